"""Detections, `cmdash-detections/1`, and the item schema they share with the truth (docs/formats.md).

    {"format": "cmdash-detections/1", "set": "<path>", "frames": [{"id": ..., "detections": {...}}]}

Items: lines [{"image": [[u1, v1], [u2, v2]], "robot": [[x1, y1], [x2, y2]]}], corners [{"type": "L"|"T"|"X",
"image": [u, v], "robot": [x, y], "heading": rad}], center_circle {"image", "robot", "heading"} | null,
robots [{"bbox": [u0, v0, u1, v1], "team": "red"|"blue", "distance": mm, "robot": [x, y]}],
ball {"image": [u, v], "radius_px": px, "robot": [x, y]} | null. Image coordinates in pixels, robot frame
in mm. Extra keys are kept; "robot" entries are optional (no camera pose).
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import DataError
from .atomic import read_json, write_json

FORMAT = "cmdash-detections/1"


def _point(v, n: int = 2) -> bool:
    return (isinstance(v, (list, tuple)) and len(v) == n
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v))


def check_items(d, source, where: str) -> None:
    """Raise DataError(source, ...) when a truth or detections object breaks the schema."""
    def bad(what):
        raise DataError(source, f"{where}: {what}")

    if not isinstance(d, dict):
        bad("must be an object")
    for k, item in enumerate(d.get("lines") or []):
        if not isinstance(item, dict) or not (isinstance(item.get("image"), list) and len(item["image"]) == 2
                                              and all(_point(p) for p in item["image"])):
            bad(f"lines[{k}] needs image [[u1, v1], [u2, v2]]")
    for k, item in enumerate(d.get("corners") or []):
        if not isinstance(item, dict) or item.get("type") not in ("L", "T", "X") or not _point(item.get("image")):
            bad(f"corners[{k}] needs type L, T or X and image [u, v]")
    c = d.get("center_circle")
    if c is not None and not (isinstance(c, dict) and _point(c.get("image"))):
        bad("center_circle needs image [u, v] (or null)")
    for k, item in enumerate(d.get("robots") or []):
        if not isinstance(item, dict) or not _point(item.get("bbox"), 4):
            bad(f"robots[{k}] needs bbox [u0, v0, u1, v1]")
    b = d.get("ball")
    if b is not None and not (isinstance(b, dict) and _point(b.get("image"))):
        bad("ball needs image [u, v] (or null)")
    for key in ("lines", "corners", "robots"):
        if key in d and d[key] is not None and not isinstance(d[key], list):
            bad(f"{key} must be a list")


def read_detections(path: str | Path) -> dict[str, dict]:
    """{frame id: detections} from a `cmdash-detections/1` file, every item checked."""
    path = Path(path)
    doc = read_json(path, FORMAT)
    frames = doc.get("frames")
    if not isinstance(frames, list):
        raise DataError(path, "missing frames list")
    out: dict[str, dict] = {}
    for k, fr in enumerate(frames):
        if not isinstance(fr, dict) or not isinstance(fr.get("id"), str):
            raise DataError(path, f"frames[{k}] needs a string id")
        if fr["id"] in out:
            raise DataError(path, f"duplicate frame id {fr['id']!r}")
        det = fr.get("detections")
        check_items(det, path, f"frame {fr['id']}")
        out[fr["id"]] = det
    return out


def write_detections(path: str | Path, doc: dict) -> None:
    """Write a detections document atomically (the caller has checked --force)."""
    if doc.get("format") != FORMAT:
        raise ValueError(f"a detections document has format {FORMAT!r}")
    write_json(path, doc)
