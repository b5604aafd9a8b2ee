"""The fit of the chromatic-distortion model (chroma/model.py) to uniform frames, by downhill simplex.

Per channel c, independently, with mu_f the channel's mean over frame f (the surface's "true"
colour) and r the integer pixel radius of the deployed radius table:

    SSE(a, b) = sum_f sum_pixels (P - mu_f - Radial(r) Intensity(P))^2

Grouping the pixels by (r, P) makes this exact in radius x 256 terms (ChannelStats):

    SSE = C - 2 sum_{r,p} S[r,p] Radial(r) Intensity(p) + sum_{r,p} N[r,p] Radial(r)^2 Intensity(p)^2

with N[r,p] the number of pixels at radius r with value p, S[r,p] the sum of (p - mu_f) over them and
C the sum of (P - mu_f)^2. An evaluation then costs the same for 3 frames or 3,000.

The scale ambiguity (Radial * s, Intensity / s) is fixed by Intensity(128) = 1: the simplex moves
5 parameters per channel, in units where each is of order one (levels of Radial at the image corner,
relative change of Intensity over half the value range), and b0 follows from the constraint.

The start point comes from alternating linear least squares (for fixed Intensity the Radial
coefficients are linear, and the other way round); nlopt's LN_NELDERMEAD then minimises the full
objective, restarting from its best point until a restart no longer improves it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import nlopt
import numpy as np

from . import model

NVALUES = 256


# --- the parametrisation: 5 free numbers per channel, of order one --------------------------------

@dataclass(frozen=True)
class Scaling:
    """theta = (alpha0, alpha1, alpha2, beta1, beta2) with x = r / radius_scale, y = (p - 128) / 128:
    Radial = alpha0 + alpha1 x + alpha2 x^2, Intensity = 1 + beta1 y + beta2 y^2."""

    radius_scale: float

    def to_coefficients(self, theta) -> np.ndarray:
        """[a0, a1, a2, b0, b1, b2] of model.py (Intensity(128) = 1 holds by construction)."""
        al0, al1, al2, be1, be2 = (float(t) for t in theta)
        s, q = self.radius_scale, model.INTENSITY_REF
        return np.array([al0, al1 / s, al2 / (s * s), 1.0 - be1 + be2, be1 / q - 2.0 * be2 / q, be2 / (q * q)])

    def to_theta(self, coeffs) -> np.ndarray:
        """Inverse of to_coefficients for coefficients normalised to Intensity(128) = 1."""
        a0, a1, a2, _b0, b1, b2 = (float(c) for c in coeffs)
        s, q = self.radius_scale, model.INTENSITY_REF
        be2 = b2 * q * q
        return np.array([a0, a1 * s, a2 * s * s, b1 * q + 2.0 * be2, be2])


# --- objectives --------------------------------------------------------------------------------

class ChannelStats:
    """Sufficient statistics of one channel over uniform frames, per (integer radius, value).

    Pixels with `valid` False are left out (clipped values), and each frame's mean is taken over
    its valid pixels.
    """

    def __init__(self, nradius: int):
        self.nradius = nradius
        self.count = np.zeros(nradius * NVALUES)     # N[r, p]
        self.sum_mu = np.zeros(nradius * NVALUES)    # sum of mu_f over the pixels at (r, p)
        self.const = 0.0                             # sum of (P - mu_f)^2
        self.npixels = 0
        self.nframes = 0

    def add_frame(self, values: np.ndarray, radius: np.ndarray, valid: np.ndarray | None = None) -> float:
        """Add one frame's channel (H, W uint8) at integer radii (H, W); returns the frame's mean mu_f."""
        v = values.ravel()
        idx = radius.ravel().astype(np.intp) * NVALUES + v
        if valid is not None:
            keep = valid.ravel()
            v, idx = v[keep], idx[keep]
        if v.size == 0:
            raise ValueError("no valid pixels in the frame")
        mu = float(v.mean(dtype=np.float64))
        counts = np.bincount(idx, minlength=self.count.size)
        self.count += counts
        self.sum_mu += mu * counts
        d = v.astype(np.float64) - mu
        self.const += float(d @ d)
        self.npixels += int(v.size)
        self.nframes += 1
        return mu

    def finish(self) -> "ChannelStats":
        n = self.count.reshape(self.nradius, NVALUES)
        self.N = n
        # S[r, p] = sum over the pixels at (r, p) of (p - mu_f)
        self.S = n * np.arange(NVALUES, dtype=np.float64)[None, :] - self.sum_mu.reshape(self.nradius, NVALUES)
        self.r = np.arange(self.nradius, dtype=np.float64)
        self.p = np.arange(NVALUES, dtype=np.float64)
        return self

    # The objective's interface (shared with PixelObjective, the benchmark's baseline).
    def sse(self, coeffs: np.ndarray) -> float:
        rad = model.radial(coeffs[:3], self.r)
        inten = model.intensity(coeffs[3:], self.p)
        return float(self.const - 2.0 * (rad @ (self.S @ inten)) + (rad * rad) @ (self.N @ (inten * inten)))

    def radial_normal(self, inten_coeffs, radius_scale: float):
        """Normal equations (A, y) of alpha for fixed Intensity: SSE = C - 2 alpha.y + alpha.A.alpha."""
        inten = model.intensity(inten_coeffs, self.p)
        g, h = self.S @ inten, self.N @ (inten * inten)
        x = self.r / radius_scale
        V = np.stack([np.ones_like(x), x, x * x], 1)
        return V.T @ (V * h[:, None]), V.T @ g

    def intensity_normal(self, radial_coeffs):
        """Normal equations (A, y) of (beta1, beta2) for fixed Radial (Intensity = 1 + W beta)."""
        rad = model.radial(radial_coeffs, self.r)
        g, h = rad @ self.S, (rad * rad) @ self.N
        y = (self.p - model.INTENSITY_REF) / model.INTENSITY_REF
        W = np.stack([y, y * y], 1)
        return W.T @ (W * h[:, None]), W.T @ (g - h)


class PixelObjective:
    """The same objective summed pixel by pixel: the benchmark's baseline and the tests' reference."""

    def __init__(self):
        self._r, self._p, self._mu = [], [], []

    def add_frame(self, values: np.ndarray, radius: np.ndarray, valid: np.ndarray | None = None) -> float:
        v = values.ravel().astype(np.float64)
        r = radius.ravel().astype(np.float64)
        if valid is not None:
            v, r = v[valid.ravel()], r[valid.ravel()]
        mu = float(v.mean())
        self._p.append(v)
        self._r.append(r)
        self._mu.append(np.full(v.size, mu))
        return mu

    def finish(self) -> "PixelObjective":
        self.r = np.concatenate(self._r)
        self.p = np.concatenate(self._p)
        self.d = self.p - np.concatenate(self._mu)
        self.npixels = self.p.size
        self.const = float(self.d @ self.d)
        return self

    def sse(self, coeffs: np.ndarray) -> float:
        e = self.d - model.radial(coeffs[:3], self.r) * model.intensity(coeffs[3:], self.p)
        return float(e @ e)

    def radial_normal(self, inten_coeffs, radius_scale: float):
        inten = model.intensity(inten_coeffs, self.p)
        x = self.r / radius_scale
        V = np.stack([inten, x * inten, x * x * inten], 1)
        return V.T @ V, V.T @ self.d

    def intensity_normal(self, radial_coeffs):
        rad = model.radial(radial_coeffs, self.r)
        y = (self.p - model.INTENSITY_REF) / model.INTENSITY_REF
        W = np.stack([rad * y, rad * y * y], 1)
        return W.T @ W, W.T @ (self.d - rad)


# --- the fit ------------------------------------------------------------------------------------

@dataclass
class FitOptions:
    """Stopping rules of the simplex (on the scaled parameters theta, see Scaling)."""

    als_iterations: int = 12          # alternating least-squares sweeps for the start point
    xtol_abs: float = 1e-7            # per parameter, scaled units
    ftol_rel: float = 1e-14
    maxeval: int = 4000               # per simplex run
    max_restarts: int = 8
    restart_gain: float = 1e-12       # a restart must lower the SSE by this relative amount to continue
    initial_step: tuple = (0.5, 0.5, 0.5, 0.05, 0.05)
    use_start: bool = True            # False: start the simplex from no distortion (tests, comparison)


@dataclass
class ChannelFit:
    coefficients: np.ndarray     # [a0, a1, a2, b0, b1, b2], Intensity(128) = 1
    sse_before: float            # sum of (P - mu_f)^2
    sse_start: float             # at the least-squares start point
    sse_after: float             # at the simplex's best point
    npixels: int
    evaluations: int
    restarts: int
    stop: str                    # why the last simplex run stopped
    seconds: float
    history: list = field(default_factory=list)  # best SSE after each simplex run

    def summary(self) -> dict:
        n = max(self.npixels, 1)
        return {"coefficients": {"radial": self.coefficients[:3].tolist(), "intensity": self.coefficients[3:].tolist()},
                "sse_before": self.sse_before, "sse_start": self.sse_start, "sse_after": self.sse_after,
                "rms_before": float(np.sqrt(self.sse_before / n)), "rms_after": float(np.sqrt(self.sse_after / n)),
                "pixels": self.npixels, "evaluations": self.evaluations, "restarts": self.restarts,
                "stop": self.stop, "seconds": self.seconds}


_STOP = {nlopt.SUCCESS: "success", nlopt.STOPVAL_REACHED: "stopval", nlopt.FTOL_REACHED: "ftol",
         nlopt.XTOL_REACHED: "xtol", nlopt.MAXEVAL_REACHED: "maxeval", nlopt.MAXTIME_REACHED: "maxtime"}


def _solve(A: np.ndarray, y: np.ndarray) -> np.ndarray:
    # lstsq gives the least-norm answer where the data cannot tell a direction apart (for example
    # the Intensity curvature of a channel seen at a single value): that direction stays at "none".
    return np.linalg.lstsq(A, y, rcond=1e-10)[0]


def start_point(obj, scaling: Scaling, iterations: int) -> np.ndarray:
    """theta from alternating linear least squares: Radial for fixed Intensity, then the reverse."""
    theta = np.zeros(5)
    best, best_f = theta, np.inf
    for _ in range(iterations):
        c = scaling.to_coefficients(theta)
        theta[:3] = _solve(*obj.radial_normal(c[3:], scaling.radius_scale))
        c = scaling.to_coefficients(theta)
        theta[3:] = _solve(*obj.intensity_normal(c[:3]))
        f = obj.sse(scaling.to_coefficients(theta))
        if not np.isfinite(f):
            break
        if f < best_f:
            best, best_f = theta.copy(), f
    return best


def fit_channel(obj, scaling: Scaling, options: FitOptions | None = None) -> ChannelFit:
    """Minimise obj.sse over the 5 free parameters by Nelder-Mead (nlopt), from the ALS start point.

    `obj` is a finished ChannelStats (or PixelObjective). Restarts rebuild the simplex around the best
    point until one gains less than `restart_gain`; nlopt's round-off stop keeps the best point seen.
    """
    o = options or FitOptions()
    t0 = time.perf_counter()
    best = {"f": np.inf, "x": np.zeros(5), "n": 0}

    def f(x, grad):
        best["n"] += 1
        v = obj.sse(scaling.to_coefficients(x))
        if not np.isfinite(v):
            return 1e300
        if v < best["f"]:
            best["f"], best["x"] = v, np.array(x, copy=True)
        return v

    theta0 = start_point(obj, scaling, o.als_iterations) if o.use_start else np.zeros(5)
    sse_start = f(theta0, None)
    history, restarts, stop = [], 0, "none"
    x = theta0
    for run in range(o.max_restarts + 1):
        before = best["f"]
        opt = nlopt.opt(nlopt.LN_NELDERMEAD, 5)
        opt.set_min_objective(f)
        opt.set_initial_step(list(o.initial_step))
        opt.set_xtol_abs(o.xtol_abs)
        opt.set_ftol_rel(o.ftol_rel)
        opt.set_maxeval(o.maxeval)
        try:
            opt.optimize(list(x))
            stop = _STOP.get(opt.last_optimize_result(), str(opt.last_optimize_result()))
        except nlopt.RoundoffLimited:
            stop = "roundoff"
        except (RuntimeError, ValueError) as e:
            # nlopt's generic failure (degenerate data): the best point seen so far still stands.
            stop = f"failure: {e}"
            history.append(best["f"])
            break
        history.append(best["f"])
        x = best["x"]
        if run > 0:
            restarts += 1
        if run > 0 and not before - best["f"] > o.restart_gain * abs(before):
            break
    return ChannelFit(coefficients=scaling.to_coefficients(best["x"]), sse_before=obj.const, sse_start=sse_start,
                      sse_after=best["f"], npixels=obj.npixels, evaluations=best["n"], restarts=restarts,
                      stop=stop, seconds=time.perf_counter() - t0, history=history)


def saturation_mask(frame: np.ndarray) -> np.ndarray:
    """(H, W, 3) True where a channel is clipped at 0 or 255."""
    return (frame == 0) | (frame == 255)


def build_objectives(frames, radius: np.ndarray, naive: bool = False, exclude_clipped: bool = True):
    """Per channel objectives over uniform frames (each (H, W, 3) uint8 Y, U, V).

    Returns (list of 3 objectives, (F, 3) array of the frame means mu_f).
    """
    nradius = int(radius.max()) + 1
    objs = [PixelObjective() if naive else ChannelStats(nradius) for _ in range(3)]
    means = []
    for fr in frames:
        clipped = saturation_mask(fr) if exclude_clipped else None
        means.append([objs[c].add_frame(fr[..., c], radius, None if clipped is None else ~clipped[..., c])
                      for c in range(3)])
    return [o.finish() for o in objs], np.array(means)


def fit_frames(frames, width: int, height: int, naive: bool = False, options: FitOptions | None = None,
               exclude_clipped: bool = True) -> list[ChannelFit]:
    """Fit the three channels to uniform frames; the coefficients are those of model.py."""
    radius = model.radius_table(width, height)
    objs, _ = build_objectives(frames, radius, naive=naive, exclude_clipped=exclude_clipped)
    scaling = Scaling(float(max(int(radius.max()), 1)))
    return [fit_channel(obj, scaling, options) for obj in objs]


def coefficients_array(fits: list[ChannelFit]) -> np.ndarray:
    """(3, 6): rows Y, U, V of [a0, a1, a2, b0, b1, b2]."""
    return np.stack([f.coefficients for f in fits])


def calibrate(uniform_set, out, tables=None, holdout=None, truth=None, force: bool = False, **kw) -> dict:
    """The whole `cmdash calibrate color` workflow (see chroma/calibrate.py); returns its summary."""
    from .calibrate import calibrate_color

    return calibrate_color(uniform_set, out, tables=tables, holdout=holdout, truth=truth, force=force, **kw)
