"""Sampling the frames of a synthetic field set: where the robot stands, where its head looks, who else
is on the field, the light and the sensor's noise.

Each frame picks a subject so that a set holds what the detectors need: the centre circle seen from
0.25-1.5 m, another robot at 0.3-1.2 m, the ball at 0.15-2 m, a field corner at 0.3-2.5 m, a point
on a line at 0.2-2 m, or a free look anywhere. On request (`landmark_share`, 0 by default, which leaves
every set as it was) a share of the frames looks instead at a goal post or a beacon from 0.3-3 m, the
range the landmark figures score (issue 16). The observer is placed at that distance from the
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
from .scene import BODIES, TEAMS, Lighting, Robot, Surround
from .materials import CLOTH_MATERIALS, WALL_MATERIALS

SUBJECTS = (("circle", 0.22), ("robot", 0.22), ("ball", 0.14), ("corner", 0.18), ("line", 0.12), ("free", 0.12))
NECK_Z = (185.0, 285.0)
TILT = (0.0, 0.8)
PAN = (-1.0, 1.0)
MIN_ROBOT_GAP = 380.0   # centre to centre, mm
MIN_BALL_GAP = 190.0    # ball centre to a robot's centre, mm
LANDMARK_RANGE = (300.0, 3000.0)  # the "landmark" subject's distance, mm (the scored range, docs/vision.md)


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
    line_width: float | None = None       # mm; None: the field file's
    motion_px: float = 0.0                # motion blur length, px
    motion_angle: float = 0.0             # rad from the image's u axis
    surround: list = dc_field(default_factory=list)  # scene.Surround past the border
    factors: dict = dc_field(default_factory=dict)   # the variation drawn (docs/synth.md), for scoring

    def to_json(self) -> dict:
        return {"subject": self.subject, "head": self.head,
                "robots": [{"pose": [r.x, r.y, r.theta], "team": r.team, "body": r.body, "posture": r.posture,
                            "head_yaw": r.head_yaw} for r in self.robots],
                "line_width": self.line_width, "motion_px": self.motion_px, "motion_angle": self.motion_angle,
                "surround": [{"kind": it.kind, "at": list(it.at) if it.kind == "person" else it.at,
                              "material": it.material} for it in self.surround],
                "factors": self.factors,
                "ball": None if self.ball is None else [float(self.ball[0]), float(self.ball[1])],
                "light": {"direction": [float(x) for x in self.lighting.direction],
                          "ambient": self.lighting.ambient, "gain": self.lighting.gain,
                          "tint": list(self.lighting.tint), "gradient": list(self.lighting.gradient),
                          "shadow_depth": self.lighting.shadow_depth, "shadow_hard": self.lighting.shadow_hard,
                          "paint_gain": self.lighting.paint_gain, "paint_wear": self.lighting.paint_wear,
                          "carpet_offset": list(self.lighting.carpet_offset)},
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


def _landmark_target(rng: np.random.Generator, fld: Field) -> tuple[np.ndarray, float]:
    """A goal post's point or a beacon's axis (field mm), equally likely, and the height (mm) to aim
    at: the middle of a post (150 mm), a beacon's band border (300 mm)."""
    posts = [p for g in fld.goals for p in fld.goal_posts(g)]
    k = int(rng.integers(len(posts) + len(fld.beacons)))
    if k < len(posts):
        return np.array(posts[k], float), 150.0
    return np.array(fld.beacons[k - len(posts)]["position"], float), fld.beacon_border_height


def sample_frame(rng: np.random.Generator, fld: Field, roll_max: float = math.radians(3.0),
                 variation: bool = True, landmark_share: float = 0.0) -> FrameSpec:
    """One frame's observer pose, head angles, other robots, ball, light and noise; with `variation`
    (the default) also what real fields vary (`vary_frame`, docs/synth.md "Variation"), drawn after
    everything else, so variation=False gives the frames of the renderer before issue 13.
    `landmark_share` (0-1): the share of frames whose subject is a goal post or a beacon; at 0 no
    draw is made for it, so the frames are those of the sampler without it."""
    names = [n for n, _ in SUBJECTS]
    w = np.array([p for _, p in SUBJECTS])
    if landmark_share > 0 and rng.uniform() < landmark_share:
        subject = "landmark"
    else:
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
    elif subject == "landmark":
        target, target_z = _landmark_target(rng, fld)
        dist = rng.uniform(*LANDMARK_RANGE)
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

    az = rng.uniform(-math.pi, math.pi)
    el = rng.uniform(math.radians(50), math.radians(85))
    light = Lighting(direction=np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]),
                     ambient=float(rng.uniform(0.45, 0.65)), gain=float(rng.uniform(0.72, 1.08)),
                     tint=(float(rng.uniform(-3.0, 3.0)), float(rng.uniform(-3.0, 3.0))),
                     texture_seed=int(rng.integers(1 << 30)))
    level = int(rng.integers(3))
    noise = ((1.5, 1.0, 1.0), (3.0, 2.0, 2.0), (5.0, 3.0, 3.0))[level]
    spec = FrameSpec(subject=subject, robot_pose=[float(obs[0]), float(obs[1]), float(theta)],
                     head={"neck_z": neck_z, "tilt": tilt, "pan": pan, "roll": roll},
                     T_robot_camera=head_pose(neck_z, tilt, pan, roll),
                     robots=robots, ball=ball, lighting=light, blur_sigma=float(rng.uniform(0.45, 0.8)),
                     noise_sigma=noise)
    if variation:
        vary_frame(rng, fld, spec, roll_max)
    return spec


