"""`cmdash synth field`: a labelled `kind: field` image set of the ERS-7's view of the 2005 field.

The library face of the command: `render_field_set(out, frames, seed, ...)` renders the frames,
writes the set atomically (io.imageset.ImageSetWriter) and the true distortion's sidecar beside it
(chroma.sidecar, outside the set), and returns the command's summary. Everything is drawn from
`seed`: the distortion once per set, each frame from its own stream (seed, frame index), so a
frame does not depend on how many frames come before it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from ..chroma.model import camera_coefficients
from ..chroma.sidecar import sidecar_path, write_distortion
from ..io.atomic import check_output
from ..io.imageset import ImageSetWriter
from ..model.camera import Camera, load_camera
from ..model.classes import CANONICAL_CLASSES
from ..model.field import Field, load_field
from .poses import sample_frame
from .render import FieldRenderer, field_from_robot
from .scene import Scene
from .truth import FrameTruth

GENERATOR = "cmdash synth field"


def frame_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), 1, int(index)]))


def render_frame(fld: Field, cam: Camera, renderer: FieldRenderer, rng: np.random.Generator,
                 coeffs: np.ndarray | None, roll_max: float, variation: bool = True, landmark_share: float = 0.0):
    """One frame: (YUV uint8 (H, W, 3), mask (H, W), FrameSpec, truth dict, Render). `variation`:
    draw what real fields vary (docs/synth.md "Variation"); False renders the plain field.
    `landmark_share`: the share of frames looking at a goal post or beacon (poses.sample_frame)."""
    spec = sample_frame(rng, fld, roll_max, variation, landmark_share)
    if spec.line_width is not None:
        fld = dataclasses.replace(fld, line_width=spec.line_width)  # this frame's paint width
    scene = Scene(fld, spec.robots, spec.ball, spec.lighting, spec.surround)
    T_fc = field_from_robot(spec.robot_pose) @ spec.T_robot_camera
    rend = renderer.render(scene, T_fc)
    yuv = renderer.sensor(rend.true_yuv, rng, coeffs, spec.blur_sigma, spec.noise_sigma,
                          spec.motion_px, spec.motion_angle)
    truth = FrameTruth(fld, scene, cam.with_pose(spec.T_robot_camera), spec.robot_pose).all(rend)
    return yuv, rend.mask, spec, truth, rend


def check_outputs(out: str | Path, distortion: bool, force: bool) -> Path:
    """Refuse an existing set (or sidecar) unless `force`; returns the sidecar's path."""
    side = sidecar_path(out)
    check_output(out, force)
    if distortion:
        check_output(side, force)
    return side


def _render_init(seed: int, supersample: int, coeffs, roll_deg: float, variation: bool = True,
                 landmark_share: float = 0.0):
    """A worker's state for `synth field` (cmdash_tools.parallel): the field, the camera, its own renderer."""
    cam = load_camera()
    return (load_field(), cam, FieldRenderer(cam, supersample), seed, coeffs, math.radians(roll_deg), variation,
            landmark_share)


def _render_work(state, k: int) -> tuple:
    """Frame k, drawn from its own stream: (yuv, mask, camera pose, robot pose, truth, its spec as JSON)."""
    fld, cam, renderer, seed, coeffs, roll, variation, landmark_share = state
    yuv, mask, spec, truth, _ = render_frame(fld, cam, renderer, frame_rng(seed, k), coeffs, roll, variation,
                                             landmark_share)
    return yuv, mask, spec.T_robot_camera, spec.robot_pose, truth, spec.to_json()


def render_field_set(out: str | Path, frames: int, seed: int, roll_deg: float = 3.0, distortion: bool = True,
                     force: bool = False, supersample: int = 3, coefficients_seed: int | None = None,
                     on_frame: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
                     workers: int | None = 1, dask: str | None = None, variation: bool = True,
                     landmark_share: float = 0.0) -> dict:
    """Render `frames` frames into the image set `out` (and `out`.distortion.json unless
    distortion=False). `roll_deg` bounds the camera's roll (deg). The distortion is that of synthetic
    camera `coefficients_seed` (default: `seed`), the same camera as a uniform set of that seed. `on_frame(k, yuv, mask)` is
    called after each frame (progress, contact sheets). `workers` / `dask`: how the frames are spread
    (cmdash_tools.parallel); every frame comes from its own random stream, so the set does not depend on it.
    `variation` draws what real fields vary (docs/synth.md "Variation"; False: the plain field).
    `landmark_share` (0-1): the share of frames looking at a goal post or a beacon from 0.3-3 m (at 0,
    the default, the set is byte for byte what it was without the option). Returns the summary of the command."""
    from ..parallel import map_frames

    out = Path(out)
    side = check_outputs(out, distortion, force)
    cam = load_camera()
    kseed = int(seed if coefficients_seed is None else coefficients_seed)
    coeffs = camera_coefficients(kseed, cam.width, cam.height) if distortion else None
    counts = {"lines": 0, "corners": 0, "circle_frames": 0, "robots": 0, "ball_frames": 0,
              "circle_within_1500": 0, "robots_within_1200": 0, "ball_within_2000": 0}
    t0 = time.perf_counter()
    meta = {"generator": {"tool": GENERATOR, "seed": int(seed), "supersample": supersample,
                          "roll_max_deg": float(roll_deg), "distorted": bool(distortion),
                          "distortion_camera": kseed if distortion else None, "variation": bool(variation)}}
    if landmark_share > 0:  # only then: a set without the option keeps its bytes
        meta["generator"]["landmark_share"] = float(landmark_share)
    with ImageSetWriter(out, kind="field", camera=cam.intrinsics_dict(), classes=CANONICAL_CLASSES,
                        force=force, extra_meta=meta) as w, \
            map_frames(frames, _render_init, (int(seed), int(supersample), coeffs, float(roll_deg), bool(variation),
                                               float(landmark_share)),
                       _render_work,
                       workers, dask) as results:
        for k, (yuv, mask, camera_pose, robot_pose, truth, spec_json) in results:
            w.add(f"{k + 1:06d}", yuv, mask=mask, camera_pose=camera_pose, robot_pose=robot_pose,
                  truth=truth, extra={"synth": spec_json})
            _count(counts, truth)
            if on_frame is not None:
                on_frame(k, yuv, mask)
    dt = time.perf_counter() - t0
    if side.exists() and (force or not distortion):
        # A stale sidecar from an earlier run would lie about this set.
        side.unlink()
    if distortion:
        write_distortion(side, coeffs, force=True, set=str(out), seed=int(seed), coefficients_seed=kseed,
                         generator=GENERATOR)
    return {"set": str(out), "frames": frames, "seconds": round(dt, 3),
            "frames_per_second": round(frames / dt, 2) if dt > 0 else None,
            "distortion": str(side) if distortion else None, "counts": counts}


def _count(counts: dict, truth: dict) -> None:
    counts["lines"] += len(truth["lines"])
    counts["corners"] += len(truth["corners"])
    counts["robots"] += len(truth["robots"])
    if truth["center_circle"] is not None:
        counts["circle_frames"] += 1
        if math.hypot(*truth["center_circle"]["robot"]) <= 1500:
            counts["circle_within_1500"] += 1
    if truth["ball"] is not None:
        counts["ball_frames"] += 1
        if math.hypot(*truth["ball"]["robot"]) <= 2000:
            counts["ball_within_2000"] += 1
    counts["robots_within_1200"] += sum(1 for r in truth["robots"] if r["distance"] <= 1200)
