"""The warm-up simulator: an ERS-7 walk with hidden systematic errors, watched by an overhead camera.

The simulated walk (docs/odometry.md, "The simulated robot"): a motor command m = (mx, my, ma)
(mm/s, mm/s, rad/s, robot frame) is clamped to the walk's command range; the body's target velocity
is the per-axis scaled command, saturated at the robot's physical speed limits,

    v* = (clip(sx * mx), clip(sy * my), clip(sa * ma)),

the body velocity v follows v* at the physical accelerations (the ramps), and the body turns at
v_a + k * v_y / sy: k rad/s per mm/s of sideways command, because the ERS-7's shorter front legs make
it turn while strafing. Speeds carry a slowly varying multiplicative slip noise; while walking the
body sways with the gait. The overhead camera samples the pose at ~30 Hz with a few mm and ~0.01 rad
of noise, drops samples (single ones and bursts) and sometimes mis-tracks (outliers).

The true maximum speed in each direction is the steady speed under the walk's maximum command:
min(s * range, limit). Everything hidden is drawn from the seed; `RobotTruth.to_json` is what
`cmdash synth warmup` writes beside the warm-up, and what the square test drives.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..io.warmup import DIRECTIONS, Run, Warmup

AXES = ("x", "y", "theta")
CASES = ("normal", "strong")
# The walk's command range (its claimed maximum speeds) is drawn around an ERS-7 walk of 2005.
_RANGE_DRAW = {"forward": (300.0, 450.0), "backward": (200.0, 320.0), "sideways": (200.0, 300.0),
               "turn": (2.0, 3.5)}


@dataclass
class RobotTruth:
    """The hidden parameters of one simulated robot (units: mm, s, rad)."""

    seed: int
    walk_range: dict                # per direction, the walk's largest command (positive magnitudes)
    limit: dict                     # per direction, the physical speed limit (positive magnitudes)
    scale: dict                     # x, y, theta: true motion / command
    strafe_turn: float              # rad/s per mm/s of sideways command
    accel: dict                     # x, y (mm/s^2), theta (rad/s^2): the body's acceleration limits
    slip_sigma: float = 0.01        # relative speed noise (each axis), AR(1)
    slip_tau: float = 0.5           # s, its correlation time
    sway: dict = field(default_factory=lambda: {"x": 2.0, "y": 4.0, "theta": 0.01, "hz": 2.0})
    camera: dict = field(default_factory=lambda: {"hz": 30.0, "sigma_mm": 3.0, "sigma_rad": 0.01,
                                                  "dropout": 0.02, "burst_per_run": 0.3, "outlier": 0.005})
    case: str = "normal"            # "normal" or "strong" (strong strafe coupling; see draw)
    # Per direction, the speed its max-speed runs of the warm-up really walked, slip included (travel along
    # the body axis / the commands' durations, summed over the runs; positive): what a fit of those runs can
    # at best recover.
    realised: dict = field(default_factory=dict)
    realised_runs: dict = field(default_factory=dict)   # per direction, each max-speed run's own

    @property
    def max_speed(self) -> dict:
        """The steady speed in each direction under the walk's maximum command (positive magnitudes)."""
        s = {"forward": self.scale["x"], "backward": self.scale["x"], "left": self.scale["y"],
             "right": self.scale["y"], "turn_left": self.scale["theta"], "turn_right": self.scale["theta"]}
        return {d: min(s[d] * self.walk_range[d], self.limit[d]) for d in DIRECTIONS}

    def to_json(self) -> dict:
        d = asdict(self)
        d["max_speed"] = self.max_speed
        return d

    @classmethod
    def from_json(cls, d: dict) -> "RobotTruth":
        keys = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in d.items() if k in keys})

    @classmethod
    def draw(cls, seed: int, case: str = "normal") -> "RobotTruth":
        """A robot with systematic errors drawn away from zero, as a real walk's are.

        case "strong" (issue 14's strong coupling): the strafe turns the robot by 0.2-0.6 rad/s at the
        walk's full sideways command (either sign), every ramp to a maximum lasts 0.3 s, the gait sways
        by 3 mm and the overhead camera's noise is 5 mm and 0.01 rad.
        """
        if case not in CASES:
            raise ValueError(f"unknown case {case!r}, expected one of {', '.join(CASES)}")
        rng = np.random.default_rng([seed, 7])

        def off(lo, hi):
            return float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))

        f = float(rng.uniform(*_RANGE_DRAW["forward"]))
        b = float(rng.uniform(*_RANGE_DRAW["backward"]))
        s = float(rng.uniform(*_RANGE_DRAW["sideways"]))
        t = float(rng.uniform(*_RANGE_DRAW["turn"]))
        walk_range = {"forward": f, "backward": b, "left": s, "right": s, "turn_left": t, "turn_right": t}
        scale = {a: 1.0 + off(0.04, 0.15) for a in AXES}
        per = {"forward": "x", "backward": "x", "left": "y", "right": "y", "turn_left": "theta", "turn_right": "theta"}
        # Some directions saturate on the body's limit, the others on the walk's range.
        limit = {d: float(scale[per[d]] * walk_range[d] * rng.uniform(0.8, 1.1)) for d in DIRECTIONS}
        accel = {"x": float(rng.uniform(600, 1500)), "y": float(rng.uniform(400, 1000)),
                 "theta": float(rng.uniform(4, 12))}
        sway = {"x": float(rng.uniform(1, 4)), "y": float(rng.uniform(2, 6)), "theta": float(rng.uniform(0.005, 0.02)),
                "hz": float(rng.uniform(1.5, 2.5))}
        camera = {"hz": 30.0, "sigma_mm": float(rng.uniform(1.5, 4.0)), "sigma_rad": float(rng.uniform(0.005, 0.015)),
                  "dropout": 0.02, "burst_per_run": 0.3, "outlier": 0.005}
        strafe_turn = off(1.5e-4, 6e-4)
        if case == "strong":
            strafe_turn = off(0.2, 0.6) / s
            top = {"x": max(min(scale["x"] * walk_range[d], limit[d]) for d in ("forward", "backward")),
                   "y": max(min(scale["y"] * walk_range[d], limit[d]) for d in ("left", "right")),
                   "theta": max(min(scale["theta"] * walk_range[d], limit[d]) for d in ("turn_left", "turn_right"))}
            accel = {a: top[a] / 0.3 for a in AXES}
            sway = {"x": 3.0, "y": 3.0, "theta": sway["theta"], "hz": sway["hz"]}
            camera = {**camera, "sigma_mm": 5.0, "sigma_rad": 0.01}
        return cls(seed=int(seed), walk_range=walk_range, limit=limit, scale=scale,
                   strafe_turn=strafe_turn, accel=accel, sway=sway, camera=camera,
                   slip_sigma=float(rng.uniform(0.003, 0.01)), case=case)


