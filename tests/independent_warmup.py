"""QA (qa2): an independent warm-up generator, written from docs/formats.md and docs/odometry.md only.

It does not use cmdash_tools.synth.warmup. Its robot is a different plausible model:

- the body velocity follows its target with a first-order lag (time constant 0.1-0.35 s per axis),
  not constant-acceleration ramps; the target is the scaled command saturated at physical limits;
- the walk is faster backward than forward (as some learnt walks are), strafe-turn of either sign;
- true turn rate = scale_theta * ma + strafe_turn * my (docs/odometry.md's walk model), where my is
  the motor's lagged sideways command (so the drift over a run is strafe_turn * target_y);
- an overhead camera at 15 or 60 Hz with 0.5-2 mm and 0.003 rad noise, a little sway, no outliers;
- runs start anywhere on the field with any heading, in shuffled order, with other durations and
  rest times (0.6 s before, 1.2 s after), optional extra fields, and no `direction` / `time_origin`.

Truth (what `fit odometry` must recover): max speeds min(scale * range, limit), scales, strafe_turn.
"""

from __future__ import annotations

import json
import math

import numpy as np

DIRS = ("forward", "backward", "left", "right", "turn_left", "turn_right")


def draw_robot(seed: int) -> dict:
    rng = np.random.default_rng([seed, 2026])
    sgn = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    rng_f, rng_b = float(rng.uniform(220, 300)), float(rng.uniform(320, 420))   # faster backward
    rng_s, rng_t = float(rng.uniform(150, 260)), float(rng.uniform(1.5, 3.0))
    walk_range = {"forward": rng_f, "backward": rng_b, "left": rng_s, "right": rng_s,
                  "turn_left": rng_t, "turn_right": rng_t}
    scale = {"x": 1 + sgn() * float(rng.uniform(0.03, 0.12)), "y": 1 + sgn() * float(rng.uniform(0.03, 0.12)),
             "theta": 1 + sgn() * float(rng.uniform(0.03, 0.12))}
    ax = {"forward": "x", "backward": "x", "left": "y", "right": "y", "turn_left": "theta", "turn_right": "theta"}
    limit = {d: float(rng.uniform(0.85, 1.15)) * scale[ax[d]] * walk_range[d] for d in DIRS}
    max_speed = {d: min(scale[ax[d]] * walk_range[d], limit[d]) for d in DIRS}
    return {"seed": seed, "walk_range": walk_range, "scale": scale, "limit": limit, "max_speed": max_speed,
            "strafe_turn": sgn() * float(rng.uniform(2e-4, 8e-4)),
            "lag": {"x": float(rng.uniform(0.1, 0.35)), "y": float(rng.uniform(0.1, 0.35)),
                    "theta": float(rng.uniform(0.1, 0.3))},
            "hz": float(rng.choice([15.0, 60.0])), "sigma_mm": float(rng.uniform(0.5, 2.0)),
            "sigma_rad": 0.003, "slip": float(rng.uniform(0.002, 0.006))}


