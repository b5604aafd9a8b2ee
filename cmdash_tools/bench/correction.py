"""Bench suite "correction": the core's colour correction of a 208 x 160 frame beside NumPy.

The baseline is what a NumPy user writes for the same tables: fancy indexing of each channel's
(R, 256) table by (radius, value). A second case holds the fastest NumPy variant we found (one
np.take over flat indices prepared once), with no target, so the ratio to the best NumPy is shown too.
"""

from __future__ import annotations

import numpy as np

from . import Case, suite

WIDTH, HEIGHT = 208, 160
BATCH = 64  # frames per call


def _setup():
    from ..chroma import model
    from ..chroma.onboard import correction_from_coefficients
    from ..synth.uniform import camera_coefficients, render_uniform_frames

    coeffs = camera_coefficients(1, WIDTH, HEIGHT)
    frames = [f for _, _, f in render_uniform_frames(6, 11, coeffs, WIDTH, HEIGHT)]
    rng = np.random.default_rng(5)
    frames += [rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8) for _ in range(2)]
    corr = correction_from_coefficients(coeffs, WIDTH, HEIGHT)
    radius = model.radius_table(WIDTH, HEIGHT)
    luts = [model.correction_table(coeffs[c], model.n_radii(WIDTH, HEIGHT)) for c in range(3)]
    return frames, corr, radius, luts


@suite("correction")
def cases() -> list[Case]:
    frames, corr, radius, luts = _setup()
    out = np.empty_like(frames[0])
    n = len(frames)

    def core():
        for k in range(BATCH):
            corr.apply(frames[k % n], out)
        return BATCH

    def fancy():
        for k in range(BATCH):
            f = frames[k % n]
            for c in range(3):
                out[..., c] = luts[c][radius, f[..., c]]
        return BATCH

    flat = np.concatenate([t.ravel() for t in luts])
    base = (np.arange(3) * luts[0].size)[None, None, :] + radius.astype(np.intp)[..., None] * 256

    def take():
        for k in range(BATCH):
            np.take(flat, base + frames[k % n], out=out)
        return BATCH

    # Both must give the core's frame, or the comparison means nothing.
    ref = np.empty_like(out)
    for f in frames:
        corr.apply(f, ref)
        for c in range(3):
            out[..., c] = luts[c][radius, f[..., c]]
        assert np.array_equal(out, ref), "NumPy baseline differs from the core"
        np.take(flat, base + f, out=out)
        assert np.array_equal(out, ref), "np.take baseline differs from the core"

    return [
        Case("correct 208x160 frame (core, 4 lookups/px)", core, unit="frames/s", baseline=fancy,
             baseline_name="NumPy fancy indexing", target_rate=20000, target_ratio=5),
        Case("correct 208x160 frame vs best NumPy found", core, unit="frames/s", baseline=take,
             baseline_name="np.take, flat indices prepared once"),
    ]
