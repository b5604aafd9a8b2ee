"""Warm-up runs, `cmdash-warmup/1` (docs/formats.md, docs/odometry.md): the one reader and writer.

A warm-up file holds the runs a robot's warm-up behaviour made for odometry calibration, each with
the ground-truth poses of the overhead camera (or a tape measure) in the field frame. The reader
validates everything the fit relies on and raises DataError naming the file and the run index.

Beside a simulated warm-up, `cmdash synth warmup` writes the hidden truth of the simulated robot
(`cmdash-warmup-truth/1`, OUT.truth.json); the fit never reads it, the evaluation does.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from . import schema as S
from .atomic import check_output, read_json, write_json

FORMAT = "cmdash-warmup/1"
TRUTH_FORMAT = "cmdash-warmup-truth/1"
KINDS = ("max_speed", "translate", "rotate")
DIRECTIONS = ("forward", "backward", "left", "right", "turn_left", "turn_right")
MIN_SPAN_S = 1.0          # a run needs at least this much time between its first and last truth sample
# Below these a command component counts as zero when telling a max-speed run's direction.
_ZERO_MM_S = 1.0
_ZERO_RAD_S = 0.01


@dataclass
class Run:
    """One warm-up run.

    command: (vx, vy, va) requested of the walk, mm/s, mm/s, rad/s, robot frame.
    target: (dx, dy, dtheta) the run was told to travel (mm, mm, rad), robot frame at the start;
        None for max-speed runs that do not give one.
    duration: seconds the command was held. truth: (N, 4) float64 rows [t, x, y, theta], field
        frame, t in seconds (strictly increasing), x, y in mm, theta in rad.
    direction: for max-speed runs, one of DIRECTIONS (given, or told from the command's sign).
    """

    index: int
    kind: str
    command: np.ndarray
    target: np.ndarray | None
    duration: float
    truth: np.ndarray
    direction: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        what = self.direction if self.kind == "max_speed" else self.kind
        return f"run {self.index} ({what})"

    def to_json(self) -> dict:
        d = {"kind": self.kind, "command": [float(v) for v in self.command]}
        if self.target is not None:
            d["target"] = [float(v) for v in self.target]
        d["duration"] = float(self.duration)
        if self.kind == "max_speed" and self.direction is not None:
            d["direction"] = self.direction
        d.update(copy.deepcopy(self.extra))
        d["truth"] = [[float(v) for v in row] for row in np.asarray(self.truth)]
        return d


@dataclass
class Warmup:
    walk: str
    runs: list[Run]
    extra: dict = field(default_factory=dict)
    path: Path | None = None

    def to_json(self) -> dict:
        d = {"format": FORMAT, "walk": self.walk}
        d.update(copy.deepcopy(self.extra))
        d["runs"] = [r.to_json() for r in self.runs]
        return d

    def runs_of(self, kind: str) -> list[Run]:
        return [r for r in self.runs if r.kind == kind]


def direction_of(command) -> str | None:
    """The max-speed direction a command asks for, or None unless exactly one axis is non-zero."""
    vx, vy, va = (float(c) for c in command)
    moving = [abs(vx) > _ZERO_MM_S, abs(vy) > _ZERO_MM_S, abs(va) > _ZERO_RAD_S]
    if sum(moving) != 1:
        return None
    if moving[0]:
        return "forward" if vx > 0 else "backward"
    if moving[1]:
        return "left" if vy > 0 else "right"
    return "turn_left" if va > 0 else "turn_right"


def _vector3(path, where: str, v, name: str) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise DataError(path, f"{where}: {name} must be a list of three numbers")
    a = np.asarray(v, np.float64)
    if not np.all(np.isfinite(a)):
        raise DataError(path, f"{where}: {name} is not finite")
    return a


def _truth(path, where: str, raw) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) < 2:
        raise DataError(path, f"{where}: truth must be a list of at least two [t, x, y, theta] samples")
    rows = []
    for k, s in enumerate(raw):
        if not isinstance(s, (list, tuple)) or len(s) != 4:
            raise DataError(path, f"{where}: truth sample {k} is not [t, x, y, theta]")
        row = []
        for x in s:
            if x is None or isinstance(x, bool) or not isinstance(x, (int, float)):
                raise DataError(path, f"{where}: truth sample {k} holds a non-number ({x!r})")
            row.append(float(x))
        if not all(math.isfinite(x) for x in row):
            raise DataError(path, f"{where}: truth sample {k} is not finite (NaN or infinite pose or time); "
                                  "leave lost samples out instead")
        rows.append(row)
    a = np.asarray(rows, np.float64)
    dt = np.diff(a[:, 0])
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        what = "goes backwards" if dt[bad[0]] < 0 else "repeats"
        raise DataError(path, f"{where}: time {what} at truth sample {k} (t = {a[k, 0]:.4g} s after "
                              f"{a[k - 1, 0]:.4g} s)")
    span = a[-1, 0] - a[0, 0]
    if span < MIN_SPAN_S:
        raise DataError(path, f"{where}: truth covers only {span:.2f} s; a run needs at least "
                              f"{MIN_SPAN_S:g} s of samples")
    return a


# Types and ranges (the validation layer, io/schema.py): commands in mm/s and rad/s, targets in mm and
# rad, durations in s, truth samples [t, x, y, theta]. The relations between them are checked below.
WARMUP_SCHEMA = S.obj({"runs": S.array_of(S.obj(
    {"kind": {"enum": list(KINDS)}},
    {"command": S.point(3, 1e5), "target": S.nullable(S.point(3, S.MM)), "duration": S.number(0, 1e5, exclusive_min=True),
     "truth": S.points(4, S.MM), "direction": {"type": "string"}}), 1)},
    {"walk": {"type": "string"}})


def parse_warmup(obj: dict, path: str | Path | None = None) -> Warmup:
    """Validate a parsed `cmdash-warmup/1` document; DataError names `path` and the run index."""
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        fmt = obj.get("format") if isinstance(obj, dict) else None
        raise DataError(path, f"unknown format {fmt!r}, expected {FORMAT!r}")
    walk = obj.get("walk", "")
    if not isinstance(walk, str):
        raise DataError(path, "walk must be a string (the walk parameter set's name)")
    raw = obj.get("runs")
    if not isinstance(raw, list) or not raw:
        raise DataError(path, "no runs (expected a non-empty runs list)")
    runs = []
    known = {"kind", "command", "target", "duration", "truth", "direction"}
    for i, r in enumerate(raw):
        where = f"run {i}"
        if not isinstance(r, dict):
            raise DataError(path, f"{where}: not an object")
        kind = r.get("kind")
        if kind not in KINDS:
            raise DataError(path, f"{where}: unknown kind {kind!r}, expected one of {', '.join(KINDS)}")
        command = _vector3(path, where, r.get("command"), "command")
        target = None
        if r.get("target") is not None:
            target = _vector3(path, where, r.get("target"), "target")
        elif kind != "max_speed":
            raise DataError(path, f"{where}: a {kind} run needs a target [dx, dy, dtheta]")
        if kind == "translate" and target is not None and abs(target[0]) + abs(target[1]) <= 0:
            raise DataError(path, f"{where}: a translate run's target has no dx or dy")
        if kind == "rotate" and target is not None and target[2] == 0:
            raise DataError(path, f"{where}: a rotate run's target has no dtheta")
        duration = r.get("duration")
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
                math.isfinite(duration) and duration > 0):
            raise DataError(path, f"{where}: duration must be a positive number of seconds")
        truth = _truth(path, where, r.get("truth"))
        direction = None
        if kind == "max_speed":
            inferred = direction_of(command)
            given = r.get("direction")
            if given is not None:
                if given not in DIRECTIONS:
                    raise DataError(path, f"{where}: unknown direction {given!r}, expected one of "
                                          f"{', '.join(DIRECTIONS)}")
                if inferred is not None and inferred != given:
                    raise DataError(path, f"{where}: direction {given!r} contradicts the command "
                                          f"{command.tolist()} ({inferred})")
                direction = given
            elif inferred is None:
                raise DataError(path, f"{where}: max_speed command {command.tolist()} does not move on exactly "
                                      "one axis; give its 'direction'")
            else:
                direction = inferred
        runs.append(Run(index=i, kind=kind, command=command, target=target, duration=float(duration),
                        truth=truth, direction=direction,
                        extra={k: copy.deepcopy(v) for k, v in r.items() if k not in known}))
    # After the checks above (whose messages name the run and the sample): the ranges they do not check.
    S.validate(obj, WARMUP_SCHEMA, path)
    extra = {k: copy.deepcopy(v) for k, v in obj.items() if k not in ("format", "walk", "runs")}
    return Warmup(walk=walk, runs=runs, extra=extra, path=Path(path) if path is not None else None)


def load_warmup(path: str | Path) -> Warmup:
    """Read and validate a `cmdash-warmup/1` file."""
    return parse_warmup(read_json(path, FORMAT), path)


def write_warmup(path: str | Path, warmup: Warmup, force: bool = False) -> Path:
    """Write atomically; refuses to overwrite unless `force`. The document is validated first."""
    path = check_output(path, force)
    doc = warmup.to_json()
    parse_warmup(doc, path)
    write_json(path, doc)
    return path


def truth_path_for(warmup_path: str | Path) -> Path:
    """Where the hidden truth of a simulated warm-up lives: OUT.json -> OUT.truth.json."""
    p = Path(warmup_path)
    stem = p.name[:-5] if p.name.endswith(".json") else p.name
    return p.with_name(stem + ".truth.json")


TRUTH_KEYS = ("max_speed", "scale", "strafe_turn", "accel", "walk_range")


def read_truth(path: str | Path) -> dict:
    """Read a `cmdash-warmup-truth/1` sidecar (the simulated robot's hidden parameters)."""
    obj = read_json(path, TRUTH_FORMAT)
    for k in TRUTH_KEYS:
        if k not in obj:
            raise DataError(path, f"missing {k!r}")
    for d in DIRECTIONS:
        v = obj["max_speed"].get(d) if isinstance(obj["max_speed"], dict) else None
        if not isinstance(v, (int, float)) or not v > 0:
            raise DataError(path, f"max_speed.{d} must be a positive number")
    return obj


def write_truth(path: str | Path, truth: dict, force: bool = False) -> Path:
    path = check_output(path, force)
    write_json(path, {"format": TRUTH_FORMAT, **truth})
    return path
