"""Ground-truth trajectories of warm-up runs: outlier removal, headings, body-frame progress, rest poses.

Inputs are a run's truth samples, (N, 4) rows [t, x, y, theta] in the field frame (s, mm, mm, rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEIGHBOURS = 3          # samples each side that predict a sample when looking for camera glitches
MIN_GLITCH_MM = 20.0    # a sample further than this (and 8 sigma) from its neighbours' prediction is a glitch
MIN_GLITCH_RAD = 0.15


def wrap(a):
    """Angle(s) to [-pi, pi)."""
    return (np.asarray(a, np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def robust_sigma(x) -> float:
    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


def noise_sigma(t: np.ndarray, v: np.ndarray) -> float:
    """Per-sample noise of a smooth signal v(t), from its second differences (robust)."""
    if len(v) < 5:
        return 0.0
    dt1 = np.diff(t)
    r = dt1[1:] / dt1[:-1]
    # Second difference that is exact for a straight line on uneven sampling; its noise variance
    # is sigma^2 (1 + (1 + r)^2 + r^2).
    d = v[2:] - v[1:-1] - (v[1:-1] - v[:-2]) * r
    return robust_sigma(d / np.sqrt(2.0 + 2.0 * r + 2.0 * r * r))


_OFFSETS = np.r_[-NEIGHBOURS:0, 1:NEIGHBOURS + 1]
_PAIRS = np.triu_indices(2 * NEIGHBOURS, 1)


def _neighbour_residuals(t: np.ndarray, v: np.ndarray, angular: bool) -> np.ndarray:
    """v minus what its neighbours predict, per sample (edges use the nearest full window).

    The prediction uses a robust local velocity (median of pairwise slopes) and a median offset,
    so one glitch among the neighbours does not spoil it.
    """
    n = len(t)
    centre = np.clip(np.arange(n), NEIGHBOURS, n - 1 - NEIGHBOURS)
    idx = centre[:, None] + _OFFSETS[None, :]
    # At the edges the sample itself may be in its window: swap it for the window's centre.
    own = idx == np.arange(n)[:, None]
    idx = np.where(own, centre[:, None], idx)
    vj = v[idx] - v[:, None]
    if angular:
        vj = wrap(vj)
    tj = t[idx] - t[:, None]
    a, b = _PAIRS
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.nanmedian((vj[:, b] - vj[:, a]) / (tj[:, b] - tj[:, a]), axis=1)
    return np.median(vj - slope[:, None] * tj, axis=1)


def find_glitches(truth: np.ndarray) -> np.ndarray:
    """Boolean mask of camera mis-tracks: samples far from what their neighbours predict."""
    t, x, y, th = truth[:, 0], truth[:, 1], truth[:, 2], truth[:, 3]
    n = len(t)
    if n < 2 * NEIGHBOURS + 1:
        return np.zeros(n, bool)
    sig_p = max(noise_sigma(t, x), noise_sigma(t, y))
    sig_a = noise_sigma(t, np.unwrap(th))
    tol_p = max(MIN_GLITCH_MM, 8.0 * sig_p)
    tol_a = max(MIN_GLITCH_RAD, 8.0 * sig_a)
    ex = _neighbour_residuals(t, x, False)
    ey = _neighbour_residuals(t, y, False)
    ea = _neighbour_residuals(t, th, True)
    return (np.hypot(ex, ey) > tol_p) | (np.abs(ea) > tol_a)


@dataclass
class Track:
    """A run's truth after glitch removal: t (s), x, y (mm, field frame), theta unwrapped (rad)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    glitches: int
    sigma_mm: float
    sigma_rad: float

    def __len__(self) -> int:
        return len(self.t)

    @property
    def span(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def max_gap(self) -> float:
        return float(np.max(np.diff(self.t))) if len(self.t) > 1 else 0.0


def make_track(truth: np.ndarray) -> Track:
    """Remove camera glitches and unwrap the heading (gaps must stay under half a turn)."""
    truth = np.asarray(truth, np.float64)
    bad = find_glitches(truth)
    good = truth[~bad]
    t, x, y = good[:, 0], good[:, 1], good[:, 2]
    th = np.unwrap(good[:, 3])
    return Track(t=t, x=x, y=y, theta=th, glitches=int(bad.sum()),
                 sigma_mm=max(noise_sigma(t, x), noise_sigma(t, y)), sigma_rad=noise_sigma(t, th))


def running_median(v: np.ndarray, half: int = 2) -> np.ndarray:
    n = len(v)
    if n <= 2 * half:
        return v.copy()
    pad = np.r_[np.full(half, v[0]), v, np.full(half, v[-1])]
    win = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1)
    return np.median(win, axis=1)


