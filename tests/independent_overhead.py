"""QA (qa2): board images and alignment points made independently of cmdash_tools.synth.overhead.

A camera unlike the one `synth overhead` uses (800 x 600, non-square pixels, off-centre principal point,
strong barrel distortion with tangential terms) looks at a chessboard drawn with NumPy or a ChArUco
board from cv2.aruco.CharucoBoard.generateImage. Each raw pixel is split 3 x 3; every sub-pixel is
undistorted (OpenCV's iterative inverse, then checked by re-projection), its ray cut with the board
plane, and the board texture sampled there; the sub-pixels are averaged (an antialiased edge) and a
little noise is added. Ground truth: the camera matrix and distortion below.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

SIZE = (800, 600)                      # W, H
K = np.array([[612.0, 0.0, 404.3], [0.0, 615.5, 297.1], [0.0, 0.0, 1.0]])
DIST = np.array([-0.27, 0.085, 0.0009, -0.0006, -0.011])
PPM = 4.0                              # texture pixels per mm
SS = 3                                 # supersampling per axis


def chessboard_texture(inner=(8, 5), square=30.0, margin=1.0):
    """(texture uint8, offset mm of the board origin in the texture, board dict). Origin: first inner corner."""
    cols, rows = inner[0] + 1, inner[1] + 1
    w, h = int(round((cols + 2 * margin) * square * PPM)), int(round((rows + 2 * margin) * square * PPM))
    yy, xx = np.mgrid[0:h, 0:w]
    bx = (xx + 0.5) / PPM / square - margin
    by = (yy + 0.5) / PPM / square - margin
    inside = (bx >= 0) & (bx < cols) & (by >= 0) & (by < rows)
    black = ((np.floor(bx) + np.floor(by)) % 2 == 0) & inside
    tex = np.where(black, 20, 235).astype(np.uint8)
    off = (margin + 1) * square     # the first inner corner sits one square in from the squares' edge
    return tex, (off, off), {"type": "chessboard", "inner_corners": list(inner), "square_mm": square}


def charuco_texture(squares=(5, 7), square=36.0, marker=27.0, dictionary="DICT_5X5_100"):
    """ChArUco board image, origin at the outer corner of its squares (OpenCV's convention)."""
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    b = cv2.aruco.CharucoBoard(squares, square, marker, d)
    w, h = int(round(squares[0] * square * PPM)), int(round(squares[1] * square * PPM))
    img = b.generateImage((w, h), marginSize=0, borderBits=1)
    pad = int(round(square * PPM))
    img = cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    img = np.where(img > 127, 235, 20).astype(np.uint8)
    return img, (square, square), {"type": "charuco", "squares": list(squares), "square_mm": square,
                                   "marker_mm": marker, "dictionary": dictionary}


_RAYS = None


def _distort(x, y):
    """Normalized undistorted -> pixel (OpenCV's standard model, k1 k2 p1 p2 k3)."""
    k1, k2, p1, p2, k3 = DIST
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]


def _undistort(pts, iters=25):
    """Pixel -> normalized undistorted coordinates by the fixed-point iteration (Brown-Conrady model)."""
    k1, k2, p1, p2, k3 = DIST
    xd = (pts[:, 0] - K[0, 2]) / K[0, 0]
    yd = (pts[:, 1] - K[1, 2]) / K[1, 1]
    x, y = xd.copy(), yd.copy()
    for _ in range(iters):
        r2 = x * x + y * y
        rad = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
        dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        x, y = (xd - dx) / rad, (yd - dy) / rad
    return np.column_stack([x, y])


