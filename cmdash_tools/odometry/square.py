"""A UMBmark-style check (Borenstein and Feng): drive a simulated robot around a square by its own odometry.

A small behaviour walks the legs of a square by dead reckoning: every tick its request goes
through the onboard pipeline (the core, through the binding), the localization integrates the
pipeline's (x', y', a'), and the simulated robot (cmdash_tools.synth.warmup.SimRobot, the same
model the warm-up simulator uses, with its hidden errors) walks the motor command. When the
odometry says the square is closed, the distance between where the robot really is and where its
odometry thinks it is, is the end-position error. Two squares:

- "forward": 4 x (walk 1 m forward, turn 90 deg left), counter-clockwise, and turning right, clockwise;
- "sideways": 4 x (strafe 1 m left, turn 90 deg right), clockwise, and (strafe left, turn left),
  counter-clockwise; this one needs strafe_turn. Strafing the same way both times keeps the
  strafe turn and the turn-scale error from cancelling in both directions at once.

Run with uncalibrated parameters (identity conversion, the walk's claimed maxima) and with the
fitted ones, several times each with the same slip noise; as in UMBmark the end error is the
centroid of the repeats' end-position errors, and the ratio of the two is the improvement.
Scale errors alone cancel around a closed square (as in UMBmark); the corner errors show them.
"""

from __future__ import annotations

import math

import numpy as np

from ..synth.warmup import RobotTruth, SimRobot
from .pipeline import INDEX, Pipeline

CRUISE = {"x": 300.0, "y": 200.0, "a": 1.5}     # requested speeds, mm/s and rad/s
TOL = {"x": 1.0, "y": 1.0, "a": 0.002}          # a leg is done within this (mm, rad) by odometry
SQUARES = {
    "forward": {"ccw": [("x", 1.0), ("a", 0.5 * math.pi)] * 4,
                "cw": [("x", 1.0), ("a", -0.5 * math.pi)] * 4},
    "sideways": {"cw": [("y", 1.0), ("a", -0.5 * math.pi)] * 4,
                 "ccw": [("y", 1.0), ("a", 0.5 * math.pi)] * 4},
}
SUBSTEPS = 4
GAIN = 0.3       # fraction of the remaining distance asked for per tick, close to the goal


def _advance(pose, twist, dt):
    """Integrate a constant body twist (mm/s, mm/s, rad/s) over dt from pose (x, y, theta)."""
    x, y, th = pose
    vx, vy, w = twist
    dth = w * dt
    k = math.sin(0.5 * dth) / (0.5 * dth) if abs(dth) > 1e-9 else 1.0
    mid = th + 0.5 * dth
    c, s = math.cos(mid), math.sin(mid)
    return (x + k * (c * vx - s * vy) * dt, y + k * (s * vx + c * vy) * dt, th + dth)


def tick_motion(prev, new, accel, dt):
    """The body's mean twist over a tick in which the pipeline's output went from `prev` to `new`.

    The body ramps to the new command at its physical acceleration (the pipeline's limits), so it
    reaches it after |change| / accel <= dt; integrating `new` over the whole tick would run ahead.
    """
    out = []
    for p, n, a in zip(prev, new, accel):
        d = n - p
        tau = min(dt, abs(d) / a) if a > 0 else 0.0
        out.append(n - 0.5 * d * tau / dt)
    return tuple(out)


