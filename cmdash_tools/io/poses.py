"""Pose estimates, `cmdash-poses/1` (docs/formats.md): one reader, one writer."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import DataError
from .atomic import read_json, write_json

FORMAT = "cmdash-poses/1"


def poses_doc(run_path: str, ids, t, poses, covs, resets) -> dict:
    """The document: per frame id, t (s), pose [x, y, theta] (field frame, mm, rad), cov 3x3, resets."""
    frames = []
    for i, ti, p, c, r in zip(ids, t, poses, covs, resets):
        frames.append({"id": i, "t": float(ti), "pose": [round(float(v), 6) for v in p],
                       "cov": [[round(float(v), 9) for v in row] for row in np.asarray(c).reshape(3, 3)],
                       "resets": int(r)})
    return {"format": FORMAT, "run": str(run_path), "frames": frames}


def write_poses(path: str | Path, doc: dict) -> None:
    write_json(path, doc)


def read_poses(path: str | Path) -> dict:
    """The document, checked: every frame has an id, a finite t, a pose of 3 and a 3x3 cov."""
    d = read_json(path, FORMAT)
    frames = d.get("frames")
    if not isinstance(frames, list):
        raise DataError(path, "missing frames list")
    for k, f in enumerate(frames):
        ok = isinstance(f, dict) and isinstance(f.get("id"), str) and isinstance(f.get("t"), (int, float))
        ok = ok and isinstance(f.get("pose"), list) and len(f["pose"]) == 3 and all(math.isfinite(v) for v in f["pose"])
        ok = ok and np.asarray(f.get("cov"), float).shape == (3, 3)
        if not ok:
            raise DataError(path, f"frame entry {k} needs id, t, pose [x, y, theta] and a 3x3 cov")
    return d
