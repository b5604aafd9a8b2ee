"""Field alignment of the overhead camera: the homography from the undistorted view to the field.

`ALIGN.json`, `cmdash-overhead-align/1`:

    {"format": "cmdash-overhead-align/1",
     "method": "points" | "auto",
     "homography": [[...], [...], [...]],        // undistorted pixel (u, v, 1) -> field (x, y, 1) mm
     "undistorted": {"camera_matrix": K_u, "image_size": [W, H]},   // the field view the homography uses
     "camera_center": [x, y, z],                 // mm, field frame: where the lens hangs
     "T_field_camera": 4x4,                      // pose of the undistorted (pinhole K_u) camera
     "residuals_mm": [...], "inliers": [...],    // per correspondence (points) or per line sample (auto)
     "median_mm": ..., "rms_mm": ..., "max_mm": ...,
     "corners": [{"type": "L", "field": [x, y], "image": [u, v]}],   // the field's corners, raw pixels
     "intrinsics": {...}}                        // a copy of OVERHEAD.json, so ALIGN.json is enough

The undistorted view here is the alignment's own "field view": the pinhole view of the lens at the
raw image's size, scaled and centred so that the carpet and the goals fill it whatever the lens (a
fisheye's all-pixels view would leave the field a few pixels wide).

Mapping an image point on an object at height h (mm) above the carpet: map it to the ground through
the homography, then move it towards the point under the camera by the factor (C_z - h) / C_z,
which is exact for a pinhole over a plane and corrects the parallax of robots and the ball.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..io import schema as S
from ..io.atomic import read_json
from ..model.field import Field, load_field
from .intrinsics import Intrinsics, intrinsics_from_dict

FORMAT = "cmdash-overhead-align/1"
POINT_VIEWS = ("raw", "undistorted")


def _apply(H: np.ndarray, p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, float).reshape(-1, 2)
    q = np.column_stack([p, np.ones(len(p))]) @ np.asarray(H, float).T
    return q[:, :2] / q[:, 2:3]


@dataclass
class Alignment:
    """A calibrated lens plus the undistorted-view-to-field homography and the camera's place."""

    intr: Intrinsics
    H: np.ndarray                      # undistorted (field view) pixels -> field mm
    T_field_camera: np.ndarray         # pinhole camera with K_u, in the field frame
    K_u: np.ndarray                    # the field view's camera matrix
    method: str = "points"
    residuals_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    info: dict = field(default_factory=dict)

    @property
    def camera_center(self) -> np.ndarray:
        return self.T_field_camera[:3, 3]

    @property
    def lens(self):
        return self.intr.lens

    def undistorted_to_field(self, uv_u: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Undistorted-view pixels (N, 2) to field points (N, 2) mm on the plane z = height."""
        g = _apply(self.H, uv_u)
        return self._lift(g, height)

    def image_to_field(self, uv_raw: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Raw image pixels (N, 2) to field points (N, 2) mm on the plane z = height."""
        return self.undistorted_to_field(self.lens.raw_to_undistorted(uv_raw, self.K_u), height)

    def field_to_undistorted(self, xy: np.ndarray, height: float = 0.0) -> np.ndarray:
        xy = np.asarray(xy, float).reshape(-1, 2)
        C = self.camera_center
        g = xy if height == 0 else C[:2] + (xy - C[:2]) * C[2] / (C[2] - height)
        return _apply(np.linalg.inv(self.H), g)

    def field_to_image(self, xy: np.ndarray, height: float = 0.0) -> np.ndarray:
        """Field points (N, 2) mm at z = height to raw image pixels (N, 2)."""
        return self.lens.undistorted_to_raw(self.field_to_undistorted(xy, height), self.K_u)

    def _lift(self, ground: np.ndarray, height: float) -> np.ndarray:
        if height == 0:
            return ground
        C = self.camera_center
        return C[:2] + (ground - C[:2]) * (C[2] - height) / C[2]

    def to_json(self, fld: Field | None = None) -> dict:
        fld = fld or load_field()
        res = np.asarray(self.residuals_mm, float)
        inl = np.asarray(self.inliers, bool)
        r_in = res[inl] if inl.any() else res
        d = {"format": FORMAT, "method": self.method, "homography": self.H.tolist(),
             "undistorted": {"camera_matrix": np.asarray(self.K_u).tolist(), "image_size": list(self.lens.size)},
             "camera_center": self.camera_center.tolist(), "T_field_camera": self.T_field_camera.tolist(),
             "residuals_mm": res.tolist(), "inliers": inl.tolist(),
             "median_mm": float(np.median(r_in)) if len(r_in) else 0.0,
             "rms_mm": float(np.sqrt(np.mean(r_in ** 2))) if len(r_in) else 0.0,
             "max_mm": float(np.max(r_in)) if len(r_in) else 0.0,
             "corners": [{"type": c.type, "field": c.point.tolist(),
                          "image": self.field_to_image(c.point[None])[0].tolist()} for c in fld.corners],
             "intrinsics": self.intr.to_json()}
        d.update(self.info)
        return d


def alignment_from_dict(d: dict, path: str | Path | None = None, intr: Intrinsics | None = None) -> Alignment:
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        got = d.get("format") if isinstance(d, dict) else None
        raise DataError(path, f"unknown format {got!r}, expected {FORMAT!r}")
    if intr is None:
        if "intrinsics" not in d:
            raise DataError(path, "holds no copy of the intrinsics: give --intrinsics")
        intr = intrinsics_from_dict(d["intrinsics"], path)
    try:
        H = np.asarray(d["homography"], float).reshape(3, 3)
        T = np.asarray(d["T_field_camera"], float).reshape(4, 4)
        K_u = np.asarray(d["undistorted"]["camera_matrix"], float).reshape(3, 3)
        if not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-300:
            raise ValueError("homography is singular")
    except (KeyError, TypeError, ValueError) as e:
        msg = f"missing key {e}" if isinstance(e, KeyError) else str(e)
        raise DataError(path, f"bad alignment: {msg}") from None
    W, Hh = (int(x) for x in d["undistorted"].get("image_size", intr.lens.size))
    if (W, Hh) != tuple(intr.lens.size):
        raise DataError(path, f"the alignment is for {W}x{Hh} images, the intrinsics for "
                              f"{intr.lens.size[0]}x{intr.lens.size[1]}")
    return Alignment(intr, H, T, K_u, str(d.get("method", "points")),
                     np.asarray(d.get("residuals_mm", []), float), np.asarray(d.get("inliers", []), bool))


def load_alignment(path: str | Path, intr: Intrinsics | None = None) -> Alignment:
    return alignment_from_dict(read_json(path), path, intr)


# ----------------------------------------------------------------------------- pose from a homography

def pose_from_homography(H: np.ndarray, K_u: np.ndarray, source=None) -> np.ndarray:
    """T_field_camera of the pinhole camera K_u whose view of the ground is H (undistorted px -> field mm)."""
    G = np.linalg.inv(H)  # field -> pixels
    M = np.linalg.inv(K_u) @ G
    lam = 2.0 / (np.linalg.norm(M[:, 0]) + np.linalg.norm(M[:, 1]))
    M = M * lam
    if M[2, 2] < 0:  # the field's origin lies in front of the camera
        M = -M
    r1, r2, t = M[:, 0], M[:, 1], M[:, 2]
    R = np.column_stack([r1, r2, np.cross(r1, r2)])
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    # R, t map field -> camera; invert
    T = np.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = -R.T @ t
    if T[2, 3] <= 0:
        raise DataError(source, "the correspondences describe a camera below the field (mirrored points?)")
    return T


def field_view(H: np.ndarray, K_from: np.ndarray, size: tuple[int, int], fld: Field,
               margin: float = 0.04) -> tuple[np.ndarray, np.ndarray]:
    """Re-express a homography (pixels of the pinhole view K_from -> field) in the field view: the
    pinhole view, same image size, whose carpet and goals fill the image. Returns (K_f, H_f)."""
    hx, hy = fld.carpet_half_extent
    gx = fld.length / 2 + fld.goal_depth
    pts = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-gx, 0.0], [gx, 0.0]])
    pix = _apply(np.linalg.inv(H), pts)
    n = np.column_stack([(pix[:, 0] - K_from[0, 2]) / K_from[0, 0], (pix[:, 1] - K_from[1, 2]) / K_from[1, 1]])
    (x0, y0), (x1, y1) = n.min(axis=0), n.max(axis=0)
    W, Hh = size
    aspect = K_from[1, 1] / K_from[0, 0]
    w, h = (x1 - x0) * (1 + 2 * margin), (y1 - y0) * (1 + 2 * margin)
    f = min(W / w, Hh / (h * aspect))
    K_f = np.array([[f, 0, (W - 1) / 2 - f * (x0 + x1) / 2], [0, f * aspect, (Hh - 1) / 2 - f * aspect * (y0 + y1) / 2],
                    [0, 0, 1.0]])
    H_f = H @ K_from @ np.linalg.inv(K_f)
    return K_f, H_f / H_f[2, 2]


