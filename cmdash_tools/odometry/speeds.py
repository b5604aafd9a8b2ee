"""Max speeds from every run at full command: the robot's mean speed there, weighted by length and noise.

Which runs count (full_command_runs), how they combine (combine_max_speeds) and the bound by scale x command
(bound_by_scaled_command); fit.fit_warmup calls them in that order.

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

import dataclasses

import numpy as np

from ..io.warmup import Run, Warmup

AXIS_OF = {"forward": "x", "backward": "x", "left": "y", "right": "y", "turn_left": "theta", "turn_right": "theta"}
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


SCALED_COMMAND_NOTE = "faster than the scaled command"


def bound_by_scaled_command(max_speed: dict, max_runs: list, scale: dict) -> None:
    """A max speed is at most the scale times the walk's maximum command (the body's limit can only lower
    it: true max = min(scale * command, limit)). Runs that read faster than that walked with more slip than
    average, and the body's limit does not bind below the scaled command (else they would read slower):
    both then measure scale * command, the runs over their own time and the translate or rotate runs over
    theirs. The max speed is the two combined by inverse variance (the scaled command's error is the
    scale's times the command). Runs more than 3 standard errors above it contradict the bound rather than
    show slip (or an error is unknown): the max speed is then the scaled command, with the larger error.
    Its `note` says so."""
    for d, e in max_speed.items():
        sc = scale.get(AXIS_OF[d])
        if not (e.ok and sc is not None and sc.ok):
            continue
        k = {"x": 0, "y": 1, "theta": 2}[AXIS_OF[d]]
        cmd = [abs(float(a.run.command[k])) for a in max_runs if a.run.index in e.runs]
        if not cmd:
            continue
        m = float(np.median(cmd))
        cap = sc.value * m
        if e.value <= cap:
            continue
        note = f"the runs read {e.value:.4g}, {SCALED_COMMAND_NOTE} (scale.{AXIS_OF[d]} x {m:.4g} = {cap:.4g}): slip"
        known = bool(e.sigma and sc.sigma and np.isfinite(e.sigma) and np.isfinite(sc.sigma))
        if known and e.value - cap <= 3.0 * np.hypot(e.sigma, sc.sigma * m):
            value, se = _combine_two(e.value, e.sigma, cap, sc.sigma * m)
            note += "; combined with it by inverse variance"
        else:
            # Far beyond what slip explains (or errors unknown): the runs contradict the physics; the bound holds.
            value, se = cap, (max(e.sigma, sc.sigma * m) if known else e.sigma)
            note += "; capped at the scaled command"
        e.note = f"{e.note}; {note}" if e.note else note
        e.value, e.sigma = float(value), se


def _combine_two(a: float, sa: float, b: float, sb: float) -> tuple[float, float]:
    wa, wb = 1.0 / sa ** 2, 1.0 / sb ** 2
    return (wa * a + wb * b) / (wa + wb), float(np.sqrt(1.0 / (wa + wb)))


def full_command_runs(w: Warmup, max_runs: list) -> list[Run]:
    """The translate and rotate runs whose command asks, on one axis only, for at least what that direction's
    max-speed runs asked (the walk's maximum): their steady stretch measures the max speed as well. Returned
    as copies that carry the direction (their kind and index stay theirs)."""
    top = {}
    for a in max_runs:
        k = {"x": 0, "y": 1, "theta": 2}[AXIS_OF[a.run.direction]]
        top[a.run.direction] = max(top.get(a.run.direction, 0.0), abs(float(a.run.command[k])))
    out = []
    for r in w.runs:
        if r.kind not in ("translate", "rotate"):
            continue
        axes = np.flatnonzero(np.abs(r.command) > 0)
        if len(axes) != 1:
            continue
        k = int(axes[0])
        d = (("forward", "backward"), ("left", "right"), ("turn_left", "turn_right"))[k][0 if r.command[k] > 0 else 1]
        if d in top and abs(float(r.command[k])) >= 0.995 * top[d]:
            out.append(dataclasses.replace(r, direction=d))
    return out
