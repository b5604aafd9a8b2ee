"""Runs (docs/formats.md "Runs"): image sets of kind "run" whose frames carry t, camera_pose and odometry.

`load_run` validates what a localizer reads (t increasing, a 4x4 camera_pose, odometry [x, y, theta]) and
returns the set with those as arrays; `run_truth` gives the scoring side (robot_pose, events), which a
localizer must never read. The writer is io.imageset.ImageSetWriter with kind "run" and the per-frame
keys as extras (synth.run).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from . import schema as S
from .imageset import ImageSet, load_imageset


@dataclass
class Run:
    set: ImageSet
    t: np.ndarray          # (N,) s
    odometry: np.ndarray   # (N, 3) mm, mm, rad (the robot's own odometry frame)

    def __len__(self) -> int:
        return len(self.set)


# What a run adds to an image set (spec/formats.md "Runs"), checked by the validation layer (io/schema.py)
# after load_imageset has checked the keys every set has. t: s, from 0 ("the first frame's t may be 0 or
# later"); odometry: mm, mm, rad in the robot's odometry frame. A field set that `cmdash log` records needs
# only the camera poses; its t and odometry, where given, are checked the same way.
def frames_schema(run: bool) -> dict:
    keys = {"t": S.number(0, 1e9), "odometry": S.POSE}
    frame = S.obj({"camera_pose": S.MATRIX4, **(keys if run else {})},
                  {**({} if run else keys), "events": S.array_of(S.NAME)})
    return S.obj({"frames": S.array_of(frame, 1)},
                 {"rate": S.number(0, 1e4, exclusive_min=True),
                  "robot": S.obj(optional={"team": {"type": "string"}, "player": S.number(1, 100, integer=True)})})


RUN_SCHEMA = frames_schema(True)


def check_frames(s: ImageSet, run: bool = True) -> None:
    """DataError naming set.json, the key (frames/<k>/t, ...) and the value unless every frame has what a
    run's reader needs (`run`: t, odometry and camera_pose; else camera_pose, t and odometry optional)."""
    s.require_frames()
    S.validate({**s.meta, "frames": [f.to_json() for f in s.frames]}, RUN_SCHEMA if run else frames_schema(False),
               s.json_path)


def load_run(path: str | Path) -> Run:
    """The run at `path`, checked for what a localizer reads; DataError naming the file, the key
    (frames/<k>/t, ...) and the value otherwise."""
    s = load_imageset(path)
    s.require_kind("run")
    check_frames(s)
    t = np.array([float(f.extra["t"]) for f in s.frames])
    for k in np.nonzero(np.diff(t) <= 0)[0][:1]:
        raise DataError(s.json_path, f"frames/{k + 1}/t: {float(t[k + 1])!r} is not after the previous frame's {float(t[k])!r}")
    odo = np.array([[float(x) for x in f.extra["odometry"]] for f in s.frames]).reshape(-1, 3)
    return Run(s, t, odo)


def run_truth(run: Run) -> tuple[np.ndarray, list[list[str]]]:
    """The true poses (N, 3) and each frame's events; DataError when a frame lacks its robot_pose."""
    poses, events = [], []
    for k, f in enumerate(run.set.frames):
        if f.robot_pose is None:
            raise DataError(run.set.json_path, f"frames/{k}/robot_pose: missing (frame {f.id}; scoring needs the truth)")
        poses.append(f.robot_pose)
        events.append(f.extra.get("events", []))  # a list of names (RUN_SCHEMA)
    return np.array(poses, np.float64).reshape(-1, 3), events
