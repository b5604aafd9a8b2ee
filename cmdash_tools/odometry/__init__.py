"""Odometry calibration from warm-up runs (CMDash'05 report, section 6.3) and the square test.

fit: max speeds, accelerations, scales and strafe_turn from a `cmdash-warmup/1` file (with 95 % intervals).
quality: what the fit checks about the runs (unusable truth, saturated runs, run-to-run variation, loose parameters).
pipeline: the Python face of the core's motion pipeline (the odometry table's parameters).
square: the UMBmark-style check through the core's pipeline. workflow: what the commands and the
demo call. sweep: the accuracy sweep over many simulated robots.
"""
