"""Intrinsic calibration of the overhead camera from board images, and the `OVERHEAD.json` file.

`cmdash-overhead-intrinsics/1`:

    {"format": "cmdash-overhead-intrinsics/1",
     "model": "standard" | "fisheye",
     "image_size": [W, H],                       // pixels
     "camera_matrix": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],
     "distortion": [k1, k2, p1, p2, k3] | [k1, k2, k3, k4],   // OpenCV's order for the model
     "undistorted": {"camera_matrix": K_u, "image_size": [W, H], "alpha": 1.0},
     "rms_px": 0.08,                             // over every detected corner of every used view
     "views": [{"image": "a.png", "found": true, "points": 54, "rms_px": 0.07}, ...],
     "not_found": ["b.png"],                     // views where the board was not found (not fatal)
     "board": {...}}                             // the board file's contents

`undistorted` is the pinhole view the field alignment works in (see lens.Lens.undistorted_matrix).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..io.atomic import read_json
from .board import Board, Detection, detect
from .images import check_size, list_images, read_bgr
from .lens import MODELS, Lens

FORMAT = "cmdash-overhead-intrinsics/1"
MIN_VIEWS = 3


@dataclass
class View:
    image: str
    found: bool
    points: int = 0
    rms_px: float | None = None
    detection: Detection | None = None
    rvec: np.ndarray | None = None
    tvec: np.ndarray | None = None
    residuals: np.ndarray | None = None  # (N, 2) pixels, reprojected - detected


@dataclass
class Intrinsics:
    """A calibrated lens and the undistorted view (K_u) the alignment uses."""

    lens: Lens
    K_u: np.ndarray
    alpha: float = 1.0
    rms_px: float | None = None
    views: list[View] = field(default_factory=list)
    board: Board | None = None

    @property
    def size(self) -> tuple[int, int]:
        return self.lens.size

    def to_json(self) -> dict:
        d = {"format": FORMAT, **self.lens.to_dict(),
             "undistorted": {"camera_matrix": np.asarray(self.K_u).tolist(), "image_size": list(self.lens.size),
                             "alpha": self.alpha}}
        if self.rms_px is not None:
            d["rms_px"] = self.rms_px
        if self.views:
            d["views"] = [{"image": v.image, "found": v.found, "points": v.points, "rms_px": v.rms_px}
                          for v in self.views]
            d["not_found"] = [v.image for v in self.views if not v.found]
        if self.board is not None:
            d["board"] = self.board.to_json()
        return d


def intrinsics_from_dict(d: dict, path: str | Path | None = None) -> Intrinsics:
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        got = d.get("format") if isinstance(d, dict) else None
        raise DataError(path, f"unknown format {got!r}, expected {FORMAT!r}")
    try:
        W, H = (int(x) for x in d["image_size"])
        lens = Lens(str(d["model"]), W, H, np.asarray(d["camera_matrix"], float), np.asarray(d["distortion"], float))
        und = d.get("undistorted") or {}
        alpha = float(und.get("alpha", 1.0))
        K_u = np.asarray(und["camera_matrix"], float).reshape(3, 3) if "camera_matrix" in und \
            else lens.undistorted_matrix(alpha)
        if W <= 0 or H <= 0 or not (lens.K[0, 0] > 0 and lens.K[1, 1] > 0 and K_u[0, 0] > 0 and K_u[1, 1] > 0):
            raise ValueError("image size and focal lengths must be positive")
    except (KeyError, TypeError, ValueError) as e:
        msg = f"missing key {e}" if isinstance(e, KeyError) else str(e)
        raise DataError(path, f"bad intrinsics: {msg}") from None
    return Intrinsics(lens, K_u, alpha, d.get("rms_px"))


def load_intrinsics(path: str | Path) -> Intrinsics:
    return intrinsics_from_dict(read_json(path), path)


def detect_views(board: Board, images_dir: str | Path, progress=None) -> tuple[list[View], tuple[int, int]]:
    """Detect the board in every image of a folder; all images must share one size."""
    files = list_images(images_dir)
    views: list[View] = []
    size = None
    it = progress(files) if progress else files
    for p in it:
        img = read_bgr(p)
        if size is None:
            size = (img.shape[1], img.shape[0])
        else:
            check_size(p, img, size, f"the first image ({files[0].name})")
        gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        det = detect(board, gray)
        views.append(View(p.name, det is not None, 0 if det is None else len(det.image_points), detection=det))
    return views, size


def calibrate_views(views: list[View], size: tuple[int, int], model: str = "standard", alpha: float = 1.0,
                    board: Board | None = None, images_dir: str | Path | None = None) -> Intrinsics:
    """Fit the lens to the detected views (OpenCV's calibrateCamera or fisheye.calibrate)."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}")
    used = [v for v in views if v.found]
    if not used:
        raise DataError(images_dir, f"the board was not found in any of the {len(views)} image(s)")
    if len(used) < MIN_VIEWS:
        raise DataError(images_dir, f"the board was found in only {len(used)} image(s) "
                                    f"({', '.join(v.image for v in used)}); at least {MIN_VIEWS} are needed")
    obj = [v.detection.object_points.astype(np.float64) for v in used]
    img = [v.detection.image_points.astype(np.float64) for v in used]
    try:
        if model == "standard":
            rms, K, D, rvecs, tvecs = cv2.calibrateCamera([o.astype(np.float32) for o in obj],
                                                          [i.astype(np.float32) for i in img], size, None, None)[:5]
        else:
            flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
            crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
            K0 = _fisheye_initial_guess(obj, img, size)
            rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
                [o.reshape(-1, 1, 3) for o in obj], [i.reshape(-1, 1, 2) for i in img], size, K0, np.zeros(4),
                flags=flags | cv2.fisheye.CALIB_USE_INTRINSIC_GUESS, criteria=crit)
    except cv2.error as e:
        raise DataError(images_dir, f"calibration failed ({str(e).strip().splitlines()[-1]}); "
                                    "add views that tilt the board and cover the image corners") from None
    lens = Lens(model, size[0], size[1], K, np.asarray(D, float).ravel())
    total_sq, total_n = 0.0, 0
    for v, o, i, r, t in zip(used, obj, img, rvecs, tvecs):
        proj = project_board(lens, o, np.asarray(r, float).ravel(), np.asarray(t, float).ravel())
        res = proj - i
        v.rvec, v.tvec, v.residuals = np.asarray(r, float).ravel(), np.asarray(t, float).ravel(), res
        sq = float((res ** 2).sum())
        v.rms_px = float(np.sqrt(sq / len(i)))
        total_sq += sq
        total_n += len(i)
    rms_px = float(np.sqrt(total_sq / total_n))
    if not np.all(np.isfinite(lens.K)) or not np.all(np.isfinite(lens.dist)):
        raise DataError(images_dir, "calibration diverged (non-finite parameters)")
    return Intrinsics(lens, lens.undistorted_matrix(alpha), alpha, rms_px, views, board)