def body_progress(track: Track) -> tuple[np.ndarray, np.ndarray]:
    """Travel along the robot's own x and y axes since the first sample (mm), following its heading.

    Each displacement between samples is rotated into the body frame at the (smoothed) heading of
    its midpoint, so a path that curves (a strafe that turns) still counts its full length.
    """
    th = running_median(track.theta)
    mid = 0.5 * (th[1:] + th[:-1])
    dx, dy = np.diff(track.x), np.diff(track.y)
    c, s = np.cos(mid), np.sin(mid)
    bx = np.r_[0.0, np.cumsum(c * dx + s * dy)]
    by = np.r_[0.0, np.cumsum(-s * dx + c * dy)]
    return bx, by


def local_slope(t: np.ndarray, s: np.ndarray, window: float) -> np.ndarray:
    """Least-squares slope of s(t) in a window of `window` seconds centred on each sample (NaN if < 4)."""
    lo = np.searchsorted(t, t - 0.5 * window, "left")
    hi = np.searchsorted(t, t + 0.5 * window, "right")
    t0 = t - t[0]
    c = lambda v: np.r_[0.0, np.cumsum(v)]  # noqa: E731
    n = (hi - lo).astype(float)
    st, ss, stt, sts = c(t0), c(s), c(t0 * t0), c(t0 * s)
    St, Ss, Stt, Sts = st[hi] - st[lo], ss[hi] - ss[lo], stt[hi] - stt[lo], sts[hi] - sts[lo]
    den = n * Stt - St * St
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (n * Sts - St * Ss) / den
    slope[(n < 4) | ~(np.abs(den) > 1e-12)] = np.nan
    return slope


@dataclass
class RestPose:
    """A robust pose at one end of a run (median of the samples in a short window)."""

    x: float
    y: float
    theta: float       # on the track's unwrapped scale
    samples: int
    sigma_mm: float    # standard error of (x, y), mm; NaN from a single sample
    sigma_rad: float
    moving: bool       # the robot was visibly moving inside the window
    stretch: bool = False   # from the whole still stretch at that end (still_samples), not a short window


def rest_pose(track: Track, at_end: bool, windows=(0.5, 0.25, 0.12)) -> RestPose:
    """The robot's pose at the start (or end) of a run, from every sample of the still stretch there.

    A dense track: the stretch before the robot starts (after it stops) moving, found by still_samples;
    the pose is the mean of its samples (those within 3 sigma of its median), so its error is the camera
    noise over the square root of the whole stretch's length. Without such a stretch (a sparse track, or
    one that starts moving at once): the median over the longest of `windows` (s) in which the robot is
    still; if it moves even in the shortest, that one, flagged `moving`.
    """
    k = still_samples(track, at_end)
    if k >= 3:
        sel = np.arange(len(track) - k, len(track)) if at_end else np.arange(k)
        return _stretch_pose(track, sel)
    for w in windows:
        p = _window_pose(track, at_end, w)
        if not p.moving:
            return p
    return p


STILL_Z = 4.0          # a local speed this many standard errors of its noise from zero is motion


