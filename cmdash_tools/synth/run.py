"""`cmdash synth run`: a rendered run (docs/formats.md "Runs"): a robot walking and looking around the field.

The robot (the observer) walks between random targets on the field at its walk's speeds: it turns on
the spot towards a target that is off to the side, then walks forward steering at it; its head scans
left and right and up and down. Its walk is the warm-up simulator's robot (synth.warmup.SimRobot) with
hidden systematic errors drawn from the seed (RobotTruth.draw); every 30 Hz tick its request goes through
the onboard motion pipeline (the core, through the binding) with uncalibrated parameters, and the
odometry integrates the pipeline's output, as odometry/square.py does: so odometry carries the walk's
systematic scale and strafe errors and its slip noise against the truth.

Events (truth; the localizer never reads them):
- `kidnapped`: the robot was picked up and put down elsewhere since the previous frame (odometry does
  not see it); --kidnaps N of them, evenly spaced after the first 8 s;
- `blocked`: another robot stands in its way; its legs move (odometry counts) but it does not.

Other robots wander the field slowly and keep clear of the observer; the ball lies somewhere and is
moved now and then. Frames are rendered by the field renderer (synth.render.FieldRenderer) with the
truth of synth.truth, every `30 / rate` ticks. Lengths mm, angles rad, time s, field frame.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field as dc_field
from pathlib import Path
from typing import Callable

import numpy as np

from ..chroma.model import camera_coefficients
from ..chroma.sidecar import write_distortion
from ..io.imageset import ImageSetWriter
from ..model.camera import load_camera
from ..model.classes import CANONICAL_CLASSES
from ..model.field import Field, load_field
from ..odometry.pipeline import INDEX, Pipeline, nominal_params
from ..odometry.square import _advance, tick_motion
from .field import check_outputs
from .poses import _clear, _on_field, _random_on_field, _wrap, head_pose
from .render import FieldRenderer, field_from_robot
from .scene import TEAMS, Lighting, Robot, Scene
from .truth import FrameTruth
from .warmup import RobotTruth, SimRobot

GENERATOR = "cmdash synth run"
TICK_HZ = 30.0
SUBSTEPS = 4
WALK_SHARE = 0.85        # of the walk's forward range, when walking
TURN_SPEED = 1.6         # rad/s requested when turning on the spot
TURN_ON_SPOT = 0.6       # rad: a target further off than this is turned to on the spot
TARGET_REACHED = 200.0   # mm
TARGET_BOX = (2300.0, 1450.0)   # targets lie within +/- these (mm): inside the field lines
OTHER_SPEED = 120.0      # mm/s, the other robots' stroll
OTHER_CLEAR = 520.0      # mm, centre to centre: others keep this far from the observer
BLOCK_SECONDS = (2.0, 3.5)
BLOCK_GAP = 290.0        # mm, the blocker's centre ahead of the observer's


@dataclass
class RunFrame:
    """What one rendered frame of a run holds, before rendering."""

    t: float
    robot_pose: tuple
    odometry: tuple
    head: dict
    T_robot_camera: np.ndarray
    robots: list
    ball: tuple | None
    events: list = dc_field(default_factory=list)


def _kidnap_times(seconds: float, kidnaps: int) -> list[float]:
    if kidnaps <= 0:
        return []
    start, end = 8.0, max(seconds - 6.0, 8.5)
    return [start + (end - start) * (k + 0.5) / kidnaps for k in range(kidnaps)]


def _block_times(seconds: float, rng) -> list[tuple[float, float]]:
    """One blocked stretch per 30 s (at least one in a run of 12 s or more), clear of the kidnaps' settling."""
    n = int(seconds // 30) + (1 if seconds >= 12 else 0)
    out = []
    for k in range(n):
        lo = seconds * (k + 0.2) / max(n, 1)
        out.append((lo, lo + float(rng.uniform(*BLOCK_SECONDS))))
    return out


class _Others:
    """The other robots: each strolls to random targets, stays clear of the observer and of each other."""

    def __init__(self, fld: Field, rng, observer, n: int):
        self.fld, self.rng = fld, rng
        self.robots: list[Robot] = []
        self.targets = []
        for _ in range(n):
            for _ in range(50):
                p = _random_on_field(rng, fld, 250.0)
                if _clear(p, [(r.x, r.y) for r in self.robots] + [tuple(observer[:2])], 700.0):
                    self.robots.append(Robot(float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi)),
                                             str(rng.choice(TEAMS))))
                    self.targets.append(_random_on_field(rng, fld, 300.0))
                    break

    def step(self, dt: float, observer, frozen: int | None = None) -> None:
        for i, r in enumerate(self.robots):
            if i == frozen:
                continue
            d = self.targets[i] - np.array([r.x, r.y])
            if np.hypot(*d) < 150.0:
                self.targets[i] = _random_on_field(self.rng, self.fld, 300.0)
                continue
            step = OTHER_SPEED * dt * d / np.hypot(*d)
            p = np.array([r.x, r.y]) + step
            others = [(o.x, o.y) for j, o in enumerate(self.robots) if j != i]
            if _clear(p, others, 420.0) and _clear(p, [tuple(observer[:2])], OTHER_CLEAR) and _on_field(self.fld, p, 200.0):
                r.x, r.y, r.theta = float(p[0]), float(p[1]), float(math.atan2(d[1], d[0]))
            else:
                self.targets[i] = _random_on_field(self.rng, self.fld, 300.0)
            # The observer walked close: step back out of its way (a robot cannot stand in another).
            v = np.array([r.x - observer[0], r.y - observer[1]])
            dist = float(np.hypot(*v))
            if dist < OTHER_CLEAR - 40.0 and dist > 1e-6:
                p = np.array(observer[:2]) + v / dist * (OTHER_CLEAR - 40.0)
                if _on_field(self.fld, p, 150.0):
                    r.x, r.y = float(p[0]), float(p[1])