def drive_square(truth: RobotTruth, params, shape: str = "forward", side_mm: float = 1000.0, seed: int = 0,
                 noise: bool = True, direction: str | None = None) -> dict:
    """Drive one square through the core's pipeline with `params`; errors in mm and rad, paths (N, 3).

    shape: "forward" or "sideways"; direction: "ccw" or "cw" (default: the shape's first).
    """
    legs = SQUARES[shape][direction or next(iter(SQUARES[shape]))]
    pipe = Pipeline(params)
    dt = pipe.tick_dt
    accel = {"x": pipe.params[INDEX["accel_x"]], "y": pipe.params[INDEX["accel_y"]],
             "a": pipe.params[INDEX["accel_theta"]]}
    acc = (accel["x"], accel["y"], accel["a"])
    robot = SimRobot(truth, (0.0, 0.0, 0.0), np.random.default_rng([seed, 3]), noise=noise)
    belief = (0.0, 0.0, 0.0)
    true_path, belief_path, corners = [robot.pose], [belief], []
    axis_index = {"x": 0, "y": 1, "a": 2}

    prev = (0.0, 0.0, 0.0)

    def tick(req):
        nonlocal belief, prev
        odo, motor, _ = pipe.step(req)
        for _ in range(SUBSTEPS):
            robot.step(motor, dt / SUBSTEPS)
        belief = _advance(belief, tick_motion(prev, odo, acc, dt), dt)
        prev = odo
        true_path.append(robot.pose)
        belief_path.append(belief)
        return odo

    for axis, amount in legs:
        goal = amount * (side_mm if axis != "a" else 1.0)
        b0 = belief
        i = axis_index[axis]
        stop_a = 0.7 * accel[axis]
        for _ in range(int(120.0 / dt)):
            if axis == "a":
                done = belief[2] - b0[2]
            else:
                c, s = math.cos(b0[2]), math.sin(b0[2])
                ex, ey = belief[0] - b0[0], belief[1] - b0[1]
                done = c * ex + s * ey if axis == "x" else -s * ex + c * ey
            rem = goal - done
            still = max(abs(v) for v in pipe.last) < 1e-9
            if abs(rem) <= TOL[axis]:
                if still:
                    break
                tick((0.0, 0.0, 0.0))
                continue
            # Cruise, then a braking profile, then (close in) a linear approach that cannot overshoot.
            speed = math.copysign(min(CRUISE[axis], math.sqrt(2.0 * stop_a * abs(rem)), GAIN / dt * abs(rem)), rem)
            req = [0.0, 0.0, 0.0]
            req[i] = speed
            tick(req)
        corners.append({"true": robot.pose, "odometry": belief})
    for _ in range(int(1.0 / dt)):       # let the body come to rest
        tick((0.0, 0.0, 0.0))
    tx, ty, tth = robot.pose
    bx, by, bth = belief
    corner_err = [math.hypot(c["true"][0] - c["odometry"][0], c["true"][1] - c["odometry"][1]) for c in corners]
    return {"end_error_mm": math.hypot(tx - bx, ty - by),
            "heading_error_rad": float(abs((tth - bth + math.pi) % (2 * math.pi) - math.pi)),
            "max_corner_error_mm": max(corner_err), "corner_errors_mm": corner_err,
            "true_path": np.asarray(true_path), "odometry_path": np.asarray(belief_path)}


def square_test(truth: RobotTruth, fitted_params, nominal_params, seed: int = 0, side_mm: float = 1000.0,
                repeats: int = 10) -> dict:
    """UMBmark: both squares in both directions, `repeats` times each, without and with the fit.

    Per direction the figure is the distance of the centroid of the end-position errors (true end
    minus odometry's end, mm) over the repeats: the systematic error, the random slip averaged out.
    Per square, as in UMBmark, the larger of the two directions (errors that cancel one way add up
    the other way). Each repeat has its own slip noise, the same with and without. Returns
    {shape: {"without": {...}, "with": {...}, "ratio": end error without / with}}; each side holds
    end_error_mm, its directions' figures (centroid_mm, mean_end_error_mm, heading_error_rad,
    max_corner_error_mm, noise_free_error_mm: the same square driven once without slip, the purely
    systematic error) and the paths of the first repeat in each direction.
    """
    out = {}
    for shape, dirs in SQUARES.items():
        res = {}
        for name, params in (("without", nominal_params), ("with", fitted_params)):
            side = {"directions": {}, "paths": {}}
            for j, d in enumerate(dirs):
                runs = [drive_square(truth, params, shape, side_mm, seed * 1000 + 100 * j + k, direction=d)
                        for k in range(repeats)]
                exact = drive_square(truth, params, shape, side_mm, direction=d, noise=False)
                ends = np.array([r["true_path"][-1, :2] - r["odometry_path"][-1, :2] for r in runs])
                c = ends.mean(axis=0)
                side["directions"][d] = {
                    "centroid_error_mm": float(np.hypot(*c)), "centroid_mm": c.tolist(),
                    "mean_end_error_mm": float(np.mean([r["end_error_mm"] for r in runs])),
                    "heading_error_rad": float(np.mean([r["heading_error_rad"] for r in runs])),
                    "max_corner_error_mm": float(max(r["max_corner_error_mm"] for r in runs)),
                    "noise_free_error_mm": exact["end_error_mm"]}
                side["paths"][d] = {"true_path": runs[0]["true_path"], "odometry_path": runs[0]["odometry_path"]}
            side["end_error_mm"] = max(v["centroid_error_mm"] for v in side["directions"].values())
            side["noise_free_error_mm"] = max(v["noise_free_error_mm"] for v in side["directions"].values())
            side["max_corner_error_mm"] = max(v["max_corner_error_mm"] for v in side["directions"].values())
            side["repeats"] = repeats
            res[name] = side
        res["ratio"] = res["without"]["end_error_mm"] / max(res["with"]["end_error_mm"], 1e-9)
        res["noise_free_ratio"] = (res["without"]["noise_free_error_mm"]
                                   / max(res["with"]["noise_free_error_mm"], 1e-9))
        out[shape] = res
    return out


def summary(result: dict) -> dict:
    """The square test's figures without the paths (for JSON)."""
    out = {}
    for shape, r in result.items():
        out[shape] = {k: {kk: vv for kk, vv in r[k].items() if kk != "paths"} for k in ("without", "with")}
        out[shape]["ratio"] = r["ratio"]
        out[shape]["noise_free_ratio"] = r["noise_free_ratio"]
    return out
