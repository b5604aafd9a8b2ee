"""The onboard colour correction, reached through the core's binding (`_core.ColorCorrection`).

Python never corrects a frame itself: it hands the bundle's table bytes (or the 18 coefficients) to
the core and lets the core's four lookups per pixel do the work, exactly as on the robot.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from ..core import _core
from ..errors import DataError
from ..io.atomic import check_output
from ..io.imageset import ImageSetWriter, load_imageset
from ..io.tables import Bundle, dataset_hash, decode_table, load_bundle

# The bundle's table names, in the order the core takes them (radius, then Y, U, V).
TABLE_NAMES = ("radius", "correction_y", "correction_u", "correction_v")
CHROMA_FILE = "chroma"


def _as_u8(data: bytes) -> np.ndarray:
    return np.frombuffer(data, dtype=np.uint8)


def correction_from_bytes(buffers: dict[str, bytes], sources: dict[str, str | Path] | None = None):
    """A loaded core correction from the four tables' file bytes, keyed by TABLE_NAMES.

    A table the core refuses raises DataError naming its source (file) and the core's status.
    """
    corr = _core.ColorCorrection()
    try:
        corr.load(*(_as_u8(buffers[n]) for n in TABLE_NAMES))
    except ValueError as e:
        which = corr.failed_table
        name = TABLE_NAMES[which] if 0 <= which < 4 else "correction tables"
        src = (sources or {}).get(name, name)
        why = str(e).split(": ", 1)[-1]
        if which == 0:
            why = _radius_beyond_rows(buffers, src) or why
        raise DataError(src, f"refused by the onboard core: {why}") from None
    return corr


def _radius_beyond_rows(buffers: dict[str, bytes], src) -> str | None:
    """Why a well-formed radius table was refused: it names rows the correction tables lack (else None)."""
    try:
        _, radius = decode_table(buffers["radius"], src, "radius")
        header, _ = decode_table(buffers["correction_y"], src, "correction")
    except DataError:
        return None
    top, rows = int(radius.max()), int(header.dims[0])
    if top < rows:
        return None
    return f"its radii reach {top} but the correction tables have {rows} rows (0..{rows - 1}): not one calibration"



def has_correction(bundle: Bundle) -> bool:
    return all(bundle.has(n) for n in TABLE_NAMES)


def load_correction(bundle: Bundle | str | Path):
    """The bundle's radius and correction tables loaded into the core (DataError names a bad file)."""
    b = bundle if isinstance(bundle, Bundle) else load_bundle(bundle)
    missing = [n for n in TABLE_NAMES if not b.has(n)]
    if missing:
        raise DataError(b.root / "manifest.json", f"bundle has no colour correction (missing {', '.join(missing)}; "
                                                  "make one with `cmdash calibrate color`)")
    return correction_from_bytes({n: b.raw(n) for n in TABLE_NAMES}, {n: b.path(n) for n in TABLE_NAMES})


def correction_from_coefficients(coeffs: np.ndarray, width: int, height: int):
    """The core's boot-time tables from the (3, 6) coefficients (rows Y, U, V)."""
    c = np.ascontiguousarray(np.asarray(coeffs, np.float64).reshape(18))
    corr = _core.ColorCorrection()
    try:
        corr.build_from_coefficients(c, int(width), int(height))
    except ValueError as e:
        raise DataError(None, f"cannot build correction tables: {e}") from None
    return corr


def correct_frame(corr, frame: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Correct one H x W x 3 uint8 Y, U, V frame with the core; `out` may be `frame` (in place)."""
    frame = np.ascontiguousarray(frame, dtype=np.uint8)
    if out is None:
        out = np.empty_like(frame)
    corr.apply(frame, out)
    return out


def _inside(name: str | None) -> str | None:
    """A set's relative file name kept as is, or None (the writer's default) when it leaves the set."""
    if name is None or Path(name).is_absolute() or ".." in Path(name).parts:
        return None
    return name


def _correct_init(tables: str, set_path: str):
    """A worker's state for `correct` (cmdash_tools.parallel): the set's index and the loaded correction."""
    return load_imageset(set_path, validate=False), load_correction(load_bundle(tables))


def _correct_work(state, i: int) -> np.ndarray:
    s, corr = state
    return correct_frame(corr, s.read_image(i))


def correct_set(tables: str | Path, set_path: str | Path, out: str | Path, force: bool = False,
                progress=None, workers: int | None = 1, dask: str | None = None) -> dict:
    """`cmdash correct`: every frame of `set_path` through the core's correction, into the set `out`.

    The output set keeps the input's kind, camera, classes, frame ids, file names, masks and
    per-frame entries; only the pixels change. Nothing is written when any input is bad.
    `progress(iterable, label)`, if given, is a context manager yielding the iterable (a progress bar).
    `workers` / `dask`: how the frames are spread (cmdash_tools.parallel); the output does not depend on it.
    """
    from ..parallel import map_frames

    out = check_output(out, force)
    bundle = load_bundle(tables)
    corr = load_correction(bundle)
    s = load_imageset(set_path)
    s.require_frames()
    if isinstance(s.meta.get("corrected"), dict):
        raise DataError(s.json_path, f"was already corrected by `cmdash correct` (with {s.meta['corrected'].get('tables')}); "
                                     f"correct its source {s.meta['corrected'].get('source')} instead")
    from ..colortable.onboard import warn_other_camera

    warn_other_camera(bundle, s.meta, s.root)
    if (s.width, s.height) != (corr.width, corr.height):
        raise DataError(s.json_path, f"frames are {s.width}x{s.height}, the correction tables in {tables} are for "
                                     f"{corr.width}x{corr.height}")
    keep = {k: v for k, v in s.meta.items() if k not in ("format", "kind", "camera", "classes")}
    keep["corrected"] = {"tables": str(tables), "source": str(s.root), "source_hash": dataset_hash(s.root)}
    results = map_frames(len(s), _correct_init, (str(tables), str(set_path)), _correct_work, workers, dask)
    bar = progress(results, "correcting") if progress else contextlib.nullcontext(results)
    with ImageSetWriter(out, kind=s.kind, camera=s.camera_dict, classes=s.classes, force=force,
                        extra_meta=keep) as w, results, bar as it:
        for i, buf in it:
            f = s.frames[i]
            mask = s.read_mask(i) if f.mask is not None else None
            w.add(f.id, buf, mask=mask, image_file=_inside(f.image), mask_file=_inside(f.mask), surface=f.surface,
                  camera_pose=f.camera_pose, robot_pose=f.robot_pose, truth=f.truth, extra=dict(f.extra))
    return {"set": str(out), "source": str(s.root), "tables": str(tables), "frames": len(s), "kind": s.kind}
