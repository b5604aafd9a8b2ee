"""The true-distortion sidecar of a synthetic image set, `cmdash-distortion/1`.

A renderer that distorts its frames with chroma.model.distort writes the coefficients it used to
`OUT.distortion.json` beside the set folder OUT (outside the set, so a fit cannot peek at it):

    {"format": "cmdash-distortion/1",
     "coefficients": {"Y": {"radial": [a0, a1, a2], "intensity": [b0, b1, b2]}, "U": {...}, "V": {...}},
     "array": [[a0, a1, a2, b0, b1, b2], [...], [...]],     // rows Y, U, V
     ...}                                                   // any provenance the writer adds

`array` is what a reader uses; `coefficients` is the same numbers spelled out for people.
This module is the one reader and writer of that file; the field and uniform renderers both use it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.atomic import check_output, read_json, write_json
from .model import CHANNELS

FORMAT = "cmdash-distortion/1"


def sidecar_path(set_path: str | Path) -> Path:
    """`OUT.distortion.json` beside the set folder `OUT` (or beside its set.json's folder)."""
    p = Path(set_path)
    if p.name == "set.json":
        p = p.parent
    return p.with_name(p.name + ".distortion.json")


def coefficients_dict(coeffs: np.ndarray) -> dict:
    """{"Y": {"radial": [a0, a1, a2], "intensity": [b0, b1, b2]}, ...} from a (3, 6) array."""
    c = np.asarray(coeffs, np.float64).reshape(3, 6)
    return {ch: {"radial": [float(x) for x in c[k, :3]], "intensity": [float(x) for x in c[k, 3:]]}
            for k, ch in enumerate(CHANNELS)}


def coefficients_from_dict(d: dict, source: str | Path | None = None) -> np.ndarray:
    """The (3, 6) array from a `coefficients_dict` mapping; DataError naming `source` if malformed."""
    out = np.zeros((3, 6))
    try:
        for k, ch in enumerate(CHANNELS):
            out[k, :3] = [float(x) for x in d[ch]["radial"]]
            out[k, 3:] = [float(x) for x in d[ch]["intensity"]]
    except (KeyError, TypeError, ValueError) as e:
        raise DataError(source, f"coefficients need radial and intensity triples for Y, U, V ({e})") from None
    if not np.all(np.isfinite(out)):
        raise DataError(source, "coefficients must be finite numbers")
    return out


def write_distortion(path: str | Path, coeffs: np.ndarray, force: bool = False, **provenance) -> Path:
    """Write the sidecar atomically; refuses to overwrite without `force`."""
    path = check_output(path, force)
    c = np.asarray(coeffs, np.float64).reshape(3, 6)
    write_json(path, {"format": FORMAT, "coefficients": coefficients_dict(c), "array": c.tolist(), **provenance})
    return path


def synthetic_camera(meta: dict) -> int | None:
    """The synthetic camera (distortion seed) a rendered set's header names, or None (a real set, or
    rendered without distortion): `generator.distortion_camera` (synth field) or `synth.distortion_camera`
    (synth uniform)."""
    for key in ("generator", "synth"):
        part = meta.get(key)
        if isinstance(part, dict) and isinstance(part.get("distortion_camera"), int):
            return part["distortion_camera"]
    return None


def read_distortion(path: str | Path) -> np.ndarray:
    """The (3, 6) true coefficients (rows Y, U, V; [a0, a1, a2, b0, b1, b2]) from a sidecar."""
    d = read_json(path, FORMAT)
    arr = d.get("array")
    if arr is not None:
        try:
            a = np.asarray(arr, dtype=np.float64)
        except (TypeError, ValueError):
            raise DataError(path, "array must be 3 rows of 6 numbers") from None
        if a.shape != (3, 6) or not np.all(np.isfinite(a)):
            raise DataError(path, "array must be 3 rows of 6 finite numbers")
        return a
    if isinstance(d.get("coefficients"), dict):
        return coefficients_from_dict(d["coefficients"], path)
    raise DataError(path, "has neither array nor coefficients")