# ----------------------------------------------------------------------------- from clicked points

# Image points in pixels, field points in mm (the validation layer, io/schema.py).
POINTS_SCHEMA = S.obj({"image_points": S.points(2, S.PIXELS), "field_points": S.points(2, S.MM)},
                      {"view": {"type": "string"}})


def read_points(path: str | Path) -> tuple[np.ndarray, np.ndarray, str]:
    """POINTS.json: image points (N, 2) px, field points (N, 2) mm, and which view the pixels are in."""
    d = read_json(path)
    S.validate(d, POINTS_SCHEMA, path)
    try:
        img = np.asarray(d["image_points"], float)
        fld = np.asarray(d["field_points"], float)
    except KeyError as e:
        raise DataError(path, f"missing key {e}") from None
    except (TypeError, ValueError):
        raise DataError(path, "image_points and field_points must be lists of [a, b] numbers") from None
    view = str(d.get("view", "raw"))
    if view not in POINT_VIEWS:
        raise DataError(path, f"view {view!r} unknown, expected one of {', '.join(POINT_VIEWS)}")
    if img.ndim != 2 or img.shape[1:] != (2,) or fld.ndim != 2 or fld.shape[1:] != (2,):
        raise DataError(path, "image_points and field_points must be lists of [a, b] pairs")
    if len(img) != len(fld):
        raise DataError(path, f"{len(img)} image points but {len(fld)} field points")
    if not (np.all(np.isfinite(img)) and np.all(np.isfinite(fld))):
        raise DataError(path, "points must be finite numbers")
    return img, fld, view


