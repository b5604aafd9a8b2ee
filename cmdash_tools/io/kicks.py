"""Kick trials, `cmdash-kick-trials/1` (docs/worldmodel.md): the one reader and writer.

Each trial is one recorded kick, measured by the overhead camera in the field frame: the kick's name,
the robot's pose at the kick's start, and the ball before (under the chin) and after (at rest).

    {"format": "cmdash-kick-trials/1",
     "trials": [{"kick": "forward", "pose": [x, y, theta], "ball_before": [x, y], "ball_after": [x, y]}]}
"""

from __future__ import annotations

from pathlib import Path

from . import schema as S
from .atomic import read_json, write_json

FORMAT = "cmdash-kick-trials/1"


TRIALS_SCHEMA = S.obj({"trials": S.array_of(S.obj({"kick": {"type": "string", "pattern": "^[A-Za-z0-9_-]+$"},
                                                    "pose": S.POSE, "ball_before": S.GROUND, "ball_after": S.GROUND}), 1)})


def read_trials(path: str | Path) -> list[dict]:
    """The trials, checked by the validation layer (io/schema.py); DataError names the file, the key
    (trials/<i>/pose, ...) and the value. Poses field frame mm, mm, rad; ball positions mm."""
    path = Path(path)
    d = read_json(path, FORMAT)
    S.validate(d, TRIALS_SCHEMA, path)
    return [{"kick": t["kick"], "pose": [float(x) for x in t["pose"]],
             "ball_before": [float(x) for x in t["ball_before"]], "ball_after": [float(x) for x in t["ball_after"]]}
            for t in d["trials"]]


def write_trials(path: str | Path, trials: list[dict], extra: dict | None = None) -> None:
    write_json(path, {"format": FORMAT, **(extra or {}), "trials": trials})