def simulate(robot: dict, command, duration: float, start, rng, before=0.6, after=1.2) -> list:
    """Truth samples [t, x, y, theta] of one run; t = 0 when the command starts (not said in the file)."""
    wr, sc, lim, lag = robot["walk_range"], robot["scale"], robot["limit"], robot["lag"]
    mx = float(np.clip(command[0], -wr["backward"], wr["forward"]))
    my = float(np.clip(command[1], -wr["right"], wr["left"]))
    ma = float(np.clip(command[2], -wr["turn_right"], wr["turn_left"]))
    tgt = np.array([float(np.clip(sc["x"] * mx, -lim["backward"], lim["forward"])),
                    float(np.clip(sc["y"] * my, -lim["right"], lim["left"])),
                    float(np.clip(sc["theta"] * ma, -lim["turn_right"], lim["turn_left"]))])
    h = 1.0 / 300.0
    period = 1.0 / robot["hz"]
    x, y, th = map(float, start)
    v = np.zeros(3)          # body velocity (mm/s, mm/s, rad/s of commanded turn)
    my_lag = 0.0             # the motor's sideways command as the legs follow it
    tau = np.array([lag["x"], lag["y"], lag["theta"]])
    slip = np.zeros(3)
    out = []
    t = -before
    next_sample = -before + float(rng.uniform(0, period))
    phase = float(rng.uniform(0, 2 * np.pi))
    while t < duration + after:
        on = 0.0 <= t < duration
        want = tgt if on else np.zeros(3)
        v += (want - v) * (h / tau)
        my_lag += ((my if on else 0.0) - my_lag) * (h / tau[1])
        slip += -slip * (h / 0.5) + robot["slip"] * math.sqrt(2 * h / 0.5) * rng.standard_normal(3)
        vb = v * (1.0 + slip)
        w = vb[2] + robot["strafe_turn"] * my_lag * (1.0 + slip[1])
        c, s = math.cos(th), math.sin(th)
        x += (c * vb[0] - s * vb[1]) * h
        y += (s * vb[0] + c * vb[1]) * h
        th += w * h
        t += h
        if t >= next_sample:
            moving = float(np.linalg.norm(v[:2]) > 5 or abs(v[2]) > 0.05)
            sway = 2.0 * moving * math.sin(2 * np.pi * 1.8 * t + phase)
            out.append([round(t, 5),
                        x - s * sway + robot["sigma_mm"] * float(rng.standard_normal()),
                        y + c * sway + robot["sigma_mm"] * float(rng.standard_normal()),
                        float((th + robot["sigma_rad"] * rng.standard_normal() + np.pi) % (2 * np.pi) - np.pi)])
            next_sample += period
    return out


def make_warmup(seed: int, hard: bool = False) -> tuple[dict, dict]:
    """(cmdash-warmup/1 document, truth) for one independent robot.

    hard: slower legs (lag up to 0.5 s), max-speed records that stop 0.4 s after the command, 20 % of samples
    lost, and translate/rotate runs measured by tape (a start and an end pose only)."""
    robot = draw_robot(seed)
    if hard:
        robot["lag"] = {k: v * 1.5 for k, v in robot["lag"].items()}
    rng = np.random.default_rng([seed, 99])
    wr = robot["walk_range"]
    plan = []
    maxcmd = {"forward": (wr["forward"], 0, 0), "backward": (-wr["backward"], 0, 0), "left": (0, wr["left"], 0),
              "right": (0, -wr["right"], 0), "turn_left": (0, 0, wr["turn_left"]),
              "turn_right": (0, 0, -wr["turn_right"])}
    for d in DIRS:
        plan.append({"kind": "max_speed", "command": list(map(float, maxcmd[d])),
                     "duration": float(rng.uniform(4.5, 6.0)), "note": f"max {d}"})
    for axis, sign in ((0, 1), (0, -1), (1, 1), (1, -1), (1, 1)):
        frac = float(rng.uniform(0.35, 0.6))
        cmd = [0.0, 0.0, 0.0]
        cmd[axis] = sign * frac * (wr["forward"] if sign > 0 else wr["backward"]) if axis == 0 else \
            sign * frac * wr["left"]
        dist = float(rng.uniform(800, 1400))
        dur = dist / abs(cmd[axis])
        plan.append({"kind": "translate", "command": cmd, "duration": dur,
                     "target": [c * dur for c in cmd], "surface": "carpet"})
    for sign, turns in ((1, 1.0), (-1, 1.5), (1, 2.0)):
        w = sign * float(rng.uniform(0.3, 0.5)) * wr["turn_left"]
        dur = turns * 2 * np.pi / abs(w)
        plan.append({"kind": "rotate", "command": [0.0, 0.0, w], "duration": dur,
                     "target": [0.0, 0.0, w * dur]})
    order = rng.permutation(len(plan))
    runs = []
    for k in order:
        p = dict(plan[k])
        start = (float(rng.uniform(-1500, 1500)), float(rng.uniform(-1000, 1000)), float(rng.uniform(-np.pi, np.pi)))
        truth = simulate(robot, p["command"], p["duration"], start, rng, after=0.4 if hard and p["kind"] == "max_speed" else 1.5)
        if hard:
            keep = rng.random(len(truth)) > 0.2
            keep[[0, -1]] = True
            truth = [s for s, k in zip(truth, keep) if k]
            if p["kind"] != "max_speed":
                truth = [truth[0], truth[-1]]
        p["truth"] = truth
        runs.append(p)
    doc = {"format": "cmdash-warmup/1", "walk": f"qa2-walk-{seed}", "team": "independent", "runs": runs}
    return doc, robot


