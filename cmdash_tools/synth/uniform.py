"""Uniform-surface image sets (`kind: uniform`) with a known chromatic distortion.

Each frame shows one flat surface filling the view (the yellow goal, the sky-blue goal, a white
wall, in turn), as the CMDash'05 colour calibration photographed them. The surface's true colour
comes from synth/materials.py, scaled per frame by a brightness factor (a darker or brighter
exposure of the same surface) so that the fit sees a range of values per channel. The camera then
distorts it with chroma.model.distort, blurs it slightly and adds sensor noise.

The distortion coefficients are drawn from their own seed, so a held-out set "from the same camera"
is rendered with the same `coefficients_seed` and a new `seed` (new frames, new noise). The true
coefficients go to the sidecar `OUT.distortion.json` beside the set (chroma/sidecar.py), never
into the set.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..chroma import model
from ..chroma.model import camera_coefficients  # noqa: F401  (re-exported for callers)
from ..chroma.sidecar import sidecar_path, write_distortion
from ..io.atomic import check_output
from ..io.imageset import ImageSetWriter
from ..model.camera import load_camera
from .materials import UNIFORM_SURFACES, material_yuv

SURFACES = tuple(UNIFORM_SURFACES)


@dataclass
class UniformParams:
    """How the uniform frames are rendered (levels are 8-bit YUV steps)."""

    brightness: tuple[float, float] = (0.6, 1.12)   # per-frame exposure factor on Y and on U, V about 128
    chroma_jitter: float = 2.0                        # per-frame colour offset of U and V (uniform +-, levels)
    blur_sigma: float = 0.7                           # optical blur, pixels
    noise_sigma: tuple[float, float, float] = (2.0, 1.5, 1.5)  # sensor noise per channel, levels


def surface_colour(surface: str, brightness: float, jitter: np.ndarray) -> np.ndarray:
    """The true (Y, U, V) of `surface` at a given exposure factor, plus a small U/V offset."""
    y, u, v = material_yuv(UNIFORM_SURFACES[surface])
    return np.array([y * brightness, 128 + (u - 128) * brightness + jitter[0], 128 + (v - 128) * brightness + jitter[1]])


def render_frame(true_yuv: np.ndarray, coeffs: np.ndarray, rng: np.random.Generator, width: int, height: int,
                 params: UniformParams, radius: np.ndarray | None = None) -> np.ndarray:
    """One distorted, blurred, noisy uint8 (H, W, 3) Y, U, V frame of a flat surface of colour `true_yuv`."""
    flat = np.broadcast_to(np.asarray(true_yuv, np.float64), (height, width, 3))
    img = model.distort(flat, coeffs, radius)
    if params.blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), params.blur_sigma, borderType=cv2.BORDER_REFLECT)
    img = img + rng.normal(0.0, 1.0, img.shape) * np.asarray(params.noise_sigma)
    return np.clip(np.floor(img + 0.5), 0, 255).astype(np.uint8)


def render_uniform_frames(n: int, seed: int, coeffs: np.ndarray, width: int = 208, height: int = 160,
                          params: UniformParams | None = None):
    """Yield (surface name, true colour (3,), frame uint8 (H, W, 3)) for n frames, surfaces in turn."""
    params = params or UniformParams()
    rng = np.random.default_rng(seed)
    r = model.pixel_radius(width, height)
    for i in range(n):
        surface = SURFACES[i % len(SURFACES)]
        b = rng.uniform(*params.brightness)
        jitter = rng.uniform(-params.chroma_jitter, params.chroma_jitter, 2)
        true = surface_colour(surface, b, jitter)
        yield surface, true, render_frame(true, coeffs, rng, width, height, params, r)


def write_uniform_set(out: str | Path, frames: int, seed: int, coefficients_seed: int | None = None,
                      force: bool = False, params: UniformParams | None = None) -> dict:
    """Render a `kind: uniform` set to `out` and its true distortion to `out.distortion.json`.

    `coefficients_seed` defaults to `seed`. Returns a summary (paths, counts per surface).
    """
    if frames < 1:
        raise ValueError("--frames must be at least 1")
    out = Path(out)
    side = sidecar_path(out)
    check_output(out, force)
    check_output(side, force)
    kseed = seed if coefficients_seed is None else coefficients_seed
    cam = load_camera()
    coeffs = camera_coefficients(kseed, cam.width, cam.height)
    counts: dict[str, int] = {}
    with ImageSetWriter(out, kind="uniform", camera=cam.intrinsics_dict(), force=force,
                        extra_meta={"synth": {"renderer": "cmdash synth uniform", "seed": seed,
                                              "distortion_camera": int(kseed)}}) as w:
        for i, (surface, _true, img) in enumerate(render_uniform_frames(frames, seed, coeffs, cam.width, cam.height,
                                                                        params)):
            w.add(f"{i + 1:06d}", img, surface=surface)
            counts[surface] = counts.get(surface, 0) + 1
    write_distortion(side, coeffs, force=True, renderer="cmdash synth uniform", coefficients_seed=kseed,
                     width=cam.width, height=cam.height)
    return {"set": str(out), "kind": "uniform", "frames": frames, "surfaces": counts, "seed": seed,
            "coefficients_seed": kseed, "distortion": str(side)}
