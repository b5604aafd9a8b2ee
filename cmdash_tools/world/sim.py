"""The physical world a scenario is drawn from: ball, robots, camera and percepts (no images).

Percepts agree with the camera: the ball is reported only where its centre projects into the image
whole, large enough to be detected, and no robot stands in the line of sight; its robot-frame
position carries noise that grows with distance. Field frame, mm, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.camera import camera_pose, load_camera

BALL_R = 42.5
ROBOT_RADIUS = 110.0      # an ERS-7 body as a vertical cylinder, for line-of-sight tests
ROBOT_HEIGHT = 280.0
ROBOT_BOX = (300.0, 200.0, 280.0)   # length, width, height of the box a robot detector would frame
CAMERA_HEIGHT = 240.0     # the head camera above the carpet, standing
CAMERA_X = 60.0           # ahead of the body centre
CHIN_X = 110.0            # the ball under the chin, robot frame
FIELD_X, FIELD_Y = 2700.0, 1800.0   # half the field of play (line centres)
_L, _W, _H = ROBOT_BOX
_BOX_XY = np.array([[dx, dy] for dx in (-_L / 2, _L / 2) for dy in (-_W / 2, _W / 2) for _ in (0, 1)])
_BOX_Z = np.array([0.0, _H] * 4)
_LOS_S = np.linspace(0.05, 0.97, 24)   # where the line of sight is tested (the ends are the camera and the target)


def rot(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def to_robot(pose, p) -> np.ndarray:
    return rot(pose[2]).T @ (np.asarray(p, float) - np.asarray(pose[:2], float))


def to_field(pose, p) -> np.ndarray:
    return np.asarray(pose[:2], float) + rot(pose[2]) @ np.asarray(p, float)


@dataclass
class Body:
    """Another robot on the field (an opponent or a teammate's body)."""

    pose: np.ndarray
    team: str


@dataclass
class Teammate:
    """A teammate that reports its ball estimate: mis-localised by `offset` (field mm) and `turn` (rad)."""

    player: int
    role: str
    pose: np.ndarray
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))
    turn: float = 0.0
    claimed_sigma: float | None = None   # None: an honest sigma; else the (over-confident) sigma it claims
    latency: float = 0.2
    range_mm: float = 2500.0
    last_seen: float | None = None
    estimate: np.ndarray | None = None
    sigma: float = 100.0


