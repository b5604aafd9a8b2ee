"""The 3-D scene of the 2005 field for the ray caster: the static field plus one frame's robots and ball.

Everything here is in the field frame (mm, docs/formats.md): origin at the centre spot, x towards the
yellow goal, z up. `Scene.cast(origin, dirs)` intersects rays that share one origin (the camera
centre) with every object and returns, per ray, the distance parameter of the nearest hit, the
object hit, its material and its shading factor. The same function renders the image and decides
the truth's occlusions, so the two cannot disagree.

Objects:
- ground z = 0: carpet inside the carpet rectangle (and on the floor of each goal), 25 mm white
  line strips around every line segment and the centre circle, a dark floor beyond;
- goals: coloured back and side walls (300 mm high, zero thickness), open mouth and top;
- beacons: vertical cylinders, a white lower half and two coloured bands (`bands[0]` on top);
- the ball: an orange sphere resting on the ground;
- ERS-7 robots: ellipsoids (torso, neck, head, four thighs, four shins); a body of one of the
  ERS-7's colours (white, black, dark grey, silver), the uniform (red or dark blue) over the
  torso's top and sides and the thighs' upper halves, a dark face; standing, walking (legs apart),
  head turned, or fallen on a side;
- past the field's border (`Surround`): walls and people (legs and a torso as cylinders), of many
  colours, white, orange and green among them; people throw shadows that may reach the carpet;
- everything else: a dark distant background.

Per frame the light may vary across the field (`Lighting.gradient`), shadows may be soft or hard and
deep enough to segment as black, the paint worn or bright, the carpet's shade and the lines' width
(the Field given) differ: see docs/synth.md, "Variation".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field as dc_field

import numpy as np

from ..model.classes import CANONICAL_CLASSES
from ..model.field import Field
from .materials import BODY_MATERIALS, MATERIALS

# Materials the renderer uses, by index (colours and classes from materials.py).
MATERIAL_NAMES = ("background", "floor", "carpet", "line", "yellow_goal", "skyblue_goal", "pink",
                  "beacon_white", "ball", "robot_body", "robot_dark", "red_uniform", "blue_uniform",
                  "robot_black", "robot_darkgrey", "robot_silver", "wall_white", "wall_grey", "wall_blue",
                  "wall_beige", "cloth_white", "cloth_orange", "cloth_green", "cloth_dark", "cloth_jeans", "skin")
M = {name: k for k, name in enumerate(MATERIAL_NAMES)}
MATERIAL_YUV = np.array([MATERIALS[n][0] for n in MATERIAL_NAMES], np.float64)
MATERIAL_CLASS = np.array([CANONICAL_CLASSES.index(MATERIALS[n][1]) for n in MATERIAL_NAMES], np.uint8)
BAND_MATERIAL = {"pink": "pink", "yellow": "yellow_goal", "skyblue": "skyblue_goal"}

# Object ids in a hit buffer.
OBJ_BACKGROUND, OBJ_GROUND, OBJ_GOAL, OBJ_BEACON, OBJ_BALL, OBJ_SURROUND = 0, 1, 2, 3, 4, 5
OBJ_ROBOT0 = 8  # robot i of the scene is object OBJ_ROBOT0 + i

TEAMS = ("red", "blue")

# The ERS-7 as ellipsoids in its own frame (origin on the ground under the body centre, x forward):
# (part, centre mm, semi-axes mm). Walking posture: torso bottom 100 mm, head top about 275 mm.
_LEG_X, _LEG_Y = 72.0, 58.0
ERS7_PARTS = [
    ("torso", (0.0, 0.0, 150.0), (105.0, 60.0, 50.0)),
    ("neck", (82.0, 0.0, 192.0), (26.0, 22.0, 34.0)),
    ("head", (122.0, 0.0, 228.0), (52.0, 44.0, 44.0)),
] + [
    (f"thigh_{fx}{fy}", (sx * _LEG_X, sy * _LEG_Y, 108.0), (30.0, 20.0, 42.0))
    for fx, sx in (("f", 1.0), ("h", -1.0)) for fy, sy in (("l", 1.0), ("r", -1.0))
] + [
    (f"shin_{fx}{fy}", (sx * _LEG_X + 8.0, sy * _LEG_Y, 44.0), (20.0, 16.0, 46.0))
    for fx, sx in (("f", 1.0), ("h", -1.0)) for fy, sy in (("l", 1.0), ("r", -1.0))
]
ERS7_BOUND_CENTER = np.array([20.0, 0.0, 140.0])
ERS7_BOUND_RADIUS = 215.0
ERS7_HEIGHT = 272.0
NECK_PIVOT = np.array([82.0, 0.0, 192.0])  # the head turns about this point (robot's own frame, mm)
POSTURES = ("standing", "walking", "fallen")
BODIES = tuple(BODY_MATERIALS)


@dataclass
class Robot:
    """A robot on the field: pose [x, y, theta] (mm, mm, rad; field frame), team red/blue, body
    colour (materials.BODY_MATERIALS), posture (standing, walking: legs a stride apart, fallen: on
    its side), head_yaw (rad, the head turned from the body) and stride (mm, walking)."""

    x: float
    y: float
    theta: float
    team: str
    body: str = "white"
    posture: str = "standing"
    head_yaw: float = 0.0
    stride: float = 0.0
    fall_side: float = 1.0  # +1: lies on its left side, -1 on its right


@dataclass
class Surround:
    """Something standing past the field's border (field frame mm): a wall (`kind` "wall": axis 0 or
    1 = the coordinate it is constant in, at `at`, spanning [lo, hi], `height`, `material`) or a
    person (`kind` "person": standing at `at` = (x, y), facing `theta`, trousers `material`,
    shirt `material2`, height `height`)."""

    kind: str
    at: tuple
    material: str
    material2: str = "cloth_dark"
    axis: int = 0
    lo: float = 0.0
    hi: float = 0.0
    height: float = 1700.0
    theta: float = 0.0


@dataclass
class Lighting:
    """Illumination: a unit direction towards the light (field frame), ambient share, overall gain,
    the light's tint (U, V offsets at full brightness: its colour temperature), the seed of the
    carpet's and the hall's textures."""

    direction: np.ndarray = dc_field(default_factory=lambda: np.array([0.3, 0.2, 0.93]))
    ambient: float = 0.55
    gain: float = 1.0
    tint: tuple = (0.0, 0.0)
    texture_seed: int = 0
    gradient: tuple = (0.0, 0.0)   # relative change of the light per metre along field x, y
    shadow_depth: float = 0.42     # share of the light a shadow's core takes away
    shadow_hard: bool = False      # hard: a sharp edge (direct light); soft: diffuse
    paint_gain: float = 1.0        # the lines' brightness relative to fresh paint
    paint_wear: float = 0.0        # how much of that worn paint lets the carpet through, in blotches
    carpet_offset: tuple = (0.0, 0.0, 0.0)  # the carpet's shade: Y, U, V offsets from materials.py


@dataclass
class Hits:
    """Per ray: nearest distance parameter t (hit = origin + t * dir), object id, material, shading."""

    t: np.ndarray
    obj: np.ndarray
    mat: np.ndarray
    shade: np.ndarray

    @classmethod
    def empty(cls, n: int) -> "Hits":
        return cls(np.full(n, np.inf), np.zeros(n, np.int16), np.full(n, M["background"], np.int8), np.ones(n))

    def take(self, idx: np.ndarray, t: np.ndarray, obj: int, mat, shade) -> None:
        """Keep the candidates (rays idx, distances t) that are nearer than the current hits."""
        ok = np.isfinite(t) & (t < self.t[idx])
        if not ok.any():
            return
        j = idx[ok]
        self.t[j] = t[ok]
        self.obj[j] = obj
        self.mat[j] = mat[ok] if np.ndim(mat) else mat
        self.shade[j] = shade[ok] if np.ndim(shade) else shade


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _bound(parts) -> tuple[np.ndarray, float]:
    """A sphere around a robot's ellipsoids (centre field mm, radius mm): for culling rays."""
    cs = np.array([c for _, c, _, _ in parts])
    centre = cs.mean(axis=0)
    return centre, float(max(np.linalg.norm(c - centre) + a.max() for _, c, _, a in parts))


