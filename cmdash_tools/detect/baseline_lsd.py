"""The baseline a user would pick for field lines: OpenCV's line segment detector on the Y channel.

`cv2.createLineSegmentDetector()` with its defaults finds straight edge segments in the (corrected)
Y channel. Each segment is oriented so that the brighter side is on its right-hand side (white on the
right, the core's convention for a line's border), then the core's own green-side checks, pairing of
borders a projected line width apart, merging and corners run on them (LineDetector.detect_from_borders):
the same rules as our detector, only the borders come from LSD instead of the class map's contours.
LSD finds no centre circle. Image coordinates in pixels (u right, v down); robot frame in mm.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from ..model.camera import Camera
from .lines import detect_from_borders


@functools.lru_cache(maxsize=1)
def _lsd():
    return cv2.createLineSegmentDetector()


def lsd_borders(y: np.ndarray) -> np.ndarray:
    """LSD's segments on a Y plane (H x W uint8), (N, 4) float32 (u1, v1, u2, v2), each with the brighter
    side on its right-hand side (the direction turned +90 degrees, v down)."""
    y = np.ascontiguousarray(y, np.uint8)
    lines = _lsd().detect(y)[0]
    if lines is None:
        return np.zeros((0, 4), np.float32)
    seg = lines.reshape(-1, 4).astype(np.float64)
    d = seg[:, 2:] - seg[:, :2]
    L = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    right = np.column_stack([-d[:, 1], d[:, 0]]) / L[:, None]
    mid = 0.5 * (seg[:, :2] + seg[:, 2:])
    h, w = y.shape

    def sample(p):
        u = np.clip(np.rint(p[:, 0]), 0, w - 1).astype(int)
        v = np.clip(np.rint(p[:, 1]), 0, h - 1).astype(int)
        return y[v, u].astype(np.int32)

    flip = sample(mid + 1.5 * right) < sample(mid - 1.5 * right)
    seg[flip] = seg[flip][:, [2, 3, 0, 1]]
    return seg.astype(np.float32)


def detect_lines_lsd(frame_yuv: np.ndarray, classmap: np.ndarray, camera: Camera, classes,
                     params: dict | None = None, occluders=None) -> dict:
    """Lines and corners of one frame by the baseline: LSD borders on the frame's Y channel, then the
    core's green-side checks (on `classmap`), pairing and corners. Returns the detections schema with
    an empty centre circle. `occluders`: robot boxes, as for our detector."""
    borders = lsd_borders(np.asarray(frame_yuv)[:, :, 0])
    return detect_from_borders(classmap, camera, classes, borders, params=params, occluders=occluders)
