"""The overhead camera's view of the field, and of calibration boards, rendered with known truth.

Everything is ray-cast through the true lens (OpenCV's standard or fisheye model) with supersampling,
so edges are antialiased and detections can be checked to a fraction of a pixel. Scenes are in the
field frame (mm, z up); the camera hangs `height` mm above the field centre looking down, so the
field's +x runs roughly along the image's u axis (or against it, when the rig is turned round).

Robots are boxes whose top (at `robot_height`) carries the team's uniform colour and a heading
marker disc ahead of the centre; the ball is an orange sphere on the carpet. Images are RGB here and
written as ordinary PNGs (R, G, B).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..model.field import Field, load_field
from ..overhead.board import Board
from ..overhead.lens import Lens

# Display colours (linear-ish RGB, 0..1) of the overhead view's materials.
COLORS = {
    "carpet": (0.16, 0.50, 0.22),
    "floor": (0.42, 0.38, 0.33),
    "line": (0.93, 0.93, 0.92),
    "yellow": (0.92, 0.80, 0.12),
    "skyblue": (0.35, 0.70, 0.92),
    "pink": (0.95, 0.42, 0.72),
    "white": (0.92, 0.92, 0.92),
    "ball": (1.00, 0.45, 0.05),
    "red": (0.80, 0.08, 0.10),
    "blue": (0.10, 0.16, 0.62),
    "body": (0.78, 0.78, 0.80),
    "marker": (0.95, 0.88, 0.10),
}
LIGHT = np.array([0.25, 0.15, 1.0]) / np.linalg.norm([0.25, 0.15, 1.0])

ROBOT_LENGTH = 300.0   # mm along the heading
ROBOT_WIDTH = 170.0
ROBOT_HEIGHT = 200.0   # top of the back, where the uniform is
MARKER_RADIUS = 35.0
MARKER_OFFSET = 80.0   # marker centre ahead of the robot centre


# ----------------------------------------------------------------------------- cameras

@dataclass
class OverheadCamera:
    """True lens and pose. T_field_camera maps camera coordinates (x right, y down, z forward) into the field."""

    lens: Lens
    T_field_camera: np.ndarray

    @property
    def center(self) -> np.ndarray:
        return self.T_field_camera[:3, 3]

    def project(self, pts_field: np.ndarray) -> np.ndarray:
        """Field points (N, 3) mm to raw pixels (N, 2)."""
        R, C = self.T_field_camera[:3, :3], self.T_field_camera[:3, 3]
        pc = (np.asarray(pts_field, float).reshape(-1, 3) - C) @ R
        return self.lens.project(pc)


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def random_lens(rng: np.random.Generator, model: str, width: int, height: int) -> Lens:
    """A wide-angle lens with known distortion (monotonic over the whole image)."""
    while True:
        if model == "standard":
            f = width * rng.uniform(0.45, 0.50)
            d = [rng.uniform(-0.22, -0.15), rng.uniform(0.015, 0.04), rng.uniform(-1e-3, 1e-3),
                 rng.uniform(-1e-3, 1e-3), 0.0]
        else:
            f = width * rng.uniform(0.46, 0.52)
            d = [rng.uniform(-0.02, 0.06), rng.uniform(-0.02, 0.01), rng.uniform(-0.004, 0.004),
                 rng.uniform(-0.001, 0.001)]
        fy = f * rng.uniform(0.998, 1.003)
        K = np.array([[f, 0, (width - 1) / 2 + rng.uniform(-6, 6)], [0, fy, (height - 1) / 2 + rng.uniform(-5, 5)],
                      [0, 0, 1.0]])
        lens = Lens(model, width, height, K, d)
        if _monotonic(lens):
            return lens


def _monotonic(lens: Lens) -> bool:
    """The distortion must map radii one to one up to beyond the image corners."""
    rmax = math.hypot(lens.width, lens.height) / lens.K[0, 0] * 1.6
    r = np.linspace(1e-4, rmax, 400)
    rd = np.hypot(*lens.distort_normalized(np.column_stack([r, np.zeros_like(r)])).T)
    return bool(np.all(np.diff(rd) > 0))


def random_overhead_camera(rng: np.random.Generator, model: str = "standard", width: int = 640, height: int = 480,
                           fld: Field | None = None, allow_turned: bool = True) -> OverheadCamera:
    """A camera 3.3-3.8 m over the field centre that sees the whole carpet, goals and beacons."""
    fld = fld or load_field()
    hx, hy = fld.carpet_half_extent
    probe = np.array([[sx * (hx + 120), sy * (hy + 120), 0.0] for sx in (-1, 1) for sy in (-1, 1)]
                     + [[sx * (fld.length / 2 + fld.goal_depth), sy * fld.goal_width / 2, fld.goal_height]
                        for sx in (-1, 1) for sy in (-1, 1)])
    for _ in range(200):
        lens = random_lens(rng, model, width, height)
        h = rng.uniform(3300, 3800)
        yaw = rng.uniform(-0.06, 0.06) + (math.pi if allow_turned and rng.random() < 0.5 else 0.0)
        # looking straight down: camera z = -field z, camera x = field x, camera y = -field y
        R = _rot("z", yaw) @ _rot("x", rng.uniform(-0.03, 0.03)) @ _rot("y", rng.uniform(-0.03, 0.03)) \
            @ np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = [rng.uniform(-120, 120), rng.uniform(-120, 120), h]
        cam = OverheadCamera(lens, T)
        uv = cam.project(probe)
        if uv[:, 0].min() > 4 and uv[:, 0].max() < width - 5 and uv[:, 1].min() > 4 and uv[:, 1].max() < height - 5:
            return cam
    raise RuntimeError("could not place an overhead camera that sees the whole field; use a wider image")


# ----------------------------------------------------------------------------- ray casting primitives

class RayGrid:
    """Exact inverse-distortion at the corners of every pixel, interpolated bilinearly to sub-pixel
    samples: the lens is smooth, so the interpolation error (< 1e-3 px) is far below any figure
    measured on the images, and the Newton inverse runs once per pixel instead of once per sample."""

    def __init__(self, lens: Lens):
        self.lens = lens
        W, H = lens.size
        us = np.arange(W + 1) - 0.5
        vs = np.arange(H + 1) - 0.5
        U, V = np.meshgrid(us, vs)
        xy = lens.pixels_to_normalized(np.column_stack([U.ravel(), V.ravel()]))
        self.x = xy[:, 0].reshape(H + 1, W + 1)
        self.y = xy[:, 1].reshape(H + 1, W + 1)

    def normalized(self, ss: int, u0: int = 0, v0: int = 0, u1: int | None = None, v1: int | None = None):
        """Normalised coordinates (N, 2) of the ss x ss samples of pixels [u0, u1) x [v0, v1), row-major."""
        W, H = self.lens.size
        u1 = W if u1 is None else u1
        v1 = H if v1 is None else v1
        off = (np.arange(ss) + 0.5) / ss  # from the pixel's corner
        uu = (np.arange(u0, u1)[:, None] + off[None, :]).ravel()
        vv = (np.arange(v0, v1)[:, None] + off[None, :]).ravel()
        iu = np.minimum(np.floor(uu).astype(int), W - 1)
        iv = np.minimum(np.floor(vv).astype(int), H - 1)
        wu = (uu - iu)[None, :]
        wv = (vv - iv)[:, None]
        out = []
        for g in (self.x, self.y):
            a = g[iv][:, iu]
            b = g[iv][:, iu + 1]
            c = g[iv + 1][:, iu]
            d = g[iv + 1][:, iu + 1]
            out.append(((1 - wv) * ((1 - wu) * a + wu * b) + wv * ((1 - wu) * c + wu * d)).ravel())
        return np.column_stack(out)

    def rays(self, ss: int, *block) -> np.ndarray:
        xy = self.normalized(ss, *block)
        return np.column_stack([xy, np.ones(len(xy))])


def _downsample(img: np.ndarray, ss: int) -> np.ndarray:
    h, w = img.shape[0] // ss, img.shape[1] // ss
    return img.reshape(h, ss, w, ss, -1).mean(axis=(1, 3))


def _hit_plane_z(C, d, z):
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z - C[2]) / d[:, 2]
    return np.where(t > 0, t, np.inf)


def _hit_box(C, d, center, yaw, half, z0, z1):
    """Ray / box (yaw about z, z from z0 to z1): distance and outward normal (field frame)."""
    c, s = math.cos(yaw), math.sin(yaw)
    o = C - np.array([center[0], center[1], 0.0])
    ox, oy = c * o[0] + s * o[1], -s * o[0] + c * o[1]
    dx, dy = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    dz = d[:, 2]
    lo = np.array([-half[0], -half[1], z0])
    hi = np.array([half[0], half[1], z1])
    tn = np.full(len(d), -np.inf)
    tf = np.full(len(d), np.inf)
    axis = np.zeros(len(d), int)
    sign = np.zeros(len(d))
    with np.errstate(divide="ignore", invalid="ignore"):
        for k, (oo, dd) in enumerate(((ox, dx), (oy, dy), (o[2], dz))):
            t1 = (lo[k] - oo) / dd
            t2 = (hi[k] - oo) / dd
            a = np.minimum(t1, t2)
            b = np.maximum(t1, t2)
            a = np.where(np.isnan(a), -np.inf, a)
            b = np.where(np.isnan(b), np.inf, b)
            upd = a > tn
            axis = np.where(upd, k, axis)
            sign = np.where(upd, np.where(dd > 0, -1.0, 1.0), sign)
            tn = np.maximum(tn, a)
            tf = np.minimum(tf, b)
    hit = (tn <= tf) & (tn > 0)
    t = np.where(hit, tn, np.inf)
    nl = np.zeros((len(d), 3))
    nl[np.arange(len(d)), axis] = sign
    n = np.column_stack([c * nl[:, 0] - s * nl[:, 1], s * nl[:, 0] + c * nl[:, 1], nl[:, 2]])
    return t, n, (ox, oy, dx, dy)


def _hit_sphere(C, d, center, r):
    o = C - center
    a = (d * d).sum(1)
    b = 2 * (d @ o)
    c = o @ o - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    t = np.where((disc > 0) & (t > 0), t, np.inf)
    p = C + d * np.where(np.isfinite(t), t, 0)[:, None]
    return t, (p - center) / r


def _hit_cylinder(C, d, center, r, h):
    ox, oy = C[0] - center[0], C[1] - center[1]
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (ox * d[:, 0] + oy * d[:, 1])
    c = ox * ox + oy * oy - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        ts = (-b - np.sqrt(disc)) / (2 * a)
    z = C[2] + ts * d[:, 2]
    ts = np.where((disc > 0) & (ts > 0) & (z >= 0) & (z <= h), ts, np.inf)
    tt = _hit_plane_z(C, d, h)
    px = C[0] + np.where(np.isfinite(tt), tt, 0) * d[:, 0] - center[0]
    py = C[1] + np.where(np.isfinite(tt), tt, 0) * d[:, 1] - center[1]
    tt = np.where(px * px + py * py <= r * r, tt, np.inf)
    top = tt < ts
    t = np.minimum(ts, tt)
    p = C + d * np.where(np.isfinite(t), t, 0)[:, None]
    n = np.column_stack([(p[:, 0] - center[0]) / r, (p[:, 1] - center[1]) / r, np.zeros(len(d))])
    n[top] = [0, 0, 1]
    return t, n, p[:, 2], top


def _shade(base, n):
    lam = np.clip(n @ LIGHT, 0, 1)
    return np.asarray(base, float)[None, :] * (0.55 + 0.45 * lam)[:, None] if np.ndim(base) == 1 \
        else base * (0.55 + 0.45 * lam)[:, None]


def _on_line(p: np.ndarray, fld: Field) -> np.ndarray:
    """Which ground points (N, 2) mm lie on a painted line (within half a line width of its centre)."""
    hw = fld.line_width / 2
    on = np.zeros(len(p), bool)
    x, y = p[:, 0], p[:, 1]
    for s in fld.lines:
        a, b = s.start, s.end
        if abs(a[1] - b[1]) < 1e-9 or abs(a[0] - b[0]) < 1e-9:
            # axis-aligned lines end at other lines, so their rectangle is enough
            lo, hi = np.minimum(a, b) - hw, np.maximum(a, b) + hw
            on |= (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])
        else:
            ab = b - a
            tt = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
            on |= np.hypot(x - a[0] - tt * ab[0], y - a[1] - tt * ab[1]) <= hw
    for arc in fld.arcs:
        near = (np.abs(x - arc.center[0]) <= arc.radius + hw) & (np.abs(y - arc.center[1]) <= arc.radius + hw)
        idx = np.nonzero(near)[0]
        r = np.hypot(x[idx] - arc.center[0], y[idx] - arc.center[1])
        on[idx[np.abs(r - arc.radius) <= hw]] = True
    return on


# ----------------------------------------------------------------------------- scenes

@dataclass
class RobotState:
    id: str
    team: str
    x: float
    y: float
    theta: float

    def to_json(self) -> dict:
        return {"id": self.id, "team": self.team, "x": self.x, "y": self.y, "theta": self.theta}


@dataclass
class SceneState:
    robots: list[RobotState] = field(default_factory=list)
    ball: tuple[float, float] | None = None

    def truth(self) -> dict:
        return {"robots": [r.to_json() for r in self.robots],
                "ball": None if self.ball is None else [float(self.ball[0]), float(self.ball[1])]}


class OverheadRenderer:
    """Renders frames of one camera; the static field is ray-cast once and reused for every frame."""

    def __init__(self, cam: OverheadCamera, fld: Field | None = None, ss: int = 3, seed: int = 0,
                 robot_height: float = ROBOT_HEIGHT):
        self.cam = cam
        self.fld = fld or load_field()
        self.ss = ss
        self.robot_height = robot_height
        self.rng = np.random.default_rng(seed)
        W, H = cam.lens.size
        self.W, self.H = W, H
        self.rays = RayGrid(cam.lens).rays(ss) @ cam.T_field_camera[:3, :3].T
        self.C = cam.center.astype(float)
        self.static_rgb, self.static_t = self._render_static()
        # slow illumination changes over the image (vignetting and an off-centre lamp)
        u, v = np.meshgrid((np.arange(W) - W / 2) / W, (np.arange(H) - H / 2) / W)
        lamp = self.rng.uniform(-0.3, 0.3, 2)
        self.gain = (1.0 - self.rng.uniform(0.05, 0.2) * (u ** 2 + v ** 2) * 2
                     - 0.08 * ((u - lamp[0]) ** 2 + (v - lamp[1]) ** 2)).astype(np.float32)
        self.white_balance = self.rng.uniform(0.95, 1.05, 3).astype(np.float32)
        self.exposure = float(self.rng.uniform(0.9, 1.08))

    def _render_static(self):
        d, C, fld, ss = self.rays, self.C, self.fld, self.ss
        t = _hit_plane_z(C, d, 0.0)
        p = C[None, :2] + d[:, :2] * np.where(np.isfinite(t), t, 0)[:, None]
        hx, hy = fld.carpet_half_extent
        on = (np.abs(p[:, 0]) <= hx) & (np.abs(p[:, 1]) <= hy)
        rgb = np.where(on[:, None], np.array(COLORS["carpet"]), np.array(COLORS["floor"]))
        # a little carpet texture, so the field is not flat colour
        tex = 1 + 0.04 * np.sin(p[:, 0] * 0.013 + np.cos(p[:, 1] * 0.011)) * np.cos(p[:, 1] * 0.017)
        rgb = rgb * tex[:, None]
        rgb[_on_line(p, fld)] = COLORS["line"]
        rgb = (rgb * (0.55 + 0.45 * LIGHT[2])).astype(np.float32)
        rgb = rgb.reshape(self.H * ss, self.W * ss, 3)
        t = t.reshape(self.H * ss, self.W * ss)
        rays = d.reshape(self.H * ss, self.W * ss, 3)
        for g in fld.goals:
            mc = np.asarray(g["mouth_center"], float)
            inward = np.asarray(g["inward"], float)
            ctr = mc + inward * fld.goal_depth / 2
            half = (fld.goal_depth / 2, fld.goal_width / 2)
            pts = np.array([[ctr[0] + sx * half[0], ctr[1] + sy * half[1], z] for sx in (-1, 1) for sy in (-1, 1)
                            for z in (0, fld.goal_height)])
            col = np.array(COLORS[g["color"]])

            def goal_hit(dd, ctr=ctr, half=half, col=col):
                tb, nb, _ = _hit_box(C, dd, ctr, 0.0, half, 0.0, fld.goal_height)
                return tb, _shade(col, nb)

            self._composite(rgb, t, rays, pts, goal_hit)
        for bc in fld.beacons:
            pos = np.asarray(bc["position"], float)
            r, hgt = fld.beacon_diameter / 2, fld.beacon_height
            pts = np.array([[pos[0] + sx * r, pos[1] + sy * r, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0, hgt)])
            bands = list(bc["bands"])

            def beacon_hit(dd, pos=pos, r=r, hgt=hgt, bands=bands):
                tb, nb, z, _ = _hit_cylinder(C, dd, pos, r, hgt)
                col = np.where((z >= hgt * 0.75)[:, None], np.array(COLORS[bands[0]]),
                               np.where((z >= hgt * 0.5)[:, None], np.array(COLORS[bands[1]]),
                                        np.array(COLORS["white"])))
                return tb, _shade(col, nb)

            self._composite(rgb, t, rays, pts, beacon_hit)
        return rgb, t

    def _region(self, pts: np.ndarray, margin: int = 3):
        """Pixel block [u0, u1) x [v0, v1) that holds the image of the points, or None."""
        uv = self.cam.project(pts)
        u0 = int(max(0, math.floor(uv[:, 0].min()) - margin))
        u1 = int(min(self.W, math.ceil(uv[:, 0].max()) + margin + 1))
        v0 = int(max(0, math.floor(uv[:, 1].min()) - margin))
        v1 = int(min(self.H, math.ceil(uv[:, 1].max()) + margin + 1))
        return (u0, u1, v0, v1) if u1 > u0 and v1 > v0 else None

    def _composite(self, rgb, tmap, rays, pts, hit) -> None:
        """Ray-cast one object over the samples of its image region and keep its nearer hits."""
        reg = self._region(pts)
        if reg is None:
            return
        ss = self.ss
        u0, u1, v0, v1 = reg
        sl = (slice(v0 * ss, v1 * ss), slice(u0 * ss, u1 * ss))
        d = rays[sl].reshape(-1, 3)
        tb, col = hit(d)
        old_t = tmap[sl].reshape(-1)
        m = tb < old_t
        if not m.any():
            return
        blk = rgb[sl].reshape(-1, 3)
        blk[m] = col[m]
        rgb[sl] = blk.reshape(rgb[sl].shape)
        old_t[m] = tb[m]
        tmap[sl] = old_t.reshape(tmap[sl].shape)

    def render(self, state: SceneState, noise: float = 2.0) -> np.ndarray:
        """One frame (H x W x 3 uint8, RGB) of the scene."""
        ss = self.ss
        rgb = self.static_rgb.copy()
        tmap = self.static_t.copy()
        rays = self.rays.reshape(self.H * ss, self.W * ss, 3)
        hl, hw, h = ROBOT_LENGTH / 2, ROBOT_WIDTH / 2, self.robot_height
        C = self.C
        for r in state.robots:
            pts = np.array([[r.x + sx * 200, r.y + sy * 200, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0, h)])

            def robot_hit(d, r=r):
                tb, nb, (ox, oy, dx, dy) = _hit_box(C, d, (r.x, r.y), r.theta, (hl, hw), 0.0, h)
                col = np.tile(np.array(COLORS["body"]), (len(d), 1))
                top = nb[:, 2] > 0.5
                # local coordinates of the top-face hit: the uniform covers the top, the marker sits ahead
                with np.errstate(invalid="ignore"):
                    lx = np.where(np.isfinite(tb), ox + tb * dx, 0)
                    ly = np.where(np.isfinite(tb), oy + tb * dy, 0)
                col[top] = COLORS[r.team]
                col[top & ((lx - MARKER_OFFSET) ** 2 + ly ** 2 <= MARKER_RADIUS ** 2)] = COLORS["marker"]
                return tb, _shade(col, nb)

            self._composite(rgb, tmap, rays, pts, robot_hit)
        if state.ball is not None:
            rad = self.fld.ball_diameter / 2
            ctr = np.array([state.ball[0], state.ball[1], rad])
            pts = ctr + np.array([[sx * rad, sy * rad, sz * rad] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])

            def ball_hit(d):
                tb, nb = _hit_sphere(C, d, ctr, rad)
                return tb, _shade(np.array(COLORS["ball"]), nb)

            self._composite(rgb, tmap, rays, pts, ball_hit)
        img = _downsample(rgb, ss)
        img = img * self.gain[..., None] * self.white_balance * self.exposure
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.5)
        img = img * 255 + self.rng.normal(0, noise, img.shape)
        return np.clip(np.round(img), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- motion

def random_scene(rng: np.random.Generator, n_robots: int, fld: Field | None = None) -> SceneState:
    fld = fld or load_field()
    robots = []
    teams = ["red", "blue"]
    pts = []
    for k in range(n_robots):
        for _ in range(100):
            x, y = rng.uniform(-fld.length / 2 + 250, fld.length / 2 - 250), rng.uniform(-fld.width / 2 + 250,
                                                                                         fld.width / 2 - 250)
            if all(math.hypot(x - a, y - b) > 450 for a, b in pts):
                break
        pts.append((x, y))
        team = teams[k % 2]
        robots.append(RobotState(f"{team}_{k // 2 + 1}", team, x, y, rng.uniform(-math.pi, math.pi)))
    for _ in range(100):
        bx, by = rng.uniform(-fld.length / 2 + 100, fld.length / 2 - 100), rng.uniform(-fld.width / 2 + 100,
                                                                                       fld.width / 2 - 100)
        if all(math.hypot(bx - a, by - b) > 260 for a, b in pts):
            break
    return SceneState(robots, (bx, by))


def simulate(rng: np.random.Generator, n_frames: int, fps: float, n_robots: int,
             fld: Field | None = None) -> list[SceneState]:
    """A short game-like sequence: robots walk and turn, the ball rolls and is kicked now and then."""
    fld = fld or load_field()
    dt = 1.0 / fps
    s0 = random_scene(rng, n_robots, fld)
    robots = [RobotState(**vars(r)) for r in s0.robots]
    speed = rng.uniform(120, 280, len(robots))
    turn = rng.uniform(-0.6, 0.6, len(robots))
    bx, by = s0.ball
    bv = rng.normal(0, 300, 2)
    out = []
    lim_x, lim_y = fld.length / 2 - 200, fld.width / 2 - 200
    for _ in range(n_frames):
        out.append(SceneState([RobotState(**vars(r)) for r in robots], (bx, by)))
        for k, r in enumerate(robots):
            turn[k] = np.clip(turn[k] + rng.normal(0, 0.3) * dt * 5, -1.2, 1.2)
            # steer back into the field near its edges
            if abs(r.x) > lim_x - 300 or abs(r.y) > lim_y - 300:
                want = math.atan2(-r.y, -r.x)
                err = (want - r.theta + math.pi) % (2 * math.pi) - math.pi
                turn[k] = np.clip(2.0 * err, -1.5, 1.5)
            r.theta = (r.theta + turn[k] * dt + math.pi) % (2 * math.pi) - math.pi
            r.x = float(np.clip(r.x + speed[k] * math.cos(r.theta) * dt, -lim_x, lim_x))
            r.y = float(np.clip(r.y + speed[k] * math.sin(r.theta) * dt, -lim_y, lim_y))
        bv *= math.exp(-0.8 * dt)
        if rng.random() < 0.03:
            bv = rng.normal(0, 700, 2)
        bx, by = bx + bv[0] * dt, by + bv[1] * dt
        if abs(bx) > fld.length / 2 - 50:
            bv[0] = -bv[0]
            bx = float(np.clip(bx, -fld.length / 2 + 50, fld.length / 2 - 50))
        if abs(by) > fld.width / 2 - 50:
            bv[1] = -bv[1]
            by = float(np.clip(by, -fld.width / 2 + 50, fld.width / 2 - 50))
    return out


def field_landmarks(fld: Field | None = None) -> np.ndarray:
    """Field points (N, 2) mm a person would click for the alignment: every corner of the lines."""
    fld = fld or load_field()
    return np.array([c.point for c in fld.corners], float)


# ----------------------------------------------------------------------------- boards

def board_texture(board: Board, px_per_mm: float):
    """Board texture (grey, float 0..1) and the mm -> texture-pixel scale; plus the board's extent
    (x0, x1, y0, y1) mm in board coordinates, quiet zone included."""
    s = board.square_mm
    if board.type == "chessboard":
        c, r = board.squares_size
        x0, y0 = -s, -s  # the first inner corner is the origin
        w, h = c * s, r * s
        n = int(round(w * px_per_mm)), int(round(h * px_per_mm))
        X = (np.arange(n[0]) + 0.5) / px_per_mm + x0
        Y = (np.arange(n[1]) + 0.5) / px_per_mm + y0
        tex = ((np.floor((X[None, :] - x0) / s) + np.floor((Y[:, None] - y0) / s)) % 2 == 1).astype(np.float32)
    else:
        cb = board.charuco()
        c, r = board.squares_size
        x0, y0 = 0.0, 0.0
        w, h = c * s, r * s
        n = int(round(w * px_per_mm)), int(round(h * px_per_mm))
        tex = cb.generateImage(n, marginSize=0, borderBits=1).astype(np.float32) / 255.0
    return tex, (x0, y0), (x0 - s, x0 + w + s, y0 - s, y0 + h + s)


def _lookup(tex: np.ndarray, tx: np.ndarray, ty: np.ndarray) -> np.ndarray:
    """Bilinear texture lookup at many points (cv2.remap limits a map's side to 32767)."""
    n = len(tx)
    w = 4096
    pad = (-n) % w
    mx = np.concatenate([tx, np.zeros(pad, np.float32)]).reshape(-1, w)
    my = np.concatenate([ty, np.zeros(pad, np.float32)]).reshape(-1, w)
    out = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=1.0)
    return out.ravel()[:n]