class SimRobot:
    """The simulated body: pose in the field frame, velocity, slip noise, gait phase.

    step(motor, dt) advances by dt seconds under a motor command (mm/s, mm/s, rad/s). Scalar
    arithmetic on purpose: a warm-up is ~10^4 small steps.
    """

    def __init__(self, truth: RobotTruth, pose=(0.0, 0.0, 0.0), rng: np.random.Generator | None = None,
                 noise: bool = True):
        self.t = truth
        self.x, self.y, self.th = (float(p) for p in pose)
        self.v = [0.0, 0.0, 0.0]
        self.eps = [0.0, 0.0, 0.0]
        self.travel = [0.0, 0.0, 0.0]   # integrated body-frame travel (mm, mm, rad), slip included
        self.phase = 0.0
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.noise = noise
        self._normals = np.empty((0, 3))
        self._k = 0
        r, lim = truth.walk_range, truth.limit
        self._rng_lo = (-r["backward"], -r["right"], -r["turn_right"])
        self._rng_hi = (r["forward"], r["left"], r["turn_left"])
        self._lim_lo = (-lim["backward"], -lim["right"], -lim["turn_right"])
        self._lim_hi = (lim["forward"], lim["left"], lim["turn_left"])
        self._s = (truth.scale["x"], truth.scale["y"], truth.scale["theta"])
        self._acc = (truth.accel["x"], truth.accel["y"], truth.accel["theta"])

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.th

    def _normal3(self):
        if self._k >= len(self._normals):
            self._normals = self.rng.standard_normal((4096, 3))
            self._k = 0
        n = self._normals[self._k]
        self._k += 1
        return n

    def step(self, motor, dt: float) -> None:
        v = self.v
        for i in range(3):
            m = min(max(float(motor[i]), self._rng_lo[i]), self._rng_hi[i])
            target = min(max(self._s[i] * m, self._lim_lo[i]), self._lim_hi[i])
            dv = target - v[i]
            lim = self._acc[i] * dt
            v[i] += lim if dv > lim else (-lim if dv < -lim else dv)
        vx, vy = v[0], v[1]
        w = v[2] + self.t.strafe_turn * v[1] / self._s[1]
        if self.noise:
            a = math.exp(-dt / self.t.slip_tau)
            b = self.t.slip_sigma * math.sqrt(1.0 - a * a)
            n = self._normal3()
            for i in range(3):
                self.eps[i] = a * self.eps[i] + b * n[i]
            vx *= 1.0 + self.eps[0]
            vy *= 1.0 + self.eps[1]
            w *= 1.0 + self.eps[2]
        self.travel[0] += vx * dt
        self.travel[1] += vy * dt
        self.travel[2] += w * dt
        # Exact integration of a constant body twist over dt.
        dth = w * dt
        mid = self.th + 0.5 * dth
        if abs(dth) > 1e-9:
            k = math.sin(0.5 * dth) / (0.5 * dth)
        else:
            k = 1.0
        c, s = math.cos(mid), math.sin(mid)
        self.x += k * (c * vx - s * vy) * dt
        self.y += k * (s * vx + c * vy) * dt
        self.th += dth
        self.phase += 2.0 * math.pi * self.t.sway["hz"] * dt * min(1.0, self.walking() / 0.1)

    def walking(self) -> float:
        """How hard the legs work, 0 (standing) .. 1 (a full-range command on some axis)."""
        r = self.t.walk_range
        return max(abs(self.v[0]) / r["forward"], abs(self.v[1]) / r["left"], abs(self.v[2]) / r["turn_left"])

    def observed_pose(self) -> tuple[float, float, float]:
        """The body centre as it sways with the gait (what a camera sees, before its own noise)."""
        amp = min(1.0, self.walking() / 0.3)
        sw = self.t.sway
        ox = amp * sw["x"] * math.sin(2.0 * self.phase)
        oy = amp * sw["y"] * math.sin(self.phase)
        c, s = math.cos(self.th), math.sin(self.th)
        return (self.x + c * ox - s * oy, self.y + s * ox + c * oy,
                self.th + amp * sw["theta"] * math.sin(self.phase + 0.5))