# --- Variation (issue 13; docs/synth.md "Variation" lists every factor and its range)
BODY_WEIGHTS = (("white", 0.4), ("black", 0.2), ("dark_grey", 0.2), ("silver", 0.2))
POSTURE_WEIGHTS = (("standing", 0.45), ("walking", 0.4), ("fallen", 0.15))
HEAD_TURN_SHARE, HEAD_YAW = 0.3, 1.2       # share of robots with the head turned, max |yaw| rad
STRIDE = (30.0, 70.0)                      # walking: front-to-back leg spread, mm
CONTACT_SHARE, CONTACT_GAP = 0.2, (200.0, 300.0)  # a second robot touching one, centre gap mm
EDGE_SHARE, EDGE_TURN = 0.25, (0.35, 0.6)  # robot frames turned so the robot is partly out of view
GAIN, TINT = (0.6, 1.15), 8.0              # light level; colour temperature as U/V offsets
GRADIENT = 0.08                            # light change per metre across the field (relative)
SHADOW_DEPTH, HARD_SHARE = (0.3, 0.8), 0.5
PAINT_GAIN, PAINT_WEAR = (0.85, 1.1), (0.0, 0.5)
LINE_WIDTH = (20.0, 30.0)                  # mm
CARPET_Y, CARPET_UV = 12.0, 5.0            # carpet shade offsets
NOISE_SCALE = (0.8, 1.5)                   # exposure noise: the base level times this
MOTION_SHARE, MOTION_PX = 0.4, (0.5, 3.0)  # frames with motion blur, its length px
WALLS, PEOPLE = (0, 4), (0, 5)             # counts past the border
WALL_GAP, WALL_HEIGHT = (300.0, 1500.0), (400.0, 1200.0)
PERSON_GAP, PERSON_HEIGHT = (150.0, 900.0), (1550.0, 1900.0)
GAIT_TILT, GAIT_Z = 0.05, 12.0             # walking: head tilt (rad) and height (mm) bob


def _pick(rng, weighted) -> str:
    names = [n for n, _ in weighted]
    w = np.array([p for _, p in weighted])
    return str(rng.choice(names, p=w / w.sum()))


