"""One frame's detections (the formats.md schema, robot frame) as the core localization's percept arrays.

Only the robot-frame ground points and headings are read: lines' ends, corners by type with their
headings, the centre circle, goal posts (by their goal's colour) and beacons (by their bands, top
first). Items without a robot-frame point (no ground under them) are left out; so are robots and the ball.
"""

from __future__ import annotations

import numpy as np

from .field import COLORS, CORNER_TYPES

EMPTY4 = np.zeros((0, 4))
EMPTY3 = np.zeros((0, 3))


def _rows(items, width: int) -> np.ndarray:
    return np.ascontiguousarray(np.array(items, np.float64).reshape(-1, width)) if items else (
        EMPTY4 if width == 4 else EMPTY3)


def percept_arrays(det: dict) -> dict:
    """{lines (N, 4), corners (N, 4), circle (0,) or (3,), posts (N, 3), beacons (N, 4)} in mm and rad."""
    lines = [[*l["robot"][0], *l["robot"][1]] for l in det.get("lines") or [] if l.get("robot")]
    corners = [[CORNER_TYPES[c["type"]], *c["robot"], c.get("heading", 0.0)] for c in det.get("corners") or []
               if c.get("robot") and c.get("type") in CORNER_TYPES]
    circ = det.get("center_circle")
    circle = np.array([*circ["robot"], circ.get("heading", 0.0)], np.float64) if circ and circ.get("robot") else np.zeros(0)
    posts = [[COLORS[g["color"]], *p["robot"]] for g in det.get("goals") or [] if g.get("color") in COLORS
             for p in g.get("posts") or [] if p.get("robot")]
    beacons = [[COLORS[b["bands"][0]], COLORS[b["bands"][1]], *b["robot"]] for b in det.get("beacons") or []
               if b.get("robot") and len(b.get("bands") or []) == 2 and all(c in COLORS for c in b["bands"])]
    return {"lines": _rows(lines, 4), "corners": _rows(corners, 4), "circle": np.ascontiguousarray(circle),
            "posts": _rows(posts, 3), "beacons": _rows(beacons, 4)}


def count(arrays: dict) -> int:
    return sum(len(arrays[k]) for k in ("lines", "corners", "posts", "beacons")) + (len(arrays["circle"]) == 3)
