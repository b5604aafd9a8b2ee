"""Bundle <-> interchange files: `cmdash tables import` and `cmdash tables export`.

Import keeps the file's class names as the bundle's class list (`classes`), adds the canonical
names detectors match on (`canonical`), and keeps what an exact export needs (`source`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..errors import DataError
from .interchange import (CMVisionColors, ColorClass, box_cube_disagreement, boxes_to_table, decode_tm, encode_tm,
                          format_cmvision, format_col, parse_col, parse_cmvision, read_col, read_cmvision, read_tm)
from .onboard import DEFAULT_RESOLUTION, NOISE_DEFAULTS, ColorTableInfo, canonical_names, default_rgb
from .train import boxes_in_values, fit_boxes, priority_order

TM_RESOLUTION = (16, 64, 64)  # what Tekkotsu's ERS-7 build is compiled for


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def is_tm(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"TMAP"
    except OSError:
        return False


def import_tm(path: Path, col_path: Path | None) -> tuple[np.ndarray, dict, list[str]]:
    """(cells, manifest metadata, warnings) for a Tekkotsu .tm with its .col."""
    tm = read_tm(path)
    if col_path is None:
        guess = [path.with_suffix(".col"), path.parent / "default.col"]
        col_path = next((g for g in guess if g.is_file()), None)
        if col_path is None:
            raise DataError(path, "a .tm needs its colour list: give --colors FILE.col (none found beside it)")
    classes, col_text = read_col(col_path)
    top = int(tm.cells.max())
    if top >= len(classes):
        raise DataError(path, f"a cell holds class {top}, but {col_path.name} lists only {len(classes)} classes "
                              f"(0..{len(classes) - 1})")
    names = [c.name for c in classes]
    warnings = []
    if tm.trailer:
        warnings.append(f"{path.name}: {len(tm.trailer)} byte(s) after the cells (Tekkotsu ignores them); "
                        "kept for an identical export")
    meta = {
        "classes": names, "canonical": canonical_names(names, "tekkotsu"), "resolution": list(tm.cells.shape),
        "min_area": [c.min_area for c in classes], "merge": [c.merge for c in classes],
        "colors_rgb": [list(c.rgb) for c in classes],
        # Tekkotsu's encoder removes noise with these values; stored off so that imported tables
        # segment exactly as CMVision2's plain encoder until asked (`cmdash segment --noise-filter`).
        "noise_filter": dict(NOISE_DEFAULTS),
        "source": {"format": "tekkotsu-tm", "file": path.name, "tm_type": tm.tm_type, "tm_header": tm.header,
                   "tm_trailer_hex": tm.trailer.hex(), "tm_sha256": _sha(path.read_bytes()),
                   "col_file": col_path.name, "col_text": col_text},
    }
    return tm.cells, meta, warnings


def import_cmvision(path: Path, resolution=DEFAULT_RESOLUTION) -> tuple[np.ndarray, dict, list[str]]:
    """(cells, metadata, warnings) for a CMVision colors.txt, quantised to `resolution`."""
    cm = read_cmvision(path)
    off = cm.class_offset
    names = cm.class_names()
    class_of_box = [k + off for k in range(len(cm.boxes))]
    cells = boxes_to_table(cm.boxes, tuple(resolution), class_of_box)
    lost = box_cube_disagreement(cm.boxes, class_of_box, cells)
    warnings = []
    if lost > 0:
        warnings.append(f"boxes quantised to {resolution[0]}x{resolution[1]}x{resolution[2]} cells: "
                        f"{100 * lost:.3f}% of the 2^24 YUV values change class (use a finer --resolution "
                        "for less)")
    rgb = [list(c[0]) for c in cm.colors]
    merge = [c[1] for c in cm.colors]
    if off:
        rgb, merge = [list(default_rgb("none"))] + rgb, [1.0] + merge
    meta = {
        "classes": names, "canonical": canonical_names(names), "resolution": list(resolution),
        "min_area": [1] * len(names), "merge": [m if 0 < m < 1 else 1.0 for m in merge], "colors_rgb": rgb,
        "source": {"format": "cmvision", "file": path.name, "text": path.read_text(), "class_offset": off,
                   "expected_num": [c[2] for c in cm.colors], "merge_raw": [c[1] for c in cm.colors],
                   "cube_disagreement": lost},
    }
    return cells, meta, warnings


def import_file(path, colors=None, resolution=DEFAULT_RESOLUTION) -> tuple[np.ndarray, dict, list[str]]:
    """A colour table from a Tekkotsu .tm (+ .col) or a CMVision colors.txt."""
    path = Path(path)
    if not path.exists():
        raise DataError(path, "no such file")
    if path.is_dir():
        raise DataError(path, "is a folder, expected a .tm or colors.txt file")
    if is_tm(path) or colors or path.suffix.lower() == ".tm":
        return import_tm(path, Path(colors) if colors else None)
    return import_cmvision(path, resolution)


# ------------------------------------------------------------------------------------------
# Export


def resample_table(cells: np.ndarray, shape) -> tuple[np.ndarray, float]:
    """The table at another resolution (per block, the most frequent class; ties to the lower
    index) and the fraction of the 2^24 YUV values whose class changes."""
    src = np.asarray(cells)
    out = src
    for axis, n in enumerate(shape):
        m = out.shape[axis]
        if n == m:
            continue
        if n > m:
            out = np.repeat(out, n // m, axis=axis)
        else:
            k = m // n
            moved = np.moveaxis(out, axis, 0).reshape((n, k) + tuple(np.delete(out.shape, axis)))
            ncls = int(src.max()) + 1
            votes = np.stack([(moved == c).sum(axis=1) for c in range(ncls)])
            out = np.moveaxis(votes.argmax(axis=0).astype(np.uint8), 0, axis)
    # Compare on the common refinement (the finer of the two per axis).
    fine = tuple(max(a, b) for a, b in zip(src.shape, shape))
    a = src
    b = out
    for axis, n in enumerate(fine):
        a = np.repeat(a, n // a.shape[axis], axis=axis)
        b = np.repeat(b, n // b.shape[axis], axis=axis)
    return np.ascontiguousarray(out, np.uint8), float(np.mean(a != b))


def export_tm(info: ColorTableInfo, out: Path, resolution=None) -> tuple[dict[Path, bytes], dict, list[str]]:
    """The .tm and .col bytes for a bundle's table: {path: bytes}, a summary, warnings."""
    warnings = []
    cells = info.cells
    changed = 0.0
    if resolution is not None and tuple(resolution) != tuple(cells.shape):
        cells, changed = resample_table(cells, tuple(resolution))
        warnings.append(f"resampled {info.resolution} -> {tuple(resolution)}: {100 * changed:.2f}% of the YUV "
                        "values change class")
    elif tuple(cells.shape) != TM_RESOLUTION:
        # A map the robot would refuse is not an export: say how to get one it loads (or, with
        # --resolution equal to the table's own, write it as it is on purpose).
        n = "x".join(str(d) for d in cells.shape)
        raise DataError(out, f"the table is {n} but Tekkotsu's ERS-7 build loads 16x64x64 maps only: give "
                             f"--resolution 16x64x64 to resample it (or --resolution {n} to write it as it is)")
    src = info.entry.get("source", {}) if isinstance(info.entry.get("source"), dict) else {}
    tm_type = src.get("tm_type", "YUV'8") if src.get("format") == "tekkotsu-tm" else "YUV'8"
    trailer = b""
    if src.get("format") == "tekkotsu-tm" and tuple(cells.shape) == tuple(info.cells.shape):
        try:
            trailer = bytes.fromhex(src.get("tm_trailer_hex", ""))
        except ValueError:
            trailer = b""
    tm_bytes = encode_tm(cells, tm_type, src.get("tm_header"), trailer)
    col_classes = [ColorClass(k, tuple(info.colors_rgb[k]), info.classes[k], max(1, info.min_area[k]),
                              float(info.merge[k])) for k in range(len(info.classes))]
    col_text = format_col(col_classes)
    if src.get("format") == "tekkotsu-tm" and isinstance(src.get("col_text"), str):
        try:
            kept = parse_col(src["col_text"], "stored .col")
            if [c.to_json() for c in kept] == [c.to_json() for c in col_classes]:
                col_text = src["col_text"]
        except DataError:
            pass
    col_path = out.with_suffix(".col")
    exact = src.get("format") == "tekkotsu-tm" and src.get("tm_sha256") == _sha(tm_bytes)
    summary = {"to": "tm", "file": str(out), "colors": str(col_path), "shape": list(cells.shape),
               "bytes": len(tm_bytes), "classes": info.classes, "lossy": {"fraction_changed": changed},
               "identical_to_imported": bool(exact)}
    return {out: tm_bytes, col_path: col_text.encode()}, summary, warnings


