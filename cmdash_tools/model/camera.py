"""The ERS-7 pinhole camera with its pose T_robot_camera.

Frames (docs/formats.md): camera is OpenCV's (x right, y down, z forward); robot frame has its origin
on the ground under the body centre, x forward, y left, z up. Lengths in mm, angles in rad.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..paths import CALIB_DATA

# Camera axes expressed in the robot frame for a level camera looking along robot +x:
# camera x = robot -y, camera y = robot -z, camera z = robot +x (columns).
_R_LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def camera_pose(height: float, tilt: float, pan: float = 0.0, roll: float = 0.0,
                x: float = 0.0, y: float = 0.0) -> np.ndarray:
    """T_robot_camera (4x4) for a camera at (x, y, height) mm in the robot frame.

    `pan` turns left about robot z, `tilt` looks down (positive) about the panned y axis, `roll`
    turns the image clockwise as seen from behind the camera (about the optical axis); all rad.
    """
    R = _rot_z(pan) @ _rot_y(tilt) @ _R_LEVEL @ _rot_z(roll)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [x, y, height]
    return T


@dataclass
class Camera:
    """Pinhole intrinsics (pixels) and a pose T_robot_camera (mm)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    T_robot_camera: np.ndarray  # 4x4

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def with_pose(self, T_robot_camera) -> "Camera":
        return Camera(self.width, self.height, self.fx, self.fy, self.cx, self.cy, np.asarray(T_robot_camera, float))

    def intrinsics_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}

    def rays(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Unit-less ray directions in the robot frame for pixels (u, v); shape (..., 3)."""
        c = np.stack([(np.asarray(u, float) - self.cx) / self.fx, (np.asarray(v, float) - self.cy) / self.fy,
                      np.ones(np.shape(u))], axis=-1)
        return c @ self.T_robot_camera[:3, :3].T

    def project(self, points_robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robot-frame points (N, 3) mm to pixels (N, 2); also a mask of points in front of the camera."""
        p = np.atleast_2d(np.asarray(points_robot, float))
        if p.shape[1] == 2:
            p = np.column_stack([p, np.zeros(len(p))])
        R, t = self.T_robot_camera[:3, :3], self.T_robot_camera[:3, 3]
        c = (p - t) @ R
        z = c[:, 2]
        front = z > 1e-6
        zs = np.where(front, z, 1.0)
        uv = np.column_stack([self.fx * c[:, 0] / zs + self.cx, self.fy * c[:, 1] / zs + self.cy])
        return uv, front

    def ground_points(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) to ground points (N, 2) in the robot frame (mm); also a mask of rays that hit."""
        uv = np.atleast_2d(np.asarray(uv, float))
        r = self.rays(uv[:, 0], uv[:, 1])
        t = self.T_robot_camera[:3, 3]
        hit = r[:, 2] < -1e-12
        s = np.where(hit, -t[2] / np.where(hit, r[:, 2], -1.0), 0.0)
        return t[:2] + s[:, None] * r[:, :2], hit

    def horizon(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The horizon line as (point, unit direction) in pixels, or None when it is not defined."""
        n = self.T_robot_camera[2, :3]  # robot z axis in camera coordinates
        a, b, c = n[0] / self.fx, n[1] / self.fy, n[2]
        norm = math.hypot(a, b)
        if norm < 1e-12:
            return None
        t = -c / norm**2
        return np.array([self.cx + a * t, self.cy + b * t]), np.array([b / norm, -a / norm])

    def below_horizon(self, u, v) -> np.ndarray:
        """Signed distance (pixels) below the horizon; > 0 where a pixel's ray descends to the ground."""
        n = self.T_robot_camera[2, :3]
        a, b = n[0] / self.fx, n[1] / self.fy
        norm = max(math.hypot(a, b), 1e-12)
        return -(a * (np.asarray(u, float) - self.cx) + b * (np.asarray(v, float) - self.cy) + n[2]) / norm


def load_camera(path: str | Path | None = None, T_robot_camera=None) -> Camera:
    """The ERS-7 camera from `calib_data/camera_ers7.json` (or `path`), with an optional pose."""
    path = Path(path) if path else CALIB_DATA / "camera_ers7.json"
    try:
        d = json.loads(path.read_text())
        T = np.eye(4) if T_robot_camera is None else np.asarray(T_robot_camera, float)
        return Camera(int(d["width"]), int(d["height"]), float(d["fx"]), float(d["fy"]), float(d["cx"]),
                      float(d["cy"]), T)
    except FileNotFoundError:
        raise DataError(path, "no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise DataError(path, f"not a camera file: {e}") from None


def check_intrinsics(d: dict, source: str | Path | None) -> None:
    """The principal point lies inside the image (pixel centres span [0, W-1] x [0, H-1]; a half pixel
    beyond is allowed). After the schema (io/schema.py CAMERA) has fixed the types and signs."""
    for c, size in (("cx", "width"), ("cy", "height")):
        if not -0.5 <= d[c] <= d[size] - 0.5:
            raise DataError(source, f"camera/{c}: {d[c]!r} lies outside the {d[size]}-pixel image")


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_EYE3 = np.eye(3)


def check_rigid(T: np.ndarray, source: str | Path | None, key: str) -> None:
    """A 4x4 pose T_a_b must be a rigid transform: orthonormal rotation with determinant +1 (to 1e-3,
    the rounding of a hand-written or 6-digit matrix) and a last row of [0, 0, 0, 1]."""
    R = T[:3, :3]
    # np.allclose's rule (|a - b| <= atol + 1e-5 |b|) written out: allclose costs ~150 us a call in
    # Python overhead, and every frame of a set has a pose (a NaN fails every comparison: refused).
    last_ok = np.all(np.abs(T[3] - _LAST_ROW) <= 1e-9 + 1e-5 * _LAST_ROW)
    orthonormal = np.all(np.abs(R @ R.T - _EYE3) <= 1e-3 + 1e-5 * _EYE3)
    if not (last_ok and orthonormal) or np.linalg.det(R) < 0:
        raise DataError(source, f"{key}: not a rigid transform (rotation part not orthonormal, or last row "
                                f"not [0, 0, 0, 1])")


def camera_from_dict(d: dict, T_robot_camera=None, source: str | Path | None = None) -> Camera:
    """A Camera from an image set's `camera` entry."""
    try:
        T = np.eye(4) if T_robot_camera is None else np.asarray(T_robot_camera, float)
        return Camera(int(d["width"]), int(d["height"]), float(d["fx"]), float(d["fy"]), float(d["cx"]),
                      float(d["cy"]), T)
    except (KeyError, TypeError, ValueError) as e:
        raise DataError(source, f"bad camera entry: {e}") from None