def wrap(a):
    """Angle(s) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def simulate_run(truth: RobotTruth, command, duration: float, start_pose, rng: np.random.Generator,
                 rest_before: float = 1.0, settle: float = 1.5, substep: float = 1.0 / 120.0,
                 travel_out: list | None = None) -> np.ndarray:
    """One run: the command held from t = 0 to `duration`, watched by the overhead camera.

    `travel_out`: a list that receives the body-frame travel the robot really made (mm, mm, rad).

    Returns the camera's truth samples, (N, 4) [t, x, y, theta], field frame, from t = -rest_before
    (standing) to duration + settle (stopped again).
    """
    cam = truth.camera
    robot = SimRobot(truth, start_pose, rng)
    period = 1.0 / cam["hz"]
    n = int(math.floor((rest_before + duration + settle) / period)) + 1
    times = -rest_before + period * np.arange(n) + rng.uniform(-1e-3, 1e-3, n)
    times[0] = -rest_before
    keep = rng.random(n) >= cam["dropout"]
    if rng.random() < cam["burst_per_run"]:
        a = rng.uniform(0.0, duration)
        keep &= ~((times > a) & (times < a + rng.uniform(0.15, 0.5)))
    keep[0] = keep[-1] = True
    zero = (0.0, 0.0, 0.0)
    cmd = tuple(float(c) for c in command)
    out = np.empty((n, 4))
    t = times[0]
    for j in range(n):
        t_next = times[j]
        while t < t_next - 1e-12:
            # Split at the command's switching times so the steps start and stop exactly.
            edge = 0.0 if t < 0.0 else (duration if t < duration else math.inf)
            h = min(substep, t_next - t, edge - t if edge > t else math.inf)
            robot.step(cmd if 0.0 <= t < duration else zero, h)
            t += h
        out[j, 0] = t_next
        out[j, 1:] = robot.observed_pose()
    out[:, 1:3] += rng.normal(0.0, cam["sigma_mm"], (n, 2))
    out[:, 3] += rng.normal(0.0, cam["sigma_rad"], n)
    bad = rng.random(n) < cam["outlier"]
    bad[0] = bad[-1] = False
    k = int(bad.sum())
    if k:
        ang = rng.uniform(0, 2 * np.pi, k)
        r = rng.uniform(50.0, 300.0, k)
        out[bad, 1] += r * np.cos(ang)
        out[bad, 2] += r * np.sin(ang)
        out[bad, 3] += rng.uniform(-np.pi, np.pi, k)
    out[:, 3] = wrap(out[:, 3])
    if travel_out is not None:
        travel_out.extend(robot.travel)
    return out[keep]


# Max-speed runs per direction in the warm-up plan. A run's speed is off the robot's max speed by its own
# slip or run-to-run jitter: +-1 % (uniform, sigma 0.58 %; the simulated slip gives ~0.5 % over a 4 s run of
# its most slippery robots). The max speed is the mean over runs, whose jitter is sigma / sqrt(n); for 1 %
# to lie 3 sigma out (the worst of a warm-up's six directions over many robots stays inside)
# n >= (3 x 1 / sqrt(3))^2 = 3: three runs a direction.
MAX_SPEED_REPEATS = 3


def warmup_plan(truth: RobotTruth, repeats: int = MAX_SPEED_REPEATS) -> list[dict]:
    """The runs a warm-up behaviour makes: six max-speed runs, four 1 m translations, two double turns,
    then `repeats - 1` more rounds of the six max-speed runs (docs/odometry.md, "The warm-up plan").

    Translate and rotate runs use half (rotations 40 %) of the walk's range, well clear of saturation,
    and hold the command until the robot's own odometry (command x time) claims the target. The extra
    rounds come last, so a warm-up cut short still has every run once.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    r = truth.walk_range
    plan = []
    max_cmd = {"forward": (r["forward"], 0, 0), "backward": (-r["backward"], 0, 0), "left": (0, r["left"], 0),
               "right": (0, -r["right"], 0), "turn_left": (0, 0, r["turn_left"]),
               "turn_right": (0, 0, -r["turn_right"])}
    max_runs = [{"kind": "max_speed", "direction": d, "command": max_cmd[d], "duration": 4.0} for d in DIRECTIONS]
    plan += [dict(p) for p in max_runs]
    for d, axis, sign in (("forward", 0, 1), ("backward", 0, -1), ("left", 1, 1), ("right", 1, -1)):
        v = 0.5 * r[d]
        dur = 1000.0 / v
        cmd = [0.0, 0.0, 0.0]
        cmd[axis] = sign * v
        plan.append({"kind": "translate", "command": tuple(cmd), "duration": dur,
                     "target": tuple(c * dur for c in cmd)})
    for d, sign in (("turn_left", 1), ("turn_right", -1)):
        w = 0.4 * r[d]
        dur = 4.0 * math.pi / w
        plan.append({"kind": "rotate", "command": (0.0, 0.0, sign * w), "duration": dur,
                     "target": (0.0, 0.0, sign * 4.0 * math.pi)})
    for _ in range(repeats - 1):
        plan += [dict(p) for p in max_runs]
    return plan