def table_to_boxes(info: ColorTableInfo) -> tuple[CMVisionColors, np.ndarray, list[int]]:
    """The best box per class for a table (cells as samples, class 0 cells kept out of boxes);
    returns the colors.txt content (colours in priority order), the boxes' table, its class list."""
    cells = info.cells
    shape = cells.shape
    ncls = len(info.classes)
    flat = cells.ravel().astype(np.int64)
    counts = np.zeros((ncls, flat.size))
    counts[flat, np.arange(flat.size)] = 1.0
    boxes, box_cells = fit_boxes(counts, shape)
    vboxes = boxes_in_values(boxes, shape)
    order = priority_order(boxes)
    cm = CMVisionColors()
    for c in order:
        merge = info.merge[c] if 0 < info.merge[c] < 1 else 0.0
        cm.colors.append((tuple(info.colors_rgb[c]), float(merge), 1, _one_word(info.classes[c])))
        cm.boxes.append(vboxes[c])
    return cm, box_cells, order


def _one_word(name: str) -> str:
    return "_".join(name.split()) or "unnamed"


def export_cmvision(info: ColorTableInfo, out: Path) -> tuple[dict[Path, bytes], dict, list[str]]:
    """colors.txt bytes for a bundle's table, with how much the boxes lose."""
    src = info.entry.get("source", {}) if isinstance(info.entry.get("source"), dict) else {}
    if src.get("format") == "cmvision" and isinstance(src.get("text"), str):
        # A table imported from boxes and unchanged since: the original file is exact.
        cm = parse_cmvision(src["text"], "stored colors.txt")
        again = boxes_to_table(cm.boxes, info.resolution, [k + cm.class_offset for k in range(len(cm.boxes))])
        if np.array_equal(again, info.cells):
            text = src["text"]
            return {out: text.encode()}, {"to": "cmvision", "file": str(out), "colors": len(cm.colors),
                                          "lossy": {"cells_changed": 0, "fraction_changed": 0.0,
                                                    "fraction_changed_classified": 0.0},
                                          "identical_to_imported": True}, []
    cm, box_cells, order = table_to_boxes(info)
    changed = int(np.count_nonzero(box_cells != info.cells))
    classified = int(np.count_nonzero(info.cells))
    lost_classified = int(np.count_nonzero((box_cells != info.cells) & (info.cells != 0)))
    frac = changed / info.cells.size
    warnings = [f"colors.txt holds one box per class: {changed} of {info.cells.size} cells ({100 * frac:.2f}%) "
                f"change class; {lost_classified} of {classified} classified cells "
                f"({100 * lost_classified / max(classified, 1):.2f}%) are lost or relabelled"] if changed else []
    summary = {"to": "cmvision", "file": str(out), "colors": len(cm.colors),
               "order": [info.classes[c] for c in order],
               "lossy": {"cells_changed": changed, "fraction_changed": frac,
                         "fraction_changed_classified": lost_classified / max(classified, 1)},
               "identical_to_imported": False}
    return {out: format_cmvision(cm).encode()}, summary, warnings
