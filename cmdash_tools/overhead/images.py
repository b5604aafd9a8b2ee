"""Folders of overhead-camera images: ordinary colour photographs (PNG/JPEG), not ERS-7 image sets.

An overhead image is read as OpenCV reads it, H x W x 3 uint8 in B, G, R order (a PNG stores R, G,
B). A sequence folder may hold `frames.json` (`cmdash-overhead-frames/1`) with each frame's time:

    {"format": "cmdash-overhead-frames/1",
     "frames": [{"image": "000001.png", "t": 0.0, "run": 0, "truth": {...}}, ...]}

`run` (optional) is the index of the warm-up run the frame belongs to; `truth` (optional, written
by `cmdash synth overhead`) is {"robots": [{"id", "team", "x", "y", "theta"}], "ball": [x, y] | null}.
Without frames.json every image in the folder is a frame, in file-name order, at t = index / fps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..io import schema as S
from ..io.atomic import read_json
from ..io.imageset import imread_quiet

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
FRAMES_FORMAT = "cmdash-overhead-frames/1"


def list_images(folder: str | Path) -> list[Path]:
    """Image files directly in `folder`, sorted by name; DataError when there is none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(folder, "no such folder" if not folder.exists() else "is not a folder of images")
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise DataError(folder, f"no image files ({', '.join(IMAGE_SUFFIXES)}) in the folder")
    return files


def read_bgr(path: str | Path) -> np.ndarray:
    """One colour image, H x W x 3 uint8 (B, G, R); grey images are expanded to three channels."""
    path = Path(path)
    img = imread_quiet(path)
    if img is None:
        raise DataError(path, "not a readable image")
    if img.dtype != np.uint8:
        if img.dtype == np.uint16:
            img = (img >> 8).astype(np.uint8)
        else:
            raise DataError(path, f"unsupported pixel type {img.dtype}")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    elif img.shape[2] != 3:
        raise DataError(path, f"has {img.shape[2]} channels, expected 1, 3 or 4")
    return img


def check_size(path: Path, img: np.ndarray, size: tuple[int, int], what: str) -> None:
    h, w = img.shape[:2]
    if (w, h) != tuple(size):
        raise DataError(path, f"is {w}x{h}, but {what} is {size[0]}x{size[1]}: all images must be the same size")


@dataclass
class Frame:
    image: Path
    t: float
    run: int | None = None
    truth: dict | None = None
    extra: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.image.name


# frames.json: each image's file and time in seconds (the validation layer, io/schema.py).
FRAMES_SCHEMA = S.obj({"frames": S.array_of(S.obj({"image": S.NAME, "t": S.number(-1e9, 1e9)},
                                                  {"run": S.nullable(S.number(0, 1e9, integer=True))}), 1)})


def load_frames(folder: str | Path, fps: float = 30.0) -> list[Frame]:
    """The frames of a sequence folder, from frames.json when there is one (times in seconds)."""
    folder = Path(folder)
    fj = folder / "frames.json"
    if not fj.is_file():
        if not fps > 0:
            raise DataError(folder, "no frames.json and no positive --fps to time the images")
        return [Frame(p, i / fps) for i, p in enumerate(list_images(folder))]
    d = read_json(fj, FRAMES_FORMAT)
    S.validate(d, FRAMES_SCHEMA, fj)
    entries = d.get("frames")
    if not isinstance(entries, list) or not entries:
        raise DataError(fj, "'frames' must be a non-empty list")
    out = []
    for k, e in enumerate(entries):
        try:
            img = folder / str(e["image"])
            t = float(e["t"])
            run = None if e.get("run") is None else int(e["run"])
        except (KeyError, TypeError, ValueError) as ex:
            raise DataError(fj, f"frame {k}: needs 'image' and a numeric 't' ({ex})") from None
        if not img.is_file():
            raise DataError(img, f"listed in {fj.name} but missing")
        extra = {kk: v for kk, v in e.items() if kk not in ("image", "t", "run", "truth")}
        out.append(Frame(img, t, run, e.get("truth"), extra))
    ts = [f.t for f in out]
    if any(b < a for a, b in zip(ts, ts[1:])) and all(f.run is None for f in out):
        raise DataError(fj, "frame times must not decrease")
    return out
