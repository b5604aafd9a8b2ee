"""A small run (spec/formats.md, "Runs") made from a rendered field set, until `cmdash synth run` exists:
the set's frames in time order, each with `t` and `odometry` (the truth pose seen from an odometry
frame that starts elsewhere, with a slow drift, so only differences between frames agree with the truth)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

RATE = 30.0
T0 = 0.5  # the first frame's t: a run need not start at 0
ODOMETRY_FRAME = (1234.0, -567.0, 0.7)  # where the odometry frame's origin lies in the field frame


def to_odometry(pose, k: int) -> list:
    """A field-frame pose in the odometry frame, with a drift of 1 mm and 1 mrad per frame."""
    ox, oy, oth = ODOMETRY_FRAME
    c, s = math.cos(oth), math.sin(oth)
    dx, dy = pose[0] - ox, pose[1] - oy
    return [c * dx + s * dy + 1.0 * k, -s * dx + c * dy, pose[2] - oth + 0.001 * k]


def make_run(field_set: Path, out: Path, events_at: int | None = None) -> Path:
    """Copy `field_set` to `out` as a run; `events_at`: a frame marked "kidnapped"."""
    shutil.copytree(field_set, out)
    meta = json.loads((out / "set.json").read_text())
    meta["kind"] = "run"
    meta["rate"] = RATE
    meta["robot"] = {"team": "red", "player": 2}
    for k, f in enumerate(meta["frames"]):
        f["t"] = round(T0 + k / RATE, 6)
        f["odometry"] = to_odometry(f["robot_pose"], k)
        if events_at == k:
            f["events"] = ["kidnapped"]
    (out / "set.json").write_text(json.dumps(meta))
    return out
