"""Detections, `cmdash-detections/1`, and the item schema they share with the truth (docs/formats.md).

    {"format": "cmdash-detections/1", "set": "<path>", "frames": [{"id": ..., "detections": {...}}]}

Items: lines [{"image": [[u1, v1], [u2, v2]], "robot": [[x1, y1], [x2, y2]]}], corners [{"type": "L"|"T"|"X",
"image": [u, v], "robot": [x, y], "heading": rad}], center_circle {"image", "robot", "heading"} | null,
robots [{"bbox": [u0, v0, u1, v1], "team": "red"|"blue", "distance": mm, "robot": [x, y]}],
ball {"image": [u, v], "radius_px": px, "robot": [x, y]} | null. Image coordinates in pixels, robot frame
in mm. Extra keys are kept; "robot" entries are optional (no camera pose).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import DataError
from . import schema as S
from .atomic import read_json, write_json

FORMAT = "cmdash-detections/1"


def check_items(d, source, where: str) -> None:
    """Raise DataError(source, "<where>/<key>: ...") when a truth or detections object breaks the schema
    (io/schema.py ITEMS: types, finite values in range), or a box whose corners are reversed."""
    if not isinstance(d, dict):
        raise DataError(source, f"{where}: must be an object")
    S.validate(d, S.ITEMS, source, where)
    for k, item in enumerate(d.get("robots") or []):
        u0, v0, u1, v1 = item["bbox"]
        if u1 < u0 or v1 < v0:
            raise DataError(source, f"{where}/robots/{k}/bbox: {item['bbox']!r} has u1 < u0 or v1 < v0 "
                                    f"(inclusive pixel bounds [u0, v0, u1, v1])")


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
        check_items(det, path, f"frames/{k}/detections")
        out[fr["id"]] = det
    return out


def write_detections(path: str | Path, doc: dict) -> None:
    """Write a detections document atomically (the caller has checked --force)."""
    if doc.get("format") != FORMAT:
        raise ValueError(f"a detections document has format {FORMAT!r}")
    write_json(path, doc)
