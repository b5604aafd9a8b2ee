"""Pose estimates, `cmdash-poses/1` (docs/formats.md): one reader, one writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError
from . import schema as S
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


POSES_SCHEMA = S.obj({"frames": S.array_of(S.obj({"id": S.NAME, "t": S.TIME, "pose": S.POSE, "cov": S.COV3},
                                                  {"resets": S.COUNT}))},
                     {"run": {"type": "string"}})


def read_poses(path: str | Path) -> dict:
    """The document, checked by the validation layer (io/schema.py): every frame has an id, a finite
    t (s), a pose [x, y, theta] (mm, mm, rad) and a 3x3 cov; DataError naming the key and value."""
    d = read_json(path, FORMAT)
    S.validate(d, POSES_SCHEMA, path)
    return d