def _request(pose, target, walk_range) -> tuple[float, float, float]:
    """The walk request (mm/s, mm/s, rad/s) towards `target`: turn on the spot, or walk and steer."""
    dx, dy = target[0] - pose[0], target[1] - pose[1]
    bearing = _wrap(math.atan2(dy, dx) - pose[2])
    if abs(bearing) > TURN_ON_SPOT:
        return 0.0, 0.0, math.copysign(TURN_SPEED, bearing)
    speed = WALK_SHARE * walk_range["forward"] * (1.0 - 0.5 * abs(bearing) / TURN_ON_SPOT)
    return speed, 0.0, 2.0 * bearing


def _head(t: float, phase: float) -> dict:
    """The head's scan: pan left-right every 4 s, tilt up-down every 2.7 s (rad); neck height mm."""
    return {"neck_z": 235.0, "pan": 1.2 * math.sin(2 * math.pi * t / 4.0 + phase),
            "tilt": 0.33 + 0.17 * math.sin(2 * math.pi * t / 2.7 + 1.3 * phase), "roll": 0.0}


def simulate_run(fld: Field, seconds: float, seed: int, kidnaps: int = 0, rate: float = 30.0) -> list[RunFrame]:
    """The run's frames (truth, odometry, head, the others, the ball, events) without pixels."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 16]))
    truth = RobotTruth.draw(int(seed))
    params = nominal_params(truth.walk_range, tick_dt=1.0 / TICK_HZ)
    pipe = Pipeline(params)
    dt = pipe.tick_dt
    acc = (params[INDEX["accel_x"]], params[INDEX["accel_y"]], params[INDEX["accel_theta"]])
    start = _random_on_field(rng, fld, 400.0)
    robot = SimRobot(truth, (float(start[0]), float(start[1]), float(rng.uniform(-math.pi, math.pi))),
                     np.random.default_rng([int(seed), 17]))
    odo = (float(rng.uniform(-500, 500)), float(rng.uniform(-500, 500)), float(rng.uniform(-math.pi, math.pi)))
    prev = (0.0, 0.0, 0.0)
    others = _Others(fld, rng, robot.pose, int(rng.integers(2, 4)))
    ball = tuple(float(v) for v in _random_on_field(rng, fld, 300.0))
    target = rng.uniform(-1, 1, 2) * TARGET_BOX
    kid = _kidnap_times(seconds, kidnaps)
    blocks = _block_times(seconds, rng)
    phase = float(rng.uniform(0, 2 * math.pi))
    every = max(1, int(round(TICK_HZ / rate)))
    ticks = int(round(seconds * TICK_HZ))
    frames: list[RunFrame] = []
    pending: list[str] = []
    blocker = None
    for k in range(ticks):
        t = k * dt
        blocked = any(a <= t < b for a, b in blocks)
        if blocked and blocker is None:
            blocker = _place_blocker(fld, robot, others)
        if not blocked and blocker is not None:
            others.robots.pop(blocker)
            others.targets.pop(blocker)
            blocker = None
        if kid and t >= kid[0]:
            kid.pop(0)
            p = _random_on_field(rng, fld, 450.0)
            robot.x, robot.y, robot.th = float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi))
            robot.v = [0.0, 0.0, 0.0]
            pending.append("kidnapped")
        if np.hypot(target[0] - robot.x, target[1] - robot.y) < TARGET_REACHED:
            target = rng.uniform(-1, 1, 2) * TARGET_BOX
        if 0 <= int(rng.integers(0, int(10 * TICK_HZ))) < 1:
            ball = tuple(float(v) for v in _random_on_field(rng, fld, 300.0))
        odo_v, motor, _ = pipe.step(_request(robot.pose, target, truth.walk_range))
        if blocked:
            robot.v = [0.0, 0.0, 0.0]  # legs moving against the other robot: no progress
        else:
            for _ in range(SUBSTEPS):
                robot.step(motor, dt / SUBSTEPS)
        odo = _advance(odo, tick_motion(prev, odo_v, acc, dt), dt)
        prev = odo_v
        others.step(dt, robot.pose, frozen=blocker)
        if blocked:
            pending.append("blocked")
        if k % every == 0:
            head = _head(t, phase)
            T = head_pose(head["neck_z"], head["tilt"], head["pan"], head["roll"])
            frames.append(RunFrame(t=round(t, 6), robot_pose=(robot.x, robot.y, _wrap(robot.th)),
                                   odometry=(odo[0], odo[1], _wrap(odo[2])), head=head, T_robot_camera=T,
                                   robots=[Robot(r.x, r.y, r.theta, r.team) for r in others.robots],
                                   ball=ball, events=sorted(set(pending))))
            pending = []
    return frames


def _place_blocker(fld: Field, robot: SimRobot, others: _Others) -> int | None:
    """A robot standing right in front of the observer; its index among the others."""
    c, s = math.cos(robot.th), math.sin(robot.th)
    p = (robot.x + BLOCK_GAP * c, robot.y + BLOCK_GAP * s)
    if not _on_field(fld, p, 150.0):
        return None
    others.robots.append(Robot(float(p[0]), float(p[1]), _wrap(robot.th + math.pi), "blue"))
    others.targets.append(np.array(p))
    return len(others.robots) - 1


def frame_count(seconds: float, rate: float = 30.0) -> int:
    """How many frames simulate_run gives for a run of `seconds` at `rate` frames/s."""
    return len(range(0, int(round(seconds * TICK_HZ)), max(1, int(round(TICK_HZ / rate)))))


def _look(seed: int) -> tuple:
    """The run's light, sensor noise (Y, U, V sigmas) and blur, drawn from its seed."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 18]))
    az, el = rng.uniform(-math.pi, math.pi), rng.uniform(math.radians(50), math.radians(85))
    light = Lighting(direction=np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]),
                     ambient=float(rng.uniform(0.45, 0.65)), gain=float(rng.uniform(0.72, 1.08)),
                     tint=(float(rng.uniform(-3.0, 3.0)), float(rng.uniform(-3.0, 3.0))),
                     texture_seed=int(rng.integers(1 << 30)))
    noise = ((1.5, 1.0, 1.0), (3.0, 2.0, 2.0), (5.0, 3.0, 3.0))[int(rng.integers(3))]
    blur = float(rng.uniform(0.45, 0.8))
    return light, noise, blur


