"""The log's two images as `foxglove.CompressedImage` messages: the frame as seen (its RGB rendering,
JPEG or PNG) and the class map as a palette PNG.

Both are encoded once per frame, inside the per-frame (worker) part of `cmdash log`; what costs is
the encoders' fixed overhead on a 208 x 160 image, so each path here does the least work around the
encoder (measured in docs/logs.md, "Figures").
"""

from __future__ import annotations

import base64
import struct
import zlib

import cv2
import numpy as np

JPEG_QUALITY = 90
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# zlib level of the segmented image: a class map is long runs of a few values, so level 1 is within a
# few per cent of level 9 in size and several times faster.
PALETTE_ZLIB_LEVEL = 1


def stamp(t: float) -> dict:
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def compressed_image(data: bytes, fmt: str, t: float, frame_id: str) -> dict:
    """A foxglove.CompressedImage message (JSON encoding: `data` base64) of encoded image bytes."""
    return {"timestamp": stamp(t), "frame_id": frame_id, "format": fmt,
            "data": base64.b64encode(data).decode("ascii")}


def image_message(bgr: np.ndarray, t: float, frame_id: str, fmt: str = "png") -> dict:
    """A foxglove.CompressedImage of a B, G, R uint8 image (OpenCV's order): "png" (lossless)
    or "jpeg" (quality JPEG_QUALITY, about 9x smaller and 20x faster to encode on noisy 208x160 frames)."""
    if fmt == "jpeg":
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    else:
        ok, buf = cv2.imencode(".png", bgr, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise RuntimeError(f"{fmt} encoding failed")
    return compressed_image(buf.tobytes(), fmt, t, frame_id)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def palette_png(classmap: np.ndarray, palette_rgb: np.ndarray) -> bytes:
    """A class map (H x W uint8, a class index per pixel) as an 8-bit palette PNG (colour type 3,
    PNG spec 11.2.2), the palette the first entries of `palette_rgb` (N x 3 uint8): every PNG reader
    decodes it to the RGB image of the classes' colours (PIL to the indices too).

    Written directly (IHDR, PLTE, one IDAT of filter-0 rows, IEND): the image is tiny, and a general
    encoder's per-call overhead was 7x the compression itself (PIL 2.6 ms against 0.36 ms here)."""
    cm = np.ascontiguousarray(classmap, np.uint8)
    h, w = cm.shape
    n = max(1, int(cm.max(initial=0)) + 1)  # the palette must hold every index the image uses
    pal = np.ascontiguousarray(palette_rgb, np.uint8).reshape(-1, 3)
    if n > len(pal):
        raise ValueError(f"class index {n - 1} has no palette entry ({len(pal)} entries)")
    rows = np.zeros((h, w + 1), np.uint8)  # each row: filter type 0 (none), then its indices
    rows[:, 1:] = cm
    return (PNG_MAGIC + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 3, 0, 0, 0))
            + _chunk(b"PLTE", pal[:n].tobytes())
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), PALETTE_ZLIB_LEVEL)) + _chunk(b"IEND", b""))


def palette_png_message(classmap: np.ndarray, palette_rgb: np.ndarray, t: float, frame_id: str) -> dict:
    """A foxglove.CompressedImage of a class map as a palette PNG (palette_png)."""
    return compressed_image(palette_png(classmap, palette_rgb), "png", t, frame_id)
