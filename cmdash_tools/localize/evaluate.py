"""`cmdash eval localization`'s scoring: the onboard localization against a run's truth, with baselines.

Four localizations of the same percepts in the same run:
- `mcl`: the filter, started at the first true pose (a robot knows where it is put on the field);
- `no_resetting`: the same with sensor resetting off (plain MCL);
- `anywhere`: the filter started anywhere (no initial pose);
- `dead_reckoning`: odometry alone from the first true pose (the core's filter with one sample, no
  noise and no percepts: the odometry differences composed).

Figures (mm, degrees, s):
- settled error: frames 5 s after the start and 5 s after each kidnap (issue 16's definition);
  median and 90th percentile of position and heading error;
- recovery after each kidnap: the time from the kidnap until the error is under 300 mm and 20 degrees
  and stays there for 1 s (null: not within the run), and the share recovered within 3 s;
- convergence when starting anywhere: the same measured from the start (before the first kidnap);
- blocked stretches: the largest error during them and 3 s after, leaving out the 5 s after a kidnap
  (a kidnap can fall in or just after a blocked stretch; its error is the recovery's figure);
- frames without percepts: how many, the longest stretch of them, and the largest settled error in
  them and the 1 s after.
"""

from __future__ import annotations

import math

import numpy as np

from ..io.runs import Run, run_truth
from .run import localize

SETTLE_S = 5.0
RECOVER_MM, RECOVER_DEG, RECOVER_HOLD_S, RECOVER_WITHIN_S = 300.0, 20.0, 1.0, 3.0
TARGETS = {"settled_median_mm": 80.0, "settled_median_deg": 3.0, "settled_p90_mm": 200.0, "settled_p90_deg": 8.0,
           "kidnap_recovered_share": 0.95, "anywhere_converged_s": 5.0}
DEAD_RECKONING = {"samples": 1, "trans_per_mm": 0.0, "trans_per_rad": 0.0, "rot_per_rad": 0.0, "rot_per_mm": 0.0,
                  "trans_floor": 0.0, "rot_floor": 0.0, "resetting": 0}


