"""The odometry fit (CMDash'05 report, section 6.3): maximum speeds and correction factors from a warm-up.

- Maximum speeds, from the max-speed runs: the robot's progress along the commanded axis (or its
  heading, for turns) against time; the acceleration ramps are found from the local speed and
  left out; a robust (Huber) line through the steady part gives the speed, with a standard error
  that allows for the gait's correlated sway (Newey-West). The ramp before the steady part gives
  the body's acceleration.
- Correction factors, from the translate and rotate runs: scale = true travel / travel the
  odometry claims, where the odometry claims the run's target (the walk's own odometry integrates
  the command until it reaches the target). True travel is measured between the robot's rest poses
  before and after the run, along the arc it walked (SE(2) logarithm in the start frame).
  strafe_turn comes from the same runs: heading change = scale_theta * target_theta + strafe_turn *
  target_y, solved by least squares, so a sideways run's heading drift per mm of claimed sideways
  travel is the unwanted turn rate per mm/s of sideways command.

Units: mm, s, rad; speeds are positive magnitudes per direction. Frames: truth in the field frame,
travel in the robot frame at the run's start.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..io.warmup import DIRECTIONS, Run, Warmup
from .quality import check_truth, loose_warnings, run_to_run_variation, saturated, turn_rate_bound
from .speeds import AXIS_OF, SCALED_COMMAND_NOTE, bound_by_scaled_command, combine_max_speeds, full_command_runs
from .trajectory import Track, body_progress, local_slope, make_track, max_excursion, path_travel, relative_twist, \
    rest_pose, robust_mean

WINDOW_S = 0.5            # local-speed window; about one stride of an ERS-7 walk
MIN_STEADY_S = 1.0        # a max-speed run needs this much steady motion
MIN_STEADY_SAMPLES = 10
STILL_MM = 25.0           # "never moved": stayed this close to the start ...
STILL_RAD = 0.08          # ... and turned less than this
Z95 = 1.959964            # two-sided 95 % of a normal distribution
SIGN_OF = {"forward": 1, "backward": -1, "left": 1, "right": -1, "turn_left": 1, "turn_right": -1}


@dataclass
class Estimate:
    """A fitted quantity: value (None when missing), standard error (None when unknown), the runs used."""

    value: float | None = None
    sigma: float | None = None
    runs: list = field(default_factory=list)
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.value is not None

    @property
    def interval(self) -> list | None:
        """The 95 % interval [low, high] (normal, from the standard error), or None when unknown."""
        if self.value is None or self.sigma is None or not np.isfinite(self.sigma):
            return None
        return [float(self.value - Z95 * self.sigma), float(self.value + Z95 * self.sigma)]


@dataclass
class MaxSpeedRun:
    """One max-speed run's analysis (progress s in mm or rad along the commanded direction)."""

    run: Run
    t: np.ndarray
    s: np.ndarray
    speed_local: np.ndarray
    steady: tuple[float, float] | None = None
    speed: float | None = None
    sigma: float | None = None
    intercept: float | None = None
    accel: float | None = None
    ramp: dict | None = None
    problem: str | None = None
    steady_speed: float | None = None   # the steady part's line alone (speed is the whole run's when whole_run)
    steady_sigma: float | None = None
    whole_run: bool = False
    span: float | None = None           # s: the time `speed` averages the robot's wandering speed over
    meas_sigma: float | None = None     # speed's error from the camera alone (rest poses, or the line's residuals)


@dataclass
class TravelRun:
    """One translate/rotate run's analysis: travel (dx mm, dy mm, dtheta rad) in its start frame."""

    run: Run
    track: Track
    travel: np.ndarray
    sigma: np.ndarray           # standard errors of travel (NaN when unknown)
    start: object
    end: object
    problem: str | None = None
    notes: list = field(default_factory=list)


