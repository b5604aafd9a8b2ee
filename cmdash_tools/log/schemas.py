"""The JSON Schemas of the log's channels (docs/logs.md lists every topic with its schema).

Images use Foxglove's `foxglove.CompressedImage` schema (JSON encoding: `data` is base64), so a log
opens in Foxglove as well as in `cmdash view`. Everything else is a `cmdash.*` schema. Units: mm,
rad, seconds; image coordinates in pixels (u right, v down, integer = pixel centre).
"""

from __future__ import annotations

NUM = {"type": "number"}
INT = {"type": "integer"}
STR = {"type": "string"}


def _arr(items, n=None):
    d = {"type": "array", "items": items}
    if n is not None:
        d["minItems"] = d["maxItems"] = n
    return d


XY = _arr(NUM, 2)
POSE = _arr(NUM, 3)
MAT3 = _arr(_arr(NUM, 3), 3)
MAT4 = _arr(_arr(NUM, 4), 4)
NULLABLE_OBJ = {"type": ["object", "null"]}

TIME = {"type": "object", "title": "time",
        "properties": {"sec": {"type": "integer", "minimum": 0},
                       "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}

COMPRESSED_IMAGE = {
    "title": "foxglove.CompressedImage", "type": "object",
    "description": "A compressed image (Foxglove's schema)",
    "properties": {"timestamp": TIME, "frame_id": STR,
                   "data": {"type": "string", "contentEncoding": "base64"}, "format": STR},
}

FRAME = {
    "title": "cmdash.Frame", "type": "object",
    "description": "Which frame of the run this is: its index from 0, its id and time (s)",
    "properties": {"index": INT, "id": STR, "t": NUM, "run": STR},
    "required": ["index", "id", "t"],
}

# The detections schema of spec/formats.md ("Truth and detections"); extra keys per item are allowed.
PERCEPTS = {
    "title": "cmdash.Percepts", "type": "object",
    "description": "What the onboard vision found (or, on /truth/percepts, what was there): the "
                   "detections schema of formats.md, image px and robot-frame mm",
    "properties": {
        "lines": _arr({"type": "object", "properties": {"image": _arr(XY, 2), "robot": _arr(XY, 2)}}),
        "corners": _arr({"type": "object", "properties": {"type": STR, "image": XY, "robot": XY, "heading": NUM}}),
        "center_circle": {"type": ["object", "null"], "properties": {"image": XY, "robot": XY, "heading": NUM}},
        "robots": _arr({"type": "object", "properties": {"bbox": _arr(NUM, 4), "team": STR, "distance": NUM,
                                                         "robot": XY}}),
        "ball": {"type": ["object", "null"], "properties": {"image": XY, "radius_px": NUM, "robot": XY}},
        "goals": _arr({"type": "object"}),
        "beacons": _arr({"type": "object"}),
    },
}

CAMERA = {
    "title": "cmdash.Camera", "type": "object",
    "description": "The camera at this frame: intrinsics (px), T_robot_camera (4x4 row-major, mm), and "
                   "the ground it sees: the image border's rays that hit the carpet, robot frame mm",
    "properties": {"width": INT, "height": INT, "fx": NUM, "fy": NUM, "cx": NUM, "cy": NUM,
                   "T_robot_camera": MAT4, "footprint": _arr(XY)},
    "required": ["width", "height", "fx", "fy", "cx", "cy", "T_robot_camera", "footprint"],
}

ODOMETRY = {
    "title": "cmdash.Odometry", "type": "object",
    "description": "Dead-reckoned pose in the robot's own odometry frame [x mm, y mm, theta rad], and the "
                   "motion since the previous frame in the previous frame's robot frame",
    "properties": {"odometry": POSE, "delta": POSE},
    "required": ["odometry", "delta"],
}

SEGMENTATION = {
    "title": "cmdash.Segmentation", "type": "object",
    "description": "The segmentation's counters for the frame, and the class list of /camera/segmented's colours",
    "properties": {"runs": INT, "regions": INT, "overflow": {"type": "boolean"}, "classes": _arr(STR),
                   "colors": _arr(_arr(INT, 3))},
}

DEBUG_TEXT = {
    "title": "cmdash.DebugText", "type": "object",
    "description": "Debug text of the frame: one line per stage (what it found, how long it took)",
    "properties": {"lines": _arr(STR)},
    "required": ["lines"],
}

TRUTH_POSE = {
    "title": "cmdash.TruthPose", "type": "object",
    "description": "The run's truth: the robot's field-frame pose [x mm, y mm, theta rad] and events "
                   "(e.g. kidnapped) since the previous frame",
    "properties": {"pose": {"type": ["array", "null"], "items": NUM}, "events": _arr(STR)},
}

POSE_ESTIMATE = {
    "title": "cmdash.PoseEstimate", "type": "object",
    "description": "The localization's field-frame estimate after the frame's update (cmdash-poses/1): "
                   "pose [x mm, y mm, theta rad], 3x3 covariance (mm, rad), resets",
    "properties": {"pose": POSE, "cov": MAT3, "resets": INT},
    "required": ["pose", "cov"],
}

SAMPLES = {
    "title": "cmdash.PoseSamples", "type": "object",
    "description": "The localization's samples: [x mm, y mm, theta rad, weight] each, field frame",
    "properties": {"samples": _arr(_arr(NUM, 4))},
    "required": ["samples"],
}

WORLD = {
    "title": "cmdash.World", "type": "object",
    "description": "The world model after the frame (a step of cmdash-world/1): the chosen ball, every "
                   "ball hypothesis with its source, opponents, teammates; field frame mm",
    "properties": {"ball": NULLABLE_OBJ, "hypotheses": _arr({"type": "object"}),
                   "opponents": _arr({"type": "object"}), "teammates": _arr({"type": "object"})},
}