def _fisheye_initial_guess(obj, img, size) -> np.ndarray:
    """A focal length guess from the board homographies (fisheye.calibrate's own guess fails on
    narrow-angle lenses): each view's homography gives f from the orthogonality of its columns."""
    W, H = size
    cx, cy = (W - 1) / 2, (H - 1) / 2
    fs = []
    for o, i in zip(obj, img):
        Hm, _ = cv2.findHomography(o[:, :2], i, 0)
        if Hm is None:
            continue
        h = Hm.copy()
        h[0] -= cx * h[2]
        h[1] -= cy * h[2]
        h1, h2 = h[:, 0], h[:, 1]
        # h1.h2 = 0 and |h1| = |h2| with K = diag(f, f, 1)
        den = h1[2] * h2[2]
        if abs(den) > 1e-12:
            f2 = -(h1[0] * h2[0] + h1[1] * h2[1]) / den
            if f2 > 0:
                fs.append(np.sqrt(f2))
        den = h1[2] ** 2 - h2[2] ** 2
        if abs(den) > 1e-12:
            f2 = -((h1[0] ** 2 + h1[1] ** 2) - (h2[0] ** 2 + h2[1] ** 2)) / den
            if f2 > 0:
                fs.append(np.sqrt(f2))
    f = float(np.median(fs)) if fs else 0.5 * max(W, H)
    return np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])