@dataclass
class OdometryFit:
    max_speed: dict
    scale: dict
    strafe_turn: Estimate
    accel: dict
    max_runs: list
    travel_runs: list
    missing: dict               # "max_speed.forward" -> why
    excluded: list              # {"run": i, "reason": ...}
    warnings: list
    run_to_run: float | None = None   # relative speed variation between runs beyond their own noise
    speed_wander: dict | None = None  # what the max speeds' run-to-run wander was taken from (speeds.py)

    def summary(self) -> dict:
        """The `fit odometry --json` figures (docs/odometry.md): values, uncertainties, what is missing."""
        def vals(d):
            return {k: e.value for k, e in d.items()}

        def sig(d):
            return {k: e.sigma for k, e in d.items()}

        def ci(d):
            return {k: e.interval for k, e in d.items()}

        return {"max_speed": vals(self.max_speed), "scale": vals(self.scale), "strafe_turn": self.strafe_turn.value,
                "uncertainty": {"max_speed": sig(self.max_speed), "scale": sig(self.scale),
                                "strafe_turn": self.strafe_turn.sigma},
                "interval": {"max_speed": ci(self.max_speed), "scale": ci(self.scale),
                             "strafe_turn": self.strafe_turn.interval, "level": 0.95},
                "run_to_run": self.run_to_run, "max_speed_wander": self.speed_wander,
                "accel": vals(self.accel), "missing": dict(self.missing), "excluded_runs": list(self.excluded),
                "warnings": list(self.warnings)}


# --- robust line fit -------------------------------------------------------------------------------

def huber_line(t: np.ndarray, s: np.ndarray, c: float = 1.345, iters: int = 30) -> tuple[float, float, np.ndarray]:
    """Huber M-estimate of s = slope * t + intercept by IRLS; returns slope, intercept, residuals."""
    w = np.ones_like(t)
    slope = intercept = 0.0
    for _ in range(iters):
        W = w.sum()
        tm, sm = (w * t).sum() / W, (w * s).sum() / W
        var = (w * (t - tm) ** 2).sum()
        if var <= 0:
            break
        new = (w * (t - tm) * (s - sm)).sum() / var
        intercept = sm - new * tm
        r = s - new * t - intercept
        scale = 1.4826 * np.median(np.abs(r - np.median(r)))
        if scale <= 1e-12:
            slope = new
            break
        u = np.abs(r) / (c * scale)
        w = np.where(u <= 1.0, 1.0, 1.0 / np.maximum(u, 1e-12))
        if abs(new - slope) <= 1e-10 * max(1.0, abs(new)):
            slope = new
            break
        slope = new
    r = s - slope * t - intercept
    return float(slope), float(intercept), r


def hac_slope_se(t: np.ndarray, r: np.ndarray, lag_s: float = 1.0) -> float:
    """Newey-West standard error of a least-squares slope with residuals r (Bartlett kernel, lag_s seconds)."""
    n = len(t)
    if n < 3:
        return float("nan")
    tc = t - t.mean()
    u = tc * r
    dt = np.median(np.diff(t))
    L = int(min(n - 1, max(1, round(lag_s / max(dt, 1e-6)))))
    S = float(u @ u)
    for k in range(1, L + 1):
        S += 2.0 * (1.0 - k / (L + 1.0)) * float(u[k:] @ u[:-k])
    den = float(tc @ tc)
    return float(np.sqrt(max(S, 0.0)) / den) * np.sqrt(n / max(n - 2, 1))


def block_slope_se(t: np.ndarray, s: np.ndarray, block_s: float = 0.5) -> float:
    """Standard error of the mean speed from the spread of the speeds of consecutive time blocks.

    The robot's real speed wanders (slip); residuals of one line hide that, the blocks show it.
    """
    k = int(min(8, max(2, np.floor((t[-1] - t[0]) / block_s))))
    edges = np.linspace(t[0], t[-1], k + 1)
    slopes = []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t <= b)
        if m.sum() >= 4:
            tc = t[m] - t[m].mean()
            slopes.append(float(tc @ (s[m] - s[m].mean()) / (tc @ tc)))
    if len(slopes) < 2:
        return float("nan")
    return float(np.std(slopes, ddof=1) / np.sqrt(len(slopes)))


# --- max-speed runs -------------------------------------------------------------------------------

