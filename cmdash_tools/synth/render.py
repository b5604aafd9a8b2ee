"""The ray caster: every pixel's rays through the ERS-7 camera into a Scene, then the sensor.

`FieldRenderer.render` casts s x s rays per pixel (supersampling, s odd so one ray goes through the
pixel centre) and averages their shaded true colours; the class mask takes the class of the centre
ray when it covers a strict majority of the pixel's rays, and 0 ("not labelled") otherwise (mixed
border pixels).
`sensor` then turns true colours into what the camera delivers: a slight optical blur, the
report's chromatic distortion (chroma.model.distort), Gaussian sensor noise, rounding to uint8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..chroma.model import distort, pixel_radius
from ..model.camera import Camera
from .scene import MATERIAL_CLASS, MATERIAL_YUV, OBJ_BALL, OBJ_GROUND, OBJ_ROBOT0, Scene


@dataclass
class Render:
    """One rendered view. true_yuv: (H, W, 3) float true colours; mask: (H, W) uint8 class indices;
    robot_map: (H, W) int16, the scene's robot index seen through the pixel's centre when it covers
    most of the pixel's rays, else -1; ball_pixels: (H, W) bool, likewise for the ball; centre_obj:
    (H, W) object id seen through each pixel's centre."""

    true_yuv: np.ndarray
    mask: np.ndarray
    robot_map: np.ndarray
    ball_pixels: np.ndarray
    centre_obj: np.ndarray


