"""Bench suite "lines": the core's line vision on 208 x 160 class maps beside the baseline a user would pick.

Frames: rendered once with the synthetic field renderer (a fixed seed, one ray per pixel, sensor blur
and noise, no chromatic distortion), so they show what the robot sees: lines, corners, the centre
circle, robots, the ball. Class maps: the frames segmented by the core with a colour table trained on
them in the setup (the robot's input), and, as a second case, the renderer's labels.
Ours: the core's whole line stage (contours, pieces, pairing, thin lines from the Y channel, corners,
centre circle) on each class map and its frame's Y channel. Baseline: OpenCV's line segment detector on the frame's Y channel, followed by the core's own
green-side checks, pairing and corners on the same class map (detect/baseline_lsd.py), i.e. the same
work with LSD instead of the contours. Single-threaded; target 5,000 frames/s.
"""

from __future__ import annotations

import numpy as np

from . import Case, suite

N_FRAMES = 32
SEED = 20050
TARGET_FPS = 5000.0


def _frames():
    import math

    from ..model import load_camera, load_field
    from ..synth.field import frame_rng, render_frame
    from ..synth.render import FieldRenderer

    from ..colortable.onboard import make_segmenter
    from ..colortable.train import TrainOptions, accumulate, assign_cells
    from ..model.classes import CANONICAL_CLASSES

    cam = load_camera()
    fld = load_field()
    renderer = FieldRenderer(cam, supersample=1)
    out = []
    for k in range(N_FRAMES):
        yuv, mask, spec, _, _ = render_frame(fld, cam, renderer, frame_rng(SEED, k), None, math.radians(3.0))
        out.append((yuv, np.ascontiguousarray(mask, np.uint8), cam.with_pose(spec.T_robot_camera)))
    opts = TrainOptions()
    counts = accumulate([(y, m) for y, m, _ in out], opts.resolution, len(CANONICAL_CLASSES))
    seg = make_segmenter(assign_cells(counts, opts.resolution, opts)[0], cam.width, cam.height)
    segmented = []
    for yuv, mask, c in out:
        seg.process(yuv)
        segmented.append((yuv, np.array(seg.class_map(), np.uint8), c))
    return segmented, out


@suite("lines")
def cases() -> list[Case]:
    import cv2

    from ..detect.baseline_lsd import lsd_borders
    from ..detect.lines import core_camera, detector, line_classes
    from ..model.classes import CANONICAL_CLASSES

    segmented, labelled = _frames()
    green, white, unknown = line_classes(CANONICAL_CLASSES)
    h, w = labelled[0][1].shape
    det = detector(w, h)
    cv2.setNumThreads(1)
    cases = []
    for name, frames, target in (("segmented", segmented, TARGET_FPS), ("label maps", labelled, None)):
        prepared = [(m, core_camera(cam)) for _, m, cam in frames]
        ys = [np.ascontiguousarray(yuv[:, :, 0]) for yuv, _, _ in frames]
        found = sum(det.detect(m, green, white, c, unknown, None, y) for (m, c), y in zip(prepared, ys))

        def ours(prepared=prepared, ys=ys):
            for (m, c), y in zip(prepared, ys):
                det.detect(m, green, white, c, unknown, None, y)
            return len(prepared)

        def lsd(prepared=prepared, ys=ys):
            for y, (m, c) in zip(ys, prepared):
                det.detect_from_borders(m, green, white, c, lsd_borders(y), unknown)
            return len(prepared)

        cases.append(Case(name=f"line vision 208x160, {name}", run=ours, baseline=lsd,
                          baseline_name="OpenCV LSD on Y + same pairing", target_rate=target,
                          target_ratio=1.0 if target else None,
                          notes={"detail": f"{N_FRAMES} rendered frames (seed {SEED}), {found} lines found by ours"}))
    return cases
