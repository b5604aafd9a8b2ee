"""Bench suite "motion": the onboard motion pipeline per tick, and the odometry fit of one warm-up.

The pipeline's baseline is what a Python user writes for the same three steps (clamp, acceleration
bound, conversion) in a plain loop; it is checked against the core before timing. The robot needs
one tick per 33 ms; the target (>= 10^6 ticks/s through the binding's batch call, i.e. < 1 us per
tick on the host) leaves the ERS-7's slower CPU a wide margin.
"""

from __future__ import annotations

import math

import numpy as np

from . import Case, suite

TICKS = 10000


def _requests(n: int) -> np.ndarray:
    k = np.arange(n)
    return np.ascontiguousarray(np.stack([600.0 * np.sin(0.05 * k), 300.0 * np.cos(0.03 * k),
                                          4.0 * np.sin(0.05 * k + 1.0)], axis=1))


def _python_pipeline(params: np.ndarray, requests: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same pipeline in plain Python (the baseline); mirrors firmware_core/src/motion.cc."""
    (_, dt, ax, ay, aa, mf, mb, ml, mr, mtl, mtr, sx, sy, sa, k) = (float(v) for v in params)
    px = py = pa = 0.0
    odo = np.empty_like(requests)
    motor = np.empty_like(requests)
    for i, (x, y, a) in enumerate(requests.tolist()):
        g = 1.0
        for v, lo, hi in ((x, mb, mf), (y, mr, ml), (a, mtr, mtl)):
            lim = hi if v >= 0 else lo
            if abs(v) > lim:
                g = min(g, lim / abs(v))
        x, y, a = x * g, y * g, a * g
        dx, dy, da = x - px, y - py, a - pa
        f = 1.0
        for d, lim in ((dx, ax * dt), (dy, ay * dt), (da, aa * dt)):
            if abs(d) > lim:
                f = min(f, lim / abs(d))
        px, py, pa = px + f * dx, py + f * dy, pa + f * da
        odo[i] = (px, py, pa)
        my = py / sy
        motor[i] = (px / sx, my, (pa - k * my) / sa)
    return odo, motor


@suite("motion")
def cases() -> list[Case]:
    from ..odometry.fit import fit_warmup
    from ..odometry.pipeline import Pipeline, default_params
    from ..synth.warmup import simulate_warmup

    params = default_params()
    params[11:15] = (0.93, 1.08, 1.06, -3e-4)
    req = _requests(TICKS)
    pipe = Pipeline(params)
    odo, motor, _ = pipe.run(req)
    o2, m2 = _python_pipeline(params, req)
    assert np.allclose(odo, o2, rtol=1e-12, atol=1e-9) and np.allclose(motor, m2, rtol=1e-12, atol=1e-9), \
        "Python baseline differs from the core"

    def core():
        pipe.reset()
        pipe.run(req)
        return TICKS

    def python():
        _python_pipeline(params, req)
        return TICKS

    warmup, _ = simulate_warmup(3)
    samples = sum(len(r.truth) for r in warmup.runs)

    def fit():
        fit_warmup(warmup)
        return 1

    return [
        Case(f"motion pipeline, {TICKS} ticks per call (core)", core, unit="ticks/s", baseline=python,
             baseline_name="plain Python loop", target_rate=1e6, target_ratio=10),
        Case(f"odometry fit of one warm-up ({len(warmup.runs)} runs, {samples} samples)", fit, unit="fits/s",
             lower_is_better=True, notes={"detail": f"{math.ceil(samples / 30)} s of 30 Hz truth"}),
    ]
