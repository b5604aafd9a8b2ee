"""The log's layers from the estimating stages: the core's localization (issue 16) and world model
(issue 17). Each `make_*` returns None when the build lacks the stage or the run its input; neither
reads the run's truth."""

from __future__ import annotations

import numpy as np

from .work import timed as _timed


def _rows(items, cols: int) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(items, float).reshape(-1, cols))


def localizer_for_field():
    """The core's Monte Carlo localizer on the core's own 2005 field (issue 16's stage), globally
    uncertain at the start; None when this build has no localization."""
    from ..core import _core

    if not hasattr(_core, "Localizer"):
        return None
    f = _core.field_2005()
    corners = [["LTX".index(c[0]), c[1], c[2], c[3]] for c in f["corners"]]
    sizes = {k: f[k] for k in ("line_width", "half_length", "half_width", "carpet_margin", "circle_radius")}
    loc = _core.Localizer(_core.localization_default_params(), _rows(f["segments"], 4), _rows(corners, 4),
                          _rows(f["posts"], 3), _rows(f["beacons"], 4), sizes)
    loc.reset_uniform()
    return loc


def localization_percepts(p: dict) -> tuple:
    """A frame's percepts (detections schema, robot frame mm) as the localizer's rows: lines (N x 4),
    corners (N x 4: type L/T/X as 0/1/2, x, y, heading), circle (empty or x, y, heading), posts, beacons."""
    lines = [[*ln["robot"][0], *ln["robot"][1]] for ln in p.get("lines", []) if "robot" in ln]
    corners = [["LTX".index(c["type"]), *c["robot"], c["heading"]] for c in p.get("corners", []) if "robot" in c]
    cc = p.get("center_circle")
    circle = np.asarray([*cc["robot"], cc["heading"]] if cc and "robot" in cc else [], float)
    return _rows(lines, 4), _rows(corners, 4), circle, _rows([], 3), _rows([], 4)


def localization_possible(ctx) -> bool:
    """Whether the localization layer runs: the build has the stage and every frame has odometry."""
    from ..core import _core

    return hasattr(_core, "Localizer") and all("odometry" in f.extra for f in ctx.set.frames)


def make_localization(ctx):
    """The localization's estimate and samples after each frame's update, from the run's odometry and
    the frame's percepts only (never the truth); absent without odometry or the stage."""
    if not localization_possible(ctx):
        return None
    loc = localizer_for_field()
    if loc is None:
        return None

    def fn(ctx, w):
        od = ctx.set.frames[w.k].extra["odometry"]
        r = _timed(w, "localize", loc.update, float(od[0]), float(od[1]), float(od[2]),
                   *localization_percepts(w.percepts))
        xyz, wt = loc.samples()
        w.estimate = ([float(x) for x in r["pose"]], [[float(x) for x in row] for row in r["cov"]])
        w.notes["localize"] = f"{int(r['resets'])} samples reset, {len(wt)} samples"
        return {"/localization/estimate": {"pose": [float(x) for x in r["pose"]],
                                           "cov": [[float(x) for x in row] for row in r["cov"]],
                                           "resets": int(r["resets"])},
                # An array: the log's encoder writes it as rows of numbers without a list per sample.
                "/localization/samples": {"samples": np.round(np.column_stack([xyz, wt]), 4)}}
    return fn


def make_world(ctx):
    """The core's world model (issue 17's stage) on each frame: the robot's own estimate (the
    localization layer's), the camera, the ball and robots it saw; no teammates, kicks or game
    manager in a run. Absent when the build lacks the stage or the run gives no estimate."""
    from ..core import _core

    if not hasattr(_core, "WorldModel") or not localization_possible(ctx):
        return None
    from ..world.track import _hyp_json, _robots

    robot = ctx.set.meta.get("robot") or {}
    team = robot.get("team", "red")
    wm = _core.WorldModel(kicks=None, role=robot.get("role", "attacker"), params={})
    cam = ctx.set.camera_dict
    intr = np.array([cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"]], float)
    no_mates, no_mate_opponents = np.zeros((0, 9)), np.zeros((0, 4))

    def fn(ctx, w):
        pose, cov = w.estimate
        ball = w.percepts.get("ball")
        _timed(w, "world", wm.step, w.t, np.ascontiguousarray(pose, float), np.ascontiguousarray(cov, float), intr,
               np.ascontiguousarray(w.camera.T_robot_camera, float),
               None if ball is None else np.ascontiguousarray(ball["robot"], float),
               _robots(w.percepts, team), False, -1, None, no_mates, no_mate_opponents)
        h = wm.selection().get("hypothesis")
        chosen = None if h is None else {"field": list(h["state"][:2]), "cov": [list(r[:2]) for r in h["cov"][:2]],
                                         "source": h["source"], "hypothesis": h["id"]}
        hyps = [_hyp_json(x) for x in wm.hypotheses()]
        opp = [{"field": [o[0], o[1]], "age": o[2], "from": "self" if o[3] == 0 else "teammate"} for o in wm.opponents()]
        w.notes["world"] = f"{len(hyps)} ball hypotheses, {len(opp)} opponents" + (f", ball from {chosen['source']}" if chosen else "")
        # The core's tuples and NumPy values as they are: the log's encoder (io/mcaplog.encode) writes them as JSON.
        return {"/world": {"ball": chosen, "hypotheses": hyps, "opponents": opp, "teammates": []}}
    return fn
