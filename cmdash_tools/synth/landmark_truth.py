"""The truth of a rendered frame's goals and beacons (docs/formats.md "Truth and detections";
rules in docs/synth.md, "Truth").

- `goals`: each goal of which some pixel's centre ray sees a wall. `posts`: its posts whose front
  end is in view: the foot of the front face's centre line (the post's point, the middle of a side
  wall's front face at the carpet, `Field.goal_posts`) or of one of the face's two vertical edges
  in the image and not hidden (from behind the goal line the face is hidden, its edge with the outer
  face is not); `image` the point's projection, `robot` its ground point. *extra*: `side` ("left":
  the post at the goal's larger field y), `visible_fraction` (the largest, over those three vertical
  lines, of the share of 13 points from 0 to 300 mm in the image and not hidden),
  `face_visible_fraction` (that share for the centre line alone, 0 where its foot is not seen: the
  rule before issue 16's sixth session, kept to compare).
- `beacons`: each beacon some of whose band pixels are seen. `bands` top first; `image` the
  projection of the axis point 300 mm up (the band border), `robot` the ground point under the
  axis. *extra*: `visible_fraction` = the smaller of the two bands' visible shares (pixel centres
  whose ray meets the band, inside the image and not hidden, over all pixel centres whose ray meets
  it, inside the image or not), `band_pixels` (visible pixels of each band, top first),
  `base_visible` (the same share for the white base), `field` (the beacon's field position).

Hidden: something (robot, ball, goal, beacon) is nearer on the ray than the point, by more than
POINT_TOL_MM (the point lies on a wall itself, so the wall's own face must not hide it).
"""

from __future__ import annotations

import math

import numpy as np

from .scene import OBJ_BEACON, OBJ_GOAL, beacon_hit, beacon_part

POINT_TOL_MM = 5.0
POST_SAMPLES = 13


