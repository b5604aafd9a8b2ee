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
from .imageset import ImageSet, load_imageset


@dataclass
class Run:
    set: ImageSet
    t: np.ndarray          # (N,) s
    odometry: np.ndarray   # (N, 3) mm, mm, rad (the robot's own odometry frame)

    def __len__(self) -> int:
        return len(self.set)


def _number_list(v, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                       for x in v)


def load_run(path: str | Path) -> Run:
    """The run at `path`, checked for what a localizer reads; DataError naming the frame otherwise."""
    s = load_imageset(path)
    s.require_kind("run")
    s.require_frames()
    t, odo = [], []
    for f in s.frames:
        ti, oi = f.extra.get("t"), f.extra.get("odometry")
        if not isinstance(ti, (int, float)) or isinstance(ti, bool) or not np.isfinite(ti):
            raise DataError(s.json_path, f"frame {f.id}: t must be a number (seconds)")
        if not _number_list(oi, 3) or not np.all(np.isfinite(oi)):
            raise DataError(s.json_path, f"frame {f.id}: odometry must be [x, y, theta], finite numbers")
        if f.camera_pose is None:
            raise DataError(s.json_path, f"frame {f.id}: has no camera_pose")
        if t and ti <= t[-1]:
            raise DataError(s.json_path, f"frame {f.id}: t {ti} does not increase (previous {t[-1]})")
        t.append(float(ti))
        odo.append([float(x) for x in oi])
    return Run(s, np.array(t), np.array(odo).reshape(-1, 3))


def run_truth(run: Run) -> tuple[np.ndarray, list[list[str]]]:
    """The true poses (N, 3) and each frame's events; DataError when a frame lacks its robot_pose."""
    poses, events = [], []
    for f in run.set.frames:
        if f.robot_pose is None:
            raise DataError(run.set.json_path, f"frame {f.id}: has no robot_pose (scoring needs the truth)")
        ev = f.extra.get("events", [])
        if not isinstance(ev, list) or not all(isinstance(e, str) for e in ev):
            raise DataError(run.set.json_path, f"frame {f.id}: events must be a list of names")
        poses.append(f.robot_pose)
        events.append(ev)
    return np.array(poses, np.float64).reshape(-1, 3), events