def project_board(lens: Lens, obj: np.ndarray, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """Board points (N, 3) mm seen at pose (rvec, tvec) to raw pixels (N, 2)."""
    R, _ = cv2.Rodrigues(np.asarray(rvec, float))
    pc = np.asarray(obj, float) @ R.T + np.asarray(tvec, float)
    return lens.project(pc)


def calibrate_folder(board: Board, images_dir: str | Path, model: str = "standard", alpha: float = 1.0,
                     progress=None) -> Intrinsics:
    """Detect, calibrate; for ChArUco boards detect once more through the first calibration and refit."""
    views, size = detect_views(board, images_dir, progress)
    intr = calibrate_views(views, size, model, alpha, board, images_dir)
    if board.type == "charuco":
        intr = refine_charuco(intr, board, images_dir, model, alpha)
    return intr


def refine_charuco(intr: Intrinsics, board: Board, images_dir: str | Path, model: str, alpha: float) -> Intrinsics:
    """Second ChArUco pass: the detector guesses each corner through the calibrated lens (a plain
    homography is pixels off near the edge of a wide-angle image, and its corner refinement then
    settles on the wrong spot). Views lost in the second pass keep their first detection."""
    cam = standard_proxy(intr.lens)
    if cam is None:
        return intr
    views = []
    for v in intr.views:
        if not v.found:
            views.append(View(v.image, False))
            continue
        gray = cv2.cvtColor(read_bgr(Path(images_dir) / v.image), cv2.COLOR_BGR2GRAY)
        det = detect(board, gray, cam) or v.detection
        views.append(View(v.image, True, len(det.image_points), detection=det))
    refined = calibrate_views(views, intr.size, model, alpha, board, images_dir)
    return refined if refined.rms_px <= intr.rms_px * 1.05 else intr


def standard_proxy(lens: Lens, tol_px: float = 0.3):
    """(K, distortion) of OpenCV's standard model for `lens`; for a fisheye lens a rational
    8-coefficient fit over the image, or None when that fit is worse than `tol_px`."""
    if lens.model == "standard":
        return lens.K, lens.dist
    from scipy.optimize import least_squares

    W, H = lens.size
    u, v = np.meshgrid(np.linspace(0, W - 1, 24), np.linspace(0, H - 1, 18))
    uv = np.column_stack([u.ravel(), v.ravel()])
    xy = lens.pixels_to_normalized(uv)

    def res(k):
        return (Lens("standard", W, H, lens.K, k).normalized_to_pixels(xy) - uv).ravel()

    fit = least_squares(res, np.zeros(8), method="lm")
    if np.abs(fit.fun).max() > tol_px:
        return None
    return lens.K, fit.x


def opencv_reference_rms(views: list[View], size: tuple[int, int], model: str = "standard") -> float:
    """The RMS that OpenCV's own calibration reaches on the same detections, with its default start
    (and, for the fisheye model, the same zero skew as ours)."""
    used = [v for v in views if v.found]
    obj = [v.detection.object_points.astype(np.float32) for v in used]
    img = [v.detection.image_points.astype(np.float32) for v in used]
    if model == "standard":
        return float(cv2.calibrateCamera(obj, img, size, None, None)[0])
    return float(cv2.fisheye.calibrate([o.reshape(-1, 1, 3).astype(np.float64) for o in obj],
                                       [i.reshape(-1, 1, 2).astype(np.float64) for i in img], size,
                                       np.eye(3), np.zeros(4),
                                       flags=cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW)[0])


def write_report(intr: Intrinsics, images_dir: str | Path, out_dir: str | Path) -> Path:
    """Per-view errors (table and bar chart), residual scatter, and a raw/undistorted view pair."""
    from ..evaluate.report import Report, new_figure

    rep = Report("Overhead camera: intrinsic calibration")
    L = intr.lens
    used = [v for v in intr.views if v.found]
    rep.text(f"Model {L.model}, image {L.width}x{L.height}, {len(used)} of {len(intr.views)} views used, "
             f"RMS reprojection error {intr.rms_px:.4f} px.")
    K = L.K
    rep.table(["fx", "fy", "cx", "cy", "distortion"],
              [[float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                ", ".join(f"{x:.5g}" for x in L.dist)]], "Camera matrix (pixels) and distortion")
    rep.table(["image", "found", "points", "RMS (px)"],
              [[v.image, "yes" if v.found else "no", v.points, "" if v.rms_px is None else float(v.rms_px)]
               for v in intr.views], "Per-view reprojection error")
    fig = new_figure(7, 3.2)
    ax = fig.add_subplot(1, 2, 1)
    ax.bar(range(len(used)), [v.rms_px for v in used], color="#3a7")
    ax.axhline(intr.rms_px, color="k", lw=0.8, ls="--")
    ax.set_xlabel("view")
    ax.set_ylabel("RMS error (px)")
    ax.set_title("per-view error")
    ax2 = fig.add_subplot(1, 2, 2)
    res = np.concatenate([v.residuals for v in used])
    ax2.scatter(res[:, 0], res[:, 1], s=2, alpha=0.5)
    ax2.set_aspect("equal")
    ax2.set_xlabel("du (px)")
    ax2.set_ylabel("dv (px)")
    ax2.set_title("residuals")
    fig.tight_layout()
    rep.figure(fig, "errors.png", "Per-view RMS error (dashed: overall) and every corner's residual")
    first = used[0]
    img = read_bgr(Path(images_dir) / first.image)
    drawn = img.copy()
    proj = first.detection.image_points + first.residuals
    for (u, v), (pu, pv) in zip(first.detection.image_points, proj):
        cv2.circle(drawn, (int(round(u * 4)), int(round(v * 4))), 12, (0, 0, 255), 1, cv2.LINE_AA, shift=2)
        cv2.drawMarker(drawn, (int(round(pu)), int(round(pv))), (0, 255, 0), cv2.MARKER_CROSS, 5, 1)
    und = L.undistort_image(img, intr.K_u)
    rep.image(np.ascontiguousarray(drawn[..., ::-1]), "view_raw.png",
              f"{first.image}: detected corners (red) and reprojected (green)")
    rep.image(np.ascontiguousarray(und[..., ::-1]), "view_undistorted.png",
              f"{first.image} undistorted (the view the field alignment uses, alpha {intr.alpha})")
    rep.numbers = {"rms_px": intr.rms_px, "per_view_rms_px": {v.image: v.rms_px for v in used},
                   "not_found": [v.image for v in intr.views if not v.found]}
    return rep.write(out_dir)