def _render_init(seconds: float, seed: int, kidnaps: int, rate: float, supersample: int, kseed: int):
    """A worker's state for `synth run` (cmdash_tools.parallel): the run's motion, simulated from its seed
    (sequential, so every worker simulates it once rather than receiving it per chunk), and a renderer."""
    fld = load_field()
    cam = load_camera()
    frames = simulate_run(fld, seconds, seed, kidnaps, rate)
    coeffs = camera_coefficients(kseed, cam.width, cam.height)
    return fld, cam, frames, FieldRenderer(cam, supersample), coeffs, _look(seed), int(seed)


def _render_work(state, k: int) -> tuple:
    """Frame k of the run: (YUV frame, mask, T_robot_camera, robot pose, truth, the frame's extra keys).
    Its sensor noise comes from its own random stream, so it does not depend on who renders it."""
    fld, cam, frames, renderer, coeffs, (light, noise, blur), seed = state
    f = frames[k]
    scene = Scene(fld, f.robots, f.ball, light)
    rend = renderer.render(scene, field_from_robot(f.robot_pose) @ f.T_robot_camera)
    frng = np.random.default_rng(np.random.SeedSequence([seed, 19, k]))
    yuv = renderer.sensor(rend.true_yuv, frng, coeffs, blur, noise)
    tr = FrameTruth(fld, scene, cam.with_pose(f.T_robot_camera), f.robot_pose).all(rend)
    extra = {"t": f.t, "odometry": [float(v) for v in f.odometry], "events": f.events,
             "synth": {"head": f.head, "robots": [{"pose": [r.x, r.y, r.theta], "team": r.team} for r in f.robots],
                       "ball": None if f.ball is None else list(f.ball)}}
    return yuv, rend.mask, f.T_robot_camera, [float(v) for v in f.robot_pose], tr, extra


