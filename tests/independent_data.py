"""A small, independent data generator for QA: data another team could bring, written from
formats.md alone. It uses neither cmdash_tools.synth nor chroma.model (no shared renderer, no shared
random coefficients): only NumPy, OpenCV's PNG writer and json.

- `uniform_set`: flat surfaces named other than ours (green_carpet, orange_panel, grey_card, ...), a
  distortion of another shape and size (a cos^4-like vignetting of Y, a V bias instead of U, a
  small U tilt), no distortion sidecar, optional other image size, set.json with unknown keys.
- `field_set`: labelled frames painted with simple geometry, a class list in another order
  (["none", "white", "green", "orange"] by default), masks with 0 = unlabelled (a band at the top
  and a margin round each object are left unlabelled), no camera_pose, unknown keys.
- `tekkotsu_set`: the real ERS-7 frames of tests/data/tekkotsu as a `kind: field` set without masks.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np

TEKKOTSU = Path(__file__).resolve().parent / "data" / "tekkotsu"
ERS7 = {"width": 208, "height": 160, "fx": 191.9, "fy": 192.2, "cx": 103.5, "cy": 79.5}

# True (Y, U, V) of each surface; names that are not in the toolkit's list.
SURFACES = {"green_carpet": (95, 105, 112), "orange_panel": (150, 85, 185), "grey_card": (135, 126, 131),
            "pale_blue_board": (160, 150, 110)}


def _write_yuv(path: Path, yuv: np.ndarray) -> None:
    """Y, U, V into the PNG's R, G, B (OpenCV writes B, G, R, hence the reversal)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), np.ascontiguousarray(yuv[:, :, ::-1]))


def _write_mask(path: Path, mask: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), np.ascontiguousarray(mask.astype(np.uint8)))


def _radius_norm(w: int, h: int) -> np.ndarray:
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    r = np.hypot(u - (w - 1) / 2, v - (h - 1) / 2)
    return r / r.max()


def distortion(true_yuv: np.ndarray, strength: float = 1.0) -> np.ndarray:
    """Our own distortion: Y vignetted by a cos^4-like falloff (~35% at the corner), V pulled down
    by up to 14 levels, U pushed up by a few levels along u only (not radially symmetric)."""
    h, w = true_yuv.shape[:2]
    rn = _radius_norm(w, h)
    out = true_yuv.astype(np.float64).copy()
    theta = np.arctan(rn * 0.9)
    out[..., 0] *= 1.0 - strength * (1.0 - np.cos(theta) ** 4) * 0.75
    out[..., 2] -= strength * 14.0 * rn ** 2
    u = np.linspace(-1, 1, w)[None, :]
    out[..., 1] += strength * 2.0 * u
    return out


def uniform_set(root: Path, frames: int = 8, seed: int = 7, size: tuple[int, int] = (208, 160),
                noise: float = 1.0, strength: float = 1.0, surfaces=None) -> Path:
    """A `kind: uniform` set; each surface appears at several exposures."""
    rng = np.random.default_rng(seed)
    w, h = size
    cam = dict(ERS7, width=w, height=h, cx=(w - 1) / 2, cy=(h - 1) / 2)
    names = list(surfaces or SURFACES)
    recs = []
    for k in range(frames):
        name = names[k % len(names)]
        gain = rng.uniform(0.8, 1.15)
        y, u, v = SURFACES[name]
        base = np.empty((h, w, 3))
        base[..., 0] = y * gain
        base[..., 1] = 128 + (u - 128) * gain
        base[..., 2] = 128 + (v - 128) * gain
        img = distortion(base, strength) + rng.normal(0, noise, base.shape)
        img = np.clip(np.floor(img + 0.5), 0, 255).astype(np.uint8)
        fid = f"s{k:03d}"
        _write_yuv(root / "img" / f"{fid}.png", img)
        recs.append({"id": fid, "image": f"img/{fid}.png", "surface": name, "exposure_gain": round(gain, 4)})
    meta = {"format": "cmdash-imageset/1", "kind": "uniform", "camera": cam, "frames": recs,
            "team": "QA independent", "recorded_with": {"tool": "independent_data.py", "seed": seed}}
    (root / "set.json").write_text(json.dumps(meta, indent=2))
    return root


