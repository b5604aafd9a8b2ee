"""The overhead camera's lens: OpenCV's standard (Brown-Conrady) or fisheye model, both directions.

Pixels follow docs/formats.md (u right, v down, integer coordinates at pixel centres). "Normalised"
coordinates are the pinhole ones, (X/Z, Y/Z) in the camera frame (x right, y down, z forward). The
undistorted view is the pinhole image with camera matrix `K_u` that the field alignment works in.

The inverse of the distortion is solved by Newton's method, so it stays accurate at the edge of a
wide-angle image where OpenCV's fixed-iteration `undistortPoints` drifts.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

MODELS = ("standard", "fisheye")


@dataclass
class Lens:
    """Intrinsics of one camera. K is 3x3 (pixels), dist holds OpenCV's coefficients for `model`:
    standard: k1, k2, p1, p2[, k3[, k4, k5, k6]]; fisheye: k1, k2, k3, k4."""

    model: str
    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray

    def __post_init__(self):
        self.K = np.asarray(self.K, float).reshape(3, 3)
        self.dist = np.asarray(self.dist, float).ravel()
        if self.model not in MODELS:
            raise ValueError(f"unknown lens model {self.model!r}")
        n = len(self.dist)
        if self.model == "fisheye" and n != 4:
            raise ValueError(f"fisheye lens needs 4 coefficients, got {n}")
        if self.model == "standard" and n not in (4, 5, 8):
            raise ValueError(f"standard lens needs 4, 5 or 8 coefficients, got {n}")

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    # --- normalised <-> distorted normalised
    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        """Pinhole normalised coordinates (N, 2) to distorted normalised coordinates (N, 2)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        d = self.dist
        if self.model == "fisheye":
            r = np.sqrt(r2)
            th = np.arctan(r)
            t2 = th * th
            thd = th * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))))
            s = np.where(r > 1e-12, thd / np.maximum(r, 1e-12), 1.0)
            return np.column_stack([x * s, y * s])
        k1, k2, p1, p2 = d[:4]
        k3 = d[4] if len(d) > 4 else 0.0
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        if len(d) == 8:
            radial = radial / (1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7])))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.column_stack([xd, yd])

    def undistort_normalized(self, xyd: np.ndarray, iterations: int = 40) -> np.ndarray:
        """Distorted normalised coordinates (N, 2) back to pinhole normalised ones (Newton's method)."""
        xyd = np.asarray(xyd, float).reshape(-1, 2)
        if self.model == "fisheye":
            return self._undistort_fisheye(xyd, iterations)
        x = xyd.copy()
        active = np.arange(len(x))
        for _ in range(iterations):
            if not len(active):
                break
            xa = x[active]
            f = self.distort_normalized(xa) - xyd[active]
            a, b, c, e = self._jacobian(xa)   # [[dxd/dx, dxd/dy], [dyd/dx, dyd/dy]]
            det = a * e - b * c
            det = np.where(np.abs(det) < 1e-12, 1e-12, det)
            dx = (e * f[:, 0] - b * f[:, 1]) / det
            dy = (-c * f[:, 0] + a * f[:, 1]) / det
            # damped near the edge of a strong lens, where a full step can leave the valid range
            step = np.hypot(dx, dy)
            lim = 0.5 * (1 + np.hypot(xa[:, 0], xa[:, 1]))
            sc = np.where(step > lim, lim / np.maximum(step, 1e-300), 1.0)
            x[active, 0] = xa[:, 0] - dx * sc
            x[active, 1] = xa[:, 1] - dy * sc
            active = active[step > 1e-14]
        return x

    def _jacobian(self, xy: np.ndarray):
        """Partial derivatives of the standard model's distorted coordinates."""
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        d = self.dist
        k1, k2, p1, p2 = d[:4]
        k3 = d[4] if len(d) > 4 else 0.0
        num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dnum = k1 + r2 * (2 * k2 + 3 * k3 * r2)
        if len(d) == 8:
            den = 1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7]))
            dden = d[5] + r2 * (2 * d[6] + 3 * d[7] * r2)
            R = num / den
            dR = (dnum * den - num * dden) / (den * den)
        else:
            R, dR = num, dnum
        a = R + 2 * x * x * dR + 2 * p1 * y + 6 * p2 * x
        b = 2 * x * y * dR + 2 * p1 * x + 2 * p2 * y
        c = 2 * x * y * dR + 2 * p1 * x + 2 * p2 * y
        e = R + 2 * y * y * dR + 6 * p1 * y + 2 * p2 * x
        return a, b, c, e

    def _undistort_fisheye(self, xyd: np.ndarray, iterations: int) -> np.ndarray:
        d = self.dist
        rd = np.hypot(xyd[:, 0], xyd[:, 1])
        th = rd.copy()
        for _ in range(iterations):
            t2 = th * th
            f = th * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3])))) - rd
            fp = 1 + t2 * (3 * d[0] + t2 * (5 * d[1] + t2 * (7 * d[2] + t2 * 9 * d[3])))
            step = f / np.where(np.abs(fp) < 1e-12, 1e-12, fp)
            th = np.clip(th - step, 0.0, np.pi / 2 - 1e-6)
            if np.abs(step).max(initial=0) < 1e-14:
                break
        r = np.tan(th)
        s = np.where(rd > 1e-12, r / np.maximum(rd, 1e-12), 1.0)
        return xyd * s[:, None]

    # --- pixels
    def pixels_to_normalized(self, uv: np.ndarray) -> np.ndarray:
        """Raw (distorted) pixels (N, 2) to pinhole normalised coordinates (N, 2)."""
        uv = np.asarray(uv, float).reshape(-1, 2)
        K = self.K
        yd = (uv[:, 1] - K[1, 2]) / K[1, 1]
        xd = (uv[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        return self.undistort_normalized(np.column_stack([xd, yd]))

    def normalized_to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Pinhole normalised coordinates (N, 2) to raw (distorted) pixels (N, 2)."""
        d = self.distort_normalized(xy)
        K = self.K
        return np.column_stack([K[0, 0] * d[:, 0] + K[0, 1] * d[:, 1] + K[0, 2], K[1, 1] * d[:, 1] + K[1, 2]])

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) mm, in front of the camera, to raw pixels (N, 2)."""
        p = np.asarray(points_cam, float).reshape(-1, 3)
        return self.normalized_to_pixels(p[:, :2] / p[:, 2:3])

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Raw pixels (N, 2) to camera-frame ray directions (N, 3) with z = 1."""
        xy = self.pixels_to_normalized(uv)
        return np.column_stack([xy, np.ones(len(xy))])

    # --- the undistorted view
    def undistorted_matrix(self, alpha: float = 1.0) -> np.ndarray:
        """K_u of the undistorted view, same image size: alpha = 1 keeps every raw pixel in view, 0 keeps
        only undistorted pixels that all have raw pixels behind them (the largest valid rectangle)."""
        W, H = self.width, self.height
        n = 64
        us = np.linspace(-0.5, W - 0.5, n)
        vs = np.linspace(-0.5, H - 0.5, n)
        top = np.column_stack([us, np.full(n, -0.5)])
        bottom = np.column_stack([us, np.full(n, H - 0.5)])
        left = np.column_stack([np.full(n, -0.5), vs])
        right = np.column_stack([np.full(n, W - 0.5), vs])
        t, b, l, r = (self.pixels_to_normalized(s) for s in (top, bottom, left, right))
        outer = (min(l[:, 0].min(), t[:, 0].min(), b[:, 0].min()), max(r[:, 0].max(), t[:, 0].max(), b[:, 0].max()),
                 min(t[:, 1].min(), l[:, 1].min(), r[:, 1].min()), max(b[:, 1].max(), l[:, 1].max(), r[:, 1].max()))
        inner = (l[:, 0].max(), r[:, 0].min(), t[:, 1].max(), b[:, 1].min())
        a = float(np.clip(alpha, 0.0, 1.0))
        x0, x1, y0, y1 = ((1 - a) * i + a * o for i, o in zip(inner, outer))
        # one scale for both axes keeps the undistorted view's pixels square when the raw ones are
        s = min(W / (x1 - x0), H / (y1 - y0) * self.K[0, 0] / self.K[1, 1])
        fx, fy = s, s * self.K[1, 1] / self.K[0, 0]
        cx = (W - 1) / 2 - fx * (x0 + x1) / 2
        cy = (H - 1) / 2 - fy * (y0 + y1) / 2
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    def undistort_maps(self, K_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """cv2.remap maps (float32) from the undistorted view with K_u back into the raw image."""
        W, H = self.width, self.height
        u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
        xy = np.column_stack([(u.ravel() - K_u[0, 2]) / K_u[0, 0], (v.ravel() - K_u[1, 2]) / K_u[1, 1]])
        raw = self.normalized_to_pixels(xy)
        return raw[:, 0].reshape(H, W).astype(np.float32), raw[:, 1].reshape(H, W).astype(np.float32)

    def undistort_image(self, img: np.ndarray, K_u: np.ndarray) -> np.ndarray:
        mx, my = self.undistort_maps(K_u)
        return cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def raw_to_undistorted(self, uv: np.ndarray, K_u: np.ndarray) -> np.ndarray:
        """Raw pixels (N, 2) to pixels of the undistorted view with K_u."""
        xy = self.pixels_to_normalized(uv)
        return np.column_stack([K_u[0, 0] * xy[:, 0] + K_u[0, 2], K_u[1, 1] * xy[:, 1] + K_u[1, 2]])

    def undistorted_to_raw(self, uv_u: np.ndarray, K_u: np.ndarray) -> np.ndarray:
        uv_u = np.asarray(uv_u, float).reshape(-1, 2)
        xy = np.column_stack([(uv_u[:, 0] - K_u[0, 2]) / K_u[0, 0], (uv_u[:, 1] - K_u[1, 2]) / K_u[1, 1]])
        return self.normalized_to_pixels(xy)

    def to_dict(self) -> dict:
        return {"model": self.model, "image_size": [self.width, self.height],
                "camera_matrix": self.K.tolist(), "distortion": self.dist.tolist()}
