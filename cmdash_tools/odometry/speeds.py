"""Max speeds from every max-speed run: the robot's mean speed at full command, weighted by length and noise.

A run's speed (fit.analyse_max_speed) is off the robot's max speed by the camera's noise (the run's
`meas_sigma`: its rest poses over the duration, or the steady line's residuals) and by how the robot's speed
wandered during that run (slip, the battery, the carpet: +-1 % from run to run), which its own track cannot
show. The max speed is the mean over the runs at full command, so each direction's is the weighted mean of
its runs' speeds with

    var_i = meas_i^2 + q v^2 / T_i

T_i (s) being the time run i's speed averages the robot's speed over (the duration for a rest-to-rest
speed, the steady part for a line) and q (relative variance x s) the robot's wander, pooled over every
direction with repeated runs (the robot, its battery and its carpet are the same in all of them). The
standard error is scaled by t_0.975(dof) / 1.96, so that value +- 1.96 se is the Student-t interval of a
mean whose variance was estimated from q's degrees of freedom. With too
few repeated runs to measure q (one run per direction) each run's error is its own within-run estimate plus
the run-to-run variation of the translate and rotate runs (fit step 7), and the intervals are wide: they say
how little one run per direction tells (docs/odometry.md, "Max speeds").

Units: speeds mm/s or rad/s (positive magnitudes), times s.
"""

from __future__ import annotations

import numpy as np

MIN_SLIP_DOF = 3        # repeated runs (beyond the first of each direction) needed to measure q
Z95 = 1.959964


def t975(dof: int) -> float:
    """The two-sided 95 % quantile of Student's t with `dof` degrees of freedom (Cornish-Fisher expansion
    about the normal's; within 1 % for dof >= 3, 0.2 % for dof >= 6)."""
    z, n = Z95, float(dof)
    return z + (z ** 3 + z) / (4 * n) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * n * n) \
        + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * n ** 3)


def _usable(a) -> bool:
    return a.speed is not None and a.span is not None and a.span > 0 and a.meas_sigma is not None \
        and np.isfinite(a.meas_sigma)


def slip_variance(by_dir: dict) -> tuple[float, int]:
    """(q, degrees of freedom): the robot's speed wander, relative variance x s, from the scatter of the
    repeated runs of each direction about their direction's length-weighted mean, less what the camera's
    noise explains. `by_dir`: direction -> list of MaxSpeedRun with a speed."""
    num, dof = 0.0, 0
    for runs in by_dir.values():
        runs = [a for a in runs if _usable(a)]
        n = len(runs)
        if n < 2:
            continue
        T = np.array([a.span for a in runs])
        v = np.array([a.speed for a in runs])
        m = np.array([a.meas_sigma for a in runs]) ** 2
        vbar = float((T * v).sum() / T.sum())
        r = v / vbar - 1.0
        # E[sum T_i r_i^2] = q (n - 1) + (camera part): weights T_i are the inverse of the slip's variance.
        num += float((T * r * r).sum() - (T * m).sum() / vbar ** 2 * (n - 1) / n)
        dof += n - 1
    return (max(num, 0.0) / dof if dof else 0.0), dof


def _weighted(v: np.ndarray, var: np.ndarray) -> tuple[float, float]:
    w = 1.0 / var
    return float((w * v).sum() / w.sum()), float(np.sqrt(1.0 / w.sum()))


def combine_max_speeds(by_dir: dict, rtr: float, estimate) -> tuple[dict, dict]:
    """Per direction an `estimate(value, sigma, runs, note)` of the max speed from all its runs, and what the
    wander was taken from: {"q", "dof", "source", "per_run_4s"} (per_run_4s: the relative error one 4 s run
    gets from the wander, sqrt(q / 4 s)).

    `by_dir`: direction -> list of MaxSpeedRun with a speed (at least one). `rtr`: the translate and rotate
    runs' relative run-to-run variation (quality.run_to_run_variation), used when q cannot be measured.
    """
    q, dof = slip_variance(by_dir)
    pooled = dof >= MIN_SLIP_DOF
    out = {}
    for d, runs in by_dir.items():
        v = np.array([a.speed for a in runs], float)
        ids = [a.run.index for a in runs]
        vbar = float(np.mean(v))
        if pooled and all(_usable(a) for a in runs):
            var = np.array([a.meas_sigma ** 2 + q * vbar ** 2 / a.span for a in runs])
            note = f"mean of {len(runs)} runs" if len(runs) > 1 else ""
        else:
            # The run's own estimate (camera noise and the wander seen within it) and the other runs' variation.
            sig = np.array([a.sigma if a.sigma is not None and np.isfinite(a.sigma) else np.nan for a in runs])
            var = sig ** 2 + (rtr * vbar) ** 2
            note = ("one run: its run-to-run variation is not measured, the interval is wide"
                    if len(runs) == 1 else f"mean of {len(runs)} runs")
        if not np.all(np.isfinite(var) & (var > 0)):
            sc = float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else None
            out[d] = estimate(float(np.mean(v)), sc, ids, note)
            continue
        value, se = _weighted(v, var)
        if pooled:
            # q is estimated from `dof` degrees of freedom: value +- 1.96 se is then the Student-t 95 % interval.
            se *= t975(dof) / Z95
        out[d] = estimate(value, se, ids, note)
    info = {"q": float(q), "dof": int(dof), "per_run_4s": float(np.sqrt(q / 4.0)),
            "source": "repeated max-speed runs" if pooled else
            "each run's own wander and the translate/rotate runs' variation (too few repeated max-speed runs)"}
    return out, info
