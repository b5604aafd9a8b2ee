"""Robots and the ball: the Python face of the onboard detector (firmware_core/src/robots.cc).

The per-frame work happens in the core; this module maps a set's class names to the core's class
indices, keeps one detector per image size and parameter set, and returns the detections in the
schema of docs/formats.md ("Truth and detections"):

    {"robots": [{"bbox": [u0, v0, u1, v1], "team": "red", "distance": 850.0, "robot": [x, y]}, ...],
     "ball": {"image": [u, v], "radius_px": 4.0, "robot": [x, y]} | None}

Image coordinates in pixels (inclusive boxes, integer = pixel centre); `robot` points in the robot
frame (mm); `distance` = hypot(robot) in mm.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import _core
from ..model.camera import Camera

# Keyword parameters: the core's RobotParams fields by name, BallParams fields with a "ball_" prefix.
ROBOT_PARAM_NAMES = tuple(n for n in dir(_core.RobotParams) if not n.startswith("_"))
BALL_PARAM_NAMES = tuple(n for n in dir(_core.BallParams) if not n.startswith("_"))
CLASS_NAMES = ("green", "white", "orange", "yellow", "skyblue", "pink", "red", "blue", "black")


def robot_classes(classes: list[str] | tuple[str, ...]) -> "_core.RobotClasses":
    """The core's class indices for a set's class list (-1 for a class the list lacks)."""
    rc = _core.RobotClasses()
    for name in CLASS_NAMES:
        setattr(rc, name, classes.index(name) if name in classes else -1)
    return rc


def core_camera(camera: Camera) -> "_core.Camera":
    """The core's Camera for a model Camera (intrinsics in px, T_robot_camera in mm)."""
    T = np.ascontiguousarray(np.asarray(camera.T_robot_camera, np.float64))
    return _core.Camera(int(camera.width), int(camera.height), float(camera.fx), float(camera.fy),
                        float(camera.cx), float(camera.cy), T)


def _split_params(params: dict) -> tuple[tuple, tuple]:
    robot, ball = [], []
    for k, v in params.items():
        if k in ROBOT_PARAM_NAMES:
            robot.append((k, v))
        elif k.startswith("ball_") and k[5:] in BALL_PARAM_NAMES:
            ball.append((k[5:], v))
        else:
            raise TypeError(f"unknown robot/ball detector parameter {k!r}")
    return tuple(sorted(robot)), tuple(sorted(ball))


def robot_params(**params) -> "_core.RobotParams":
    """The core's RobotParams with the given fields changed (mm, px; see robots.h)."""
    p = _core.RobotParams()
    for k, v in params.items():
        if k not in ROBOT_PARAM_NAMES:
            raise TypeError(f"unknown robot detector parameter {k!r}")
        setattr(p, k, v)
    return p


@functools.lru_cache(maxsize=16)
def _detectors(width: int, height: int, classes: tuple[str, ...], robot: tuple, ball: tuple):
    rp = robot_params(**dict(robot))
    bp = _core.BallParams()
    for k, v in ball:
        setattr(bp, k, v)
    rc = robot_classes(classes)
    return (_core.RobotDetector(width, height, rp, rc), _core.BallDetector(width, height, bp, rc.orange), rp, rc)


def detectors(width: int, height: int, classes, **params):
    """The (robot detector, ball detector, RobotParams, RobotClasses) for an image size, class list
    and parameters; built once and reused (their buffers are sized at construction)."""
    robot, ball = _split_params(params)
    return _detectors(int(width), int(height), tuple(classes), robot, ball)


def _as_class_map(classmap) -> np.ndarray:
    m = np.asarray(classmap)
    if m.ndim != 2 or m.dtype != np.uint8:
        raise ValueError(f"class map must be an H x W uint8 array, got {m.dtype} {m.shape}")
    return np.ascontiguousarray(m)


def detect_robots_ball(classmap, camera: Camera, classes, **params) -> dict:
    """Robots and the ball in one segmented frame.

    classmap: H x W uint8 class indices into `classes` (a set's class names); camera: the frame's
    Camera with its T_robot_camera. Keyword parameters override the core's defaults (RobotParams
    names; BallParams names prefixed "ball_"). Returns {"robots": [...], "ball": {...} | None} in
    the detections schema; robots nearest first, each with extra keys `top_estimated` (its top was
    hidden against the background and set from the robot's height) and `cut` (touches the border).
    """
    m = _as_class_map(classmap)
    h, w = m.shape
    if (w, h) != (camera.width, camera.height):
        raise ValueError(f"class map is {w}x{h}, the camera {camera.width}x{camera.height}")
    rdet, bdet, _, _ = detectors(w, h, classes, **params)
    cam = core_camera(camera)
    robots = []
    for r in rdet.detect(m, cam):
        robots.append({"bbox": [int(x) for x in r["bbox"]], "team": r["team"], "distance": float(r["distance"]),
                       "robot": [float(x) for x in r["robot"]], "top_estimated": bool(r["top_estimated"]),
                       "cut": bool(r["cut"])})
    b = bdet.detect(m, cam)
    ball = None
    if b is not None:
        ball = {"image": [float(x) for x in b["image"]], "radius_px": float(b["radius_px"]),
                "robot": [float(x) for x in b["robot"]], "score": float(b["score"])}
    return {"robots": robots, "ball": ball}