def write(path, seed: int, hard: bool = False) -> dict:
    doc, robot = make_warmup(seed, hard)
    with open(path, "w") as f:
        json.dump(doc, f)
    return robot


def errors(summary: dict, robot: dict) -> dict:
    """Relative errors of a fit's --json summary against the truth (strafe_turn relative to its size)."""
    out = {f"max_speed.{d}": abs(summary["max_speed"][d] / robot["max_speed"][d] - 1) for d in DIRS}
    out.update({f"scale.{a}": abs(summary["scale"][a] / robot["scale"][a] - 1) for a in ("x", "y", "theta")})
    out["strafe_turn"] = abs(summary["strafe_turn"] / robot["strafe_turn"] - 1)
    return out


# --- issue 14: another simulator's warm-ups under a strong strafe turn -------------------------------------
#
# Written from the description only (not from cmdash_tools.synth.warmup): linear 0.3 s velocity ramps
# at the start and the end of every command; a 30 Hz overhead track with 5 mm / 0.01 rad Gaussian noise; a
# 3 mm sideways gait sway in the body frame; every run's speeds scaled by one factor drawn in 1 +- 1 %; a
# strafe turn of 0.2-0.6 rad/s (either sign) at the walk's full sideways command. Sideways translations are
# the short strafes a user records (400-600 mm at 100-140 mm/s), which turn such a robot by up to ~1.2 rad.
# The turn follows the sideways command through the same ramp: true turn = scale_theta * ma + k * my(t).


def draw_strafe_robot(seed: int) -> dict:
    rng = np.random.default_rng([seed, 1414])
    sgn = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    wr_f, wr_b = float(rng.uniform(280, 400)), float(rng.uniform(200, 300))
    wr_s, wr_t = float(rng.uniform(180, 260)), float(rng.uniform(1.8, 3.2))
    walk_range = {"forward": wr_f, "backward": wr_b, "left": wr_s, "right": wr_s,
                  "turn_left": wr_t, "turn_right": wr_t}
    scale = {a: 1 + sgn() * float(rng.uniform(0.02, 0.14)) for a in ("x", "y", "theta")}
    ax = {"forward": "x", "backward": "x", "left": "y", "right": "y", "turn_left": "theta", "turn_right": "theta"}
    limit = {d: float(rng.uniform(0.85, 1.15)) * scale[ax[d]] * walk_range[d] for d in DIRS}
    max_speed = {d: min(scale[ax[d]] * walk_range[d], limit[d]) for d in DIRS}
    full_strafe_turn = sgn() * float(rng.uniform(0.2, 0.6))          # rad/s at the full sideways command
    return {"seed": seed, "walk_range": walk_range, "scale": scale, "limit": limit, "max_speed": max_speed,
            "strafe_turn": full_strafe_turn / wr_s, "full_strafe_turn": full_strafe_turn,
            "ramp_s": 0.3, "hz": 30.0, "sigma_mm": 5.0, "sigma_rad": 0.01, "sway_mm": 3.0,
            "sway_hz": float(rng.uniform(1.6, 2.4)), "jitter": 0.01}


def _ramp(t: float, duration: float, ramp: float) -> float:
    """0..1: how far the legs have reached the command (linear ramps up from 0 and down from `duration`)."""
    if t < 0.0:
        return 0.0
    if t < duration:
        return min(t / ramp, 1.0)
    return max(0.0, 1.0 - (t - duration) / ramp)


