"""The report's chromatic distortion model, per channel c in (Y, U, V):

    P_c - mu_c = Radial_c(r) * Intensity_c(P_c)

with P the observed value, mu the true value (a uniform frame's mean), r the pixel radius
(docs/formats.md), Radial_c(r) = a0 + a1 r + a2 r^2 and Intensity_c(p) = b0 + b1 p + b2 p^2.
Coefficients are an array (3, 6): per channel [a0, a1, a2, b0, b1, b2].

Scale: (Radial * s, Intensity / s) is the same model, so we fix Intensity_c(128) = 1. The fit,
the renderer and the tables all use this normalisation, so coefficients are reproducible.

The correction of an observed value p at integer radius r is p - Radial(r) * Intensity(p), rounded
half up and clamped to [0, 255]; the core computes its boot-time tables with the same expression
in the same order (no fused multiply-add), so both sides are bit-identical.
"""

from __future__ import annotations

import numpy as np

CHANNELS = ("Y", "U", "V")
INTENSITY_REF = 128.0


def pixel_radius(width: int, height: int) -> np.ndarray:
    """r(u, v) = hypot(u - (W-1)/2, v - (H-1)/2), float64 (H, W), pixels."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    return np.hypot(u - (width - 1) / 2.0, v - (height - 1) / 2.0)


def radius_table(width: int, height: int) -> np.ndarray:
    """The deployed radius table: floor(r + 0.5) as uint8 (H, W)."""
    r = np.floor(pixel_radius(width, height) + 0.5)
    if r.max() > 255:
        raise ValueError(f"{width}x{height}: radius exceeds the table's 8-bit range")
    return r.astype(np.uint8)


def n_radii(width: int, height: int) -> int:
    """Rows of a correction table: max integer radius + 1."""
    return int(radius_table(width, height).max()) + 1


def radial(a: np.ndarray, r) -> np.ndarray:
    r = np.asarray(r, np.float64)
    return a[0] + a[1] * r + a[2] * (r * r)


def intensity(b: np.ndarray, p) -> np.ndarray:
    p = np.asarray(p, np.float64)
    return b[0] + b[1] * p + b[2] * (p * p)


def normalise(coeffs: np.ndarray) -> np.ndarray:
    """Rescale each channel so that Intensity(128) = 1 (the model's scale is otherwise free)."""
    c = np.array(coeffs, np.float64).reshape(3, 6).copy()
    for k in range(3):
        s = intensity(c[k, 3:], INTENSITY_REF)
        if abs(s) > 1e-12:
            c[k, :3] *= s
            c[k, 3:] /= s
    return c


def correction_table(channel_coeffs: np.ndarray, nradius: int) -> np.ndarray:
    """(nradius, 256) uint8: the corrected value for each (integer radius, observed value)."""
    a, b = channel_coeffs[:3], channel_coeffs[3:]
    r = np.arange(nradius, dtype=np.float64)[:, None]
    p = np.arange(256, dtype=np.float64)[None, :]
    rad = a[0] + a[1] * r + a[2] * (r * r)
    inten = b[0] + b[1] * p + b[2] * (p * p)
    v = p - rad * inten
    return np.clip(np.floor(v + 0.5), 0, 255).astype(np.uint8)


def distort(true_yuv: np.ndarray, coeffs: np.ndarray, r: np.ndarray | None = None, iterations: int = 8) -> np.ndarray:
    """Apply the model to true colours (H, W, 3) float: solve P = T + Radial(r) Intensity(P) by
    fixed-point iteration (it converges since |Radial * Intensity'| << 1). Returns float (H, W, 3)."""
    t = np.asarray(true_yuv, np.float64)
    h, w = t.shape[:2]
    r = pixel_radius(w, h) if r is None else r
    p = t.copy()
    for k in range(3):
        rad = radial(coeffs[k, :3], r)
        for _ in range(iterations):
            p[..., k] = t[..., k] + rad * intensity(coeffs[k, 3:], p[..., k])
    return p


def random_coefficients(rng: np.random.Generator, width: int = 208, height: int = 160) -> np.ndarray:
    """A plausible ERS-7 distortion: darker and bluer towards the corners (Y down, U up, V a little down).

    Magnitudes at the image corner: Y loses about 10-25% of its value, U gains about 6-16 levels,
    V loses up to about 6 levels.
    """
    rmax = float(np.hypot((width - 1) / 2, (height - 1) / 2))
    c = np.zeros((3, 6))
    # Y: darkening proportional to brightness, so Intensity_Y(p) ~ p / 128 with a little curvature.
    c[0, :3] = [rng.uniform(-1, 1), rng.uniform(-0.02, 0.02), -rng.uniform(10, 25) / rmax**2]
    b1, b2 = rng.uniform(0.005, 0.0078), rng.uniform(-5e-6, 5e-6)
    c[0, 3:] = [1 - 128 * b1 - 128**2 * b2, b1, b2]
    # U: blue bias, nearly independent of the value.
    c[1, :3] = [rng.uniform(-1, 1), rng.uniform(-0.01, 0.01), rng.uniform(6, 16) / rmax**2]
    b1, b2 = rng.uniform(-0.002, 0.002), rng.uniform(-1e-5, 1e-5)
    c[1, 3:] = [1 - 128 * b1 - 128**2 * b2, b1, b2]
    # V: a slight loss of red.
    c[2, :3] = [rng.uniform(-1, 1), rng.uniform(-0.01, 0.01), -rng.uniform(0, 6) / rmax**2]
    b1, b2 = rng.uniform(-0.002, 0.002), rng.uniform(-1e-5, 1e-5)
    c[2, 3:] = [1 - 128 * b1 - 128**2 * b2, b1, b2]
    return normalise(c)


def camera_coefficients(coefficients_seed: int, width: int = 208, height: int = 160) -> np.ndarray:
    """The (3, 6) distortion of synthetic camera number `coefficients_seed`.

    Every renderer (uniform surfaces, field scenes) draws its camera from here, so a uniform set and a
    field set rendered with the same coefficients seed come from the same camera.
    """
    return random_coefficients(np.random.default_rng([coefficients_seed, 0xC0105]), width, height)
