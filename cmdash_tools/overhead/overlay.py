"""A robot's own estimates drawn over the undistorted overhead view (the CMDash'05 report's Figure 11).

`EST.json`, `cmdash-estimates/1`: what a robot believed, frame by frame (field frame, mm, rad):

    {"format": "cmdash-estimates/1",
     "frames": [{"image": "000001.png",          // the overhead frame it belongs to (or "t": seconds)
                 "robots": [{"id": "red_1",
                             "pose": [x, y, theta],
                             "covariance": [[sxx, sxy, sxt], [sxy, syy, syt], [sxt, syt, stt]],
                             "head_pan": 0.0,               // optional, rad: where the camera looks
                             "ball": [x, y],                // optional: its ball estimate
                             "ball_covariance": [[..], [..]]}]}]}   // optional, 2x2

Drawn: the pose with its 2-sigma position ellipse and heading spread, the camera's horizontal field
of view as a wedge, and the ball estimate (with its ellipse when given).
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..io.atomic import read_json
from ..model.field import Field, load_field
from .align import Alignment
from .images import Frame

FORMAT = "cmdash-estimates/1"
ERS7_HFOV_DEG = 56.9

ROBOT_BGR = (255, 255, 0)      # cyan
WEDGE_BGR = (255, 200, 120)
BALL_BGR = (0, 140, 255)       # orange
FIELD_BGR = (80, 80, 255)


def _matrix(v, n, where, path):
    a = np.asarray(v, float)
    if a.shape != (n, n) or not np.all(np.isfinite(a)):
        raise DataError(path, f"{where}: must be a {n}x{n} matrix of numbers")
    a = (a + a.T) / 2
    if np.linalg.eigvalsh(a).min() < -1e-9 * max(1.0, abs(a).max()):
        raise DataError(path, f"{where}: is not a covariance (not positive semi-definite)")
    return a


def load_estimates(path: str | Path) -> list[dict]:
    """The frames of an EST.json, validated: each robot's pose (3,), covariance (3, 3), optional ball."""
    return load_estimates_doc(read_json(path, FORMAT), path)