class LandmarkTruth:
    """Goal and beacon truth of one frame, from a truth.FrameTruth's scene, camera and pose."""

    def __init__(self, ft):
        self.ft = ft
        self.field = ft.field
        self.cam = ft.cam

    def _in_image(self, uv: np.ndarray, front: np.ndarray) -> np.ndarray:
        W, H = self.cam.width, self.cam.height
        return front & (uv[:, 0] >= -0.5) & (uv[:, 0] <= W - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= H - 0.5)

    def _unhidden(self, p_field3: np.ndarray) -> np.ndarray:
        """Which field-frame 3-D points (N, 3) nothing hides from the camera (ground excluded)."""
        o = self.ft.o_field
        D = p_field3 - o
        hits = self.ft.scene.cast(o, D, ground=False)
        return hits.t >= 1.0 - POINT_TOL_MM / np.maximum(np.linalg.norm(D, axis=1), 1.0)

    def _seen(self, p_field3: np.ndarray) -> np.ndarray:
        pr = self.ft.to_robot(p_field3[:, :2])
        uv, front = self.cam.project(np.column_stack([pr, p_field3[:, 2]]))
        ok = self._in_image(uv, front)
        if ok.any():
            j = np.nonzero(ok)[0]
            ok[j] = self._unhidden(p_field3[j])
        return ok

    # --- goals
    def goals(self, render) -> list[dict]:
        from ..model.classes import CANONICAL_CLASSES

        out = []
        hz = np.linspace(0.0, self.field.goal_height, POST_SAMPLES)
        for g in self.field.goals:
            colour = g["color"]
            k = CANONICAL_CLASSES.index(colour) if colour in CANONICAL_CLASSES else -1
            if not np.any((render.centre_obj == OBJ_GOAL) & (render.mask == k)):
                continue
            posts = []
            inward = np.asarray(g.get("inward", [1.0, 0.0]), float)
            across = np.array([-inward[1], inward[0]]) * self.field.goal_wall / 2
            for side, p in zip(("left", "right"), self.field.goal_posts(g)):
                # The post is the side wall's front end: seen when its front face's centre line or
                # one of the face's two vertical edges is. From behind the goal line (the carpet
                # beside the goal) the face itself is hidden, but its edge with the outer face,
                # goal_wall / 2 from the post's point, shows where the wall ends.
                shares = []
                for q in (p, p - across, p + across):
                    if not self._seen(np.array([[q[0], q[1], 0.0]]))[0]:
                        shares.append(0.0)
                        continue
                    col = np.column_stack([np.full(POST_SAMPLES, q[0]), np.full(POST_SAMPLES, q[1]), hz])
                    shares.append(max(float(self._seen(col).mean()), 1e-3))
                frac = max(shares)
                if frac == 0.0:
                    continue
                pr = self.ft.to_robot(p)[0]
                uv, _ = self.cam.project(pr[None, :])
                posts.append({"image": uv[0].tolist(), "robot": pr.tolist(), "side": side,
                              "visible_fraction": round(frac, 3), "face_visible_fraction": round(shares[0], 3)})
            out.append({"color": colour, "posts": posts})
        return out

    # --- beacons
    def _silhouette(self, pos: np.ndarray):
        """Pixel centres (u, v) around the beacon's image (also outside the image) whose rays meet
        its cylinder, with the height (mm) and field point where they first do."""
        f = self.field
        R, H = f.beacon_diameter / 2, f.beacon_height
        pr = self.ft.to_robot(pos)[0]
        box = np.array([[pr[0] + sx * R, pr[1] + sy * R, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, H)])
        uv, front = self.cam.project(box)
        if not front.all():
            return None
        W, Hh = self.cam.width, self.cam.height
        u0, u1 = math.floor(uv[:, 0].min()) - 1, math.ceil(uv[:, 0].max()) + 1
        v0, v1 = math.floor(uv[:, 1].min()) - 1, math.ceil(uv[:, 1].max()) + 1
        # Only beacons near the image matter; a silhouette far off the image has no pixel in it.
        if u1 < 0 or v1 < 0 or u0 > W - 1 or v0 > Hh - 1 or (u1 - u0) * (v1 - v0) > 400_000:
            return None
        vv, uu = np.mgrid[v0:v1 + 1, u0:u1 + 1]
        uu, vv = uu.ravel().astype(float), vv.ravel().astype(float)
        rays_r = self.cam.rays(uu, vv)
        o_r = self.cam.T_robot_camera[:3, 3]
        t, ok, z = beacon_hit(o_r, rays_r, pr, R, H)
        p_r = o_r + np.where(ok, t, 0.0)[:, None] * rays_r
        p_f = np.column_stack([self.ft.to_field(p_r[:, :2]), p_r[:, 2]])
        return uu[ok], vv[ok], z[ok], p_f[ok]

    def beacons(self) -> list[dict]:
        f = self.field
        border = f.beacon_border_height
        out = []
        for b in f.beacons:
            pos = np.array(b["position"], float)
            sil = self._silhouette(pos)
            if sil is None:
                continue
            uu, vv, z, p_f = sil
            W, H = self.cam.width, self.cam.height
            inside = (uu >= 0) & (uu <= W - 1) & (vv >= 0) & (vv <= H - 1)
            seen = inside.copy()
            if seen.any():
                j = np.nonzero(seen)[0]
                o = self.ft.o_field
                D = p_f[j] - o
                hits = self.ft.scene.cast(o, D, ground=False)
                # The beacon itself is the nearest hit at t = 1; anything nearer hides it.
                near = hits.t >= 1.0 - POINT_TOL_MM / np.maximum(np.linalg.norm(D, axis=1), 1.0)
                seen[j] = near & (hits.obj == OBJ_BEACON)
            part = beacon_part(f, z)
            parts = [part == 0, part == 1, part == 2]
            shares = [float(seen[m].sum()) / max(int(m.sum()), 1) for m in parts]
            counts = [int(seen[m].sum()) for m in parts[:2]]
            if sum(counts) == 0:
                continue
            pr = self.ft.to_robot(pos)[0]
            uv, _ = self.cam.project(np.array([[pr[0], pr[1], border]]))
            out.append({"bands": list(b["bands"]), "image": uv[0].tolist(), "robot": pr.tolist(),
                        "visible_fraction": round(min(shares[0], shares[1]), 3), "band_pixels": counts,
                        "base_visible": round(shares[2], 3), "field": pos.tolist()})
        return out
