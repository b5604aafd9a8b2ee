"""Kick trials, `cmdash-kick-trials/1` (docs/worldmodel.md): the one reader and writer.

Each trial is one recorded kick, measured by the overhead camera in the field frame: the kick's name,
the robot's pose at the kick's start, and the ball before (under the chin) and after (at rest).

    {"format": "cmdash-kick-trials/1",
     "trials": [{"kick": "forward", "pose": [x, y, theta], "ball_before": [x, y], "ball_after": [x, y]}]}
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import DataError
from .atomic import read_json, write_json

FORMAT = "cmdash-kick-trials/1"
NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


def _vec(v, n: int, where: str, path) -> list[float]:
    if not isinstance(v, list) or len(v) != n or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                                     or not math.isfinite(x) for x in v):
        raise DataError(path, f"{where}: expected {n} finite numbers, got {v!r}")
    return [float(x) for x in v]


def read_trials(path: str | Path) -> list[dict]:
    """The trials, checked; DataError names the file and the trial."""
    path = Path(path)
    d = read_json(path, FORMAT)
    trials = d.get("trials")
    if not isinstance(trials, list) or not trials:
        raise DataError(path, "trials: expected a non-empty list")
    out = []
    for i, t in enumerate(trials):
        w = f"trial {i}"
        if not isinstance(t, dict):
            raise DataError(path, f"{w}: expected an object")
        for k in ("kick", "pose", "ball_before", "ball_after"):
            if k not in t:
                raise DataError(path, f"{w}: missing {k}")
        if not isinstance(t["kick"], str) or not t["kick"] or not set(t["kick"]) <= NAME_CHARS:
            raise DataError(path, f"{w}.kick: expected a name of letters, digits, _ and -, got {t['kick']!r}")
        out.append({"kick": t["kick"], "pose": _vec(t["pose"], 3, f"{w}.pose", path),
                    "ball_before": _vec(t["ball_before"], 2, f"{w}.ball_before", path),
                    "ball_after": _vec(t["ball_after"], 2, f"{w}.ball_after", path)})
    return out


def write_trials(path: str | Path, trials: list[dict], extra: dict | None = None) -> None:
    write_json(path, {"format": FORMAT, **(extra or {}), "trials": trials})
