"""`cmdash bench` suite "pipeline": the whole onboard frame (correct, segment, lines, robots, ball)
on 208x160 synthetic field frames, with the per-stage split.

The frames are rendered with the chromatic distortion of their synthetic camera; the correction is
built from that camera's coefficients (as `calibrate color` would deliver), the colour table is
trained on the corrected frames. Everything per frame runs in the core (`_core.FramePipeline`), one
thread; the split times each stage on its own, with the correction as its own pass, and a second
case folds the correction into the segmenter's lookups (the production path).
"""

from __future__ import annotations

import functools
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import Case, suite

TARGET_RATE = 3_000.0
STAGES = ("correct", "segment", "lines", "robots", "ball")


@dataclass
class FieldFrames:
    """Rendered frames with what the pipeline needs: poses (N, 4, 4), masks, the camera's distortion
    coefficients (3, 6), a colour table trained on the corrected frames, the class list, intrinsics."""

    frames: np.ndarray
    masks: list
    poses: np.ndarray
    coeffs: np.ndarray
    cells: np.ndarray
    classes: list
    camera: object
    class_maps: list


@functools.lru_cache(maxsize=2)
def field_frames(n: int = 12, seed: int = 31) -> FieldFrames:
    """Render n field frames (seed), correct them with their camera's oracle tables, train a colour
    table on them and segment them with the core (the class maps robots are detected on)."""
    from .._core import ColorCorrection
    from ..chroma.sidecar import read_distortion, sidecar_path
    from ..colortable.onboard import make_segmenter
    from ..colortable.train import TrainOptions, accumulate, assign_cells
    from ..io.imageset import load_imageset
    from ..synth.field import render_field_set

    with tempfile.TemporaryDirectory(prefix="cmdash-bench-pipe.") as td:
        out = Path(td) / "field"
        render_field_set(out, n, seed)
        s = load_imageset(out)
        coeffs = np.asarray(read_distortion(sidecar_path(out)), float).reshape(3, 6)
        frames = np.stack([s.read_image(i) for i in range(len(s))])
        masks = [s.read_mask(i) for i in range(len(s))]
        poses = np.stack([np.asarray(f.camera_pose, float) for f in s.frames])
        classes = s.classes
        camera = s.camera(0)
    corr = ColorCorrection()
    corr.build_from_coefficients(np.ascontiguousarray(coeffs.reshape(18)), frames.shape[2], frames.shape[1])
    fixed = []
    for f in frames:
        g = np.empty_like(f)
        corr.apply(f, g)
        fixed.append(g)
    opts = TrainOptions()
    cells, _ = assign_cells(accumulate(zip(fixed, masks), opts.resolution, len(classes)), opts.resolution, opts)
    seg = make_segmenter(cells, frames.shape[2], frames.shape[1])
    maps = []
    for g in fixed:
        seg.process(g)
        maps.append(np.ascontiguousarray(seg.class_map()))
    return FieldFrames(frames, masks, np.ascontiguousarray(poses), coeffs, cells, list(classes), camera, maps)


def make_pipeline(ff: FieldFrames):
    """The core's FramePipeline loaded with the frames' correction and colour table."""
    from .._core import FramePipeline
    from ..detect.robots import robot_classes, robot_params

    rc = robot_classes(ff.classes)
    min_area = [1] * len(ff.classes)
    p = FramePipeline(ff.frames.shape[2], ff.frames.shape[1], min_area, robot_params(), rc,
                      ff.classes.index("none") if "none" in ff.classes else -1)
    p.set_table(np.ascontiguousarray(ff.cells))
    p.set_correction(np.ascontiguousarray(ff.coeffs.reshape(18)))
    return p


def stage_split(p, ff: FieldFrames, fused: bool, repeats: int = 30) -> dict:
    """Microseconds per frame of each stage over `repeats` passes of the frames."""
    cam = ff.camera
    p.reset()
    for _ in range(repeats):
        p.run(ff.frames, ff.poses, cam.fx, cam.fy, cam.cx, cam.cy, fused)
    secs = p.stage_seconds()
    n = max(p.frames, 1)
    return {name: 1e6 * s / n for name, s in zip(STAGES, secs)}


def _split_text(us: dict) -> str:
    total = sum(us.values())
    parts = [f"{k} {v:.1f} us" for k, v in us.items() if v > 0]
    return " + ".join(parts) + f" = {total:.1f} us/frame ({1e6 / total:,.0f} frames/s)" if total > 0 else ""


@suite("pipeline")
def pipeline_suite() -> list[Case]:
    ff = field_frames()
    cam = ff.camera
    cases = []
    for fused in (False, True):
        p = make_pipeline(ff)

        def run(p=p, fused=fused) -> int:
            p.run(ff.frames, ff.poses, cam.fx, cam.fy, cam.cx, cam.cy, fused)
            return len(ff.frames)

        split = stage_split(p, ff, fused)
        label = ("whole frame, correction fused into segmentation" if fused
                 else "whole frame: correct, segment, lines, robots, ball")
        cases.append(Case(name=label, run=run, target_rate=TARGET_RATE,
                          notes={"detail": _split_text(split), "stages_us": split}))
    return cases