def render_run(out: str | Path, seconds: float, seed: int, kidnaps: int = 0, rate: float = 30.0,
               coefficients_seed: int | None = None, supersample: int = 3, force: bool = False,
               on_frame: Callable[[int, int], None] | None = None, workers: int | None = 1,
               dask: str | None = None) -> dict:
    """Render the run into the image set `out` (kind "run") and the camera's distortion sidecar beside it.
    `on_frame(k, total)` is called after each frame. `workers` / `dask`: how the frames are rendered
    (cmdash_tools.parallel); the motion is simulated from the seed and every frame's noise has its own
    random stream, so the run does not depend on it. Returns the command's summary."""
    from ..parallel import map_frames

    out = Path(out)
    side = check_outputs(out, True, force)
    cam = load_camera()
    kseed = int(seed if coefficients_seed is None else coefficients_seed)
    coeffs = camera_coefficients(kseed, cam.width, cam.height)
    n = frame_count(seconds, rate)
    meta = {"robot": {"team": "red", "player": 2}, "rate": TICK_HZ / max(1, int(round(TICK_HZ / rate))),
            "generator": {"tool": GENERATOR, "seed": int(seed), "seconds": float(seconds), "kidnaps": int(kidnaps),
                          "supersample": supersample, "distortion_camera": kseed}}
    counts = {"kidnapped": 0, "blocked_frames": 0, "lines": 0, "corners": 0, "goals": 0, "beacons": 0}
    t0 = time.perf_counter()
    args = (float(seconds), int(seed), int(kidnaps), float(rate), int(supersample), kseed)
    with ImageSetWriter(out, kind="run", camera=cam.intrinsics_dict(), classes=CANONICAL_CLASSES, force=force,
                        extra_meta=meta) as w, map_frames(n, _render_init, args, _render_work, workers, dask) as results:
        for k, (yuv, mask, T, robot_pose, tr, extra) in results:
            w.add(f"{k + 1:06d}", yuv, mask=mask, camera_pose=T, robot_pose=robot_pose, truth=tr, extra=extra)
            counts["kidnapped"] += "kidnapped" in extra["events"]
            counts["blocked_frames"] += "blocked" in extra["events"]
            for key in ("lines", "corners", "goals", "beacons"):
                counts[key] += len(tr.get(key) or [])
            if on_frame is not None:
                on_frame(k, n)
    write_distortion(side, coeffs, force=True, set=str(out), seed=int(seed), coefficients_seed=kseed,
                     generator=GENERATOR)
    dt = time.perf_counter() - t0
    return {"run": str(out), "frames": n, "seconds": float(seconds), "rate": meta["rate"],
            "kidnaps": counts["kidnapped"], "blocked_frames": counts["blocked_frames"],
            "render_seconds": round(dt, 2), "distortion": str(side), "truth_counts": counts}