class World:
    """Ball and robots; `percepts` renders one step's detections through the camera model."""

    def __init__(self, rng: np.random.Generator, team: str = "red", friction: float | None = None,
                 noise_scale: float = 1.0, miss_rate: float = 0.05, false_rate: float = 0.0):
        self.rng = rng
        self.team = team
        self.cam = load_camera()
        self.friction = friction if friction is not None else float(rng.uniform(430.0, 570.0))
        self.ball = np.zeros(2)
        self.vel = np.zeros(2)
        self.in_play = True
        self.bodies: list[Body] = []
        self.noise_scale = noise_scale
        self.miss_rate = miss_rate
        self.false_rate = false_rate

    # -- physics --
    def roll(self, dt: float) -> None:
        sp = float(np.hypot(*self.vel))
        if sp <= 0:
            return
        if sp <= self.friction * dt:
            self.ball = self.ball + self.vel * (sp / self.friction) / 2.0
            self.vel = np.zeros(2)
            return
        nv = self.vel * (1.0 - self.friction * dt / sp)
        self.ball = self.ball + 0.5 * (self.vel + nv) * dt
        self.vel = nv

    def kick_to(self, displacement_field: np.ndarray) -> None:
        """Set the ball rolling so that it comes to rest `displacement_field` (mm) away."""
        d = float(np.hypot(*displacement_field))
        self.vel = np.zeros(2) if d < 1e-9 else displacement_field * math.sqrt(2.0 * self.friction / d)

    def out_of_bounds(self) -> bool:
        return abs(self.ball[0]) > FIELD_X + 100 or abs(self.ball[1]) > FIELD_Y + 100

    # -- camera --
    def camera_T(self, pan: float, tilt: float) -> np.ndarray:
        return camera_pose(CAMERA_HEIGHT, tilt, pan, x=CAMERA_X)

    def _blocked(self, pose, T, target_field: np.ndarray, target_z: float, skip: Body | None = None) -> bool:
        """Whether a robot body (a vertical cylinder) cuts the line of sight from the camera to the target."""
        bodies = [b for b in self.bodies if b is not skip]
        if not bodies:
            return False
        cam_f = to_field(pose, T[:2, 3])
        a = np.array([cam_f[0], cam_f[1], T[2, 3]])
        b = np.array([target_field[0], target_field[1], target_z])
        p = a + _LOS_S[:, None] * (b - a)                      # (S, 3) points along the line of sight
        c = np.array([body.pose[:2] for body in bodies])       # (B, 2)
        d = np.hypot(p[None, :, 0] - c[:, None, 0], p[None, :, 1] - c[:, None, 1])
        return bool(np.any((d < ROBOT_RADIUS) & (p[None, :, 2] < ROBOT_HEIGHT)))

    def _ball_image(self, T, rb: np.ndarray):
        cam = self.cam.with_pose(T)
        uv, front = cam.project(np.array([[rb[0], rb[1], BALL_R]]))
        if not front[0]:
            return None
        c = (np.array([rb[0], rb[1], BALL_R]) - T[:3, 3]) @ T[:3, :3]
        r = 0.5 * (cam.fx + cam.fy) * BALL_R / c[2]
        u, v = uv[0]
        inside = 2.0 <= u <= cam.width - 3.0 and 2.0 <= v <= cam.height - 3.0
        return (float(u), float(v), float(r)) if inside and r >= 2.0 else None

    def percepts(self, pose_true: np.ndarray, T: np.ndarray) -> dict:
        """This step's detections (robot frame) for a robot at pose_true with camera pose T."""
        det: dict = {"ball": None, "robots": []}
        if self.in_play:
            rb = to_robot(pose_true, self.ball)
            img = self._ball_image(T, rb)
            d = float(np.hypot(*rb))
            p_miss = self.miss_rate + 0.25 * min(d / 4000.0, 1.0) ** 2
            if img is not None and not self._blocked(pose_true, T, self.ball, BALL_R) and self.rng.random() > p_miss:
                det["ball"] = self._ball_percept(T, rb, d)
        if det["ball"] is None and self.false_rate and self.rng.random() < self.false_rate:
            det["ball"] = self._false_ball(T)
        for body in self.bodies:
            r = self._robot_percept(pose_true, T, body)
            if r is not None:
                det["robots"].append(r)
        return det

    def _ball_percept(self, T, rb: np.ndarray, d: float) -> dict | None:
        k = self.noise_scale
        sr, st = k * (10.0 + 0.06 * d), k * (5.0 + 0.015 * d)
        u = rb / max(d, 1e-9)
        noisy = rb + u * self.rng.normal(0, sr) + np.array([-u[1], u[0]]) * self.rng.normal(0, st)
        img = self._ball_image(T, noisy)
        if img is None:
            return None
        return {"image": [img[0], img[1]], "radius_px": img[2], "robot": [float(noisy[0]), float(noisy[1])]}

    def _false_ball(self, T) -> dict | None:
        cam = self.cam.with_pose(T)
        u, v = self.rng.uniform(5, cam.width - 6), self.rng.uniform(5, cam.height - 6)
        g, hit = cam.ground_points(np.array([[u, v]]))
        if not hit[0] or np.hypot(*g[0]) > 4000:
            return None
        img = self._ball_image(T, g[0])
        if img is None:
            return None
        return {"image": [img[0], img[1]], "radius_px": img[2], "robot": [float(g[0][0]), float(g[0][1])]}

    def _robot_percept(self, pose_true, T, body: Body) -> dict | None:
        """A robot detector's output for `body`: its box's image bounds, team and ground point."""
        centre = to_robot(pose_true, body.pose[:2])
        if abs(math.atan2(centre[1], centre[0]) - math.atan2(T[1, 2], T[0, 2])) > 1.2 and np.hypot(*centre) > 400:
            return None   # far outside the camera's 57 deg: skip the projection
        H = ROBOT_BOX[2]
        cam = self.cam.with_pose(T)
        cuv, cf = cam.project(np.array([[centre[0], centre[1], H / 2]]))
        if not cf[0] or not (0 <= cuv[0][0] < cam.width and 0 <= cuv[0][1] < cam.height):
            return None
        R = rot(body.pose[2] - pose_true[2])
        xy = _BOX_XY @ R.T + centre
        uv, front = cam.project(np.column_stack([xy, _BOX_Z]))
        if not front.all() or self._blocked(pose_true, T, body.pose[:2], H / 2, skip=body):
            return None
        u0, v0 = np.clip(uv.min(0), 0, [cam.width - 1, cam.height - 1])
        u1, v1 = np.clip(uv.max(0), 0, [cam.width - 1, cam.height - 1])
        return {"bbox": [float(np.floor(u0)), float(np.floor(v0)), float(np.ceil(u1)), float(np.ceil(v1))],
                "team": body.team, "distance": float(np.hypot(*centre)), "robot": [float(centre[0]), float(centre[1])]}

    # -- teammates --
    def teammate_message(self, m: Teammate, t: float) -> dict:
        """What teammate m sends at t: its (possibly mis-localised) ball estimate and the opponents it sees."""
        rel = self.ball - m.pose[:2]
        d = float(np.hypot(*rel))
        bearing = math.atan2(rel[1], rel[0]) - m.pose[2]
        sees = self.in_play and d < m.range_mm and abs(math.remainder(bearing, 2 * math.pi)) < 1.2
        if sees and self.rng.random() < 0.85:
            m.sigma = 40.0 + 0.05 * d
            # What a mis-localised teammate believes: its wrong pose applied to what it sees.
            seen = to_field([m.pose[0] + m.offset[0], m.pose[1] + m.offset[1], m.pose[2] + m.turn],
                            to_robot(m.pose, self.ball) + self.rng.normal(0, m.sigma, 2))
            m.estimate, m.last_seen = seen, t
        msg = {"player": m.player, "role": m.role, "pose": [float(v) for v in m.pose], "ball": None}
        if m.estimate is not None:
            s = m.claimed_sigma if m.claimed_sigma is not None else m.sigma
            msg["ball"] = {"field": [float(v) for v in m.estimate], "cov": [[s * s, 0.0], [0.0, s * s]],
                           "age": float(t - m.last_seen + m.latency)}
        opp = []
        for b in self.bodies:
            if b.team != self.team and np.hypot(*(b.pose[:2] - m.pose[:2])) < 2000:
                opp.append({"field": [float(v) for v in b.pose[:2] + self.rng.normal(0, 60, 2)], "age": m.latency})
        msg["opponents"] = opp
        return msg