def _longest_true_run(mask: np.ndarray) -> tuple[int, int] | None:
    best, start, bl = None, None, 0
    for i, m in enumerate(np.r_[mask, False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if i - start > bl:
                best, bl = (start, i - 1), i - start
            start = None
    return best


def _close_gaps(t: np.ndarray, ok: np.ndarray, near: np.ndarray, max_gap_s: float) -> np.ndarray:
    """`ok` with short interruptions filled: a run of not-ok samples shorter than max_gap_s whose
    samples are all `near` (the robot's speed wobbles with slip, it does not ramp) counts as ok."""
    out = ok.copy()
    n = len(ok)
    i = 0
    while i < n:
        if ok[i]:
            i += 1
            continue
        j = i
        while j < n and not ok[j]:
            j += 1
        if 0 < i and j < n and t[j] - t[i - 1] <= max_gap_s + 1e-9 and near[i:j].all():
            out[i:j] = True
        i = j
    return out


def progress(run: Run, track: Track) -> np.ndarray:
    """The run's progress along its commanded direction: mm along the body axis, or rad of turn."""
    d = run.direction
    sign = SIGN_OF[d]
    if AXIS_OF[d] == "theta":
        return sign * (track.theta - track.theta[0])
    bx, by = body_progress(track)
    return sign * (bx if AXIS_OF[d] == "x" else by)


def analyse_max_speed(run: Run, command_starts_at_zero: bool = False, track: Track | None = None) -> MaxSpeedRun:
    """Steady speed (positive, mm/s or rad/s) of one max-speed run, with its ramp and uncertainty.

    `command_starts_at_zero`: the warm-up says (time_origin "command start") that t = 0 is when the
    command began and t = duration when it stopped, which pins the ramps' onsets. `track`: the run's
    make_track, when already made.
    """
    track = make_track(run.truth) if track is None else track
    t = track.t
    s = progress(run, track)
    v = local_slope(t, s, WINDOW_S)
    out = MaxSpeedRun(run=run, t=t, s=s, speed_local=v)
    dist, turn = max_excursion(track)
    if dist < STILL_MM and turn < STILL_RAD:
        out.problem = (f"the robot never moved (stayed within {dist:.0f} mm and {turn:.2f} rad of its start)")
        return out
    if np.count_nonzero(np.isfinite(v)) < MIN_STEADY_SAMPLES:
        out.problem = f"too few truth samples ({len(t)}) to measure a speed; max-speed runs need a dense track"
        return out
    v90 = float(np.nanpercentile(v, 90))
    unit_min = 0.02 if AXIS_OF[run.direction] == "theta" else 5.0
    if not v90 > unit_min:
        out.problem = f"no steady motion {run.direction.replace('_', ' ')} (the robot moved, but not that way)"
        return out
    finite = np.isfinite(v)
    moving = finite & (v > 0.5 * v90)
    vp = float(np.median(v[moving]))
    seg = None
    for _ in range(4):
        dev = np.abs(v - vp)
        near = finite & (dev < 0.25 * vp)
        tol = max(0.03 * vp, 4.0 * 1.4826 * float(np.median(dev[near])) if near.any() else 0.0)
        seg = _longest_true_run(_close_gaps(t, finite & (dev <= tol), finite & (dev <= 2.0 * tol), 0.5 * WINDOW_S))
        if seg is None:
            break
        vp = float(np.median(v[seg[0]:seg[1] + 1]))
    if seg is None:
        out.problem = "no steady part found"
        return out
    # The local speed at a sample averages a window around it: trim half a window at each end so
    # that no ramp sample remains.
    ta, tb = t[seg[0]] + 0.5 * WINDOW_S, t[seg[1]] - 0.5 * WINDOW_S
    sel = (t >= ta) & (t <= tb)
    if tb - ta < MIN_STEADY_S or sel.sum() < MIN_STEADY_SAMPLES:
        out.problem = (f"steady part only {max(tb - ta, 0):.2f} s long (need {MIN_STEADY_S:g} s); "
                       "hold the maximum command longer")
        return out
    slope, icpt, r = huber_line(t[sel], s[sel])
    out.steady = (float(ta), float(tb))
    out.speed, out.intercept = slope, icpt
    hac = hac_slope_se(t[sel], r)
    out.sigma = max(hac, block_slope_se(t[sel], s[sel]))
    out.steady_speed, out.steady_sigma = out.speed, out.sigma
    out.span, out.meas_sigma = float(tb - ta), float(hac)
    whole = _whole_run_speed(run, track, s, out.sigma, tb - ta)
    if whole is not None:
        out.speed, out.sigma, out.meas_sigma = whole
        out.span = float(run.duration)
        out.whole_run = True
    resid = 1.4826 * float(np.median(np.abs(r)))
    if command_starts_at_zero:
        out.accel, out.ramp = _ramp_accel_timed(t, s, v, slope, icpt, run.duration, ta, tb)
    if out.accel is None:
        out.accel, out.ramp = _ramp_accel(t, s, v, slope, icpt, ta, resid)
    return out


def _whole_run_speed(run: Run, track: Track, s: np.ndarray, sigma_steady: float,
                     steady_s: float) -> tuple[float, float, float] | None:
    """The speed from the whole run, rest to rest: travel / duration, with its standard error and the part of
    it from the rest poses' camera noise alone; None when the record does not stand still at both ends.

    The body's response to the command is the same at the start and at the stop (a constant-acceleration
    ramp, a first-order lag: any linear response that settles to the command), so what the ramp up loses
    against the command the ramp down gains back: the travel from rest to rest is the steady speed times
    the command's `duration`, wherever t = 0 lies. It averages the gait's slip over the whole run, not
    only over the steady part the line sees. Its error: the steady part's (whose slip dominates) for
    the longer time (the slip's mean shrinks as 1 / sqrt(time)), and the rest poses' noise.
    """
    p0, p1 = rest_pose(track, at_end=False), rest_pose(track, at_end=True)
    if not (p0.stretch and p1.stretch) or not run.duration > steady_s:
        return None
    if AXIS_OF[run.direction] == "theta":
        sig_rest, sg = float(np.hypot(p0.sigma_rad, p1.sigma_rad)), track.sigma_rad
    else:
        sig_rest, sg = float(np.hypot(p0.sigma_mm, p1.sigma_mm)), track.sigma_mm
    n = len(s)
    travel = robust_mean(s[n - p1.samples:], sg) - robust_mean(s[:p0.samples], sg)
    if not travel > 0:
        return None
    se = float(np.hypot(sigma_steady * np.sqrt(steady_s / run.duration), sig_rest / run.duration))
    return float(travel / run.duration), se, float(sig_rest / run.duration)


def _still(v_local: np.ndarray, v: float) -> bool:
    """The robot stands in this window: its local speed is small beside the run's speed, on average
    and everywhere (camera noise makes single samples wobble)."""
    x = v_local[np.isfinite(v_local)]
    return x.size > 0 and abs(float(np.mean(x))) < 0.1 * v and float(np.max(np.abs(x))) < 0.35 * v


def _ramp_accel_timed(t, s, v_local, v, b, duration, ta, tb) -> tuple[float | None, dict | None]:
    """The ramps' acceleration when the record says the command started at t = 0 and stopped at
    `duration`: a constant-acceleration ramp from rest at t = 0 meets the steady line s = v t + b
    after tau = 2 (t_cross - 0), where the line crosses the rest level; the stop likewise. The mean
    of the two ramps (either alone if only one is seen)."""
    taus = []
    rest0 = t <= min(0.0, t[0] + 0.4)
    if rest0.sum() >= 3 and _still(v_local[rest0], v):
        s0 = float(np.median(s[rest0]))
        taus.append(2.0 * ((s0 - b) / v - 0.0))
    rest1 = t >= max(t[-1] - 0.4, duration + 0.3)
    if rest1.sum() >= 3 and _still(v_local[rest1], v):
        s1 = float(np.median(s[rest1]))
        taus.append(2.0 * (s1 - (v * duration + b)) / v)
    taus = [x for x in taus if 0.02 <= x <= 3.0]
    if not taus or ta < 0.0 or tb > duration:
        return None, None
    tau = float(np.mean(taus))
    return float(v / tau), {"onset": 0.0, "ramp_s": tau, "ramps": len(taus), "timed": True}


def _ramp_accel(t, s, v_local, v, b, t_steady, resid_sigma) -> tuple[float | None, dict | None]:
    """The acceleration of the ramp before the steady part: a constant-acceleration start that joins
    the steady line smoothly, fitted to the samples before the steady part. None when the record
    does not begin at rest (then the onset is not seen) or the best ramp is at the search's edge."""
    pre = t < t_steady
    rest = t <= t[0] + 0.4
    if pre.sum() < 8 or rest.sum() < 3 or v <= 0 or not _still(v_local[rest], v):
        return None, None
    s0 = float(np.median(s[rest]))
    tt, ss = t[pre], s[pre]
    cap = (6.0 * max(resid_sigma, 1e-9)) ** 2
    best = None
    for tau in np.geomspace(0.02, 3.0, 150):
        ts = (s0 - b) / v - 0.5 * tau
        m = np.where(tt < ts, s0, np.where(tt < ts + tau, s0 + 0.5 * v / tau * (tt - ts) ** 2, v * tt + b))
        r = ss - m
        cost = float(np.sum(np.minimum(r * r, cap)))
        if best is None or cost < best[0]:
            best = (cost, tau, ts)
    _, tau, ts = best
    if tau <= 0.021 or tau >= 2.9 or ts < t[0]:
        return None, None
    return float(v / tau), {"onset": float(ts), "ramp_s": float(tau), "rest": s0}


def _combine(values, sigmas, runs) -> Estimate:
    v = np.asarray(values, float)
    s = np.asarray([x if x is not None and np.isfinite(x) and x > 0 else np.nan for x in sigmas], float)
    if len(v) == 1:
        return Estimate(float(v[0]), None if np.isnan(s[0]) else float(s[0]), list(runs))
    if np.all(np.isfinite(s)):
        w = 1.0 / s ** 2
        m = float((w * v).sum() / w.sum())
        se = float(np.sqrt(1.0 / w.sum()))
    else:
        m, se = float(v.mean()), float("nan")
    scatter = float(v.std(ddof=1) / np.sqrt(len(v)))
    se = scatter if not np.isfinite(se) else max(se, scatter)
    return Estimate(m, se, list(runs))


# --- translate / rotate runs ---------------------------------------------------------------------------

def dense_track(run: Run, track: Track) -> bool:
    """Whether a track follows the robot closely enough to count its turns and integrate its path: ten
    samples or more, no gap in which the robot could turn half a turn unseen (at 1.5 x the commanded
    turn rate plus 0.5 rad/s, which covers a strafe's own turn)."""
    return len(track) >= 10 and track.max_gap * turn_rate_bound(run) < np.pi


def analyse_travel(run: Run, track: Track | None = None) -> TravelRun:
    """True travel (dx, dy mm; dtheta rad) of a translate/rotate run, rest to rest, along the robot's axes.

    A dense track is integrated along the whole recorded path in the robot's own frame, at the heading
    the truth gives at every sample (trajectory.path_travel): exact for any path, however much the
    strafe turns the robot. A sparse track (a tape measure: a start and an end pose) can only give the
    constant twist that joins its ends (SE(2) logarithm in the start frame): exact for an arc, and for
    translations only while the turn stays under 1.5 rad.
    """
    track = make_track(run.truth) if track is None else track
    p0, p1 = rest_pose(track, at_end=False), rest_pose(track, at_end=True)
    dth = p1.theta - p0.theta
    notes = []
    target = run.target
    if dense_track(run, track):
        travel = path_travel(track, p0, p1)
    else:
        k = np.round((target[2] - dth) / (2 * np.pi))
        if k != 0:
            notes.append(f"heading change taken as {dth + 2 * np.pi * k:.3f} rad (nearest to the target; "
                         "the track is too sparse to count turns)")
        dth = dth + 2 * np.pi * k
        travel = relative_twist(p0, p1, dth)
        if abs(dth) >= 1.5 and run.kind == "translate":
            travel[:2] = np.nan
    se_p = float(np.hypot(p0.sigma_mm, p1.sigma_mm))
    se_a = float(np.hypot(p0.sigma_rad, p1.sigma_rad))
    slip = _slip_se(run, track)
    if slip is not None:
        k = 2 if run.kind == "rotate" else int(np.argmax(np.abs(target[:2])))
        if k == 2:
            se_a = float(np.hypot(se_a, slip))
        else:
            se_p = float(np.hypot(se_p, slip))
    out = TravelRun(run=run, track=track, travel=travel, sigma=np.array([se_p, se_p, se_a]), start=p0, end=p1,
                    notes=notes)
    dist, turn = max_excursion(track)
    if dist < STILL_MM and turn < STILL_RAD:
        out.problem = f"the robot never moved (stayed within {dist:.0f} mm and {turn:.2f} rad of its start)"
        return out
    if run.kind == "translate" and not np.all(np.isfinite(travel[:2])):
        out.problem = (f"turned {dth:.2f} rad during a translation and the track is too sparse to follow the "
                       "path; cannot measure its travel")
        return out
    # A run that went the other way than its target says is a mislabelled or mis-tracked run, not a
    # scale: a least-squares fit through it would give a factor the core refuses (or a silly one).
    k = 2 if run.kind == "rotate" else int(np.argmax(np.abs(target[:2])))
    if travel[k] * target[k] < 0:
        what = "turned" if k == 2 else "moved"
        unit = "rad" if k == 2 else "mm"
        out.problem = (f"the robot {what} the wrong way ({travel[k]:.3g} {unit} along {'xy'[k] if k < 2 else 'theta'}"
                       f", target {target[k]:.3g} {unit})")
        return out
    if p0.moving:
        notes.append("the robot was already moving when the record began; travel is measured from the first samples")
    if p1.moving:
        notes.append("the robot was still moving when the record ended; travel is measured to the last samples")
    return out


def _slip_se(run: Run, track: Track) -> float | None:
    """Standard error a run's travel gets from the robot's wandering speed (mm or rad), from a dense
    track: the spread of block speeds over the middle 80 % of the travel, times the travel's duration."""
    if len(track) < 20:
        return None
    if run.kind == "rotate":
        s = np.sign(run.target[2]) * (track.theta - track.theta[0])
    else:
        bx, by = body_progress(track)
        k = int(np.argmax(np.abs(run.target[:2])))
        s = np.sign(run.target[k]) * (bx if k == 0 else by)
    total = float(np.median(s[-5:]))
    if not total > 0:
        return None
    m = (s > 0.1 * total) & (s < 0.9 * total)
    if m.sum() < 10:
        return None
    tm, sm = track.t[m], s[m]
    speed = (sm[-1] - sm[0]) / max(tm[-1] - tm[0], 1e-9)
    se = block_slope_se(tm, sm)
    if not (np.isfinite(se) and speed > 0):
        return None
    return float(se * total / speed)


def _lstsq(A: np.ndarray, d: np.ndarray, sd: np.ndarray):
    """Least squares with a standard error from the runs' own noise and from their scatter (the larger)."""
    AtA = A.T @ A
    inv = np.linalg.inv(AtA)
    x = inv @ A.T @ d
    se = np.full(len(x), np.nan)
    if np.all(np.isfinite(sd)):
        cov = inv @ A.T @ np.diag(sd ** 2) @ A @ inv
        se = np.sqrt(np.diag(cov))
    dof = len(d) - len(x)
    if dof > 0:
        rss = float(np.sum((d - A @ x) ** 2))
        se_sc = np.sqrt(np.diag(inv) * rss / dof)
        se = np.where(np.isfinite(se), np.maximum(se, se_sc), se_sc)
    return x, se


# --- the whole fit ---------------------------------------------------------------------------------

def fit_warmup(w: Warmup) -> OdometryFit:
    """Fit max speeds, accelerations, scales and strafe_turn from a validated warm-up.

    Quantities the warm-up cannot give (no run for them, or every such run unusable) are None and
    listed in `missing` with the reason; unusable runs are listed in `excluded`. A run whose truth
    cannot be used at all (check_truth) raises DataError naming it.
    """
    excluded, warnings, missing = [], [], {}
    tracks = {}
    for r in w.runs:
        tracks[r.index] = make_track(r.truth)
        check_truth(w, r, tracks[r.index])
    max_runs = []
    timed = str(w.extra.get("time_origin", "")).lower() == "command start"
    for r in w.runs_of("max_speed"):
        a = analyse_max_speed(r, timed, tracks[r.index])
        max_runs.append(a)
        if a.problem:
            excluded.append({"run": r.index, "kind": r.kind, "direction": r.direction, "reason": a.problem})
    for r in full_command_runs(w, max_runs):
        # A translate or rotate run at the walk's full command is a max-speed run too; if its steady part
        # cannot be measured it simply adds nothing (it is not excluded: its travel may still serve).
        a = analyse_max_speed(r, timed, tracks[r.index])
        if a.problem is None:
            max_runs.append(a)
    max_speed, accel_dir = {}, {}
    for d in DIRECTIONS:
        good = [a for a in max_runs if a.run.direction == d and a.speed is not None]
        if good:
            max_speed[d] = _combine([a.speed for a in good], [a.sigma for a in good], [a.run.index for a in good])
            acc = [a.accel for a in good if a.accel is not None]
            accel_dir[d] = float(np.median(acc)) if acc else None
        else:
            tried = [a for a in max_runs if a.run.direction == d]
            why = ("no max-speed run " + d.replace("_", " ")) if not tried else "; ".join(
                f"run {a.run.index}: {a.problem}" for a in tried)
            max_speed[d] = Estimate(note=why)
            missing[f"max_speed.{d}"] = why
            accel_dir[d] = None
    accel = {}
    for axis, pair in (("x", ("forward", "backward")), ("y", ("left", "right")), ("theta", ("turn_left", "turn_right"))):
        vals = [accel_dir[d] for d in pair if accel_dir[d] is not None]
        # The slower direction bounds the axis: the pipeline must never ask for more than the body gives.
        accel[axis] = Estimate(min(vals)) if vals else Estimate(note="no ramp measured on this axis")
        if not vals:
            missing[f"accel.{axis}"] = "no max-speed run on this axis started at rest with a measurable ramp"

    travel_runs = []
    for r in w.runs:
        if r.kind in ("translate", "rotate"):
            a = analyse_travel(r, tracks[r.index])
            if a.problem is None:
                a.problem = saturated(a, max_speed)
            travel_runs.append(a)
            if a.problem:
                excluded.append({"run": r.index, "kind": r.kind, "reason": a.problem})
            for n in a.notes:
                warnings.append(f"run {r.index} ({r.kind}): {n}")
    good = [a for a in travel_runs if a.problem is None]
    rtr = run_to_run_variation(good)
    scale = {}
    for k, axis in ((0, "x"), (1, "y")):
        rows = [a for a in good if a.run.kind == "translate" and abs(a.run.target[k]) > 0]
        if not rows:
            why = f"no usable translate run along {axis}"
            scale[axis] = Estimate(note=why)
            missing[f"scale.{axis}"] = why
            continue
        A = np.array([[a.run.target[k]] for a in rows])
        d = np.array([a.travel[k] for a in rows])
        sd = np.hypot([a.sigma[k] for a in rows], rtr * np.abs(d))
        x, se = _lstsq(A, d, sd)
        scale[axis] = Estimate(float(x[0]), _none(se[0]), [a.run.index for a in rows])
    # Heading change = scale_theta * target_theta + strafe_turn * target_y, over every usable run.
    rows = [a for a in good if abs(a.run.target[2]) > 0 or abs(a.run.target[1]) > 0]
    has_t = any(abs(a.run.target[2]) > 0 for a in rows)
    has_y = any(abs(a.run.target[1]) > 0 for a in rows)
    cols = [c for c, h in ((2, has_t), (1, has_y)) if h]
    if not has_t:
        missing["scale.theta"] = "no usable rotate run"
    if not has_y:
        missing["strafe_turn"] = "no usable sideways translate run (strafe_turn comes from their heading drift)"
    if cols:
        use = [a for a in rows if all(abs(a.run.target[c]) == 0 for c in (1, 2) if c not in cols)]
        A = np.array([[a.run.target[c] for c in cols] for a in use])
        d = np.array([a.travel[2] for a in use])
        sd = np.hypot([a.sigma[2] for a in use], rtr * np.abs(d))
        x, se = _lstsq(A, d, sd)
        sol = dict(zip(cols, zip(x, se)))
        ids = [a.run.index for a in use]
        scale["theta"] = (Estimate(float(sol[2][0]), _none(sol[2][1]), [a.run.index for a in use
                                                                        if abs(a.run.target[2]) > 0])
                          if 2 in sol else Estimate(note=missing["scale.theta"]))
        strafe = (Estimate(float(sol[1][0]), _none(sol[1][1]), [i for a, i in zip(use, ids) if abs(a.run.target[1]) > 0])
                  if 1 in sol else Estimate(note=missing["strafe_turn"]))
    else:
        scale["theta"] = Estimate(note=missing["scale.theta"])
        strafe = Estimate(note=missing["strafe_turn"])
    scale = {k: scale[k] for k in ("x", "y", "theta")}
    # The max speeds again, now that the runs' variation is known: the mean over every run at full command,
    # weighted by length and noise (speeds.py). The first pass above only decided which runs were saturated.
    by_dir = {d: [a for a in max_runs if a.run.direction == d and a.speed is not None] for d in DIRECTIONS}
    combined, wander = combine_max_speeds({d: r for d, r in by_dir.items() if r}, rtr,
                                          lambda v, sg, ids, note: Estimate(v, sg, ids, note))
    max_speed.update(combined)
    bound_by_scaled_command(max_speed, max_runs, scale)
    fit = OdometryFit(max_speed=max_speed, scale=scale, strafe_turn=strafe, accel=accel, max_runs=max_runs,
                      travel_runs=travel_runs, missing=missing, excluded=excluded, warnings=warnings,
                      run_to_run=float(rtr), speed_wander=wander)
    fit.warnings += loose_warnings(fit)
    return fit


def _none(x) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None