def _normaliser(p: np.ndarray) -> np.ndarray:
    c = p.mean(axis=0)
    s = np.sqrt(2) / max(np.mean(np.linalg.norm(p - c, axis=1)), 1e-12)
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])


def fit_homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray | None:
    """H with dst ~ H(src), in double precision: normalised DLT, then (more than four points) the
    least-squares error on the dst side (field mm) minimised."""
    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    Ts, Td = _normaliser(src), _normaliser(dst)
    a, b = _apply(Ts, src), _apply(Td, dst)
    rows = []
    for (x, y), (u, v) in zip(a, b):
        rows.append([-x, -y, -1, 0, 0, 0, u * x, u * y, u])
        rows.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
    _, sv, Vt = np.linalg.svd(np.asarray(rows))
    if len(src) > 4 and sv[-2] < 1e-12 * sv[0]:
        return None
    Hn = Vt[-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    if abs(H[2, 2]) < 1e-300:
        return None
    H = H / H[2, 2]
    if len(src) > 4:
        from scipy.optimize import least_squares

        def res(h):
            return (_apply(np.append(h, 1.0).reshape(3, 3), src) - dst).ravel()

        H = np.append(least_squares(res, H.ravel()[:8], method="lm").x, 1.0).reshape(3, 3)
    return H


def _collinear_message(p: np.ndarray, unit: str) -> str | None:
    """Why these points cannot fix a homography, or None when they can."""
    n = len(p)
    q = p - p.mean(axis=0)
    s = np.linalg.svd(q, compute_uv=False)
    scale = max(s[0], 1e-12)
    if s[1] / scale < 1e-3:
        return f"all {n} points lie on one line"
    if n == 4:
        for i in range(4):
            a, b, c = (p[j] for j in range(4) if j != i)
            area = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
            if area < 1e-3 * max(np.linalg.norm(b - a), np.linalg.norm(c - a)) ** 2:
                return f"three of the four {unit} points are collinear"
    return None


def align_points(intr: Intrinsics, image_points, field_points, view: str = "raw", ransac_mm: float = 50.0,
                 source=None, fld: Field | None = None) -> Alignment:
    """The homography from four or more correspondences; with five or more, RANSAC (threshold in mm
    on the field) rejects wrong clicks and the inliers are refitted by least squares."""
    img = np.asarray(image_points, float).reshape(-1, 2)
    fp = np.asarray(field_points, float).reshape(-1, 2)
    n = len(img)
    if n < 4:
        raise DataError(source, f"{n} point(s) given, a homography needs at least four")
    for pts, unit in ((fp, "field"), (img, "image")):
        msg = _collinear_message(pts, unit)
        if msg:
            raise DataError(source, f"degenerate {unit} points: {msg}")
    if len(np.unique(np.round(fp, 6), axis=0)) < n:
        raise DataError(source, "the same field point is given twice")
    und = intr.lens.raw_to_undistorted(img, intr.K_u) if view == "raw" else img
    if n == 4:
        H = fit_homography(und, fp)
        inl = np.ones(n, bool)
    else:
        H, mask = cv2.findHomography(und, fp, cv2.RANSAC, ransac_mm, maxIters=5000, confidence=0.999)
        if H is None:
            raise DataError(source, "no homography fits these points")
        inl = mask.ravel().astype(bool)
        if inl.sum() < 4:
            raise DataError(source, f"only {int(inl.sum())} points agree within {ransac_mm} mm")
        H = fit_homography(und[inl], fp[inl])
    if H is None or not np.all(np.isfinite(H)):
        raise DataError(source, "no homography fits these points (degenerate configuration)")
    res = np.linalg.norm(_apply(H, und) - fp, axis=1)
    pose_from_homography(H, intr.K_u, source)  # refuses a mirrored or impossible view
    K_f, H_f = field_view(H, intr.K_u, intr.lens.size, fld or load_field())
    T = pose_from_homography(H_f, K_f, source)
    info = {"points": n, "inlier_count": int(inl.sum()), "ransac_mm": ransac_mm if n > 4 else None}
    return Alignment(intr, H_f, T, K_f, "points", res, inl, info)


# ----------------------------------------------------------------------------- from the field's own lines

def whiteness(bgr: np.ndarray, line_px: float) -> np.ndarray:
    """How much each pixel looks like a thin white line: the white top-hat of the smallest channel
    (white is bright in all three, the carpet is not), float32."""
    m = bgr.min(axis=2).astype(np.float32)
    k = int(max(5, 2 * round(2.5 * line_px) + 1))
    kern = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    return cv2.morphologyEx(m, cv2.MORPH_TOPHAT, kern)


def _hsv(bgr):
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)