def _cylinder(o, D, idx, pos, R: float, z0: float, z1: float):
    """t and unit normals of rays idx hitting the vertical cylinder of radius R about (pos) between
    heights z0 and z1 (field mm); t = inf for misses."""
    t, _, z = _ray_cylinder(o, D[idx], pos, R, z0, z1)
    nx = np.nan_to_num((o[0] - pos[0] + t * D[idx, 0]) / R)
    ny = np.nan_to_num((o[1] - pos[1] + t * D[idx, 1]) / R)
    return t, np.column_stack([nx, ny, np.zeros(len(idx))]), z


def _cone(o: np.ndarray, D: np.ndarray, Dn: np.ndarray, c: np.ndarray, rho: float,
          spread: float = 0.0) -> np.ndarray:
    """Indices of the rays from o along D (norms Dn) that pass within rho of point c, in front
    (or within `spread` rad more of it)."""
    v = c - o
    dist = float(np.linalg.norm(v))
    if dist <= rho * 1.0001:
        return np.arange(len(D))
    ang = math.asin(rho / dist) + spread
    if ang >= math.pi / 2:
        return np.arange(len(D))
    return np.nonzero(np.einsum("ij,j->i", D, v / dist) >= math.cos(ang) * Dn)[0]


def _near(x: np.ndarray, y: np.ndarray, c, r: float) -> np.ndarray:
    """Indices of the points (x, y) in the square of half side r around c."""
    return np.nonzero((np.abs(x - c[0]) <= r) & (np.abs(y - c[1]) <= r))[0]


