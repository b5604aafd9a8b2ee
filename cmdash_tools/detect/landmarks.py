"""Goals and beacons: the Python face of the onboard landmark stage (firmware_core/src/landmarks*.cc).

The per-frame work happens in the core; this module maps a set's class names to the core's class
indices, keeps one detector per image size and parameter set, and returns the detections in the
schema of docs/formats.md ("Truth and detections"):

    {"goals": [{"color": "yellow", "posts": [{"image": [u, v], "robot": [x, y]}, ...]}, ...],
     "beacons": [{"bands": ["pink", "yellow"], "image": [u, v], "robot": [x, y]}, ...]}

Image coordinates in pixels (integer = pixel centre); `robot` points in the robot frame (mm). Rules
in docs/landmarks.md.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import _core
from ..model.camera import Camera
from .robots import core_camera

PARAM_NAMES = tuple(n for n in dir(_core.LandmarkParams) if not n.startswith("_"))
CLASS_NAMES = ("green", "white", "yellow", "skyblue", "pink")


def landmark_classes(classes) -> "_core.LandmarkClasses":
    """The core's class indices for a set's class list (-1 for a class the list lacks)."""
    lc = _core.LandmarkClasses()
    for name in CLASS_NAMES:
        setattr(lc, name, list(classes).index(name) if name in classes else -1)
    return lc


def landmark_params(**params) -> "_core.LandmarkParams":
    """The core's LandmarkParams with the given fields changed (mm, px; see landmarks.h)."""
    p = _core.LandmarkParams()
    for k, v in params.items():
        if k not in PARAM_NAMES:
            raise TypeError(f"unknown landmark detector parameter {k!r}")
        setattr(p, k, v)
    return p


@functools.lru_cache(maxsize=16)
def _detector(width: int, height: int, classes: tuple[str, ...], params: tuple):
    return _core.LandmarkDetector(width, height, landmark_params(**dict(params)), landmark_classes(classes))


def detector(width: int, height: int, classes, **params) -> "_core.LandmarkDetector":
    """The landmark detector for an image size, class list and parameters; built once and reused."""
    return _detector(int(width), int(height), tuple(classes), tuple(sorted(params.items())))


def detect_landmarks(classmap, camera: Camera, classes, **params) -> dict:
    """Goals (with their posts) and beacons in one segmented frame.

    classmap: H x W uint8 class indices into `classes`; camera: the frame's Camera with its
    T_robot_camera. Returns {"goals": [...], "beacons": [...]} in the detections schema; extra keys:
    a goal's `bbox`, a post's `distance` and `top_cue`, a beacon's `distance`, `cues` (heights
    measured along its axis; 0: ranged by its width) and `residual_mm`.
    """
    m = np.asarray(classmap)
    if m.ndim != 2 or m.dtype != np.uint8:
        raise ValueError(f"class map must be an H x W uint8 array, got {m.dtype} {m.shape}")
    m = np.ascontiguousarray(m)
    h, w = m.shape
    if (w, h) != (camera.width, camera.height):
        raise ValueError(f"class map is {w}x{h}, the camera {camera.width}x{camera.height}")
    out = detector(w, h, classes, **params).detect(m, core_camera(camera))
    goals = [{"color": g["color"], "posts": [{"image": [float(x) for x in p["image"]],
                                             "robot": [float(x) for x in p["robot"]],
                                             "distance": float(p["distance"]), "top_cue": bool(p["top_cue"])}
                                            for p in g["posts"]],
              "bbox": [int(x) for x in g["bbox"]]} for g in out["goals"]]
    beacons = [{"bands": list(b["bands"]), "image": [float(x) for x in b["image"]],
                "robot": [float(x) for x in b["robot"]], "distance": float(b["distance"]),
                "cues": int(b["cues"]), "residual_mm": float(b["residual_mm"])} for b in out["beacons"]]
    return {"goals": goals, "beacons": beacons}