def _hue_mask(hsv, lo, hi, s_min=70, v_min=60):
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    return ((h >= lo) & (h <= hi) & (s >= s_min) & (v >= v_min)).astype(np.uint8)


def _carpet_quad(raw: np.ndarray, lens, K_n: np.ndarray):
    """The four corners of the green carpet, in pixels of the pinhole view K_n, or None. The carpet
    is found in the raw image and only its outline is undistorted, so any lens will do."""
    hsv = _hsv(raw)
    green = _hue_mask(hsv, 35, 95, 50, 35)
    H, W = green.shape
    k = max(3, int(0.012 * max(W, H)) | 1)
    green = cv2.morphologyEx(green, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(green)
    if n < 2:
        return None
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[big, cv2.CC_STAT_AREA] < 0.03 * W * H:
        return None
    cnts, _ = cv2.findContours((lab == big).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(cnts, key=cv2.contourArea).reshape(-1, 2).astype(float)
    und = lens.raw_to_undistorted(c, K_n).astype(np.float32)
    hull = cv2.convexHull(und)
    peri = cv2.arcLength(hull, True)
    for eps in np.linspace(0.005, 0.1, 40):
        q = cv2.approxPolyDP(hull, eps * peri, True)
        if len(q) == 4:
            return q.reshape(4, 2).astype(float)
    return cv2.boxPoints(cv2.minAreaRect(hull)).astype(float)


def _model_samples(fld: Field, step: float, end_gap: float):
    """Points on the field's line centres with their unit normals and kind (0 segment, 1 circle arc)."""
    pts, nrm, kind, ref = [], [], [], []
    for s in fld.lines:
        a, b = s.start, s.end
        L = float(np.linalg.norm(b - a))
        d = (b - a) / L
        n = np.array([-d[1], d[0]])
        m = max(2, int((L - 2 * end_gap) // step))
        for t in np.linspace(end_gap, L - end_gap, m):
            pts.append(a + d * t)
            nrm.append(n)
            kind.append(0)
            ref.append(a)
    for arc in fld.arcs:
        m = max(12, int(2 * math.pi * arc.radius / step))
        for ang in np.linspace(arc.start_angle, arc.end_angle, m, endpoint=False):
            n = np.array([math.cos(ang), math.sin(ang)])
            p = arc.center + arc.radius * n
            # where the halfway line crosses the circle the normal search sees two lines
            if any(abs(_point_segment_distance(p, s.start, s.end)) < end_gap for s in fld.lines):
                continue
            pts.append(p)
            nrm.append(n)
            kind.append(1)
            ref.append(arc.center)
    return np.array(pts), np.array(nrm), np.array(kind), np.array(ref)


def _point_segment_distance(p, a, b):
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0, 1)
    return float(np.linalg.norm(p - a - t * ab))


def _sample(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples of a float image at pixel positions (..., 2); 0 outside."""
    sh = uv.shape[:-1]
    flat = uv.reshape(-1, 2).astype(np.float32)
    n = len(flat)
    w = 4096
    pad = (-n) % w
    mx = np.concatenate([flat[:, 0], np.full(pad, -10, np.float32)]).reshape(-1, w)
    my = np.concatenate([flat[:, 1], np.full(pad, -10, np.float32)]).reshape(-1, w)
    out = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.ravel()[:n].reshape(sh)


MIN_FOUND_FRACTION = 0.7   # of the visible model samples that must find their line in an accepted auto fit


class _LineFitter:
    """Model-based fit: search along each projected line sample's normal for the white line centre,
    then fit the homography to those hits by robust least squares in field millimetres."""

    def __init__(self, intr: Intrinsics, raw: np.ndarray, fld: Field, K_u: np.ndarray):
        self.intr, self.raw, self.fld = intr, raw, fld
        self.lens, self.K_u = intr.lens, K_u

    def prepare(self, H: np.ndarray):
        lens, K_u = self.lens, self.K_u
        # the line's width in raw pixels near the field centre sets the filter and the sampling
        c = np.array([[0.0, 0.0], [100.0, 0.0]])
        uv = lens.undistorted_to_raw(_apply(np.linalg.inv(H), c), K_u)
        self.px_per_mm = float(np.linalg.norm(uv[1] - uv[0]) / 100.0)
        self.line_px = max(1.0, self.fld.line_width * self.px_per_mm)
        self.white = whiteness(self.raw, self.line_px)
        step = max(20.0, 2.0 / self.px_per_mm)
        gap = max(60.0, 4.0 * self.fld.line_width)
        self.P, self.N, self.kind, self.ref = _model_samples(self.fld, step, gap)

    def project(self, H, p):
        return self.lens.undistorted_to_raw(_apply(np.linalg.inv(H), p), self.K_u)

    def score(self, H) -> float:
        """Mean line evidence under the projected model (for choosing among initial guesses)."""
        uv = self.project(H, self.P)
        W, Hh = self.lens.size
        ok = (uv[:, 0] >= 0) & (uv[:, 0] < W) & (uv[:, 1] >= 0) & (uv[:, 1] < Hh)
        if ok.mean() < 0.5:
            return 0.0
        v = _sample(self.white, uv)
        return float(np.mean(np.where(ok, v, 0)))

    def search(self, H, radius_px: float):
        """Line centres (undistorted px) found along the normals; with the model samples they match."""
        P, N = self.P, self.N
        uv = self.project(H, P)
        uv2 = self.project(H, P + N * 10.0)
        nr = uv2 - uv
        nl = np.linalg.norm(nr, axis=1, keepdims=True)
        nr = nr / np.maximum(nl, 1e-9)
        offs = np.arange(-radius_px, radius_px + 1e-9, 0.5)
        prof = _sample(self.white, uv[:, None, :] + offs[None, :, None] * nr[:, None, :])
        W, Hh = self.lens.size
        inside = (uv[:, 0] > radius_px) & (uv[:, 0] < W - 1 - radius_px) & (uv[:, 1] > radius_px) \
            & (uv[:, 1] < Hh - 1 - radius_px)
        k = np.argmax(prof, axis=1)
        peak = prof[np.arange(len(prof)), k]
        # a line is an isolated ridge: its peak stands well above this field's typical ridge height
        good = inside & (peak > 0.35 * np.percentile(peak[inside], 75) if inside.any() else inside)
        good &= (k > 0) & (k < len(offs) - 1)
        # sub-pixel centre: centroid of the ridge above half its height, within a line width of the peak
        half = max(2, int(round(self.line_px * 1.5 / 0.5)))
        idx = np.clip(k[:, None] + np.arange(-half, half + 1)[None, :], 0, len(offs) - 1)
        vals = prof[np.arange(len(prof))[:, None], idx]
        wts = np.clip(vals - 0.5 * peak[:, None], 0, None)
        sw = wts.sum(axis=1)
        off = np.where(sw > 0, (wts * offs[idx]).sum(axis=1) / np.maximum(sw, 1e-12), offs[k])
        found = uv + off[:, None] * nr
        und = self.lens.raw_to_undistorted(found[good], self.K_u)
        return und, good

    def found_fraction(self, H, good) -> float:
        """The share of the model samples in view under H whose line the last search found."""
        if good is None or len(good) != len(self.P):
            return 0.0
        uv = self.project(H, self.P)
        W, Hh = self.lens.size
        m = 4.0
        inside = (uv[:, 0] > m) & (uv[:, 0] < W - 1 - m) & (uv[:, 1] > m) & (uv[:, 1] < Hh - 1 - m)
        return float((good & inside).sum() / max(int(inside.sum()), 1))

    def fit(self, H0, und, good, f_scale_mm: float):
        from scipy.optimize import least_squares

        P, N, kind, ref = self.P[good], self.N[good], self.kind[good], self.ref[good]
        rad = self.fld.arcs[0].radius if self.fld.arcs else 0.0
        # normalise both sides so that the eight parameters are of one size
        cu = und.mean(axis=0)
        su = und.std() + 1e-9
        Tu = np.array([[1 / su, 0, -cu[0] / su], [0, 1 / su, -cu[1] / su], [0, 0, 1]])
        sf = 1000.0
        Tf = np.diag([1 / sf, 1 / sf, 1.0])
        Hn0 = Tf @ H0 @ np.linalg.inv(Tu)
        Hn0 = Hn0 / Hn0[2, 2]
        un = _apply(Tu, und)
        circ = kind == 1

        def resid(h):
            Hn = np.append(h, 1.0).reshape(3, 3)
            q = _apply(Hn, un) * sf
            r = np.einsum("ij,ij->i", q - P, N)
            if circ.any():
                r[circ] = np.linalg.norm(q[circ] - ref[circ], axis=1) - rad
            return r

        sol = least_squares(resid, Hn0.ravel()[:8], loss="soft_l1", f_scale=f_scale_mm, method="trf", x_scale="jac")
        Hn = np.append(sol.x, 1.0).reshape(3, 3)
        H = np.linalg.inv(Tf) @ Hn @ Tu
        return H / H[2, 2], resid(sol.x)


def _goal_evidence(und_bgr: np.ndarray, H: np.ndarray, fld: Field, K_u, C) -> float:
    """> 0 when the yellow goal sits at +x under H, < 0 when the colours say the field is turned round."""
    hsv = _hsv(und_bgr)
    yellow = _hue_mask(hsv, 20, 38, 80, 80)
    sky = _hue_mask(hsv, 90, 112, 80, 80)
    Hi = np.linalg.inv(H)
    Hh, W = yellow.shape
    score = {}
    for sign in (1, -1):
        x0 = sign * fld.length / 2
        x1 = sign * (fld.length / 2 + fld.goal_depth)
        poly = np.array([[x0, -fld.goal_width / 2], [x1, -fld.goal_width / 2], [x1, fld.goal_width / 2],
                         [x0, fld.goal_width / 2]])
        m = np.zeros((Hh, W), np.uint8)
        # the goal's footprint and its top, which parallax moves outwards in the image
        for z in (0.0, fld.goal_height):
            g = poly if z == 0 else C[:2] + (poly - C[:2]) * C[2] / (C[2] - z)
            pix = _apply(Hi, g)
            cv2.fillConvexPoly(m, np.round(pix).astype(np.int32), 1)
        area = max(int(m.sum()), 1)
        score[sign] = (float((yellow & m).sum()) / area, float((sky & m).sum()) / area)
    return (score[1][0] + score[-1][1]) - (score[-1][0] + score[1][1])


def align_auto(intr: Intrinsics, raw_bgr: np.ndarray, fld: Field | None = None, initial: Alignment | None = None,
               source=None) -> Alignment:
    """Find the field's lines in an overhead image and fit the field model to them.

    The first guess comes from the green carpet's outline (or from `initial`, e.g. clicked points),
    the field's 180-degree symmetry is broken by the goal colours, and the fit then alternates a
    search for each projected line's centre along its normal with a robust homography fit, with a
    shrinking search window. Residuals are the hits' distances from the model lines, in mm.
    """
    fld = fld or load_field()
    lens = intr.lens
    W, Hh = lens.size
    if raw_bgr.shape[1] != W or raw_bgr.shape[0] != Hh:
        raise DataError(source, f"is {raw_bgr.shape[1]}x{raw_bgr.shape[0]}, the intrinsics are for {W}x{Hh}")
    if initial is not None:
        K_f, cands = initial.K_u, [initial.H]
    else:
        # a pinhole view at the lens's own focal length to find the carpet in
        K_n = np.array([[lens.K[0, 0], 0, (W - 1) / 2], [0, lens.K[1, 1], (Hh - 1) / 2], [0, 0, 1.0]])
        quad = _carpet_quad(raw_bgr, lens, K_n)
        if quad is None:
            raise DataError(source, "no green carpet found: cannot place the field (give --points)")
        hx, hy = fld.carpet_half_extent
        model = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], float)
        raw_cands = []
        for flip in (False, True):
            q = quad[::-1] if flip else quad
            for sh in range(4):
                qq = np.roll(q, sh, axis=0)
                Hc = cv2.getPerspectiveTransform(qq.astype(np.float32), model.astype(np.float32)).astype(float)
                try:
                    pose_from_homography(Hc, K_n)
                except DataError:
                    continue
                raw_cands.append(Hc)
        if not raw_cands:
            raise DataError(source, "the carpet's outline gives no physically possible view")
        K_f, _ = field_view(raw_cands[0], K_n, lens.size, fld)
        cands = [Hc @ K_n @ np.linalg.inv(K_f) for Hc in raw_cands]
        cands = [Hc / Hc[2, 2] for Hc in cands]
    fitter = _LineFitter(intr, raw_bgr, fld, K_f)
    fitter.prepare(cands[0])
    scored = sorted(((fitter.score(Hc), k) for k, Hc in enumerate(cands)), reverse=True)
    # refine the best two (a turned-round field scores the same) and let the goals decide
    best = []
    for _, k in scored[:2] if initial is None else scored[:1]:
        Hk = cands[k]
        fitter.prepare(Hk)
        Hk, res, good = _refine(fitter, Hk)
        best.append((Hk, res, good, fitter.found_fraction(Hk, good)))
    if len(best) == 2:
        und = lens.undistort_image(raw_bgr, K_f)
        ev = [_goal_evidence(und, b[0], fld, K_f, pose_from_homography(b[0], K_f)[:3, 3]) for b in best]
        pick = int(np.argmax(ev))
        if max(abs(e) for e in ev) < 0.02:
            raise DataError(source, "cannot tell the two halves of the field apart: no goal colours seen "
                                    "(give --points)")
        H, res, good, found = best[pick]
    else:
        H, res, good, found = best[0]
    if good.sum() < 20:
        raise DataError(source, f"only {int(good.sum())} line points found: this does not look like the field")
    # The residuals only count the samples that found a line, so a model that sits on a few real
    # lines and misses the rest (a wrong first guess: the carpet cut off by the image edge) would
    # look perfect. A right fit finds nearly every visible sample (robots and beacons hide a few).
    if found < MIN_FOUND_FRACTION:
        raise DataError(source, f"the fitted field model finds only {found:.0%} of the field lines it should see "
                                "(the carpet's outline gave a wrong first guess: is the whole field in view?); "
                                "give --points")
    # the final field view from the fitted homography
    K_final, H = field_view(H, K_f, lens.size, fld)
    T = pose_from_homography(H, K_final, source)
    inl = np.abs(res) < max(3 * 1.4826 * np.median(np.abs(res)), 5.0)
    info = {"line_samples": int(len(good)), "line_hits": int(good.sum()), "inlier_count": int(inl.sum())}
    return Alignment(intr, H, T, K_final, "auto", np.abs(res), inl, info)


def _refine(fitter: _LineFitter, H):
    lp = fitter.line_px
    good = None
    res = np.zeros(0)
    for radius, fs in ((max(10.0, 5 * lp), 40.0), (max(7.0, 3.5 * lp), 20.0), (max(5.0, 2.5 * lp), 10.0),
                       (max(4.0, 2 * lp), 6.0), (max(3.0, 1.5 * lp), 5.0), (max(3.0, 1.5 * lp), 5.0)):
        und, good = fitter.search(H, radius)
        if good.sum() < 8:
            break
        H, r = fitter.fit(H, und, good, fs)
        res = np.zeros(len(good))
        res[good] = r
    if good is None:
        good = np.zeros(0, bool)
    return H, res[good], good


def median_image(paths: list[Path], limit: int = 15) -> np.ndarray:
    """The per-pixel median of up to `limit` frames spread over a sequence: moving robots vanish."""
    from .images import read_bgr, check_size

    step = max(1, len(paths) // limit)
    pick = paths[::step][:limit]
    imgs = []
    for p in pick:
        im = read_bgr(p)
        if imgs:
            check_size(p, im, (imgs[0].shape[1], imgs[0].shape[0]), f"the first frame ({pick[0].name})")
        imgs.append(im)
    return np.median(np.stack(imgs), axis=0).astype(np.uint8) if len(imgs) > 2 else imgs[0]