def _hash01(ix: np.ndarray, iy: np.ndarray, seed: int) -> np.ndarray:
    """A deterministic pseudo-random value in [0, 1) per integer cell (for the carpet's texture)."""
    h = (ix.astype(np.int64) * 73856093) ^ (iy.astype(np.int64) * 19349663) ^ (seed * 83492791 + 1)
    h = (h ^ (h >> 13)) * 1274126177
    h = h ^ (h >> 16)
    return (h & 0xFFFF).astype(np.float64) / 65536.0


def _value_noise(x: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    """Smooth noise in [0, 1): hashed values on the integer lattice, interpolated with smoothstep."""
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    fx, fy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
    a = _hash01(x0, y0, seed)
    b = _hash01(x0 + 1, y0, seed)
    c = _hash01(x0, y0 + 1, seed)
    d = _hash01(x0 + 1, y0 + 1, seed)
    return (a + (b - a) * fx) * (1 - fy) + (c + (d - c) * fx) * fy


def _ray_cylinder(o: np.ndarray, D: np.ndarray, pos, R: float, z0: float, z1: float):
    """Where rays o + t D (o (3,), D (N, 3), field mm) first meet the vertical cylinder of radius R
    about the axis through pos (x, y) between heights z0 and z1: (t, ok, z) per ray, t = inf where
    it misses, z the hit's height (meaningful where ok)."""
    dx, dy = D[:, 0], D[:, 1]
    ox, oy = o[0] - pos[0], o[1] - pos[1]
    a = dx * dx + dy * dy
    b = 2 * (ox * dx + oy * dy)
    c = ox * ox + oy * oy - R * R
    disc = b * b - 4 * a * c
    ok = (disc >= 0) & (a > 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2 * a)
    z = o[2] + t * D[:, 2]
    ok &= (t > 1e-9) & (z >= z0) & (z <= z1)
    return np.where(ok, t, np.inf), ok, z


def beacon_hit(o: np.ndarray, D: np.ndarray, pos, radius: float, height: float):
    """Where rays o + t D (o (3,), D (N, 3), one frame, mm) first meet a beacon: a vertical cylinder
    of `radius` about the axis through pos (x, y), from the ground to `height`. Returns (t, ok, z) per
    ray: t the ray parameter of the hit (inf where it misses), ok whether it hits, z the height of the
    hit (mm; meaningful where ok). The renderer and the truth (landmark_truth.py) both use it."""
    return _ray_cylinder(o, D, pos, radius, 0, height)


def beacon_part(fld: Field, z: np.ndarray) -> np.ndarray:
    """Which part of a beacon each height z (mm) is on: 0 the top band (bands[0]), 1 the band below it,
    2 the white base (docs/formats.md: base 0-200 mm, bands 200-300 and 300-400 mm)."""
    return np.where(z >= fld.beacon_border_height, 0, np.where(z >= fld.beacon_base_height, 1, 2))


class Scene:
    """The field with one frame's robots, ball and light. Build once per frame; cast any number of rays."""

    def __init__(self, fld: Field, robots: list[Robot] = (), ball: tuple[float, float] | None = None,
                 lighting: Lighting | None = None, surround: list[Surround] = ()):
        self.field = fld
        self.robots = list(robots)
        self.surround = list(surround)
        self.ball = None if ball is None else np.array([ball[0], ball[1], fld.ball_diameter / 2])
        self.ball_radius = fld.ball_diameter / 2
        self.light = lighting or Lighting()
        L = np.asarray(self.light.direction, float)
        self._L = L / np.linalg.norm(L)
        self._hw = fld.line_width / 2
        self._segments = [(s.start, s.end) for s in fld.lines]
        self._goals = []
        for g in fld.goals:
            m = np.array(g["mouth_center"], float)
            ix = float(np.sign(g["inward"][0])) or 1.0
            back = m[0] + ix * fld.goal_depth
            self._goals.append((m[0], back, m[1], g["color"]))
        self._goal_floor_x = max([abs(g[1]) for g in self._goals], default=fld.length / 2 + fld.goal_depth)
        self._beacons = [(np.array(b["position"], float), [BAND_MATERIAL.get(c, "pink") for c in b["bands"]])
                         for b in fld.beacons]
        self._robot_parts = [self._robot_ellipsoids(r) for r in self.robots]
        self._robot_bounds = [_bound(parts) for parts in self._robot_parts]
        # This scene's colours: the carpet's shade varies by frame.
        self.material_yuv = MATERIAL_YUV.copy()
        self.material_yuv[M["carpet"]] += np.asarray(self.light.carpet_offset, np.float64)

    # --- geometry helpers
    @staticmethod
    def _robot_ellipsoids(r: Robot):
        """(part, centre (field mm), rotation part -> field, semi-axes) of robot r in its posture."""
        Rb = _rot_z(r.theta)
        p = np.array([r.x, r.y, 0.0])
        parts = []
        for name, c, a in ERS7_PARTS:
            c = np.array(c, np.float64)
            Rl = np.eye(3)
            if name in ("head", "neck") and r.head_yaw:
                Rl = _rot_z(r.head_yaw)
                c = NECK_PIVOT + Rl @ (c - NECK_PIVOT)
            if r.posture == "walking" and (name.startswith("thigh") or name.startswith("shin")):
                # A trot: diagonal legs swing together, half a stride forward or back.
                diag = 1.0 if name[-2:] in ("fl", "hr") else -1.0
                c[0] += diag * 0.5 * r.stride * (0.6 if name.startswith("thigh") else 1.0)
            if r.posture == "fallen":
                # On its side: rolled a quarter turn about its long axis, resting on the ground.
                Rx = _rot_x(r.fall_side * math.pi / 2)
                c = Rx @ (c - np.array([0.0, 0.0, 150.0])) + np.array([0.0, 0.0, 80.0])
                Rl = Rx @ Rl
            parts.append((name, p + Rb @ c, Rb @ Rl, np.array(a)))
        return parts

    def robot_bound(self, i: int) -> tuple[np.ndarray, float]:
        return self._robot_bounds[i]

    # --- the one intersection routine
    def cast(self, o: np.ndarray, D: np.ndarray, ground: bool = True,
             coarse: tuple[np.ndarray, int, float] | None = None, pixel_angle: float = 0.0) -> Hits:
        """Nearest hits of rays o + t D (o (3,), D (N, 3), field frame mm). With ground=False the ground
        is skipped (an occlusion test for points on the ground).

        `coarse` = (C, g, spread) speeds up culling: rays [k g, (k+1) g) all lie within `spread` rad of
        the direction C[k] (a pixel's sub-rays around its centre ray). `pixel_angle` (rad) is the
        angle each ray stands for; the carpet's texture is averaged over that footprint."""
        self._pixel_angle = pixel_angle
        o = np.asarray(o, np.float64)
        D = np.asarray(D, np.float64).reshape(-1, 3)
        n = len(D)
        hits = Hits.empty(n)
        Dn = np.sqrt(np.einsum("ij,ij->i", D, D))
        if coarse is None:
            self._cull = lambda c, rho: _cone(o, D, Dn, c, rho)
        else:
            C, g, spread = coarse
            Cn = np.sqrt(np.einsum("ij,ij->i", C, C))
            fan = np.arange(g)

            def cull(c, rho):
                k = _cone(o, C, Cn, c, rho, spread)
                return (k[:, None] * g + fan).ravel()

            self._cull = cull
        if ground:
            self._cast_ground(o, D, Dn, hits)
        self._cast_goals(o, D, Dn, hits)
        self._cast_beacons(o, D, Dn, hits)
        if self.ball is not None:
            self._cast_ball(o, D, Dn, hits)
        for i in range(len(self.robots)):
            self._cast_robot(i, o, D, Dn, hits)
        for item in self.surround:
            self._cast_surround(item, o, D, Dn, hits)
        self._gradient(o, D, hits)
        self._background(D, Dn, hits)
        return hits

    def _gradient(self, o, D, hits: Hits) -> None:
        """Light that varies across the hall: the shading of every hit scales with its field x, y."""
        gx, gy = self.light.gradient
        if not (gx or gy):
            return
        j = np.nonzero(np.isfinite(hits.t))[0]
        p = o[:2] + hits.t[j, None] * D[j, :2]
        hits.shade[j] *= np.clip(1.0 + (gx * p[:, 0] + gy * p[:, 1]) / 1000.0, 0.4, 1.6)

    def _cast_surround(self, item: Surround, o, D, Dn, hits: Hits) -> None:
        """A wall or a person past the border (see Surround)."""
        if item.kind == "wall":
            a = item.axis
            mid = 0.5 * (item.lo + item.hi)
            cen = np.array([item.at, mid, item.height / 2]) if a == 0 else np.array([mid, item.at, item.height / 2])
            idx = self._cull(cen, math.hypot(0.5 * (item.hi - item.lo), item.height / 2))
            if not len(idx):
                return
            t = self._rect(o, D, idx, a, item.at, item.lo, item.hi, item.height)
            nrm = np.zeros(3)
            nrm[a] = 1.0 if o[a] > item.at else -1.0
            hits.take(idx, t, OBJ_SURROUND, M[item.material], float(self._lambert(nrm, 0.75)))
            return
        x, y = item.at
        c, s = math.cos(item.theta), math.sin(item.theta)
        leg_h, H = 0.5 * item.height, item.height
        idx = self._cull(np.array([x, y, H / 2]), math.hypot(260.0, H / 2))
        if not len(idx):
            return
        # Two legs (trousers), a torso (shirt), a head (skin).
        for side in (-1.0, 1.0):
            pos = (x - s * side * 100.0, y + c * side * 100.0)
            t, nrm, _ = _cylinder(o, D, idx, pos, 75.0, 0.0, leg_h)
            hits.take(idx, t, OBJ_SURROUND, M[item.material], self._lambert(nrm, 0.6))
        t, nrm, _ = _cylinder(o, D, idx, (x, y), 190.0, leg_h, 0.87 * H)
        hits.take(idx, t, OBJ_SURROUND, M[item.material2], self._lambert(nrm, 0.6))
        t, nrm, _ = _cylinder(o, D, idx, (x, y), 90.0, 0.87 * H, H)
        hits.take(idx, t, OBJ_SURROUND, M["skin"], self._lambert(nrm, 0.6))

    def _lambert(self, nrm: np.ndarray, ambient: float | None = None) -> np.ndarray:
        a = self.light.ambient if ambient is None else ambient
        if np.ndim(nrm) == 1:
            return a + (1.0 - a) * max(float(nrm @ self._L), 0.0)
        return a + (1.0 - a) * np.clip(np.einsum("ij,j->i", nrm, self._L), 0.0, None)

    def ground_material(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Material index of ground points (field frame mm)."""
        f = self.field
        hx, hy = f.carpet_half_extent
        hw = self._hw
        ax, ay = np.abs(x), np.abs(y)
        carpet = (ax <= hx) & (ay <= hy)
        carpet |= (ax <= self._goal_floor_x) & (ay <= f.goal_width / 2)
        mat = np.where(carpet, M["carpet"], M["floor"]).astype(np.int8)
        line = np.zeros(len(x), bool)
        for a, b in self._segments:
            if a[0] == b[0]:
                lo, hi = min(a[1], b[1]), max(a[1], b[1])
                line |= (np.abs(x - a[0]) <= hw) & (y >= lo - hw) & (y <= hi + hw)
            elif a[1] == b[1]:
                lo, hi = min(a[0], b[0]), max(a[0], b[0])
                line |= (np.abs(y - a[1]) <= hw) & (x >= lo - hw) & (x <= hi + hw)
            else:
                d = b - a
                s = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / float(d @ d), 0.0, 1.0)
                line |= np.hypot(x - a[0] - s * d[0], y - a[1] - s * d[1]) <= hw
        for arc in f.arcs:  # full circles on this field
            line |= np.abs(np.hypot(x - arc.center[0], y - arc.center[1]) - arc.radius) <= hw
        mat[line] = M["line"]
        return mat

    def line_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance (mm) from ground points to the nearest line's centre line or the circle."""
        d = np.full(len(x), np.inf)
        for a, b in self._segments:
            ab = b - a
            s = np.clip(((x - a[0]) * ab[0] + (y - a[1]) * ab[1]) / float(ab @ ab), 0.0, 1.0)
            d = np.minimum(d, np.hypot(x - a[0] - s * ab[0], y - a[1] - s * ab[1]))
        for arc in self.field.arcs:
            d = np.minimum(d, np.abs(np.hypot(x - arc.center[0], y - arc.center[1]) - arc.radius))
        return d

    def _cast_ground(self, o, D, Dn, hits: Hits) -> None:
        if o[2] <= 0:
            return
        idx = np.nonzero(D[:, 2] < -1e-12)[0]
        t = -o[2] / D[idx, 2]
        x = o[0] + t * D[idx, 0]
        y = o[1] + t * D[idx, 1]
        mat = self.ground_material(x, y)
        seed = self.light.texture_seed
        # Carpet pile: fine and coarse cells, their contrast averaged down over the ray's footprint
        # on the ground (as a pixel would average them); paint and the floor are smoother.
        fp = t * Dn[idx] ** 2 / -D[idx, 2] * self._pixel_angle
        tex = (_hash01(np.floor(x / 4.0), np.floor(y / 4.0), seed) - 0.5) * (0.16 * np.minimum(1.0, 4.0 / (fp + 1e-9)))
        tex += (_hash01(np.floor(x / 23.0), np.floor(y / 23.0), seed + 1) - 0.5) * (
            0.08 * np.minimum(1.0, 23.0 / (fp + 1e-9)))
        tex = np.where(mat == M["carpet"], tex, tex * 0.35)
        shade = self._lambert(np.array([0.0, 0.0, 1.0])) * (1.0 + tex)
        lt = self.light
        if lt.paint_gain != 1.0 or lt.paint_wear > 0.0:
            # Worn paint: blotches (about 60 mm) where the paint's excess over the carpet fades.
            j = mat == M["line"]
            if j.any():
                ratio = self.material_yuv[M["carpet"], 0] / self.material_yuv[M["line"], 0]
                wear = lt.paint_wear * _value_noise(x[j] / 60.0, y[j] / 60.0, seed + 3)
                shade[j] *= lt.paint_gain * (1.0 - wear) + wear * ratio
        shade *= self._shadows(x, y)
        hits.take(idx, t, OBJ_GROUND, mat, shade)

    def _shadows(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Soft shadows of the ball and robots on the ground, cast away from the light."""
        f = np.ones(len(x))
        L = self._L
        off = -L[:2] / max(L[2], 0.2)
        depth = self.light.shadow_depth
        hard = self.light.shadow_hard
        if self.ball is not None:
            c = self.ball[:2] + off * self.ball[2]
            j = _near(x, y, c, 4.0 * self.ball_radius)
            d2 = (x[j] - c[0]) ** 2 + (y[j] - c[1]) ** 2
            f[j] *= 1.0 - 0.55 * np.exp(-d2 / (2 * (0.75 * self.ball_radius) ** 2))
        for r in self.robots:
            c = np.array([r.x, r.y]) + off * 120.0
            j = _near(x, y, c, 320.0)
            ct, st = math.cos(r.theta), math.sin(r.theta)
            lx = (x[j] - c[0]) * ct + (y[j] - c[1]) * st
            ly = -(x[j] - c[0]) * st + (y[j] - c[1]) * ct
            q = (lx / 125.0) ** 2 + (ly / 78.0) ** 2
            f[j] *= 1.0 - depth * np.exp(-(q ** 4 if hard else q * q))
        for item in self.surround:
            if item.kind != "person":
                continue
            # A person's shadow, thrown away from the light, may reach onto the carpet.
            reach = off * 0.6 * item.height
            c = np.array(item.at) + reach
            span = max(float(np.hypot(*reach)), 200.0)
            j = _near(x, y, c, span + 250.0)
            if not len(j):
                continue
            u = reach / max(float(np.hypot(*reach)), 1e-9)
            lx = (x[j] - c[0]) * u[0] + (y[j] - c[1]) * u[1]
            ly = -(x[j] - c[0]) * u[1] + (y[j] - c[1]) * u[0]
            q = (lx / span) ** 2 + (ly / 200.0) ** 2
            f[j] *= 1.0 - depth * np.exp(-(q ** 4 if hard else q * q))
        return f

    def _rect(self, o, D, idx, axis: int, c: float, lo: float, hi: float, zmax: float):
        """t of rays idx hitting the vertical rectangle {axis = c, other in [lo, hi], z in [0, zmax]}."""
        other = 1 - axis
        d = D[idx, axis]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (c - o[axis]) / d
        p_o = o[other] + t * D[idx, other]
        z = o[2] + t * D[idx, 2]
        ok = (t > 1e-9) & (p_o >= lo) & (p_o <= hi) & (z >= 0.0) & (z <= zmax)
        return np.where(ok, t, np.inf)

    def _cast_goals(self, o, D, Dn, hits: Hits) -> None:
        f = self.field
        hwid = f.goal_width / 2
        for mouth_x, back_x, cy, color in self._goals:
            cx = (mouth_x + back_x) / 2
            rho = math.sqrt((f.goal_depth / 2) ** 2 + (hwid + f.goal_wall) ** 2 + (f.goal_height / 2) ** 2)
            idx = self._cull(np.array([cx, cy, f.goal_height / 2]), rho)
            if not len(idx):
                continue
            mat = M["yellow_goal" if color == "yellow" else "skyblue_goal"]
            x0, x1 = min(mouth_x, back_x), max(mouth_x, back_x)
            # Side walls `goal_wall` thick, their inner faces goal_width apart; their front faces
            # (the posts) on the mouth's x. Their tops (300 mm) are above every ERS-7 camera.
            wo = hwid + f.goal_wall
            walls = [(0, back_x, cy - wo, cy + wo), (0, mouth_x, cy - wo, cy - hwid), (0, mouth_x, cy + hwid, cy + wo)]
            walls += [(1, cy + sy * w, x0, x1) for sy in (-1.0, 1.0) for w in (hwid, wo)]
            for axis, c, lo, hi in walls:
                t = self._rect(o, D, idx, axis, c, lo, hi, f.goal_height)
                nrm = np.zeros(3)
                nrm[axis] = 1.0 if o[axis] > c else -1.0  # the face towards the viewer
                # Inside faces get less light: the walls shade each other.
                inner = (axis == 0 and c == back_x and abs(o[0]) < abs(c)) or (axis == 1 and abs(o[1] - cy) < hwid)
                sh = float(self._lambert(nrm, 0.72)) * (0.82 if inner else 1.0)
                hits.take(idx, t, OBJ_GOAL, mat, sh)

    def _cast_beacons(self, o, D, Dn, hits: Hits) -> None:
        f = self.field
        R, H = f.beacon_diameter / 2, f.beacon_height
        for pos, bands in self._beacons:
            idx = self._cull(np.array([pos[0], pos[1], H / 2]), math.hypot(R, H / 2))
            if not len(idx):
                continue
            t, ok, z = beacon_hit(o, D[idx], pos, R, H)
            nx = (o[0] - pos[0] + t * D[idx, 0]) / R
            ny = (o[1] - pos[1] + t * D[idx, 1]) / R
            nrm = np.column_stack([np.nan_to_num(nx), np.nan_to_num(ny), np.zeros(len(idx))])
            mat = np.array([M[bands[0]], M[bands[1]], M["beacon_white"]])[beacon_part(f, np.where(ok, z, 0.0))]
            hits.take(idx, t, OBJ_BEACON, mat.astype(np.int8), self._lambert(nrm, 0.7))

    def _sphere(self, o, D, idx, c, r):
        v = o - c
        d = D[idx]
        a = np.einsum("ij,ij->i", d, d)
        b = 2 * np.einsum("ij,j->i", d, v)
        cc = float(v @ v) - r * r
        disc = b * b - 4 * a * cc
        ok = disc >= 0
        t = (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2 * a)
        ok &= t > 1e-9
        return np.where(ok, t, np.inf)

    def _cast_ball(self, o, D, Dn, hits: Hits) -> None:
        c, r = self.ball, self.ball_radius
        idx = self._cull(c, r)
        if not len(idx):
            return
        t = self._sphere(o, D, idx, c, r)
        fin = np.isfinite(t)
        p = o + np.where(fin, t, 0.0)[:, None] * D[idx]
        nrm = (p - c) / r
        shade = self._lambert(nrm, 0.45)
        # A soft highlight from the light, seen from the camera.
        view = -D[idx] / Dn[idx, None]
        h = self._L + view
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        shade = shade + 0.35 * np.clip(np.einsum("ij,ij->i", nrm, h), 0, 1) ** 24
        hits.take(idx, t, OBJ_BALL, M["ball"], shade)

    def _cast_robot(self, i: int, o, D, Dn, hits: Hits) -> None:
        bc, br = self.robot_bound(i)
        idx = self._cull(bc, br)
        if not len(idx):
            return
        uniform = M["red_uniform" if self.robots[i].team == "red" else "blue_uniform"]
        body = M[BODY_MATERIALS.get(self.robots[i].body, "robot_body")]
        d_all, dn_all = D[idx], Dn[idx]
        for name, c, R, a in self._robot_parts[i]:
            sub = _cone(o, d_all, dn_all, c, float(a.max()))
            if not len(sub):
                continue
            ol = (R.T @ (o - c)) / a
            dl = np.einsum("ij,jk->ik", d_all[sub], R) / a
            A = np.einsum("ij,ij->i", dl, dl)
            B = 2 * (dl @ ol)
            C = float(ol @ ol) - 1.0
            disc = B * B - 4 * A * C
            ok = disc >= 0
            if not ok.any():
                continue
            t = (-B - np.sqrt(np.where(ok, disc, 0.0))) / (2 * A)
            ok &= t > 1e-9
            t = np.where(ok, t, np.inf)
            q = ol + np.where(ok, t, 0.0)[:, None] * dl  # on the unit sphere
            nrm = np.einsum("ij,kj->ik", q / a, R)
            nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
            mat = np.full(len(sub), body, np.int8)
            if name == "torso":
                mat[(np.abs(q[:, 0]) < 0.8) & (q[:, 2] > -0.3)] = uniform
            elif name.startswith("thigh"):
                mat[q[:, 2] > -0.1] = uniform
            elif name == "head":
                mat[(q[:, 0] > 0.55) & (np.abs(q[:, 2]) < 0.55)] = M["robot_dark"]
            elif name == "neck":
                mat[:] = M["robot_dark"]
            elif name.startswith("shin"):
                mat[q[:, 2] < -0.82] = M["robot_dark"]
            hits.take(idx[sub], t, OBJ_ROBOT0 + i, mat, self._lambert(nrm, 0.5))

    def _background(self, D, Dn, hits: Hits) -> None:
        """Rays that hit nothing see the dark hall: a faint, blotchy falloff with elevation."""
        idx = np.nonzero(~np.isfinite(hits.t))[0]
        if not len(idx):
            return
        d = D[idx] / Dn[idx, None]
        az = np.arctan2(d[:, 1], d[:, 0])
        el = d[:, 2]
        seed = self.light.texture_seed
        blot = 0.65 * _value_noise(az * 7.0, el * 7.0, seed + 7) + 0.35 * _value_noise(az * 23.0, el * 23.0, seed + 8)
        # Brighter clutter (people, walls) just above the horizon, darker higher up.
        hits.shade[idx] = 0.8 + 0.9 * blot * np.exp(-5.0 * np.clip(el, 0, None))
        hits.obj[idx] = OBJ_BACKGROUND
        hits.mat[idx] = M["background"]
