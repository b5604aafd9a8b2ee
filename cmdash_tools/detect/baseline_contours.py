"""The baseline a user would pick for robots: OpenCV contours of the obstacle mask on the field.

For comparison only (`cmdash eval vision --baseline contours`, `cmdash bench`); the robot runs the
core's detector (detect/robots.py). What a competent OpenCV user writes:

1. the obstacle mask: every labelled pixel that is not green and not orange, below the camera's
   horizon and inside the field (the convex hull of the green pixels, so the dark hall beyond the
   carpet is not one huge obstacle);
2. a morphological opening (removes thin field lines far away) and closing (joins a robot's parts);
3. external contours; each one's bounding box; boxes smaller than `min_area_px` or filling less than
   `min_fill` of their box (lines seen at an angle) are dropped, and so are boxes whose size is not
   plausible for a robot at their ground distance (the same physical limits as the core's);
4. team and distance by the core's own steps (`_core.robot_team`, `_core.box_ground_point`), so the
   comparison is about finding the robots.

Output: {"robots": [...], "ball": None} in the detections schema.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .. import _core
from ..model.camera import Camera
from .robots import core_camera, robot_classes, robot_params

DEFAULTS = {"open_px": 5, "close_px": 5, "min_area_px": 20, "min_fill": 0.3}


def obstacle_mask(classmap: np.ndarray, camera: Camera, classes) -> np.ndarray:
    """uint8 mask (255 = obstacle) of non-green, non-orange labelled pixels on the field below the horizon."""
    m = np.asarray(classmap)
    h, w = m.shape
    idx = {n: (classes.index(n) if n in classes else -1) for n in ("none", "green", "orange")}
    obst = (m != idx["green"]) & (m != idx["orange"]) & (m != idx["none"])
    vv, uu = np.mgrid[0:h, 0:w]
    obst &= camera.below_horizon(uu, vv) > 0
    green = (m == idx["green"]).astype(np.uint8)
    field = np.zeros((h, w), np.uint8)
    pts = cv2.findNonZero(green)
    if pts is not None and len(pts) >= 3:
        cv2.fillConvexPoly(field, cv2.convexHull(pts), 1)
    obst &= field.astype(bool)
    return obst.astype(np.uint8) * 255


def detect_robots_contours(classmap, camera: Camera, classes, **params) -> dict:
    """Robots by OpenCV contours of the obstacle mask (the baseline); detections schema, ball None.

    Parameters: open_px, close_px (kernel sizes, px), min_area_px, min_fill, plus the core's
    RobotParams names for the physical limits and the team step.
    """
    opts = dict(DEFAULTS)
    core_opts = {}
    for k, v in params.items():
        if k in opts:
            opts[k] = v
        else:
            core_opts[k] = v
    rp = robot_params(**core_opts)
    rc = robot_classes(list(classes))
    m = np.ascontiguousarray(np.asarray(classmap, np.uint8))
    mask = obstacle_mask(m, camera, list(classes))
    if opts["open_px"] > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (opts["open_px"], opts["open_px"]))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
    if opts["close_px"] > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (opts["close_px"], opts["close_px"]))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cam = core_camera(camera)
    h, w = m.shape
    t = np.asarray(camera.T_robot_camera, float)[:3, 3]
    robots = []
    for c in contours:
        x, y, bw, bh = cv2.boundingRect(c)
        area = cv2.contourArea(c)
        if bw * bh < opts["min_area_px"] or area < opts["min_fill"] * bw * bh:
            continue
        bbox = [int(x), int(y), int(x + bw - 1), int(y + bh - 1)]
        g = _core.box_ground_point(cam, bbox)
        if g is None:
            continue
        gx, gy, dist = g
        rng = math.sqrt((gx - t[0]) ** 2 + (gy - t[1]) ** 2 + t[2] ** 2)
        width_mm = bw * rng / camera.fx
        height_mm = bh * rng / camera.fy
        cut_side = bbox[0] == 0 or bbox[2] == w - 1
        cut_bottom = bbox[3] == h - 1
        if not cut_bottom and (width_mm > rp.max_width_mm or height_mm > rp.max_height_mm):
            continue
        if not cut_side and width_mm < rp.min_width_mm:
            continue
        if not cut_bottom and height_mm < rp.min_height_mm:
            continue
        team, _, _ = _core.robot_team(m, bbox, rng, camera.fx, camera.fy, rp, rc)
        robots.append({"bbox": bbox, "team": team, "distance": float(dist), "robot": [float(gx), float(gy)]})
    robots.sort(key=lambda r: r["distance"])
    return {"robots": robots, "ball": None}
