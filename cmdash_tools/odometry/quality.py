"""What the odometry fit checks about its runs (docs/odometry.md): truth that cannot be used at all (an
error naming the run), runs at the body's speed limit (excluded), the run-to-run variation the 95 %
intervals carry, parameters the runs do not pin down (warnings).

Units: mm, s, rad. The runs are fit.MaxSpeedRun / fit.TravelRun analyses; the tracks trajectory.Track.
"""

from __future__ import annotations

import numpy as np

from ..errors import DataError
from ..io.warmup import Run, Warmup
from .trajectory import Track, body_progress, find_jump

MIN_DENSE_SAMPLES = 20    # a max-speed run's track needs this many samples (an overhead camera gives ~30 per s)
# A parameter whose 95 % interval is wider than this (relative; strafe_turn: of its own size, or of the
# turn it would cause at full strafe) is not determined by the runs: the fit warns.
LOOSE_REL = {"max_speed": 0.08, "scale": 0.08, "strafe_turn": 0.5}


def turn_rate_bound(run: Run) -> float:
    """The fastest the robot may turn during a run (rad/s): 1.5 x the commanded rate plus 0.5 rad/s."""
    return abs(float(run.command[2])) * 1.5 + 0.5


def check_truth(w: Warmup, run: Run, track: Track) -> None:
    """DataError (naming the file and the run) when a run's truth cannot be used at all: a max-speed run
    with too few samples to see a speed, a dense track with a gap the robot could turn half a turn in,
    a jump no walking robot makes."""
    where = f"run {run.index} ({run.direction or run.kind})"
    if run.kind == "max_speed" and len(track) < MIN_DENSE_SAMPLES:
        raise DataError(w.path, f"{where}: only {len(track)} usable truth samples over {track.span:.2f} s; a max-speed "
                                f"run needs a dense track (at least {MIN_DENSE_SAMPLES}; an overhead camera gives ~30 per s)")
    if run.kind == "max_speed" or len(track) >= 10:
        gaps = np.diff(track.t)
        k = int(np.argmax(gaps))
        rate = turn_rate_bound(run)
        if gaps[k] * rate >= np.pi:
            raise DataError(w.path, f"{where}: the truth has a gap of {gaps[k]:.2f} s after t = {track.t[k]:.3f} s, "
                                    f"in which the robot may turn half a turn unseen (up to {rate:.2g} rad/s); "
                                    "its heading cannot be followed")
    jump = find_jump(track)
    if jump is not None:
        raise DataError(w.path, f"{where}: {jump}")


def saturated(a, max_speed: dict) -> str | None:
    """Why a translate/rotate run cannot give its scale because the body was at its speed limit the whole
    way (its travel then shows the limit, not the scale), or None.

    The run's speed over the middle of its travel (dense tracks) or its mean speed (sparse ones) is
    compared with the max-speed run's speed in the same direction: within 2 % of it (or above) is the limit.
    """
    run, target = a.run, a.run.target
    k = 2 if run.kind == "rotate" else int(np.argmax(np.abs(target[:2])))
    d = {0: ("forward", "backward"), 1: ("left", "right"), 2: ("turn_left", "turn_right")}[k][0 if target[k] > 0 else 1]
    top = max_speed.get(d)
    if top is None or not top.ok or not np.isfinite(a.travel[k]):
        return None
    total = abs(float(a.travel[k]))
    speed = total / run.duration
    tr = a.track
    if len(tr) >= 20:
        if k == 2:
            prog = np.sign(target[2]) * (tr.theta - tr.theta[0])
        else:
            prog = np.sign(target[k]) * body_progress(tr)[k]
        mid = (prog > 0.2 * total) & (prog < 0.8 * total)
        if mid.sum() >= 10:
            speed = float(np.polyfit(tr.t[mid], prog[mid], 1)[0])
    if speed < 0.98 * top.value:
        return None
    unit = "rad/s" if k == 2 else "mm/s"
    return (f"saturated throughout: it moved at {speed:.4g} {unit}, the measured maximum {d.replace('_', ' ')} is "
            f"{top.value:.4g} {unit}; its travel shows the limit, not the scale (command less than the maximum)")


def run_to_run_variation(good: list) -> float:
    """Relative speed variation between runs that their own tracks cannot show (a run walked 1 % faster
    than the next: the battery, the carpet, the gait's start), pooled over the translate and rotate runs:
    the scatter of each axis's per-run ratios travel / target about the axis's mean (relative; 0 when no
    axis has two runs).

    The runs' own noise is not subtracted: their standard errors allow for the gait's sway and are
    larger than the noise of a rest-to-rest travel, so the difference would hide the variation. The
    scatter bounds it from above, with as many degrees of freedom as there are repeated runs.
    """
    q, dof = 0.0, 0
    groups = {}
    for a in good:
        k = 2 if a.run.kind == "rotate" else int(np.argmax(np.abs(a.run.target[:2])))
        groups.setdefault(k, []).append(a)
    for k, runs in groups.items():
        r = np.array([a.travel[k] / a.run.target[k] for a in runs])
        if len(runs) < 2 or not np.all(np.isfinite(r)):
            continue
        rel = r / np.mean(r)
        q += float(np.sum((rel - 1.0) ** 2))
        dof += len(runs) - 1
    return float(np.sqrt(q / dof)) if dof else 0.0


def loose_warnings(fit) -> list[str]:
    """A warning per fitted parameter the runs do not pin down: its 95 % interval is wider than LOOSE_REL
    of its value (strafe_turn: than half its value, and than 0.05 rad/s of turn at the fastest strafe)."""
    out = []
    side = [e.value for d, e in fit.max_speed.items() if d in ("left", "right") and e.ok] or [250.0]
    entries = [(f"max_speed.{d}", e, "max_speed") for d, e in fit.max_speed.items()]
    entries += [(f"scale.{a}", e, "scale") for a, e in fit.scale.items()] + [("strafe_turn", fit.strafe_turn, "strafe_turn")]
    for name, e, group in entries:
        ci = e.interval
        if ci is None:
            continue
        half = 0.5 * (ci[1] - ci[0])
        rel = half / max(abs(e.value), 1e-12)
        if group == "strafe_turn" and half * max(side) < 0.05:
            continue
        if rel > LOOSE_REL[group]:
            out.append(f"{name} is not pinned by the runs: its 95 % interval is +-{100 * rel:.1f} % of the value "
                       f"(runs {', '.join(map(str, e.runs))}); record longer or more runs")
    return out