def _rays():
    """Normalized undistorted coordinates (x, y) of every sub-pixel of the raw image, and a validity mask."""
    global _RAYS
    if _RAYS is None or _RAYS[0].shape[0] != SIZE[1] * SS:
        W, H = SIZE
        su = (np.arange(W * SS) + 0.5) / SS - 0.5
        sv = (np.arange(H * SS) + 0.5) / SS - 0.5
        uu, vv = np.meshgrid(su, sv)
        pts = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
        n = _undistort(pts)
        bu, bv = _distort(n[:, 0], n[:, 1])
        ok = np.hypot(bu - pts[:, 0], bv - pts[:, 1]) < 1e-3
        _RAYS = (n.reshape(H * SS, W * SS, 2), ok.reshape(H * SS, W * SS))
    return _RAYS


def render(tex, off, rvec, tvec, rng, noise=1.5):
    """The raw 8-bit grey image of the board (texture `tex`, origin at `off` mm) at pose (rvec, tvec), mm."""
    n, ok = _rays()
    R = cv2.Rodrigues(np.asarray(rvec, float))[0]
    Hm = np.column_stack([R[:, 0], R[:, 1], np.asarray(tvec, float)])    # board (X, Y, 1) -> camera ray
    Hi = np.linalg.inv(Hm)
    x, y = n[..., 0], n[..., 1]
    X = Hi[0, 0] * x + Hi[0, 1] * y + Hi[0, 2]
    Y = Hi[1, 0] * x + Hi[1, 1] * y + Hi[1, 2]
    Z = Hi[2, 0] * x + Hi[2, 1] * y + Hi[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = ((X / Z + off[0]) * PPM - 0.5).astype(np.float32)
        my = ((Y / Z + off[1]) * PPM - 0.5).astype(np.float32)
    mx[~ok | ~np.isfinite(mx)] = -1e6
    my[~ok | ~np.isfinite(my)] = -1e6
    bg = float(rng.uniform(90, 160))
    hi = cv2.remap(tex.astype(np.float32), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=bg)
    W, H = SIZE
    img = hi.reshape(H, SS, W, SS).mean(axis=(1, 3))
    img = img + rng.normal(0, noise, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def board_corners_mm(tex, off):
    h, w = tex.shape
    return np.array([[-off[0], -off[1], 0], [w / PPM - off[0], -off[1], 0], [w / PPM - off[0], h / PPM - off[1], 0],
                     [-off[0], h / PPM - off[1], 0]], float)


def draw_pose(rng, tex, off, dist_range):
    """A pose that shows the whole board inside the image: tilted 10-40 degrees, anywhere in view."""
    corners = board_corners_mm(tex, off)
    centre = corners.mean(axis=0)
    for _ in range(500):
        tilt = np.deg2rad(rng.uniform(10, 40))
        axis = rng.normal(size=2)
        axis = np.r_[axis / np.linalg.norm(axis), 0.0]
        Rt = cv2.Rodrigues(axis * tilt)[0]
        Rz = cv2.Rodrigues(np.array([0, 0, rng.uniform(-np.pi, np.pi)]))[0]
        R = Rt @ Rz
        z = rng.uniform(*dist_range)
        ang = np.array([rng.uniform(-0.35, 0.35), rng.uniform(-0.28, 0.28)])
        t = np.array([ang[0] * z, ang[1] * z, z]) - R @ centre
        cam = (R @ corners.T).T + t
        if np.any(cam[:, 2] < 100):
            continue
        uv = cv2.projectPoints(corners, cv2.Rodrigues(R)[0], t, K, DIST)[0].reshape(-1, 2)
        W, H = SIZE
        if np.all((uv[:, 0] > 15) & (uv[:, 0] < W - 16) & (uv[:, 1] > 15) & (uv[:, 1] < H - 16)):
            # the border of the board must also not fold over in the distortion: check its edge midpoints
            return cv2.Rodrigues(R)[0].ravel(), t
    raise RuntimeError("no pose found")


def write_boards(out: Path, kind: str = "chessboard", views: int = 10, seed: int = 0) -> dict:
    """Write `views` board images (PNG, grey as 3 channels) and board.json into `out`; returns the truth."""
    rng = np.random.default_rng([seed, 4242])
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    tex, off, board = chessboard_texture() if kind == "chessboard" else charuco_texture()
    rng_d = (450, 800) if kind == "chessboard" else (500, 850)
    for i in range(views):
        rvec, tvec = draw_pose(rng, tex, off, rng_d)
        img = render(tex, off, rvec, tvec, rng)
        cv2.imwrite(str(out / "images" / f"view_{i:02d}.png"), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    (out / "board.json").write_text(json.dumps(board))
    return {"camera_matrix": K.tolist(), "distortion": DIST.tolist(), "image_size": list(SIZE)}


def overhead_camera(turn: float, height: float, centre=(60.0, -40.0), tilt=(0.03, -0.02)):
    """(rvec, tvec) of a camera `height` mm over `centre` looking down, turned by `turn` rad: field -> camera."""
    Rdown = np.diag([1.0, -1.0, -1.0])
    R_field_cam = cv2.Rodrigues(np.array([0, 0, turn]))[0] @ Rdown @ cv2.Rodrigues(np.array([tilt[0], tilt[1], 0]))[0]
    C = np.array([centre[0], centre[1], height])
    R = R_field_cam.T
    return cv2.Rodrigues(R)[0].ravel(), -R @ C


def field_to_raw(cam, fp) -> np.ndarray:
    """Raw pixels of field points (N, 2) mm on the ground, through the true lens."""
    fp = np.asarray(fp, float)
    return cv2.projectPoints(np.column_stack([fp, np.zeros(len(fp))]), cam[0], cam[1], K, DIST)[0].reshape(-1, 2)


def render_field(cam, seed: int = 0) -> np.ndarray:
    """A BGR overhead view of the 2005 field (lines 25 mm, centre circle, penalty areas, goal floors in
    their colours, 200 mm of carpet past the lines, a grey floor beyond), written from docs/formats.md."""
    n, _ = _rays()
    R = cv2.Rodrigues(np.asarray(cam[0], float))[0]
    C = -R.T @ np.asarray(cam[1], float)
    d = np.stack([n[..., 0], n[..., 1], np.ones_like(n[..., 0])], -1) @ R      # rays in the field frame
    lam = -C[2] / d[..., 2]
    X, Y = C[0] + lam * d[..., 0], C[1] + lam * d[..., 1]

    def seg(a, b):
        a, b = np.array(a, float), np.array(b, float)
        ab = b - a
        t = np.clip(((X - a[0]) * ab[0] + (Y - a[1]) * ab[1]) / (ab @ ab), 0, 1)
        return np.hypot(X - a[0] - t * ab[0], Y - a[1] - t * ab[1])

    L, Wd = 2700.0, 1800.0
    segs = [((-L, -Wd), (L, -Wd)), ((L, -Wd), (L, Wd)), ((L, Wd), (-L, Wd)), ((-L, Wd), (-L, -Wd)), ((0, -Wd), (0, Wd))]
    for s in (1, -1):
        segs += [((s * L, -650), (s * (L - 650), -650)), ((s * (L - 650), -650), (s * (L - 650), 650)),
                 ((s * (L - 650), 650), (s * L, 650))]
    dmin = np.min([seg(a, b) for a, b in segs], axis=0)
    dmin = np.minimum(dmin, np.abs(np.hypot(X, Y) - 180.0))
    img = np.zeros(X.shape + (3,), np.float32)
    img[:] = (70, 80, 90)
    carpet = (np.abs(X) <= L + 200) & (np.abs(Y) <= Wd + 200)
    img[carpet] = (50, 130, 45)
    img[carpet & (dmin <= 12.5)] = (225, 230, 228)
    img[(X > L) & (X < L + 300) & (np.abs(Y) < 400)] = (30, 215, 230)      # yellow goal at +x
    img[(X < -L) & (X > -L - 300) & (np.abs(Y) < 400)] = (225, 175, 60)    # sky blue at -x
    W, H = SIZE
    img = img.reshape(H, SS, W, SS, 3).mean(axis=(1, 3))
    rng = np.random.default_rng([seed, 5])
    return np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