def load_estimates_doc(d: dict, path: str | Path | None = None) -> list[dict]:
    """Validate a parsed `cmdash-estimates/1` document (see load_estimates)."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise DataError(path, f"expected format {FORMAT!r}")
    frames = d.get("frames")
    if not isinstance(frames, list):
        raise DataError(path, "'frames' must be a list")
    out = []
    for i, f in enumerate(frames):
        if not isinstance(f, dict) or ("image" not in f and "t" not in f):
            raise DataError(path, f"frame {i}: needs 'image' (or 't')")
        robots = []
        for j, r in enumerate(f.get("robots", [])):
            where = f"frame {i} robot {j}"
            try:
                pose = np.asarray(r["pose"], float)
                if pose.shape != (3,) or not np.all(np.isfinite(pose)):
                    raise ValueError
            except (KeyError, TypeError, ValueError):
                raise DataError(path, f"{where}: pose must be [x, y, theta]") from None
            cov = _matrix(r.get("covariance", np.zeros((3, 3))), 3, f"{where} covariance", path)
            rec = {"id": str(r.get("id", f"robot{j}")), "pose": pose, "covariance": cov,
                   "head_pan": float(r.get("head_pan", 0.0))}
            if r.get("ball") is not None:
                b = np.asarray(r["ball"], float)
                if b.shape != (2,) or not np.all(np.isfinite(b)):
                    raise DataError(path, f"{where}: ball must be [x, y]")
                rec["ball"] = b
                if r.get("ball_covariance") is not None:
                    rec["ball_covariance"] = _matrix(r["ball_covariance"], 2, f"{where} ball_covariance", path)
            robots.append(rec)
        out.append({"image": f.get("image"), "t": f.get("t"), "robots": robots})
    return out


def match_estimates(frames: list[Frame], est: list[dict]) -> list[tuple[Frame, dict]]:
    """Pairs (frame, estimate) by image name, else by the nearest time within half a frame."""
    by_name = {e["image"]: e for e in est if e.get("image")}
    timed = [(float(e["t"]), e) for e in est if e.get("t") is not None and not e.get("image")]
    ts = sorted(f.t for f in frames)
    half = (np.median(np.diff(ts)) / 2) if len(ts) > 1 else math.inf
    out = []
    for f in frames:
        e = by_name.get(f.image.name)
        if e is None and timed:
            dt, e = min(((abs(t - f.t), e) for t, e in timed), key=lambda x: x[0])
            if dt > half:
                e = None
        if e is not None:
            out.append((f, e))
    return out


def _ellipse_points(center: np.ndarray, cov2: np.ndarray, k: float, n: int = 60) -> np.ndarray:
    w, V = np.linalg.eigh(cov2)
    w = np.sqrt(np.clip(w, 0, None)) * k
    a = np.linspace(0, 2 * math.pi, n)
    return center + (np.cos(a)[:, None] * w[0] * V[:, 0] + np.sin(a)[:, None] * w[1] * V[:, 1])


def _poly(img, pts_px, color, thick=1, closed=False):
    p = np.round(np.asarray(pts_px) * 16).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(img, [p], closed, color, thick, cv2.LINE_AA, shift=4)


def draw_estimates(und_bgr: np.ndarray, align: Alignment, robots: list[dict], sigma: float = 2.0,
                   fov_deg: float = ERS7_HFOV_DEG, fov_range: float = 1500.0, fld: Field | None = None,
                   draw_field: bool = False) -> np.ndarray:
    """Draw estimates onto an undistorted overhead frame (BGR); returns the new image."""
    img = und_bgr.copy()
    to_px = align.field_to_undistorted
    if draw_field:
        fld = fld or load_field()
        for s in fld.lines:
            _poly(img, to_px(np.linspace(s.start, s.end, 20)), FIELD_BGR, 1)
        for a in fld.arcs:
            ang = np.linspace(a.start_angle, a.end_angle, 60)
            _poly(img, to_px(a.center + a.radius * np.column_stack([np.cos(ang), np.sin(ang)])), FIELD_BGR, 1)
    for r in robots:
        x, y, th = r["pose"]
        c = np.array([x, y])
        cov = r["covariance"]
        # the camera's field of view as a translucent wedge
        look = th + r.get("head_pan", 0.0)
        half = math.radians(fov_deg) / 2
        ang = np.linspace(look - half, look + half, 24)
        wedge = np.vstack([c, c + fov_range * np.column_stack([np.cos(ang), np.sin(ang)])])
        layer = img.copy()
        cv2.fillPoly(layer, [np.round(to_px(wedge) * 16).astype(np.int32)], WEDGE_BGR, cv2.LINE_AA, shift=4)
        img = cv2.addWeighted(layer, 0.25, img, 0.75, 0)
        _poly(img, to_px(wedge), WEDGE_BGR, 1, closed=True)
        # position ellipse and heading with its spread
        _poly(img, to_px(_ellipse_points(c, cov[:2, :2], sigma)), ROBOT_BGR, 2, closed=True)
        st = math.sqrt(max(cov[2, 2], 0.0)) * sigma
        L = 250.0
        for a, w in ((th, 2), (th - st, 1), (th + st, 1)):
            _poly(img, to_px(np.array([c, c + L * np.array([math.cos(a), math.sin(a)])])), ROBOT_BGR, w)
        pc = to_px(c[None])[0]
        cv2.circle(img, tuple(np.round(pc * 16).astype(int)), 4 * 16, ROBOT_BGR, -1, cv2.LINE_AA, shift=4)
        cv2.putText(img, r["id"], (int(pc[0]) + 6, int(pc[1]) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, ROBOT_BGR, 1,
                    cv2.LINE_AA)
        if "ball" in r:
            b = r["ball"]
            bp = to_px(b[None])[0]
            cv2.circle(img, tuple(np.round(bp * 16).astype(int)), 5 * 16, BALL_BGR, 2, cv2.LINE_AA, shift=4)
            _poly(img, to_px(np.array([c, b])), BALL_BGR, 1)
            if "ball_covariance" in r:
                _poly(img, to_px(_ellipse_points(b, r["ball_covariance"], sigma)), BALL_BGR, 1, closed=True)
    return img


def overlay_frame(raw_bgr: np.ndarray, align: Alignment, robots: list[dict], **kw) -> np.ndarray:
    """Undistort a raw overhead frame and draw the estimates on it (BGR)."""
    und = align.lens.undistort_image(raw_bgr, align.K_u)
    return draw_estimates(und, align, robots, **kw)
