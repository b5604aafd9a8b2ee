"""World-model scenarios (`cmdash-scenario/1`) and estimates (`cmdash-world/1`): the one reader and
writer of each (formats in ../shared/spec/formats.md, extensions in docs/worldmodel.md).

A scenario is one robot's percepts (robot frame), actions and teammates' messages step by step, with
the truth (field frame) for scoring. The reader checks every field the world model relies on and
raises DataError naming the file and the step. Units: mm, rad, s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from . import schema as S
from .atomic import read_json, write_json

FORMAT = "cmdash-scenario/1"
WORLD_FORMAT = "cmdash-world/1"
ROLES = ("goalie", "defender", "supporter", "attacker", "unknown")
SOURCES = ("vision", "possession", "kick", "kick_failed", "game_manager", "teammate")


@dataclass
class Scenario:
    """A validated scenario. `steps` keep the file's keys; numbers are checked, shapes normalised:
    pose (3,), camera_pose (4, 4) arrays, pose_cov (3, 3) or None, ball/robots as in the file."""

    camera: dict
    robot: dict
    kicks: dict                      # name -> {"mean": (2,), "cov": (2, 2)}
    steps: list
    extra: dict = field(default_factory=dict)   # other top-level keys (kind, seed, ...), kept as they are

    @property
    def kick_names(self) -> list[str]:
        return list(self.kicks)


# The validation layer's schemas (io/schema.py) of both formats: types, shapes, finite values in range.
# What relates values (a covariance that is one, time order, a kick the scenario names) is checked below.
ROLE = {"enum": list(ROLES)}
SOURCE = {"enum": list(SOURCES)}
KICK = S.obj({"mean": S.GROUND, "cov": S.COV2})
# Percepts are the detections schema (robot frame); the world model needs each ball's and robot's ground point.
PERCEPTS = S.obj(optional={
    **S.ITEMS["properties"],
    "ball": S.nullable(S.obj({"robot": S.GROUND}, {"image": S.PIXEL, "radius_px": S.number(0, S.PIXELS, exclusive_min=True)})),
    "robots": S.array_of(S.obj({"bbox": S.point(4, S.PIXELS), "robot": S.GROUND, "team": {"type": "string"}},
                               {"distance": S.number(0, S.MM)}))})
TEAMMATE = S.obj({"player": S.number(1, 100, integer=True)},
                 {"role": ROLE, "pose": S.nullable(S.POSE),
                  "ball": S.nullable(S.obj({"field": S.GROUND}, {"cov": S.COV2, "age": S.AGE})),
                  "opponents": S.nullable(S.array_of(S.obj({"field": S.GROUND}, {"age": S.AGE})))})
STEP = S.obj({"t": S.TIME, "pose": S.POSE, "camera_pose": S.MATRIX4},
             {"pose_cov": S.nullable(S.COV3), "detections": S.nullable(PERCEPTS), "possession": {"type": "boolean"},
              "kick": S.nullable(S.NAME), "game": S.nullable(S.obj(optional={"ball_replaced_at": S.nullable(S.GROUND)})),
              "teammates": S.nullable(S.array_of(TEAMMATE)),
              "truth": S.nullable(S.obj(optional={"ball": S.nullable(S.GROUND), "pose": S.nullable(S.POSE)}))})
SCENARIO_SCHEMA = S.obj({"camera": S.CAMERA, "steps": S.array_of(STEP, 1)},
                        {"robot": S.nullable(S.obj(optional={"team": {"type": "string"}, "role": ROLE,
                                                             "player": S.number(1, 100, integer=True)})),
                         "kicks": {"type": "object", "additionalProperties": KICK}})
WORLD_SCHEMA = S.obj({"steps": S.array_of(S.obj(
    {"t": S.TIME, "ball": S.nullable(S.obj({"field": S.GROUND, "source": SOURCE},
                                           {"cov": S.COV2, "hypothesis": S.nullable(S.COUNT)})),
     "hypotheses": S.array_of(S.obj({"source": SOURCE, "state": S.numeric([4], S.MM)},
                                    {"id": S.COUNT, "cov": S.matrix(4, 4, 1e14), "noise": S.number(1, 5, integer=True)}))},
    {"opponents": S.array_of(S.obj({"field": S.GROUND}, {"age": S.AGE, "from": {"type": "string"}}))}))},
    {"scenario": {"type": "string"}})


def _cov(v, where: str, path) -> np.ndarray:
    """A covariance (already a finite n x n by the schema) that is symmetric positive semi-definite."""
    c = np.asarray(v, dtype=float)
    scale = 1 + np.abs(c).max()
    if not np.allclose(c, c.T, atol=1e-6 * scale) or np.linalg.eigvalsh(0.5 * (c + c.T)).min() < -1e-6 * scale:
        raise DataError(path, f"{where}: {v!r} is not a symmetric positive semi-definite covariance")
    return c


def _a(v) -> np.ndarray:
    return np.asarray(v, dtype=float)


def read_kicks(d, path, where: str = "kicks") -> dict:
    """A kicks object {name: {"mean": [dx, dy], "cov": [[...], [...]]}} (robot frame, mm)."""
    S.validate(d, {"type": "object", "additionalProperties": KICK}, path, where)
    return {name: {"mean": _a(k["mean"]), "cov": _cov(k["cov"], f"{where}/{name}/cov", path)} for name, k in d.items()}


def _detections(d) -> dict:
    d = d or {}
    ball = d.get("ball")
    robots = [dict(r, bbox=_a(r["bbox"]), robot=_a(r["robot"]), distance=float(r.get("distance", np.hypot(*r["robot"]))))
              for r in d.get("robots", [])]
    return dict(d, ball=None if ball is None else dict(ball, robot=_a(ball["robot"])), robots=robots)


def _teammates(v, where: str, path) -> list:
    out = []
    for i, m in enumerate(v or []):
        ball = m.get("ball")
        if ball is not None:
            ball = {"field": _a(ball["field"]), "cov": _cov(ball.get("cov", [[1e4, 0], [0, 1e4]]), f"{where}/{i}/ball/cov", path),
                    "age": float(ball.get("age", 0.0))}
        opp = [{"field": _a(o["field"]), "age": float(o.get("age", 0.0))} for o in m.get("opponents") or []]
        out.append(dict(m, role=m.get("role", "unknown"), ball=ball, opponents=opp))
    return out


def _step(s, i: int, kicks: dict, path, t_prev: float | None) -> dict:
    w = f"steps/{i}"
    t = float(s["t"])
    if t_prev is not None and t < t_prev:
        raise DataError(path, f"{w}/t: {s['t']!r} goes back in time (previous {t_prev:g}); steps must be in time order")
    out = dict(s, t=t, pose=_a(s["pose"]), camera_pose=_a(s["camera_pose"]), possession=bool(s.get("possession", False)))
    out["pose_cov"] = None if s.get("pose_cov") is None else _cov(s["pose_cov"], f"{w}/pose_cov", path)
    out["detections"] = _detections(s.get("detections"))
    kick = s.get("kick")
    if kick is not None and kick not in kicks:
        raise DataError(path, f"{w}/kick: {kick!r} is not one of the scenario's kicks ({', '.join(kicks) or 'none'})")
    rep = (s.get("game") or {}).get("ball_replaced_at")
    out["game"] = {} if rep is None else dict(s["game"], ball_replaced_at=_a(rep))
    out["teammates"] = _teammates(s.get("teammates"), f"{w}/teammates", path)
    if s.get("truth") is not None:
        tb = s["truth"].get("ball")
        out["truth"] = dict(s["truth"], ball=None if tb is None else _a(tb))
    return out


def read_scenario(path: str | Path) -> Scenario:
    """Read and check a `cmdash-scenario/1` file: the validation layer (SCENARIO_SCHEMA), then the camera's
    intrinsics, the covariances, time order and kick names; DataError naming the file, key and value."""
    from ..model.camera import check_intrinsics

    path = Path(path)
    d = read_json(path, FORMAT)
    S.validate(d, SCENARIO_SCHEMA, path)
    check_intrinsics(d["camera"], path)
    camera = {k: d["camera"][k] for k in ("width", "height", "fx", "fy", "cx", "cy")}
    robot = dict(d.get("robot") or {})
    robot["role"] = robot.get("role", "attacker")
    kicks = read_kicks(d.get("kicks", {}), path)
    out, t_prev = [], None
    for i, s in enumerate(d["steps"]):
        out.append(_step(s, i, kicks, path, t_prev))
        t_prev = out[-1]["t"]
    extra = {k: v for k, v in d.items() if k not in ("format", "camera", "robot", "kicks", "steps")}
    return Scenario(camera, robot, kicks, out, extra)


def scenario_to_json(sc: Scenario) -> dict:
    """The file form of a scenario (arrays as lists)."""
    steps = []
    for s in sc.steps:
        s = dict(s)
        if s.get("pose_cov") is None:
            s.pop("pose_cov", None)
        if not s.get("game"):
            s.pop("game", None)
        steps.append(s)
    kicks = {n: {"mean": k["mean"], "cov": k["cov"]} for n, k in sc.kicks.items()}
    return {"format": FORMAT, **sc.extra, "camera": sc.camera, "robot": sc.robot, "kicks": kicks, "steps": steps}


def write_scenario(path: str | Path, sc: Scenario) -> None:
    write_json(path, scenario_to_json(sc))


def write_world(path: str | Path, scenario_path: str, steps: list, extra: dict | None = None) -> None:
    """Write `cmdash-world/1`: per step the chosen ball, the hypotheses, the opponents."""
    write_json(path, {"format": WORLD_FORMAT, "scenario": str(scenario_path), **(extra or {}), "steps": steps})


def read_world(path: str | Path) -> dict:
    """Read a `cmdash-world/1` file, checked by the validation layer (WORLD_SCHEMA): steps with t (s),
    ball (field frame mm, or null) and hypotheses [x, y, vx, vy] (mm, mm/s)."""
    path = Path(path)
    d = read_json(path, WORLD_FORMAT)
    S.validate(d, WORLD_SCHEMA, path)
    return d
