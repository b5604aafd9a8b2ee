"""The truth of a rendered frame, in the schema of docs/formats.md ("Truth and detections").

Every item is computed from the same Scene and camera the image was rendered with; image points
are the camera's projection of the robot-frame points, so `Camera.project(robot) == image` holds
exactly for lines, corners, the circle and the ball (at the ball's centre height), and
`Camera.ground_points(bottom centre of bbox) == robot` for robots.

Rules (documented in docs/synth.md):
- A ground point of a line (or corner, or circle) is *visible* when it is in front of the camera,
  its projection lies in [0, W-1] x [0, H-1], no object (robot, ball, goal, beacon) is nearer on
  its ray, and the 25 mm strip there is at least `min_width_px` (0.5) pixels wide in the image
  across the line's direction (a strip seen at grazing angles far away is not in the image).
- `lines`: each field line is sampled every 8 mm; every maximal run of visible samples is one
  segment (so an occluder splits a line into one segment per visible run), its ends refined by
  bisection to 0.01 mm; segments shorter than 3 px in the image are dropped. Extra keys: `name`
  (the field line), `width_px` (the strip's width in the image at each end).
- `corners`: every corner of the field whose point is visible across each of its arms (an X
  corner's arms are the halfway line and the circle's tangent). `heading` is converted to the robot
  frame, in (-pi, pi]. Extra key: `width_px` (narrowest arm).
- `center_circle`: when the centre spot is in front of the camera and at least 40% of the circle
  (72 samples) is visible; `heading` is the halfway line's direction in the robot frame, in [0, pi).
  Extra key: `visible_fraction`. Otherwise null.
- `robots`: a robot covering at least 12 pixels (a pixel is the robot's when most of its rays hit
  it); `bbox` bounds exactly those pixels. Extra keys: `pixels`, `truncated` (the box touches the
  image border, so `robot` may be nearer than the robot), `pose` (its true [x, y, theta] in the
  observer's robot frame).
- `ball`: when it covers at least 3 pixels. `image` is the projection of the sphere's centre,
  `radius_px` = fx * R / sqrt(D^2 - R^2) (D: camera to centre), `robot` the ball's ground position
  (its centre is R above it). Extra keys: `pixels`, `occluded` (something hides more than 10% of
  its silhouette in the image), `truncated` (the silhouette is cut by the image border). Else null.
- `goals`, `beacons`: synth/landmark_truth.py.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.camera import Camera
from ..model.field import Field
from .render import Render, field_from_robot
from .scene import OBJ_BALL, Scene

SAMPLE_MM = 8.0
MIN_WIDTH_PX = 0.5
MIN_SEGMENT_PX = 3.0
MIN_ROBOT_PIXELS = 12
MIN_BALL_PIXELS = 3
CIRCLE_SAMPLES = 72
CIRCLE_MIN_FRACTION = 0.4


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


_ARMS: dict[int, tuple[Field, list[np.ndarray]]] = {}


def corner_arms(fld: Field) -> list[np.ndarray]:
    """Per corner of `fld`, the field-frame unit directions (k, 2) of the lines through it (an X
    corner's: the halfway line and the circle's tangent). Cached per field object."""
    hit = _ARMS.get(id(fld))
    if hit is not None and hit[0] is fld:
        return hit[1]
    out = []
    for c in fld.corners:
        dirs, p = [], c.point
        for seg in fld.lines:
            ab = seg.end - seg.start
            t = float(np.clip((p - seg.start) @ ab / (ab @ ab), 0.0, 1.0))
            if np.linalg.norm(seg.start + t * ab - p) < 1.0:
                dirs.append(ab / np.linalg.norm(ab))
        for arc in fld.arcs:
            r = p - arc.center
            if abs(np.linalg.norm(r) - arc.radius) < 1.0:
                dirs.append(np.array([-r[1], r[0]]) / np.linalg.norm(r))
        out.append(np.array(dirs or [[1.0, 0.0]]))
    _ARMS[id(fld)] = (fld, out)
    return out


class FrameTruth:
    """Truth of one frame: the scene, the camera (with T_robot_camera) and the observer's pose."""

    def __init__(self, fld: Field, scene: Scene, camera: Camera, robot_pose, min_width_px: float = MIN_WIDTH_PX):
        self.field = fld
        self.scene = scene
        self.cam = camera
        self.pose = [float(v) for v in robot_pose]
        self.T_fr = field_from_robot(robot_pose)
        self.R_rf = self.T_fr[:2, :2].T
        self.o_field = (self.T_fr @ camera.T_robot_camera)[:3, 3]
        self.min_width = min_width_px
        self.hw = fld.line_width / 2

    # --- frames
    def to_robot(self, pf: np.ndarray) -> np.ndarray:
        """Field-frame ground points (N, 2) to the robot frame."""
        return (np.atleast_2d(pf) - self.T_fr[:2, 3]) @ self.R_rf.T

    def to_field(self, pr: np.ndarray) -> np.ndarray:
        return np.atleast_2d(pr) @ self.R_rf + self.T_fr[:2, 3]

    # --- visibility of ground points
    def width_px(self, pr: np.ndarray, dir_r: np.ndarray) -> np.ndarray:
        """Image width (px) of the line strip at robot-frame ground points pr (N, 2), running along
        unit directions dir_r (N, 2); 0 where the strip is not in front of the camera."""
        n = np.column_stack([-dir_r[:, 1], dir_r[:, 0]])
        a, fa = self.cam.project(pr + self.hw * n)
        b, fb = self.cam.project(pr - self.hw * n)
        c, fc = self.cam.project(pr + 2.0 * dir_r)
        d, fd = self.cam.project(pr - 2.0 * dir_r)
        e = c - d
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12)
        ab = a - b
        w = np.abs(e[:, 0] * ab[:, 1] - e[:, 1] * ab[:, 0])
        return np.where(fa & fb & fc & fd, w, 0.0)

    def visible(self, pr: np.ndarray, dir_r: np.ndarray | None = None) -> np.ndarray:
        """Which robot-frame ground points (N, 2) the image shows (see the module's rules)."""
        pr = np.atleast_2d(pr)
        W, H = self.cam.width, self.cam.height
        uv, front = self.cam.project(pr)
        ok = front & (uv[:, 0] >= 0) & (uv[:, 0] <= W - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= H - 1)
        if dir_r is not None and ok.any():
            j = np.nonzero(ok)[0]
            ok[j] = self.width_px(pr[j], dir_r[j]) >= self.min_width
        if ok.any():
            j = np.nonzero(ok)[0]
            pf = self.to_field(pr[j])
            D = np.column_stack([pf, np.zeros(len(j))]) - self.o_field
            hits = self.scene.cast(self.o_field, D, ground=False)
            tol = 1.0 / np.maximum(np.linalg.norm(D, axis=1), 1.0)
            ok[j] = hits.t >= 1.0 - tol
        return ok

    # --- items
    def lines(self) -> list[dict]:
        # All lines' samples in one visibility query, then all run ends bisected together.
        segs = []
        for seg in self.field.lines:
            a, b = self.to_robot(seg.start)[0], self.to_robot(seg.end)[0]
            L = float(np.linalg.norm(b - a))
            n = max(int(math.ceil(L / SAMPLE_MM)), 2)
            segs.append((seg.name, a, b, (b - a) / L, np.linspace(0.0, 1.0, n + 1)))
        pts = np.concatenate([a + s[:, None] * (b - a) for _, a, b, _, s in segs])
        dirs = np.concatenate([np.tile(d, (len(s), 1)) for _, _, _, d, s in segs])
        vis_all = self.visible(pts, dirs)
        runs, inside, outside, owner = [], [], [], []
        k0 = 0
        for li, (_, a, b, d, s) in enumerate(segs):
            vis = vis_all[k0:k0 + len(s)]
            k0 += len(s)
            if not vis.any():
                continue
            edges = np.diff(vis.astype(np.int8))
            starts = np.nonzero(edges == 1)[0]   # vis[i] False, vis[i+1] True
            ends = np.nonzero(edges == -1)[0]    # vis[i] True, vis[i+1] False
            # A run is (line, start: sample value or index of a boundary to refine, end: likewise).
            bs = [len(inside) + j for j in range(len(starts))]
            inside += list(s[starts + 1])
            outside += list(s[starts])
            be = [len(inside) + j for j in range(len(ends))]
            inside += list(s[ends])
            outside += list(s[ends + 1])
            owner += [li] * (len(starts) + len(ends))
            st = ([("v", s[0])] if vis[0] else []) + [("b", j) for j in bs]
            en = [("b", j) for j in be] + ([("v", s[-1])] if vis[-1] else [])
            runs += [(li, x, y) for x, y in zip(st, en)]
        inside, outside = np.array(inside, float), np.array(outside, float)
        if len(inside):
            A = np.array([segs[i][1] for i in owner])
            AB = np.array([segs[i][2] - segs[i][1] for i in owner])
            Dd = np.array([segs[i][3] for i in owner])
            for _ in range(12):
                mid = 0.5 * (inside + outside)
                ok = self.visible(A + mid[:, None] * AB, Dd)
                inside = np.where(ok, mid, inside)
                outside = np.where(ok, outside, mid)
        out = []
        for li, x, y in runs:
            name, a, b, d, _ = segs[li]
            s0 = x[1] if x[0] == "v" else inside[x[1]]
            s1 = y[1] if y[0] == "v" else inside[y[1]]
            p0, p1 = a + s0 * (b - a), a + s1 * (b - a)
            uv, _ = self.cam.project(np.array([p0, p1]))
            if np.linalg.norm(uv[1] - uv[0]) < MIN_SEGMENT_PX:
                continue
            w = self.width_px(np.array([p0, p1]), np.array([d, d]))
            out.append({"image": uv.tolist(), "robot": [p0.tolist(), p1.tolist()], "name": name,
                        "width_px": [round(float(v), 3) for v in w]})
        return out

    def corners(self) -> list[dict]:
        cs = self.field.corners
        arms = corner_arms(self.field)
        pr = self.to_robot(np.array([c.point for c in cs]))
        owner = np.concatenate([[k] * len(arms[k]) for k in range(len(cs))]).astype(int)
        dirs = np.concatenate([arms[k] for k in range(len(cs))]) @ self.R_rf.T
        ok = self.visible(pr[owner], dirs)
        width = self.width_px(pr[owner], dirs)
        out = []
        for k, c in enumerate(cs):
            if not ok[owner == k].all():
                continue
            uv, _ = self.cam.project(pr[k:k + 1])
            out.append({"type": c.type, "image": uv[0].tolist(), "robot": pr[k].tolist(),
                        "heading": float(_wrap(c.heading - self.pose[2])),
                        "width_px": round(float(width[owner == k].min()), 3)})
        return out

    def center_circle(self) -> dict | None:
        if not self.field.arcs:
            return None
        arc = self.field.arcs[0]
        cr = self.to_robot(arc.center)
        uv, front = self.cam.project(cr)
        if not front[0]:
            return None
        ang = np.linspace(0.0, 2 * np.pi, CIRCLE_SAMPLES, endpoint=False)
        pf = arc.center + arc.radius * np.column_stack([np.cos(ang), np.sin(ang)])
        tf = np.column_stack([-np.sin(ang), np.cos(ang)])
        frac = float(self.visible(self.to_robot(pf), tf @ self.R_rf.T).mean())
        if frac < CIRCLE_MIN_FRACTION:
            return None
        def through_centre(s):
            d, q = s.end - s.start, arc.center - s.start
            return abs(d[0] * q[1] - d[1] * q[0]) < 1e-6 * float(d @ d)

        halfway = [s for s in self.field.lines if through_centre(s)]
        hd = math.atan2(*(halfway[0].end - halfway[0].start)[::-1]) if halfway else math.pi / 2
        return {"image": uv[0].tolist(), "robot": cr[0].tolist(),
                "heading": float((hd - self.pose[2]) % math.pi), "visible_fraction": round(frac, 3)}

    def robots(self, render: Render) -> list[dict]:
        out = []
        W, H = self.cam.width, self.cam.height
        for i, r in enumerate(self.scene.robots):
            vs, us = np.nonzero(render.robot_map == i)
            if len(us) < MIN_ROBOT_PIXELS:
                continue
            u0, u1, v0, v1 = int(us.min()), int(us.max()), int(vs.min()), int(vs.max())
            g, hit = self.cam.ground_points(np.array([[(u0 + u1) / 2.0, float(v1)]]))
            if not hit[0]:
                continue
            pr = self.to_robot(np.array([r.x, r.y]))[0]
            out.append({"bbox": [u0, v0, u1, v1], "team": r.team, "distance": float(np.hypot(*g[0])),
                        "robot": g[0].tolist(), "pixels": int(len(us)),
                        "truncated": bool(u0 == 0 or v0 == 0 or u1 == W - 1 or v1 == H - 1),
                        "pose": [float(pr[0]), float(pr[1]), float(_wrap(r.theta - self.pose[2]))]})
        return out

    def ball(self, render: Render) -> dict | None:
        if self.scene.ball is None:
            return None
        npx = int(render.ball_pixels.sum())
        if npx < MIN_BALL_PIXELS:
            return None
        R = self.scene.ball_radius
        pr = self.to_robot(self.scene.ball[:2])[0]
        c3 = np.array([pr[0], pr[1], R])
        uv, front = self.cam.project(c3)
        t = self.cam.T_robot_camera[:3, 3]
        D = float(np.linalg.norm(c3 - t))
        radius = self.cam.fx * R / math.sqrt(max(D * D - R * R, 1e-9))
        # The silhouette through pixel centres with nothing else in the scene, against what is seen.
        W, H = self.cam.width, self.cam.height
        vv, uu = np.mgrid[0:H, 0:W]
        cam_dirs = np.stack([(uu.ravel() - self.cam.cx) / self.cam.fx, (vv.ravel() - self.cam.cy) / self.cam.fy,
                             np.ones(W * H)], axis=-1)
        rays = np.einsum("ij,kj->ik", cam_dirs, self.cam.T_robot_camera[:3, :3])
        oc = t - c3
        a = np.einsum("ij,ij->i", rays, rays)
        b = 2 * rays @ oc
        disc = b * b - 4 * a * (oc @ oc - R * R)
        tt = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
        sil = int(((disc >= 0) & (tt > 0)).sum())
        seen = int((render.centre_obj == OBJ_BALL).sum())
        # The whole disc: does it spill over the image border?
        trunc = bool(uv[0, 0] - radius < -0.5 or uv[0, 0] + radius > W - 0.5 or uv[0, 1] - radius < -0.5
                     or uv[0, 1] + radius > H - 0.5)
        return {"image": uv[0].tolist(), "radius_px": float(radius), "robot": pr.tolist(), "pixels": npx,
                "occluded": bool(seen < 0.9 * sil), "truncated": trunc}

    def all(self, render: Render) -> dict:
        from .landmark_truth import LandmarkTruth

        lm = LandmarkTruth(self)
        return {"lines": self.lines(), "corners": self.corners(), "center_circle": self.center_circle(),
                "robots": self.robots(render), "ball": self.ball(render), "goals": lm.goals(render),
                "beacons": lm.beacons()}