def slope_noise(t: np.ndarray, window: float) -> np.ndarray:
    """Per sample, the standard error of local_slope's slope for unit noise per sample (1 / sqrt(sum (t - mean)^2)
    over the window); NaN where the window holds under 4 samples."""
    lo = np.searchsorted(t, t - 0.5 * window, "left")
    hi = np.searchsorted(t, t + 0.5 * window, "right")
    t0 = t - t[0]
    c = lambda v: np.r_[0.0, np.cumsum(v)]  # noqa: E731
    n = (hi - lo).astype(float)
    st, stt = c(t0), c(t0 * t0)
    St, Stt = st[hi] - st[lo], stt[hi] - stt[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        ss = Stt - St * St / n
        out = 1.0 / np.sqrt(ss)
    out[(n < 4) | ~(ss > 1e-12)] = np.nan
    return out


def still_samples(track: Track, at_end: bool, window: float = 0.5) -> int:
    """How many samples at the start (end) of a dense track the robot stands still for.

    The robot moves at a sample when the local speed of its position or heading (least-squares slope in a
    `window` s window) is more than STILL_Z standard errors of the camera's noise from zero, for at least a
    window's length in a row (a lone noisy window is not motion). The still
    stretch ends half a window before the first such sample (begins half a window after the last): a
    window's slope sees motion up to half a window ahead, so earlier samples are before the onset. 0 for a
    sparse track (under 20 samples) or one whose first (last) sample already moves.
    """
    t = track.t
    if len(t) < 20:
        return 0
    k = slope_noise(t, window)
    with np.errstate(invalid="ignore"):
        vp = np.hypot(local_slope(t, track.x, window), local_slope(t, track.y, window)) / (k * max(track.sigma_mm, 1e-3))
        va = np.abs(local_slope(t, track.theta, window)) / (k * max(track.sigma_rad, 1e-5))
    idx = np.flatnonzero(_lasting(t, (vp > STILL_Z) | (va > STILL_Z), window))
    if not idx.size:
        k = len(t)
    elif at_end:
        k = int(np.count_nonzero(t > t[idx[-1]] + 0.5 * window))
    else:
        k = int(np.count_nonzero(t < t[idx[0]] - 0.5 * window))
    # Motion slower than a window can show (a creep of a few mm/s) still drifts over the whole stretch:
    # halve the stretch, keeping the samples furthest from the run, until it shows none.
    while k >= 3 and _drifts(track, slice(len(t) - k, len(t)) if at_end else slice(0, k)):
        k //= 2
    return k


def _lasting(t: np.ndarray, mask: np.ndarray, span: float) -> np.ndarray:
    """`mask` with only its stretches of consecutive True samples that last at least `span` s: a run's motion
    lasts, a noise blip in one window (or an edge window of a few samples) does not."""
    out = np.zeros_like(mask)
    i, n = 0, len(mask)
    while i < n:
        if not mask[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and mask[j + 1]:
            j += 1
        if t[j] - t[i] >= span:
            out[i:j + 1] = True
        i = j + 1
    return out


def _drifts(track: Track, sel: slice) -> bool:
    """Whether a line through the stretch's positions or headings has a slope more than STILL_Z standard
    errors (of the camera's noise) from zero."""
    t = track.t[sel]
    tc = t - t.mean()
    ss = float(tc @ tc)
    if not ss > 0:
        return False
    for v, sg in ((track.x[sel], track.sigma_mm), (track.y[sel], track.sigma_mm), (track.theta[sel], track.sigma_rad)):
        if abs(float(tc @ (v - v.mean())) / ss) > STILL_Z * max(sg, 1e-9) / np.sqrt(ss):
            return True
    return False


def robust_mean(v: np.ndarray, sigma: float) -> float:
    """Mean of the values within 3 sigma of their median (the median itself when sigma is 0)."""
    v = np.asarray(v, np.float64)
    m = float(np.median(v))
    keep = np.abs(v - m) <= 3.0 * sigma
    return float(np.mean(v[keep])) if sigma > 0 and keep.any() else m


def _window_pose(track: Track, at_end: bool, window: float) -> RestPose:
    t = track.t
    if at_end:
        sel = np.flatnonzero(t >= t[-1] - window)
    else:
        sel = np.flatnonzero(t <= t[0] + window)
    x, y, th = track.x[sel], track.y[sel], track.theta[sel]
    n = len(sel)
    moving = False
    if n >= 3:
        k = max(1, n // 3)
        shift = np.hypot(np.median(x[-k:]) - np.median(x[:k]), np.median(y[-k:]) - np.median(y[:k]))
        turn = abs(np.median(th[-k:]) - np.median(th[:k]))
        moving = bool(shift > max(10.0, 5.0 * track.sigma_mm) or turn > max(0.03, 5.0 * track.sigma_rad))
    se_p = track.sigma_mm * 1.2533 / np.sqrt(n) if n > 1 else np.nan
    se_a = track.sigma_rad * 1.2533 / np.sqrt(n) if n > 1 else np.nan
    return RestPose(float(np.median(x)), float(np.median(y)), float(np.median(th)), n, float(se_p), float(se_a),
                    moving)


def _stretch_pose(track: Track, sel: np.ndarray) -> RestPose:
    n = len(sel)
    return RestPose(robust_mean(track.x[sel], track.sigma_mm), robust_mean(track.y[sel], track.sigma_mm),
                    robust_mean(track.theta[sel], track.sigma_rad), n, float(track.sigma_mm / np.sqrt(n)),
                    float(track.sigma_rad / np.sqrt(n)), False, True)


def relative_twist(p0: RestPose, p1: RestPose, dtheta: float) -> np.ndarray:
    """(dx, dy, dtheta): the constant body twist, integrated over the run, that takes p0 to p1.

    dx, dy are in mm along the robot's axes at the start; with dtheta = 0 this is the straight
    displacement, otherwise the SE(2) logarithm, so the travel along an arc (a strafe that turns)
    is its length and not its chord. Used for |dtheta| < 1.5 rad (translations); beyond that only
    dtheta is meaningful.
    """
    c, s = np.cos(p0.theta), np.sin(p0.theta)
    ex, ey = p1.x - p0.x, p1.y - p0.y
    rel = np.array([c * ex + s * ey, -s * ex + c * ey])
    phi = float(dtheta)
    if 1e-9 < abs(phi) < 1.5:
        a = np.sin(phi) / phi
        b = (1.0 - np.cos(phi)) / phi
        V = np.array([[a, -b], [b, a]])
        rel = np.linalg.solve(V, rel)
    return np.array([rel[0], rel[1], phi])


def max_excursion(track: Track) -> tuple[float, float]:
    """How far the robot got from its start: 90th percentiles of distance (mm) and turn (rad)."""
    p0 = rest_pose(track, at_end=False)
    d = np.hypot(track.x - p0.x, track.y - p0.y)
    a = np.abs(track.theta - p0.theta)
    return float(np.percentile(d, 90)), float(np.percentile(a, 90))


def path_travel(track: Track, p0: RestPose, p1: RestPose) -> np.ndarray:
    """(dx, dy, dtheta): the travel along the robot's own axes over the whole recorded path, rest to rest.

    Every displacement between samples is turned into the body frame at the heading the truth gives
    at that moment (body_progress) and summed, so the travel is right for any path: an arc, a strafe
    whose turn builds up with the ramp, a turn of more than a radian. The ends are the robust means of the
    body progress over the rest stretches of p0 and p1 (their `samples` first and last samples). dx, dy in
    mm, dtheta in rad (the unwrapped heading change).
    """
    bx, by = body_progress(track)
    a, b = slice(0, p0.samples), slice(len(track) - p1.samples, len(track))
    # The body frame of body_progress is the robot's frame at each sample; the sum is along the path, in
    # the robot's own frame as it turned: what the walk's odometry integrates.
    sg = track.sigma_mm
    return np.array([robust_mean(bx[b], sg) - robust_mean(bx[a], sg), robust_mean(by[b], sg) - robust_mean(by[a], sg),
                     float(p1.theta - p0.theta)])


MAX_WALK_MM_S = 1500.0       # three times an ERS-7's fastest walk (~0.5 m/s): faster is a jump in the track
MAX_TURN_RAD_S = 12.0        # three times its fastest turn (~4 rad/s)
MIN_JUMP_MM = 100.0          # below this a step between samples may be camera noise over a short interval
MIN_JUMP_RAD = 0.6


def find_jump(track: Track) -> str | None:
    """A step between consecutive samples that no walking robot makes (after glitches are removed), or None.

    A jump is further than MIN_JUMP_MM (and 10 sigma of the camera's noise) at more than MAX_WALK_MM_S,
    or a heading step over MIN_JUMP_RAD at more than MAX_TURN_RAD_S: a mis-tracked robot, a track that
    switched robots, or two recordings joined.
    """
    if len(track) < 2:
        return None
    dt = np.diff(track.t)
    d = np.hypot(np.diff(track.x), np.diff(track.y))
    a = np.abs(np.diff(track.theta))
    bad_p = (d > max(MIN_JUMP_MM, 10.0 * track.sigma_mm)) & (d > MAX_WALK_MM_S * dt)
    bad_a = (a > max(MIN_JUMP_RAD, 10.0 * track.sigma_rad)) & (a > MAX_TURN_RAD_S * dt)
    k = np.flatnonzero(bad_p | bad_a)
    if not k.size:
        return None
    k = int(k[0])
    if bad_p[k]:
        return (f"the track jumps {d[k]:.0f} mm in {dt[k]:.3g} s at t = {track.t[k + 1]:.3f} s "
                f"({d[k] / dt[k]:.0f} mm/s; a walking ERS-7 makes at most ~500 mm/s)")
    return (f"the heading jumps {a[k]:.2f} rad in {dt[k]:.3g} s at t = {track.t[k + 1]:.3f} s "
            f"({a[k] / dt[k]:.1f} rad/s; a walking ERS-7 turns at most ~4 rad/s)")
