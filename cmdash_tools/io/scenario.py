"""World-model scenarios (`cmdash-scenario/1`) and estimates (`cmdash-world/1`): the one reader and
writer of each (formats in ../shared/spec/formats.md, extensions in docs/worldmodel.md).

A scenario is one robot's percepts (robot frame), actions and teammates' messages step by step, with
the truth (field frame) for scoring. The reader checks every field the world model relies on and
raises DataError naming the file and the step. Units: mm, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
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


def _num(v, where: str, path, lo=-math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
        raise DataError(path, f"{where}: expected a finite number{'' if lo == -math.inf else f' >= {lo:g}'}, got {v!r}")
    return float(v)


def _arr(v, shape: tuple, where: str, path) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise DataError(path, f"{where}: expected numbers of shape {list(shape)}") from None
    if a.shape != shape:
        raise DataError(path, f"{where}: expected shape {list(shape)}, got {list(a.shape)}")
    if not np.all(np.isfinite(a)):
        raise DataError(path, f"{where}: not finite")
    return a


def _cov(v, n: int, where: str, path) -> np.ndarray:
    c = _arr(v, (n, n), where, path)
    if not np.allclose(c, c.T, atol=1e-6 * (1 + np.abs(c).max())) or np.linalg.eigvalsh(0.5 * (c + c.T)).min() < -1e-6 * (1 + np.abs(c).max()):
        raise DataError(path, f"{where}: not a symmetric positive semi-definite covariance")
    return c


def _read_camera(d, path) -> dict:
    if not isinstance(d, dict):
        raise DataError(path, "camera: expected an object with width, height, fx, fy, cx, cy")
    out = {}
    for k in ("width", "height", "fx", "fy", "cx", "cy"):
        if k not in d:
            raise DataError(path, f"camera: missing {k}")
        out[k] = _num(d[k], f"camera.{k}", path, 0)
    out["width"], out["height"] = int(out["width"]), int(out["height"])
    if out["width"] < 1 or out["height"] < 1 or out["fx"] <= 0 or out["fy"] <= 0:
        raise DataError(path, "camera: width, height, fx and fy must be positive")
    return out


def read_kicks(d, path, where: str = "kicks") -> dict:
    """A kicks object {name: {"mean": [dx, dy], "cov": [[...], [...]]}} (robot frame, mm)."""
    if not isinstance(d, dict):
        raise DataError(path, f"{where}: expected an object of kick name: {{mean, cov}}")
    out = {}
    for name, k in d.items():
        if not isinstance(k, dict) or "mean" not in k or "cov" not in k:
            raise DataError(path, f"{where}.{name}: expected mean and cov")
        out[name] = {"mean": _arr(k["mean"], (2,), f"{where}.{name}.mean", path),
                     "cov": _cov(k["cov"], 2, f"{where}.{name}.cov", path)}
    return out


def _read_detections(d, where: str, path) -> dict:
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise DataError(path, f"{where}: expected an object")
    ball = d.get("ball")
    if ball is not None:
        if not isinstance(ball, dict) or "robot" not in ball:
            raise DataError(path, f"{where}.ball: expected null or an object with robot [x, y]")
        ball = dict(ball, robot=_arr(ball["robot"], (2,), f"{where}.ball.robot", path))
    robots = d.get("robots", [])
    if not isinstance(robots, list):
        raise DataError(path, f"{where}.robots: expected a list")
    rs = []
    for i, r in enumerate(robots):
        w = f"{where}.robots[{i}]"
        if not isinstance(r, dict):
            raise DataError(path, f"{w}: expected an object")
        for k in ("bbox", "robot", "team"):
            if k not in r:
                raise DataError(path, f"{w}: missing {k}")
        bbox = _arr(r["bbox"], (4,), f"{w}.bbox", path)
        pt = _arr(r["robot"], (2,), f"{w}.robot", path)
        dist = _num(r.get("distance", float(np.hypot(*pt))), f"{w}.distance", path, 0)
        if not isinstance(r["team"], str):
            raise DataError(path, f"{w}.team: expected a colour name")
        rs.append(dict(r, bbox=bbox, robot=pt, distance=dist))
    return dict(d, ball=ball, robots=rs)


def _read_teammates(v, where: str, path) -> list:
    if v is None:
        return []
    if not isinstance(v, list):
        raise DataError(path, f"{where}: expected a list")
    out = []
    for i, m in enumerate(v):
        w = f"{where}[{i}]"
        if not isinstance(m, dict) or "player" not in m:
            raise DataError(path, f"{w}: expected an object with player")
        if isinstance(m["player"], bool) or not isinstance(m["player"], int) or m["player"] < 1:
            raise DataError(path, f"{w}.player: expected a positive integer")
        role = m.get("role", "unknown")
        if role not in ROLES:
            raise DataError(path, f"{w}.role: unknown role {role!r}, expected one of {', '.join(ROLES)}")
        ball = m.get("ball")
        if ball is not None:
            if not isinstance(ball, dict) or "field" not in ball:
                raise DataError(path, f"{w}.ball: expected null or an object with field, cov, age")
            ball = {"field": _arr(ball["field"], (2,), f"{w}.ball.field", path),
                    "cov": _cov(ball.get("cov", [[1e4, 0], [0, 1e4]]), 2, f"{w}.ball.cov", path),
                    "age": _num(ball.get("age", 0.0), f"{w}.ball.age", path, 0)}
        opp = []
        for j, o in enumerate(m.get("opponents", []) or []):
            if not isinstance(o, dict) or "field" not in o:
                raise DataError(path, f"{w}.opponents[{j}]: expected an object with field and age")
            opp.append({"field": _arr(o["field"], (2,), f"{w}.opponents[{j}].field", path),
                        "age": _num(o.get("age", 0.0), f"{w}.opponents[{j}].age", path, 0)})
        out.append(dict(m, role=role, ball=ball, opponents=opp))
    return out


def _read_step(s, i: int, kicks: dict, path, t_prev: float | None) -> dict:
    w = f"step {i}"
    if not isinstance(s, dict):
        raise DataError(path, f"{w}: expected an object")
    for k in ("t", "pose", "camera_pose"):
        if k not in s:
            raise DataError(path, f"{w}: missing {k}")
    t = _num(s["t"], f"{w}.t", path)
    if t_prev is not None and t < t_prev:
        raise DataError(path, f"{w}: t {t:g} goes back in time (previous {t_prev:g}); steps must be in time order")
    out = dict(s)
    out["t"] = t
    out["pose"] = _arr(s["pose"], (3,), f"{w}.pose", path)
    out["pose_cov"] = None if s.get("pose_cov") is None else _cov(s["pose_cov"], 3, f"{w}.pose_cov", path)
    out["camera_pose"] = _arr(s["camera_pose"], (4, 4), f"{w}.camera_pose", path)
    out["detections"] = _read_detections(s.get("detections"), f"{w}.detections", path)
    if not isinstance(s.get("possession", False), bool):
        raise DataError(path, f"{w}.possession: expected true or false")
    out["possession"] = bool(s.get("possession", False))
    kick = s.get("kick")
    if kick is not None and kick not in kicks:
        raise DataError(path, f"{w}.kick: {kick!r} is not one of the scenario's kicks ({', '.join(kicks) or 'none'})")
    game = s.get("game") or {}
    if not isinstance(game, dict):
        raise DataError(path, f"{w}.game: expected an object")
    rep = game.get("ball_replaced_at")
    out["game"] = {} if rep is None else dict(game, ball_replaced_at=_arr(rep, (2,), f"{w}.game.ball_replaced_at", path))
    out["teammates"] = _read_teammates(s.get("teammates"), f"{w}.teammates", path)
    truth = s.get("truth")
    if truth is not None:
        if not isinstance(truth, dict):
            raise DataError(path, f"{w}.truth: expected an object")
        tb = truth.get("ball")
        out["truth"] = dict(truth, ball=None if tb is None else _arr(tb, (2,), f"{w}.truth.ball", path))
    return out


def read_scenario(path: str | Path) -> Scenario:
    """Read and check a `cmdash-scenario/1` file."""
    path = Path(path)
    d = read_json(path, FORMAT)
    camera = _read_camera(d.get("camera"), path)
    robot = d.get("robot", {}) or {}
    if not isinstance(robot, dict):
        raise DataError(path, "robot: expected an object with team, player, role")
    role = robot.get("role", "attacker")
    if role not in ROLES:
        raise DataError(path, f"robot.role: unknown role {role!r}, expected one of {', '.join(ROLES)}")
    robot = dict(robot, role=role)
    kicks = read_kicks(d.get("kicks", {}), path)
    steps = d.get("steps")
    if not isinstance(steps, list) or not steps:
        raise DataError(path, "steps: expected a non-empty list")
    out, t_prev = [], None
    for i, s in enumerate(steps):
        out.append(_read_step(s, i, kicks, path, t_prev))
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
    """Read a `cmdash-world/1` file (checked: steps with t, ball, hypotheses)."""
    path = Path(path)
    d = read_json(path, WORLD_FORMAT)
    steps = d.get("steps")
    if not isinstance(steps, list):
        raise DataError(path, "steps: expected a list")
    for i, s in enumerate(steps):
        if not isinstance(s, dict) or "t" not in s or "hypotheses" not in s or "ball" not in s:
            raise DataError(path, f"step {i}: expected t, ball and hypotheses")
        b = s["ball"]
        if b is not None and (not isinstance(b, dict) or b.get("source") not in SOURCES):
            raise DataError(path, f"step {i}.ball: expected null or an object with field, cov, source")
    return d
