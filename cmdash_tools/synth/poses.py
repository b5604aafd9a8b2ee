"""Sampling the frames of a synthetic field set: where the robot stands, where its head looks, who else
is on the field, the light and the sensor's noise.

Each frame picks a subject so that a set holds what the detectors need: the centre circle seen from
0.25-1.5 m, another robot at 0.3-1.2 m, the ball at 0.15-2 m, a field corner at 0.3-2.5 m, a point
on a line at 0.2-2 m, or a free look anywhere. The observer is placed at that distance from the
subject with the subject near the middle of the view (bearing and tilt jittered by about the
half-field of view), its head panned up to +/-1 rad. All lengths mm, angles rad, field frame.

The head: the camera sits `head_length` in front of the neck pivot (calib_data/camera_ers7.json),
the pivot `neck_x` in front of the body centre at a height drawn per frame (posture), so the camera
is 125-290 mm above the ground, tilted 0-0.8 rad down.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field as dc_field

import numpy as np

from ..model.camera import camera_pose
from ..model.field import Field
from ..paths import CALIB_DATA
from .scene import TEAMS, Lighting, Robot

SUBJECTS = (("circle", 0.22), ("robot", 0.22), ("ball", 0.14), ("corner", 0.18), ("line", 0.12), ("free", 0.12))
NECK_Z = (185.0, 285.0)
TILT = (0.0, 0.8)
PAN = (-1.0, 1.0)
MIN_ROBOT_GAP = 380.0   # centre to centre, mm
MIN_BALL_GAP = 190.0    # ball centre to a robot's centre, mm


def _neck() -> tuple[float, float]:
    try:
        d = json.loads((CALIB_DATA / "camera_ers7.json").read_text())["neck"]
        return float(d["x"]), float(d["head_length"])
    except (OSError, KeyError, ValueError):
        return 65.0, 80.0


NECK_X, HEAD_LENGTH = _neck()


@dataclass
class FrameSpec:
    """Everything random about one frame."""

    subject: str
    robot_pose: list                      # observer [x, y, theta], field frame
    head: dict                            # neck_z, tilt, pan, roll
    T_robot_camera: np.ndarray            # 4x4
    robots: list = dc_field(default_factory=list)   # other robots (scene.Robot)
    ball: tuple | None = None             # (x, y) field frame
    lighting: Lighting = dc_field(default_factory=Lighting)
    blur_sigma: float = 0.6
    noise_sigma: tuple = (3.0, 2.0, 2.0)

    def to_json(self) -> dict:
        return {"subject": self.subject, "head": self.head,
                "robots": [{"pose": [r.x, r.y, r.theta], "team": r.team} for r in self.robots],
                "ball": None if self.ball is None else [float(self.ball[0]), float(self.ball[1])],
                "light": {"direction": [float(x) for x in self.lighting.direction],
                          "ambient": self.lighting.ambient, "gain": self.lighting.gain,
                          "tint": list(self.lighting.tint)},
                "blur_sigma": self.blur_sigma, "noise_sigma": list(self.noise_sigma)}


def head_pose(neck_z: float, tilt: float, pan: float, roll: float) -> np.ndarray:
    """T_robot_camera for the ERS-7 head: the camera head_length ahead of the neck pivot."""
    cx = NECK_X + HEAD_LENGTH * math.cos(tilt) * math.cos(pan)
    cy = HEAD_LENGTH * math.cos(tilt) * math.sin(pan)
    cz = neck_z - HEAD_LENGTH * math.sin(tilt)
    return camera_pose(cz, tilt, pan, roll, cx, cy)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _on_field(fld: Field, p, margin: float = 0.0) -> bool:
    """Whether something of radius `margin` (mm) centred at p stands on the carpet, clear of the
    goals and the beacons."""
    hx, hy = fld.carpet_half_extent
    if abs(p[0]) > hx - margin or abs(p[1]) > hy - margin:
        return False
    if abs(p[0]) > fld.length / 2 - margin and abs(p[1]) < fld.goal_width / 2 + margin:
        return False
    return all(math.hypot(p[0] - b["position"][0], p[1] - b["position"][1]) > fld.beacon_diameter / 2 + margin
               for b in fld.beacons)


def _random_on_field(rng, fld: Field, margin: float) -> np.ndarray:
    hx, hy = fld.carpet_half_extent
    while True:
        p = np.array([rng.uniform(-hx + margin, hx - margin), rng.uniform(-hy + margin, hy - margin)])
        if _on_field(fld, p, margin):
            return p


def _clear(p, others, gap) -> bool:
    return all(math.hypot(p[0] - q[0], p[1] - q[1]) >= gap for q in others)


def sample_frame(rng: np.random.Generator, fld: Field, roll_max: float = math.radians(3.0)) -> FrameSpec:
    """One frame's observer pose, head angles, other robots, ball, light and noise."""
    names = [n for n, _ in SUBJECTS]
    w = np.array([p for _, p in SUBJECTS])
    subject = str(rng.choice(names, p=w / w.sum()))
    robots: list[Robot] = []
    ball = None
    target_z = 0.0
    if subject == "circle":
        target = rng.normal(0.0, 60.0, 2)
        dist = rng.uniform(250.0, 1500.0)
    elif subject == "robot":
        target = _random_on_field(rng, fld, 250.0)
        robots.append(Robot(float(target[0]), float(target[1]), float(rng.uniform(-math.pi, math.pi)),
                            str(rng.choice(TEAMS))))
        dist = rng.uniform(MIN_ROBOT_GAP, 1200.0)
        target_z = 120.0
    elif subject == "ball":
        target = _random_on_field(rng, fld, 150.0)
        ball = (float(target[0]), float(target[1]))
        dist = rng.uniform(150.0, 2000.0)
        target_z = 40.0
    elif subject == "corner":
        c = fld.corners[int(rng.integers(len(fld.corners)))]
        target = c.point + rng.normal(0.0, 80.0, 2)
        dist = rng.uniform(300.0, 2500.0)
    elif subject == "line":
        s = fld.lines[int(rng.integers(len(fld.lines)))]
        target = s.start + rng.uniform() * (s.end - s.start)
        dist = rng.uniform(200.0, 2000.0)
    else:
        target = _random_on_field(rng, fld, 200.0)
        dist = 0.0

    pan = float(rng.uniform(*PAN))
    neck_z = float(rng.uniform(*NECK_Z))
    roll = float(rng.uniform(-roll_max, roll_max))
    obs = None
    for _ in range(60):
        if subject == "free":
            obs = _random_on_field(rng, fld, 150.0)
            bearing = rng.uniform(-math.pi, math.pi)
            tilt = float(rng.uniform(*TILT))
        else:
            bearing = rng.uniform(-math.pi, math.pi)
            obs = target - dist * np.array([math.cos(bearing), math.sin(bearing)])
            if not _on_field(fld, obs, 120.0):
                obs = None
                continue
            cam_z = neck_z - HEAD_LENGTH * math.sin(0.4)
            horiz = max(dist - NECK_X - HEAD_LENGTH * 0.9, 60.0)
            tilt = float(np.clip(math.atan2(cam_z - target_z, horiz) + rng.uniform(-0.25, 0.25), *TILT))
        if not _clear(obs, [(r.x, r.y) for r in robots], MIN_ROBOT_GAP):
            obs = None
            continue
        if ball is not None and not _clear(ball, [obs], MIN_BALL_GAP + 60.0):
            obs = None
            continue
        break
    if obs is None:  # no placement found near the subject: a free look
        subject = "free"
        obs = _random_on_field(rng, fld, 150.0)
        bearing = rng.uniform(-math.pi, math.pi)
        tilt = float(rng.uniform(*TILT))
        robots = [r for r in robots if _clear((r.x, r.y), [obs], MIN_ROBOT_GAP)]
        if ball is not None and not _clear(ball, [obs], MIN_BALL_GAP + 60.0):
            ball = None
    jitter = rng.uniform(-0.3, 0.3) if subject != "free" else 0.0
    theta = _wrap(bearing - pan + jitter)

    # Other robots anywhere on the field, some in front of the observer.
    for _ in range(int(rng.integers(0, 4))):
        for _ in range(30):
            if rng.uniform() < 0.5:
                d = rng.uniform(400.0, 2500.0)
                a = theta + pan + rng.uniform(-0.6, 0.6)
                p = obs + d * np.array([math.cos(a), math.sin(a)])
                if not _on_field(fld, p, 150.0):
                    continue
            else:
                p = _random_on_field(rng, fld, 150.0)
            taken = [(r.x, r.y) for r in robots] + [tuple(obs)]
            if _clear(p, taken, MIN_ROBOT_GAP) and (ball is None or _clear(ball, [p], MIN_BALL_GAP)):
                robots.append(Robot(float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi)),
                                    str(rng.choice(TEAMS))))
                break
    if ball is None and rng.uniform() < 0.8:
        for _ in range(30):
            if rng.uniform() < 0.6:
                d = rng.uniform(200.0, 2200.0)
                a = theta + pan + rng.uniform(-0.5, 0.5)
                p = obs + d * np.array([math.cos(a), math.sin(a)])
            else:
                p = _random_on_field(rng, fld, 100.0)
            hx, hy = fld.length / 2, fld.width / 2
            if abs(p[0]) > hx or abs(p[1]) > hy:
                continue
            if _clear(p, [(r.x, r.y) for r in robots] + [tuple(obs)], MIN_BALL_GAP):
                ball = (float(p[0]), float(p[1]))
                break

    T = head_pose(neck_z, tilt, pan, roll)
    az = rng.uniform(-math.pi, math.pi)
    el = rng.uniform(math.radians(50), math.radians(85))
    light = Lighting(direction=np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]),
                     ambient=float(rng.uniform(0.45, 0.65)), gain=float(rng.uniform(0.72, 1.08)),
                     tint=(float(rng.uniform(-3.0, 3.0)), float(rng.uniform(-3.0, 3.0))),
                     texture_seed=int(rng.integers(1 << 30)))
    level = int(rng.integers(3))
    noise = ((1.5, 1.0, 1.0), (3.0, 2.0, 2.0), (5.0, 3.0, 3.0))[level]
    return FrameSpec(subject=subject, robot_pose=[float(obs[0]), float(obs[1]), float(theta)],
                     head={"neck_z": neck_z, "tilt": tilt, "pan": pan, "roll": roll}, T_robot_camera=T,
                     robots=robots, ball=ball, lighting=light, blur_sigma=float(rng.uniform(0.45, 0.8)),
                     noise_sigma=noise)