def vary_frame(rng: np.random.Generator, fld: Field, spec: FrameSpec, roll_max: float) -> None:
    """Draw what real fields vary into `spec` (in place): robot bodies, postures and contacts, the
    camera's gait, light, shadows, paint, carpet, noise, motion blur, what stands past the border."""
    robots = spec.robots
    # Two robots in contact: a robot beside one already there, touching it.
    if robots and rng.uniform() < CONTACT_SHARE:
        r0 = robots[int(rng.integers(len(robots)))]
        for _ in range(20):
            a = rng.uniform(-math.pi, math.pi)
            d = rng.uniform(*CONTACT_GAP)
            p = (r0.x + d * math.cos(a), r0.y + d * math.sin(a))
            others = [(r.x, r.y) for r in robots if r is not r0] + [tuple(spec.robot_pose[:2])]
            if _on_field(fld, p, 150.0) and _clear(p, others, MIN_ROBOT_GAP) and \
                    (spec.ball is None or _clear(spec.ball, [p], MIN_BALL_GAP)):
                robots.append(Robot(float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi)),
                                    str(rng.choice(TEAMS))))
                break
    for r in robots:
        r.body = _pick(rng, BODY_WEIGHTS)
        r.posture = _pick(rng, POSTURE_WEIGHTS)
        r.stride = float(rng.uniform(*STRIDE)) if r.posture == "walking" else 0.0
        r.head_yaw = float(rng.uniform(-HEAD_YAW, HEAD_YAW)) if rng.uniform() < HEAD_TURN_SHARE else 0.0
        r.fall_side = 1.0 if rng.uniform() < 0.5 else -1.0
    # The subject robot partly out of the frame: the observer looks past it.
    if spec.subject == "robot" and rng.uniform() < EDGE_SHARE:
        spec.robot_pose[2] = _wrap(spec.robot_pose[2] + rng.choice([-1.0, 1.0]) * rng.uniform(*EDGE_TURN))
    # The camera while walking: the head bobs and pitches with the gait.
    h = spec.head
    h["tilt"] = float(np.clip(h["tilt"] + rng.uniform(-GAIT_TILT, GAIT_TILT), TILT[0], TILT[1]))
    h["neck_z"] = float(h["neck_z"] + rng.uniform(-GAIT_Z, GAIT_Z))
    spec.T_robot_camera = head_pose(h["neck_z"], h["tilt"], h["pan"], h["roll"])
    lt = spec.lighting
    lt.gain = float(rng.uniform(*GAIN))
    lt.tint = (float(rng.uniform(-TINT, TINT)), float(rng.uniform(-TINT, TINT)))
    lt.gradient = (float(rng.uniform(-GRADIENT, GRADIENT)), float(rng.uniform(-GRADIENT, GRADIENT)))
    lt.shadow_depth = float(rng.uniform(*SHADOW_DEPTH))
    lt.shadow_hard = bool(rng.uniform() < HARD_SHARE)
    lt.paint_gain = float(rng.uniform(*PAINT_GAIN))
    lt.paint_wear = float(rng.uniform(*PAINT_WEAR))
    lt.carpet_offset = (float(rng.uniform(-CARPET_Y, CARPET_Y)), float(rng.uniform(-CARPET_UV, CARPET_UV)),
                        float(rng.uniform(-CARPET_UV, CARPET_UV)))
    spec.line_width = float(rng.uniform(*LINE_WIDTH))
    k = float(rng.uniform(*NOISE_SCALE))
    spec.noise_sigma = tuple(float(n * k) for n in spec.noise_sigma)
    if rng.uniform() < MOTION_SHARE:
        spec.motion_px = float(rng.uniform(*MOTION_PX))
        spec.motion_angle = float(rng.uniform(-math.pi, math.pi))
    spec.surround = _surround(rng, fld)
    spec.factors = {"gain": lt.gain, "tint": float(math.hypot(*lt.tint)),
                    "gradient": float(math.hypot(*lt.gradient)), "shadow_depth": lt.shadow_depth,
                    "shadow_hard": lt.shadow_hard, "paint_gain": lt.paint_gain, "paint_wear": lt.paint_wear,
                    "carpet_y": lt.carpet_offset[0], "line_width": spec.line_width,
                    "noise_y": spec.noise_sigma[0], "motion_px": spec.motion_px,
                    "people": sum(1 for it in spec.surround if it.kind == "person"),
                    "contact": bool(len(robots) >= 2 and min(
                        math.hypot(a.x - b.x, a.y - b.y) for i, a in enumerate(robots) for b in robots[i + 1:])
                        < CONTACT_GAP[1] + 1.0)}


def _surround(rng: np.random.Generator, fld: Field) -> list:
    """Walls and people past the carpet's edge."""
    hx, hy = fld.carpet_half_extent
    out = []
    for _ in range(int(rng.integers(WALLS[0], WALLS[1] + 1))):
        axis = int(rng.integers(2))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        half = (hx, hy)[axis]
        span = (hy, hx)[axis] + 1500.0
        lo = float(rng.uniform(-span, span * 0.3))
        hi = float(min(span, lo + rng.uniform(1000.0, 2 * span)))
        out.append(Surround("wall", sign * (half + float(rng.uniform(*WALL_GAP))), str(rng.choice(WALL_MATERIALS)),
                            axis=axis, lo=lo, hi=hi, height=float(rng.uniform(*WALL_HEIGHT))))
    for _ in range(int(rng.integers(PEOPLE[0], PEOPLE[1] + 1))):
        side = int(rng.integers(4))
        gap = float(rng.uniform(*PERSON_GAP))
        if side < 2:
            p = ((1 if side == 0 else -1) * (hx + gap), float(rng.uniform(-hy - 300.0, hy + 300.0)))
        else:
            p = (float(rng.uniform(-hx - 300.0, hx + 300.0)), (1 if side == 2 else -1) * (hy + gap))
        out.append(Surround("person", p, str(rng.choice(CLOTH_MATERIALS)), material2=str(rng.choice(CLOTH_MATERIALS)),
                            height=float(rng.uniform(*PERSON_HEIGHT)), theta=float(rng.uniform(-math.pi, math.pi))))
    return out
