"""The onboard detectors' Python faces; the per-frame work is in the core (firmware_core).

- `lines`: field lines, L/T/X corners and the centre circle (firmware_core/src/lines.cc)
- `robots`: robots and the ball (firmware_core/src/robots.cc)
- `frame`: every detector on one frame or a whole set (`cmdash detect`), from a bundle's segmentation
  or a set's own masks
- `baseline_lsd`, `baseline_contours`: the baselines a user would write, for `cmdash eval vision
  --baseline` and `cmdash bench`
"""
