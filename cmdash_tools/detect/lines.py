"""Line vision: the Python face of the onboard line stage (firmware_core/src/lines.cc).

The per-frame work happens in the core. This module maps a set's class names to the core's class
indices, keeps one detector per image size and parameter set, and returns detections in the schema of
docs/formats.md ("Truth and detections"):

    {"lines": [{"image": [[u1, v1], [u2, v2]], "robot": [[x1, y1], [x2, y2]]}, ...],
     "corners": [{"type": "L", "image": [u, v], "robot": [x, y], "heading": h}, ...],
     "center_circle": {"image": [u, v], "robot": [x, y], "heading": h} | None}

Image coordinates in pixels (integer = pixel centre, v down); robot-frame points in mm on the ground;
headings in rad in the robot frame (the circle's modulo pi, in [-pi/2, pi/2)).
"""

from __future__ import annotations

import functools

import numpy as np

from .. import _core
from ..errors import DataError
from ..model.camera import Camera

# The carpet, the lines and "could not say" by class name. Tekkotsu's maps call their white
# "unsaturated" and their unknown "unclassified".
GREEN_NAMES = ("green",)
WHITE_NAMES = ("white", "unsaturated")
UNKNOWN_NAMES = ("none", "unclassified")


def line_classes(classes) -> tuple[int, int, int]:
    """(green, white, unknown) class indices in a class list; -1 for a class the list lacks."""
    classes = list(classes)

    def find(names):
        for n in names:
            if n in classes:
                return classes.index(n)
        return -1

    return find(GREEN_NAMES), find(WHITE_NAMES), find(UNKNOWN_NAMES)


def core_camera(camera: Camera) -> "_core.Camera":
    """The core's Camera for a model Camera (intrinsics in px, T_robot_camera in mm)."""
    T = np.ascontiguousarray(np.asarray(camera.T_robot_camera, np.float64))
    return _core.Camera(int(camera.width), int(camera.height), float(camera.fx), float(camera.fy),
                        float(camera.cx), float(camera.cy), T)


@functools.lru_cache(maxsize=8)
def _detector(width: int, height: int, params: tuple) -> "_core.LineDetector":
    return _core.LineDetector(width, height, dict(params))


def detector(width: int, height: int, params: dict | None = None) -> "_core.LineDetector":
    """The core's LineDetector for this image size and keyword parameters (LineParams field names)."""
    return _detector(int(width), int(height), tuple(sorted((params or {}).items())))


def default_params() -> dict:
    """The core's default LineParams, by name."""
    return dict(_core.LineDetector(8, 8).params)


def _classmap(classmap) -> np.ndarray:
    cm = np.asarray(classmap)
    if cm.ndim != 2 or cm.dtype != np.uint8:
        raise ValueError(f"class map must be H x W uint8, got {cm.shape} {cm.dtype}")
    return np.ascontiguousarray(cm)


def _round(x, nd=2):
    return [round(float(v), nd) for v in x]


def results(det: "_core.LineDetector") -> dict:
    """The last run's lines, corners and circle as a detections dict (see the module's docstring)."""
    lines = []
    for e in det.lines():
        d = {"image": [_round(e["image"][0]), _round(e["image"][1])]}
        if "robot" in e:
            d["robot"] = [_round(e["robot"][0], 1), _round(e["robot"][1], 1)]
        d["width_px"] = round(float(e["width_px"]), 2)
        lines.append(d)
    corners = []
    for e in det.corners():
        d = {"type": e["type"], "image": _round(e["image"])}
        if "robot" in e:
            d["robot"] = _round(e["robot"], 1)
            d["heading"] = round(float(e["heading"]), 4)
        corners.append(d)
    c = det.circle()
    circle = None
    if c is not None:
        circle = {"image": _round(c["image"]), "robot": _round(c["robot"], 1), "heading": round(float(c["heading"]), 4),
                  "radius_mm": round(float(c["radius_mm"]), 1)}
    return {"lines": lines, "corners": corners, "center_circle": circle}


def _boxes(occluders) -> np.ndarray | None:
    if occluders is None or len(occluders) == 0:
        return None
    b = np.ascontiguousarray(np.asarray(occluders, np.int32).reshape(-1, 4))
    return b


def detect_lines(classmap: np.ndarray, camera: Camera, classes, params: dict | None = None,
                 stats: bool = False, occluders=None, frame: np.ndarray | None = None) -> dict:
    """Lines, corners and the centre circle of one frame's class map (H x W uint8 class indices).

    `camera` carries the frame's T_robot_camera (the horizon and the robot frame come from it);
    `classes` is the class list the map's indices refer to. `occluders`: inclusive pixel boxes
    [u0, v0, u1, v1] of robots found in the frame; a line lying mostly inside one is that robot's.
    `frame` (optional): the frame the map came from (H x W x 3 Y, U, V, colour-corrected like the
    segmentation's input, or H x W Y); its Y channel shows lines too thin (about 2 px and under) for
    the class map, which the stage then also finds (docs/vision.md, "Thin lines").
    With `stats`, the result also holds the core's counters under "line_stats" (contours, pieces,
    pairs, overflow).
    """
    cm = _classmap(classmap)
    h, w = cm.shape
    if (w, h) != (camera.width, camera.height):
        raise ValueError(f"class map is {w}x{h}, the camera {camera.width}x{camera.height}")
    green, white, unknown = line_classes(classes)
    det = detector(w, h, params)
    fr = None
    if frame is not None:
        fr = np.ascontiguousarray(frame, np.uint8)
        if fr.shape[:2] != (h, w):
            raise ValueError(f"frame is {fr.shape[1]}x{fr.shape[0]}, the class map {w}x{h}")
    det.detect(cm, green, white, core_camera(camera), unknown, _boxes(occluders), fr)
    out = results(det)
    if stats:
        out["line_stats"] = dict(det.stats())
    return out


def detect_from_borders(classmap: np.ndarray, camera: Camera, classes, borders: np.ndarray,
                        params: dict | None = None, occluders=None) -> dict:
    """The core's green-side checks, pairing and corners on border segments found elsewhere.

    `borders`: (N, 4) float (u1, v1, u2, v2) px, each oriented with white on its right-hand side
    (the direction turned +90 degrees, image coordinates with v down). No centre circle.
    """
    cm = _classmap(classmap)
    h, w = cm.shape
    green, white, unknown = line_classes(classes)
    det = detector(w, h, params)
    b = np.ascontiguousarray(np.asarray(borders, np.float32).reshape(-1, 4))
    det.detect_from_borders(cm, green, white, core_camera(camera), b, unknown, _boxes(occluders))
    return results(det)


def pieces(classmap: np.ndarray, camera: Camera, classes, params: dict | None = None) -> list[tuple]:
    """For drawing: the contour pieces of one frame, (u1, v1, u2, v2, kind); kind 0 straight, 1 arc,
    2 along the image edge or horizon, 3 too short."""
    cm = _classmap(classmap)
    h, w = cm.shape
    green, white, unknown = line_classes(classes)
    det = detector(w, h, params)
    det.detect(cm, green, white, core_camera(camera), unknown)
    return list(det.pieces())


def check_classes(classes, source) -> None:
    """DataError when a class list lacks green or white (the line stage needs both)."""
    g, w, _ = line_classes(classes)
    if g < 0 or w < 0:
        missing = [n for n, i in (("green", g), ("white", w)) if i < 0]
        raise DataError(source, f"class list {list(classes)} has no {' or '.join(missing)} class")