def simulate_strafe(robot: dict, command, duration: float, start, rng, before=0.8, after=1.2) -> list:
    """Truth samples [t, x, y, theta] (field frame) of one run; t = 0 when the command starts."""
    wr, sc, lim = robot["walk_range"], robot["scale"], robot["limit"]
    m = np.array([float(np.clip(command[0], -wr["backward"], wr["forward"])),
                  float(np.clip(command[1], -wr["right"], wr["left"])),
                  float(np.clip(command[2], -wr["turn_right"], wr["turn_left"]))])
    jit = 1.0 + float(rng.uniform(-robot["jitter"], robot["jitter"]))
    body = np.array([np.clip(sc["x"] * m[0], -lim["backward"], lim["forward"]),
                     np.clip(sc["y"] * m[1], -lim["right"], lim["left"]),
                     np.clip(sc["theta"] * m[2], -lim["turn_right"], lim["turn_left"])]) * jit
    # The turn is due to the legs' sideways command, so it saturates where the command does (the walk's range).
    extra_turn = robot["strafe_turn"] * m[1] * jit
    h = 1.0 / 600.0
    x, y, th = map(float, start)
    out = []
    t = -before
    next_sample = -before
    phase = float(rng.uniform(0, 2 * np.pi))
    while t <= duration + after + 1e-9:
        if t >= next_sample - 1e-12:
            f = _ramp(t, duration, robot["ramp_s"])
            sway = robot["sway_mm"] * min(1.0, 4.0 * f) * math.sin(phase)
            c, s = math.cos(th), math.sin(th)
            out.append([round(t, 4),
                        x - s * sway + robot["sigma_mm"] * float(rng.standard_normal()),
                        y + c * sway + robot["sigma_mm"] * float(rng.standard_normal()),
                        float((th + robot["sigma_rad"] * rng.standard_normal() + np.pi) % (2 * np.pi) - np.pi)])
            next_sample += 1.0 / robot["hz"]
        # Midpoint integration of the body twist over one small step.
        f = _ramp(t + 0.5 * h, duration, robot["ramp_s"])
        vx, vy = body[0] * f, body[1] * f
        w = body[2] * f + extra_turn * f
        mid = th + 0.5 * w * h
        c, s = math.cos(mid), math.sin(mid)
        x += (c * vx - s * vy) * h
        y += (s * vx + c * vy) * h
        th += w * h
        phase += 2 * np.pi * robot["sway_hz"] * h * (f > 0)
        t += h
    return out


def make_strafe_warmup(seed: int, repeats: int = 1) -> tuple[dict, dict]:
    """(cmdash-warmup/1 document, truth) of one strongly coupled robot from the other simulator.

    `repeats`: max-speed runs per direction; the extra rounds come after all other runs (which they leave as
    they were), each with its own +-1 % jitter."""
    robot = draw_strafe_robot(seed)
    rng = np.random.default_rng([seed, 1415])
    wr = robot["walk_range"]
    maxcmd = {"forward": (wr["forward"], 0, 0), "backward": (-wr["backward"], 0, 0), "left": (0, wr["left"], 0),
              "right": (0, -wr["right"], 0), "turn_left": (0, 0, wr["turn_left"]),
              "turn_right": (0, 0, -wr["turn_right"])}
    plan = [{"kind": "max_speed", "command": list(map(float, maxcmd[d])), "duration": 5.0} for d in DIRS]
    for sign in (1, -1):
        v = sign * 0.5 * (wr["forward"] if sign > 0 else wr["backward"])
        dur = 1000.0 / abs(v)
        plan.append({"kind": "translate", "command": [v, 0.0, 0.0], "duration": dur, "target": [v * dur, 0.0, 0.0]})
    for sign in (1, -1, 1, -1):
        v = sign * float(rng.uniform(100, 140))
        dur = float(rng.uniform(400, 600)) / abs(v)
        plan.append({"kind": "translate", "command": [0.0, v, 0.0], "duration": dur, "target": [0.0, v * dur, 0.0]})
    for sign in (1, -1):
        w = sign * 0.4 * wr["turn_left"]
        dur = 4 * np.pi / abs(w)
        plan.append({"kind": "rotate", "command": [0.0, 0.0, w], "duration": dur, "target": [0.0, 0.0, w * dur]})
    plan += [dict(p) for _ in range(repeats - 1) for p in plan[:len(DIRS)]]
    runs = []
    for p in plan:
        start = (float(rng.uniform(-1500, 1500)), float(rng.uniform(-1000, 1000)), float(rng.uniform(-np.pi, np.pi)))
        p = dict(p)
        p["truth"] = simulate_strafe(robot, p["command"], p["duration"], start, rng)
        runs.append(p)
    return {"format": "cmdash-warmup/1", "walk": f"other-sim-{seed}", "runs": runs}, robot