class BoardRenderer:
    """Renders a planar board at random poses through a known lens (board images for calibration)."""

    def __init__(self, lens: Lens, board: Board, seed: int = 0, ss: int = 4):
        self.lens, self.board, self.ss = lens, board, ss
        self.rng = np.random.default_rng(seed)
        self.ppm = max(4.0, 12.0 / board.square_mm * 8)
        self.tex, self.origin, self.extent = board_texture(board, self.ppm)
        self.grid = RayGrid(lens)

    def random_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """R (board -> camera) and t (mm): the board fills a fair part of the image, anywhere in it,
        tilted 10-40 degrees, always whole in view."""
        L, rng = self.lens, self.rng
        x0, x1, y0, y1 = self.extent
        ctr = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        outline = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float)
        size = max(x1 - x0, y1 - y0)
        for _ in range(500):
            target = np.array([rng.uniform(0.1, 0.9) * L.width, rng.uniform(0.1, 0.9) * L.height])
            ray = L.rays(target[None])[0]
            ray /= np.linalg.norm(ray)
            frac = rng.uniform(0.35, 0.7)
            dist = size * L.K[0, 0] / (frac * L.width)
            # tilted 10 to 40 degrees about a random axis in the board's plane, turned up to 30 degrees
            ax = rng.uniform(0, 2 * math.pi)
            tilt = rng.uniform(0.17, 0.7)
            R = _rot("z", rng.uniform(-0.5, 0.5)) @ _rot("z", ax) @ _rot("x", tilt) @ _rot("z", -ax)
            t = ray * dist - R @ ctr
            pc = outline @ R.T + t
            if np.any(pc[:, 2] < 50):
                continue
            # the board must face the camera
            if (R[:, 2] @ (R @ ctr + t)) <= 0:
                continue
            uv = L.project(pc)
            if uv[:, 0].min() > 3 and uv[:, 0].max() < L.width - 4 and uv[:, 1].min() > 3 and uv[:, 1].max() < L.height - 4:
                return R, t
        raise RuntimeError("could not place the board in view")

    def render(self, R: np.ndarray, t: np.ndarray, noise: float = 1.5) -> np.ndarray:
        """An RGB image (H x W x 3 uint8) of the board at pose (R, t)."""
        L, ss, rng = self.lens, self.ss, self.rng
        W, H = L.size
        u, v = np.meshgrid(np.arange(W) / W, np.arange(H) / H)
        base = rng.uniform(0.25, 0.55)
        bg = base + 0.12 * np.sin(u * rng.uniform(3, 9) + rng.uniform(0, 6)) * np.cos(v * rng.uniform(2, 7))
        img = np.repeat(bg[..., None], 3, axis=2) * rng.uniform(0.9, 1.1, 3)
        x0, x1, y0, y1 = self.extent
        outline = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float)
        uv = L.project(outline @ R.T + t)
        u0, u1 = int(max(0, uv[:, 0].min() - 3)), int(min(W, uv[:, 0].max() + 4))
        v0, v1 = int(max(0, uv[:, 1].min() - 3)), int(min(H, uv[:, 1].max() + 4))
        d = self.grid.rays(ss, u0, v0, u1, v1)
        # ray / plane: the board plane is z_b = 0, i.e. n . (p - t) = 0 with n = R[:, 2]
        nrm = R[:, 2]
        s = (nrm @ t) / (d @ nrm)
        pb = (d * s[:, None] - t) @ R  # board coordinates
        inside = (s > 0) & (pb[:, 0] >= x0) & (pb[:, 0] <= x1) & (pb[:, 1] >= y0) & (pb[:, 1] <= y1)
        tx = ((pb[:, 0] - self.origin[0]) * self.ppm - 0.5).astype(np.float32)
        ty = ((pb[:, 1] - self.origin[1]) * self.ppm - 0.5).astype(np.float32)
        val = _lookup(self.tex, tx, ty)
        paper = 0.05 + 0.85 * val * (0.9 + 0.1 * abs(nrm[2]))
        region = img[v0:v1, u0:u1]
        bgs = np.repeat(np.repeat(region, ss, axis=0), ss, axis=1).reshape(-1, 3)
        bgs[inside] = paper[inside, None]
        region[:] = _downsample(bgs.reshape((v1 - v0) * ss, (u1 - u0) * ss, 3), ss)
        img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.5)
        img = img * 255 + rng.normal(0, noise, img.shape)
        return np.clip(np.round(img), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- a whole synthetic set

TRUTH_FORMAT = "cmdash-overhead-truth/1"
DEFAULT_BOARDS = {
    "chessboard": {"type": "chessboard", "inner_corners": [9, 6], "square_mm": 40.0},
    "charuco": {"type": "charuco", "squares": [7, 9], "square_mm": 30.0, "marker_mm": 22.0,
                "dictionary": "DICT_4X4_50"},
}


def _estimates(rng: np.random.Generator, states: list[SceneState], names: list[str], n_robots: int = 2) -> dict:
    """What the robots might have believed: their poses and the ball, off by an amount their
    covariance explains (so the drawn ellipses mean something)."""
    frames = []
    for st, name in zip(states, names):
        robots = []
        for r in st.robots[:n_robots]:
            sx, sy, st_ = rng.uniform(40, 160), rng.uniform(40, 160), rng.uniform(0.05, 0.25)
            rho = rng.uniform(-0.5, 0.5)
            cov = np.array([[sx * sx, rho * sx * sy, 0], [rho * sx * sy, sy * sy, 0], [0, 0, st_ * st_]])
            pose = np.array([r.x, r.y, r.theta]) + rng.multivariate_normal(np.zeros(3), cov)
            rec = {"id": r.id, "pose": pose.tolist(), "covariance": cov.tolist(),
                   "head_pan": float(rng.uniform(-0.6, 0.6))}
            if st.ball is not None:
                sb = rng.uniform(30, 120)
                rec["ball"] = (np.asarray(st.ball) + rng.normal(0, sb, 2)).tolist()
                rec["ball_covariance"] = [[sb * sb, 0.0], [0.0, sb * sb]]
            robots.append(rec)
        frames.append({"image": name, "robots": robots})
    return {"format": "cmdash-estimates/1", "frames": frames}


def clean_warmup(seed: int):
    """A warm-up from the odometry simulator with a perfect camera: the robot's true (swaying) path.

    Returns (Warmup, hidden robot truth dict)."""
    from .warmup import RobotTruth, simulate_warmup

    truth = RobotTruth.draw(seed)
    truth.camera = {"hz": 30.0, "sigma_mm": 0.0, "sigma_rad": 0.0, "dropout": 0.0, "burst_per_run": 0.0,
                    "outlier": 0.0}
    w, t = simulate_warmup(seed, truth, repeats=1)
    return w, t.to_json()


def keep_on_field(warmup, fld: Field | None = None, margin: float = 300.0):
    """A copy of the warm-up with each run's path moved (not turned) so that it stays on the field of
    play, `margin` mm inside the lines, as a warm-up behaviour would: the odometry simulator starts
    runs anywhere, and a path into a beacon would hide the robot from the camera at its rest pose."""
    import copy

    fld = fld or load_field()
    w = copy.deepcopy(warmup)
    lim = np.array([fld.length / 2 - margin, fld.width / 2 - margin])
    for run in w.runs:
        tr = np.array(run.truth, float)
        lo, hi = tr[:, 1:3].min(axis=0), tr[:, 1:3].max(axis=0)
        shift = np.zeros(2)
        for a in range(2):
            if hi[a] - lo[a] > 2 * lim[a]:
                shift[a] = -(lo[a] + hi[a]) / 2
            elif hi[a] > lim[a]:
                shift[a] = lim[a] - hi[a]
            elif lo[a] < -lim[a]:
                shift[a] = -lim[a] - lo[a]
        tr[:, 1:3] += shift
        run.truth = tr
    return w


def warmup_states(warmup, fps: float, team: str = "red") -> list[tuple[int, float, SceneState]]:
    """(run, t, scene) at `fps` along each run's truth, interpolated; one robot, no ball."""
    out = []
    for k, run in enumerate(warmup.runs):
        tr = np.asarray(run.truth, float)
        t0, t1 = tr[0, 0], tr[-1, 0]
        th = np.unwrap(tr[:, 3])
        for t in np.arange(t0, t1 + 1e-9, 1.0 / fps):
            x = float(np.interp(t, tr[:, 0], tr[:, 1]))
            y = float(np.interp(t, tr[:, 0], tr[:, 2]))
            a = float(np.interp(t, tr[:, 0], th))
            a = (a + math.pi) % (2 * math.pi) - math.pi
            out.append((k, float(t), SceneState([RobotState(f"{team}_1", team, x, y, a)], None)))
    return out


def write_overhead_set(out, frames: int = 30, fps: float = 10.0, robots: int = 4, boards: int = 15,
                       board_type: str = "chessboard", model: str = "standard", width: int = 640,
                       height: int = 480, seed: int = 0, warmup=None, warmup_fps: float = 10.0,
                       warmup_truth: dict | None = None, ss: int = 3, progress=None, force: bool = False) -> dict:
    """Render a whole synthetic overhead set into the folder `out` (written atomically):

        truth.json             the true lens and pose (cmdash-overhead-truth/1)
        intrinsics_truth.json  the true lens as an OVERHEAD.json (cmdash-overhead-intrinsics/1)
        board.json, boards/    the calibration board and its images
        frames/                the overhead frames and frames.json (times, truth per frame)
        points.json            the field's corners as a person would click them (raw pixels)
        estimates.json         robot estimates to overlay (cmdash-estimates/1)
        warmup.json            with `warmup`: the runs the frames show, each path moved onto the field
                               (keep_on_field), and warmup.truth.json (the robot's hidden parameters)
    """
    from pathlib import Path

    from ..io.atomic import atomic_dir, write_json
    from ..overhead.board import board_from_dict
    from ..overhead.intrinsics import Intrinsics

    rng = np.random.default_rng(seed)
    fld = load_field()
    cam = random_overhead_camera(rng, model, width, height, fld)
    board = board_from_dict(DEFAULT_BOARDS[board_type])
    intr = Intrinsics(cam.lens, cam.lens.undistorted_matrix(1.0))
    with atomic_dir(out, force) as tmp:
        tmp = Path(tmp)
        write_json(tmp / "truth.json", {"format": TRUTH_FORMAT, "seed": seed, "model": model,
                                        "intrinsics": intr.to_json(), "T_field_camera": cam.T_field_camera,
                                        "camera_center": cam.center, "robot_height": ROBOT_HEIGHT,
                                        "ball_diameter": fld.ball_diameter, "marker_color": "yellow",
                                        "robot_size": [ROBOT_LENGTH, ROBOT_WIDTH]})
        write_json(tmp / "intrinsics_truth.json", intr.to_json())
        write_json(tmp / "board.json", board.to_json())
        (tmp / "boards").mkdir()
        br = BoardRenderer(cam.lens, board, seed=seed + 1)
        for k in (progress(range(boards), "boards") if progress and boards else range(boards)):
            R, t = br.random_pose()
            cv2.imwrite(str(tmp / "boards" / f"board_{k:03d}.png"), br.render(R, t)[..., ::-1])
        # the clicked points: every field corner, with a person's half-pixel of clicking error
        lm = field_landmarks(fld)
        uv = cam.project(np.column_stack([lm, np.zeros(len(lm))])) + rng.normal(0, 0.5, (len(lm), 2))
        write_json(tmp / "points.json", {"image_points": uv, "field_points": lm, "view": "raw",
                                         "image": "frames/" + "000000.png"})
        renderer = OverheadRenderer(cam, fld, ss=ss, seed=seed + 2)
        fdir = tmp / "frames"
        fdir.mkdir()
        if warmup is not None:
            warmup = keep_on_field(warmup, fld)
            seq = warmup_states(warmup, warmup_fps)
        else:
            seq = [(None, k / fps, s) for k, s in enumerate(simulate(rng, frames, fps, robots, fld))]
        entries = []
        names = []
        it = progress(seq, "frames") if progress else seq
        for k, (run, t, st) in enumerate(it):
            name = f"{k:06d}.png"
            cv2.imwrite(str(fdir / name), renderer.render(st)[..., ::-1])
            e = {"image": name, "t": round(t, 6)}
            if run is not None:
                e["run"] = run
            e["truth"] = st.truth()
            entries.append(e)
            names.append(name)
        write_json(fdir / "frames.json", {"format": "cmdash-overhead-frames/1", "frames": entries})
        write_json(tmp / "estimates.json", _estimates(rng, [s for _, _, s in seq], names))
        if warmup is not None:
            from ..io.warmup import write_warmup

            write_warmup(tmp / "warmup.json", warmup, force=True)
            if warmup_truth is not None:
                write_json(tmp / "warmup.truth.json", {"format": "cmdash-warmup-truth/1", **warmup_truth})
    return {"out": str(out), "model": model, "image_size": [width, height], "boards": boards,
            "board": board.type, "frames": len(seq), "camera_center": cam.center.tolist(),
            "focal_px": [float(cam.lens.K[0, 0]), float(cam.lens.K[1, 1])],
            "warmup_runs": None if warmup is None else len(warmup.runs)}