def errors(est: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (mm) and absolute heading (deg) error per frame."""
    pos = np.hypot(est[:, 0] - truth[:, 0], est[:, 1] - truth[:, 1])
    d = (est[:, 2] - truth[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return pos, np.degrees(np.abs(d))


def settled_mask(t: np.ndarray, kidnaps: list[int]) -> np.ndarray:
    m = t - t[0] >= SETTLE_S
    for k in kidnaps:
        m &= ~((t >= t[k]) & (t < t[k] + SETTLE_S))
    return m


def recovery_time(t, pos, deg, start: int, end: int | None = None) -> float | None:
    """Seconds from frame `start` until the error is under the thresholds and stays there for 1 s
    (within frames [start, end)); None when it never is."""
    end = len(t) if end is None else end
    ok, tt = ((pos < RECOVER_MM) & (deg < RECOVER_DEG))[start:end], t[start:end]
    for i in np.flatnonzero(ok):
        if ok[(tt >= tt[i]) & (tt < tt[i] + RECOVER_HOLD_S)].all():
            return float(tt[i] - tt[0])
    return None


def _stats(pos, deg, mask) -> dict:
    if not mask.any():
        return {"frames": 0, "median_mm": None, "p90_mm": None, "median_deg": None, "p90_deg": None}
    return {"frames": int(mask.sum()), "median_mm": float(np.median(pos[mask])), "p90_mm": float(np.percentile(pos[mask], 90)),
            "median_deg": float(np.median(deg[mask])), "p90_deg": float(np.percentile(deg[mask], 90))}


def score(run: Run, est: dict, truth: np.ndarray, events: list[list[str]]) -> dict:
    t = run.t
    kid = [i for i, e in enumerate(events) if "kidnapped" in e]
    pos, deg = errors(est["pose"], truth)
    rec = []
    for n, k in enumerate(kid):
        end = kid[n + 1] if n + 1 < len(kid) else None
        rec.append({"t": float(t[k]), "frame": run.set.frames[k].id, "recovery_s": recovery_time(t, pos, deg, k, end)})
    within = [r["recovery_s"] is not None and r["recovery_s"] <= RECOVER_WITHIN_S for r in rec]
    settled = settled_mask(t, kid)
    after_kidnap = ~settled & (t - t[0] >= SETTLE_S)
    near_block = _within(t, np.array(["blocked" in e for e in events]), 3.0) & ~after_kidnap
    blind = est["terms"] == 0
    near_blind = _within(t, blind, 1.0) & settled
    return {"settled": _stats(pos, deg, settled), "all": _stats(pos, deg, np.ones(len(t), bool)),
            "kidnaps": rec, "recovered_within_3s": float(np.mean(within)) if within else None,
            "converged_s": recovery_time(t, pos, deg, 0, kid[0] if kid else None),
            "blocked_max_mm": float(pos[near_block].max()) if near_block.any() else None,
            "blocked_max_deg": float(deg[near_block].max()) if near_block.any() else None,
            "no_percept_frames": int(blind.sum()), "no_percept_longest_s": _longest(t, blind),
            "no_percept_max_mm": float(pos[near_blind].max()) if near_blind.any() else None,
            "resets": int(est["resets"].sum()), "error_mm": pos, "error_deg": deg}


def _within(t: np.ndarray, flags: np.ndarray, after_s: float) -> np.ndarray:
    """Frames that are flagged or within `after_s` seconds after a flagged one."""
    out = np.zeros(len(t), bool)
    for i in np.flatnonzero(flags):
        out |= (t >= t[i]) & (t <= t[i] + after_s)
    return out


def _longest(t: np.ndarray, flags: np.ndarray) -> float:
    """The longest stretch of consecutive flagged frames (s, from the first to one frame past the last)."""
    best, start = 0.0, None
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for i, f in enumerate(flags):
        if f and start is None:
            start = i
        if start is not None and (not f or i == len(t) - 1):
            last = i - 1 if not f else i
            best = max(best, float(t[last] - t[start]) + step)
            start = None
    return best


def evaluate_run(run: Run, percepts: list[dict], params: dict | None = None) -> dict:
    """The four localizations and their scores; arrays kept for the plots."""
    truth, events = run_truth(run)
    start = truth[0]
    runs = {"mcl": localize(run, percepts, start, params),
            "no_resetting": localize(run, percepts, start, {**(params or {}), "resetting": 0}),
            "anywhere": localize(run, percepts, None, params),
            "dead_reckoning": localize(run, [None] * len(run), start, DEAD_RECKONING)}
    scores = {k: score(run, v, truth, events) for k, v in runs.items()}
    return {"truth": truth, "events": events, "estimates": runs, "scores": scores}


def summary(run: Run, ev: dict, percept_source: str) -> dict:
    """The --json figures (no arrays)."""
    sc = {k: {kk: vv for kk, vv in v.items() if kk not in ("error_mm", "error_deg")} for k, v in ev["scores"].items()}
    m = sc["mcl"]
    figs = {"settled_median_mm": m["settled"]["median_mm"], "settled_median_deg": m["settled"]["median_deg"],
            "settled_p90_mm": m["settled"]["p90_mm"], "settled_p90_deg": m["settled"]["p90_deg"],
            "kidnap_recovered_share": m["recovered_within_3s"], "anywhere_converged_s": sc["anywhere"]["converged_s"]}
    met = {}
    for k, target in TARGETS.items():
        v = figs[k]
        if v is None:
            met[k] = None
        elif k == "kidnap_recovered_share":
            met[k] = v >= target
        else:
            met[k] = v <= target
    frames_with = sum(1 for p in ev.get("percepts", []) if p)
    return {"run": str(run.set.root), "frames": len(run), "duration_s": float(run.t[-1] - run.t[0]),
            "percepts": percept_source, "kidnaps": len(m["kidnaps"]), "figures": figs, "targets": TARGETS,
            "targets_met": met, "filters": sc, **({"frames_with_percepts": frames_with} if frames_with else {})}