# Painted-colour truth of the field classes (Y, U, V).
PAINT = {"green": (90, 110, 115), "white": (200, 128, 128), "orange": (140, 80, 190), "yellow": (170, 50, 150),
         "pink": (150, 140, 190)}


def field_set(root: Path, frames: int = 6, seed: int = 3, classes=("none", "white", "green", "orange"),
              size: tuple[int, int] = (208, 160), distorted: bool = False, noise: float = 2.0,
              with_masks: bool = True) -> Path:
    """A labelled `kind: field` set painted with simple geometry (green floor, white lines, orange disc)."""
    rng = np.random.default_rng(seed)
    w, h = size
    classes = list(classes)
    cam = dict(ERS7, width=w, height=h, cx=(w - 1) / 2, cy=(h - 1) / 2)
    recs = []
    for k in range(frames):
        img = np.zeros((h, w, 3), np.float64)
        lab = np.zeros((h, w), np.int32)      # class names' indices in `classes`
        horizon = int(rng.integers(10, 40))
        img[:] = (60, 128, 128)                # a dark grey wall above the horizon, unlabelled
        img[horizon:] = PAINT["green"]
        lab[horizon:] = classes.index("green")
        for _ in range(2):
            p0 = (int(rng.integers(0, w)), int(rng.integers(horizon, h)))
            p1 = (int(rng.integers(0, w)), int(rng.integers(horizon, h)))
            th = int(rng.integers(3, 7))
            m = np.zeros((h, w), np.uint8)
            cv2.line(m, p0, p1, 1, th)
            m[:horizon] = 0
            img[m > 0] = PAINT["white"]
            lab[m > 0] = classes.index("white")
        if "orange" in classes:
            c = (int(rng.integers(20, w - 20)), int(rng.integers(horizon + 10, h - 10)))
            m = np.zeros((h, w), np.uint8)
            cv2.circle(m, c, int(rng.integers(5, 12)), 1, -1)
            img[m > 0] = PAINT["orange"]
            lab[m > 0] = classes.index("orange")
        for extra in ("yellow", "pink"):
            if extra in classes:
                x0 = int(rng.integers(0, w - 30))
                img[horizon:horizon + 15, x0:x0 + 25] = PAINT[extra]
                lab[horizon:horizon + 15, x0:x0 + 25] = classes.index(extra)
        # Blur the edges a little, like a lens; label only the pixels whose 3x3 neighbourhood agrees.
        img = cv2.GaussianBlur(img, (3, 3), 0.7)
        if distorted:
            img = distortion(img)
        img = np.clip(np.floor(img + rng.normal(0, noise, img.shape) + 0.5), 0, 255).astype(np.uint8)
        lab8 = lab.astype(np.uint8)
        agree = (cv2.erode(lab8, np.ones((3, 3), np.uint8)) == cv2.dilate(lab8, np.ones((3, 3), np.uint8)))
        mask = np.where(agree, lab8, 0).astype(np.uint8)
        fid = f"f{k:02d}"
        _write_yuv(root / "frames" / f"{fid}.png", img)
        rec = {"id": fid, "image": f"frames/{fid}.png", "lighting": "lab"}
        if with_masks:
            _write_mask(root / "masks" / f"{fid}.png", mask)
            rec["mask"] = f"masks/{fid}.png"
        recs.append(rec)
    meta = {"format": "cmdash-imageset/1", "kind": "field", "camera": cam, "classes": classes, "frames": recs,
            "venue": "QA lab", "notes": ["painted geometry", "no camera pose"]}
    (root / "set.json").write_text(json.dumps(meta, indent=2))
    return root


def tekkotsu_set(root: Path) -> Path:
    """The real frames (Y, U, V already in R, G, B) as a `kind: field` set without masks."""
    recs = []
    for p in sorted(TEKKOTSU.glob("test*.png")):
        (root / "frames").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(p, root / "frames" / p.name)
        recs.append({"id": p.stem, "image": f"frames/{p.name}"})
    meta = {"format": "cmdash-imageset/1", "kind": "field", "camera": dict(ERS7), "frames": recs}
    (root / "set.json").write_text(json.dumps(meta, indent=2))
    return root