def _rotate(d: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Directions (N, 3) rotated by R (rows d @ R.T); einsum, so no BLAS threads fight over 2 cores."""
    return np.einsum("ij,kj->ik", d.reshape(-1, 3), R)


def pose_inverse(T: np.ndarray) -> np.ndarray:
    R, t = T[:3, :3], T[:3, 3]
    Ti = np.eye(4)
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ t
    return Ti


def field_from_robot(robot_pose) -> np.ndarray:
    """T_field_robot (4x4) of a robot pose [x, y, theta] (mm, rad; field frame)."""
    x, y, th = (float(v) for v in robot_pose)
    c, s = np.cos(th), np.sin(th)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = [x, y]
    return T


def motion_kernel(length_px: float, angle: float) -> np.ndarray:
    """A normalised line kernel: the exposure's smear of `length_px` px along `angle` (rad from u)."""
    n = int(math.ceil(length_px)) | 1
    k = np.zeros((n + 2, n + 2), np.float64)
    c = (n + 1) / 2.0
    for t in np.linspace(-length_px / 2, length_px / 2, 8 * n):
        u, v = c + t * math.cos(angle), c + t * math.sin(angle)
        u0, v0 = int(math.floor(u)), int(math.floor(v))
        fu, fv = u - u0, v - v0
        k[v0, u0] += (1 - fu) * (1 - fv)
        k[v0, u0 + 1] += fu * (1 - fv)
        k[v0 + 1, u0] += (1 - fu) * fv
        k[v0 + 1, u0 + 1] += fu * fv
    return k / k.sum()


class FieldRenderer:
    """Renders Scenes through one camera's intrinsics at `supersample` x `supersample` rays a pixel."""

    def __init__(self, camera: Camera, supersample: int = 3):
        if supersample < 1 or supersample % 2 == 0:
            raise ValueError("supersample must be odd (1, 3, 5): one ray must pass through each pixel centre")
        self.camera = camera
        self.s = s = supersample
        W, H = camera.width, camera.height
        off = (np.arange(s) + 0.5) / s - 0.5
        # Ray order (v, u, sub-row, sub-column): a pixel's s*s rays are consecutive.
        V = np.arange(H)[:, None, None, None] + off[None, None, :, None] + np.zeros((1, W, 1, s))
        U = np.arange(W)[None, :, None, None] + off[None, None, None, :] + np.zeros((H, 1, s, 1))
        self._dirs_cam = np.stack([(U - camera.cx) / camera.fx, (V - camera.cy) / camera.fy,
                                   np.ones_like(U)], axis=-1).reshape(H * W, s * s, 3)
        vc, uc = np.mgrid[0:H, 0:W].astype(np.float64)
        self._centre_cam = np.stack([(uc - camera.cx) / camera.fx, (vc - camera.cy) / camera.fy,
                                     np.ones_like(uc)], axis=-1).reshape(-1, 3)
        # Largest angle between a pixel's centre ray and its other rays (a pixel spans at most 1/f rad).
        self._spread = 1.05 * math.sqrt(2.0) * (s - 1) / (2.0 * s) / min(camera.fx, camera.fy)
        self._radius = pixel_radius(W, H)

    def rays(self, T_field_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The camera centre and all sub-pixel ray directions (H*W*s*s, 3), field frame."""
        return T_field_camera[:3, 3].copy(), _rotate(self._dirs_cam, T_field_camera[:3, :3])

    def render(self, scene: Scene, T_field_camera: np.ndarray, adaptive: bool = True) -> Render:
        """Render `scene` seen by a camera at T_field_camera (4x4, mm).

        adaptive: cast the s*s rays only where a pixel may be mixed: where its centre ray's object
        or material differs from a neighbour's, or the ground under it lies within a footprint of a
        line strip's edge (a line thinner than a pixel falls between centre rays). Elsewhere every
        ray of the pixel would see the same surface, so the centre ray stands for all of them (the
        image border is always supersampled). The mask and object maps come out identical to a full
        supersampling; colours differ only by the shading's and the texture's variation within a
        pixel."""
        W, H, s = self.camera.width, self.camera.height, self.s
        n, g = W * H, s * s
        o = T_field_camera[:3, 3].copy()
        Rfc = T_field_camera[:3, :3]
        C = _rotate(self._centre_cam, Rfc)
        f = min(self.camera.fx, self.camera.fy)
        if s == 1:
            return self._assemble(scene, scene.cast(o, C, pixel_angle=1.0 / f), None, np.arange(0), s)
        if adaptive:
            hc = scene.cast(o, C, pixel_angle=1.0 / f)
            sel = np.nonzero(self._mixed(scene, o, C, hc, f).ravel())[0]
        else:
            hc, sel = None, np.arange(n)
        D = _rotate(self._dirs_cam[sel], Rfc)
        hf = scene.cast(o, D, coarse=(C[sel], g, self._spread), pixel_angle=1.0 / (f * s))
        return self._assemble(scene, hc, hf, sel, s)

    def _mixed(self, scene: Scene, o, C, hc, f) -> np.ndarray:
        W, H = self.camera.width, self.camera.height
        key = (hc.obj.astype(np.int32) * 64 + hc.mat).reshape(H, W)
        k = np.pad(key, 1, mode="edge")
        mixed = np.zeros((H, W), bool)
        # No neighbours beyond the border to compare with: its pixels are always supersampled.
        mixed[0, :] = mixed[-1, :] = mixed[:, 0] = mixed[:, -1] = True
        for dv in (0, 1, 2):
            for du in (0, 1, 2):
                if dv != 1 or du != 1:
                    mixed |= k[dv:dv + H, du:du + W] != key
        gnd = np.nonzero(hc.obj == OBJ_GROUND)[0]
        if len(gnd):
            t = hc.t[gnd]
            Cg = C[gnd]
            x, y = o[0] + t * Cg[:, 0], o[1] + t * Cg[:, 1]
            nn = np.einsum("ij,ij->i", Cg, Cg)
            fp = t * nn / (f * np.maximum(-Cg[:, 2], 1e-9))  # the pixel's extent on the ground, mm
            hw = scene.field.line_width / 2
            near = np.abs(scene.line_distance(x, y) - hw) <= 1.5 * fp + 1.0
            mixed.ravel()[gnd[near]] = True
        return mixed

    def _assemble(self, scene: Scene, hc, hf, sel: np.ndarray, s: int) -> Render:
        """Colours, mask and object maps from the centre hits hc (all pixels; None when every
        pixel was supersampled) and the fine hits hf of the pixels `sel` (None when s == 1)."""
        W, H = self.camera.width, self.camera.height
        g = s * s
        gain = scene.light.gain
        tint = np.asarray(scene.light.tint, np.float64)

        def colour(h):
            base = getattr(scene, "material_yuv", MATERIAL_YUV)[h.mat]
            sh = (h.shade * gain)[:, None]
            col = base * sh
            col[:, 1:] += 128.0 * (1.0 - sh) + sh * tint  # chroma scales about 128 with the light
            return col

        n = W * H
        if hc is not None:
            true = colour(hc)
            cls = MATERIAL_CLASS[hc.mat].copy()
            centre = hc.obj.copy()
            major = np.ones(n, bool)
        else:
            true = np.zeros((n, 3))
            cls = np.zeros(n, np.uint8)
            centre = np.zeros(n, np.int16)
            major = np.zeros(n, bool)
        if hf is not None and len(sel):
            # A pixel takes its centre ray's class (object) when that covers most of its rays.
            need = g // 2 + 1
            mid = (s // 2) * s + s // 2
            true[sel] = colour(hf).reshape(-1, g, 3).mean(axis=1)
            fc = MATERIAL_CLASS[hf.mat].reshape(-1, g)
            c0 = fc[:, mid]
            cls[sel] = np.where(np.count_nonzero(fc == c0[:, None], axis=1) >= need, c0, 0)
            fo = hf.obj.reshape(-1, g)
            o0 = fo[:, mid]
            centre[sel] = o0
            major[sel] = np.count_nonzero(fo == o0[:, None], axis=1) >= need
        robot_map = np.where(major & (centre >= OBJ_ROBOT0), centre - OBJ_ROBOT0, -1).astype(np.int16)
        return Render(true.reshape(H, W, 3), cls.reshape(H, W).astype(np.uint8), robot_map.reshape(H, W),
                      (major & (centre == OBJ_BALL)).reshape(H, W), centre.reshape(H, W))

    def sensor(self, true_yuv: np.ndarray, rng: np.random.Generator, coeffs: np.ndarray | None,
               blur_sigma: float = 0.6, noise_sigma: tuple[float, float, float] = (3.0, 2.0, 2.0),
               motion_px: float = 0.0, motion_angle: float = 0.0) -> np.ndarray:
        """What the camera delivers, uint8 (H, W, 3) Y/U/V: optical blur (Gaussian, px), motion blur
        (the image smeared `motion_px` px along `motion_angle` rad from the u axis during the
        exposure), then the chromatic distortion of `coeffs` (3, 6) (None = none), then Gaussian
        noise per channel (levels)."""
        img = np.asarray(true_yuv, np.float64)
        if blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur_sigma, borderType=cv2.BORDER_REFLECT)
        if motion_px > 0.25:
            img = cv2.filter2D(img, -1, motion_kernel(motion_px, motion_angle), borderType=cv2.BORDER_REFLECT)
        if coeffs is not None:
            img = distort(img, coeffs, self._radius)
        img = img + rng.standard_normal(img.shape) * np.asarray(noise_sigma, np.float64)
        return np.clip(np.floor(img + 0.5), 0, 255).astype(np.uint8)