def simulate_warmup(seed: int, truth: RobotTruth | None = None, case: str = "normal",
                    repeats: int = MAX_SPEED_REPEATS) -> tuple[Warmup, RobotTruth]:
    """A whole simulated warm-up of the robot drawn from `seed` and `case` (or of `truth`), and its hidden truth.

    `repeats`: max-speed runs per direction (warmup_plan). The first twelve runs do not depend on it.
    `truth.realised[d]` is the speed the max-speed runs of direction d really walked together (their
    body-frame travel over their summed durations, slip included); `truth.realised_runs[d]` each run's.
    """
    truth = truth if truth is not None else RobotTruth.draw(seed, case)
    rng = np.random.default_rng([seed, 11])
    runs = []
    made_by_dir: dict = {}
    for i, p in enumerate(warmup_plan(truth, repeats)):
        start = (float(rng.uniform(-2000, 2000)), float(rng.uniform(-1200, 1200)), float(rng.uniform(-np.pi, np.pi)))
        made = []
        samples = simulate_run(truth, p["command"], p["duration"], start, rng, travel_out=made)
        if p["kind"] == "max_speed":
            k = {"x": 0, "y": 1, "theta": 2}[{"forward": "x", "backward": "x", "left": "y", "right": "y"}.get(
                p["direction"], "theta")]
            made_by_dir.setdefault(p["direction"], []).append((abs(made[k]), p["duration"]))
        for c, dec in enumerate((4, 2, 2, 5)):
            samples[:, c] = np.round(samples[:, c], dec)
        runs.append(Run(index=i, kind=p["kind"], command=np.asarray(p["command"], float),
                        target=None if "target" not in p else np.asarray(p["target"], float),
                        duration=float(p["duration"]), truth=samples, direction=p.get("direction")))
    for d, made in made_by_dir.items():
        truth.realised[d] = sum(a for a, _ in made) / sum(b for _, b in made)
        truth.realised_runs[d] = [a / b for a, b in made]
    w = Warmup(walk=f"simulated ERS-7 walk (seed {seed})", runs=runs,
               extra={"truth_source": "overhead camera (simulated)", "time_origin": "command start",
                      "robot": f"sim-{seed}"})
    return w, truth
