"""`cmdash segment`'s library side: run the onboard segmentation over an image set.

Output folder (written atomically):
    masks/<id>.png     8-bit, 1 channel: the class index of each pixel (the table's class list)
    regions.json       {"format": "cmdash-regions/1", "classes": [...], "canonical": [...],
                        "frames": [{"id", "regions": [{"class", "area", "bbox", "centroid"}],
                                    "overflow": bool, "runs": n}]}
`bbox` is [u0, v0, u1, v1] inclusive, `centroid` [u, v] in pixels (pixel centres are integers).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.atomic import atomic_dir, write_json
from ..io.imageset import load_imageset, write_png
from ..io.tables import load_bundle
from .onboard import correction_bytes, load_colortable, make_segmenter, memory_bytes, regions_of

REGIONS_FORMAT = "cmdash-regions/1"


def segmenter_for(bundle_path, width: int, height: int, use_correction: bool = True,
                  min_area: int | None = None, use_merge: bool = True, frames_source=None,
                  noise_filter: bool | None = None):
    """(Segmenter, ColorTableInfo, corrected?) for a bundle and an image size (of `frames_source`'s frames).

    `noise_filter` None: as the bundle's colortable entry says (`noise_filter.enabled`, default off)."""
    bundle = load_bundle(bundle_path)
    info = load_colortable(bundle)
    corr = correction_bytes(bundle, (width, height), frames_source) if use_correction else None
    areas = None if min_area is None else [int(min_area)] * len(info.classes)
    seg = make_segmenter(info, width, height, correction=corr, min_area=areas, use_merge=use_merge,
                         source=bundle.root, noise_filter=noise_filter)
    return seg, info, corr is not None


def mask_preview(class_map, canonical: list[str], scale: int = 2):
    """A mask to look at: each class in its display colour (x`scale`), its key below. The mask itself
    holds class indices (0, 1, 2, ...), which an image viewer shows as black."""
    import numpy as np

    from ..evaluate.report import class_legend, class_map_to_rgb

    rgb = class_map_to_rgb(class_map, canonical)
    big = np.repeat(np.repeat(rgb, scale, 0), scale, 1)
    present = sorted(set(np.unique(np.asarray(class_map)).tolist()) & set(range(len(canonical))))
    return np.concatenate([big, class_legend([canonical[c] for c in present], big.shape[1])], axis=0)


def _segment_init(bundle_path, set_path, use_correction, min_area, use_merge, noise_filter=None):
    """A worker's state for `segment` (cmdash_tools.parallel): the set's index, its own Segmenter."""
    imageset = load_imageset(set_path, validate=False)   # the caller validated it
    seg, info, _ = segmenter_for(bundle_path, imageset.width, imageset.height, use_correction, min_area,
                                 use_merge, frames_source=imageset.json_path, noise_filter=noise_filter)
    return imageset, seg, info


def _segment_work(state, i: int) -> tuple:
    imageset, seg, info = state
    seg.process(imageset.read_image(i))
    return (np.array(seg.class_map(), np.uint8), regions_of(seg, info.classes), bool(seg.overflow),
            int(seg.num_runs), int(seg.runs_dropped), int(seg.regions_dropped))


def segment_set(bundle_path, set_path, out, force: bool = False, use_correction: bool = True,
                min_area: int | None = None, use_merge: bool = True, progress=None, workers: int | None = 1,
                dask: str | None = None, noise_filter: bool | None = None) -> dict:
    """Segment every frame of a set; write masks and regions.json into `out`; return a summary.

    `progress(iterable)` may return a context manager yielding the iterable (click's progress bar).
    `workers` / `dask`: how the frames are spread (cmdash_tools.parallel); the output does not depend on it.
    """
    from ..parallel import map_frames

    imageset = load_imageset(set_path)
    imageset.require_frames()
    seg, info, corrected = segmenter_for(bundle_path, imageset.width, imageset.height, use_correction, min_area,
                                         use_merge, frames_source=imageset.json_path, noise_filter=noise_filter)
    noise = {**info.noise, "enabled": bool(seg.noise_filter)}
    frames_out, total_regions, overflow_frames = [], 0, 0
    results = map_frames(len(imageset), _segment_init, (str(bundle_path), str(set_path), use_correction, min_area,
                                                        use_merge, noise_filter), _segment_work, workers, dask)
    bar = progress(results) if progress else contextlib.nullcontext(results)
    with atomic_dir(out, force) as tmp, results, bar as frames_iter:
        for i, (class_map, regs, overflow, num_runs, runs_dropped, regions_dropped) in frames_iter:
            fr = imageset.frames[i]
            write_png(Path(tmp) / "masks" / f"{fr.id}.png", class_map)
            write_png(Path(tmp) / "previews" / f"{fr.id}.png", mask_preview(class_map, info.canonical))
            total_regions += len(regs)
            overflow_frames += int(overflow)
            frames_out.append({"id": fr.id, "mask": f"masks/{fr.id}.png", "preview": f"previews/{fr.id}.png",
                               "regions": regs,
                               "overflow": overflow, "runs": num_runs,
                               "runs_dropped": runs_dropped, "regions_dropped": regions_dropped})
        write_json(Path(tmp) / "regions.json", {
            "format": REGIONS_FORMAT, "set": str(imageset.root), "tables": str(bundle_path),
            "corrected": corrected, "noise_filter": noise, "classes": info.classes, "canonical": info.canonical,
            "frames": frames_out})
    return {"out": str(out), "frames": len(frames_out), "classes": info.classes, "corrected": corrected,
            "noise_filter": noise, "runs": sum(f["runs"] for f in frames_out),
            "regions": total_regions, "overflow_frames": overflow_frames,
            "table_shape": list(info.resolution), "memory_bytes": memory_bytes(seg)}


def side_by_side(bundle_path, set_path, ids: list[str] | None = None, max_frames: int = 4, scale: int = 2,
                 use_correction: bool = True) -> np.ndarray:
    """An RGB contact sheet: each frame beside its segmentation (for reports, e.g. `cmdash demo`)."""
    from ..evaluate.report import class_map_to_rgb, contact_sheet, yuv_to_rgb

    imageset = load_imageset(set_path)
    seg, info, _ = segmenter_for(bundle_path, imageset.width, imageset.height, use_correction,
                                 frames_source=imageset.json_path)
    chosen = [k for k, f in enumerate(imageset.frames) if ids is None or f.id in ids][:max_frames]
    if not chosen:
        raise DataError(imageset.json_path, "no frames to show")
    tiles = []
    for i in chosen:
        frame = imageset.read_image(i)
        seg.process(frame)
        tiles += [yuv_to_rgb(frame), class_map_to_rgb(seg.class_map(), info.canonical)]
    return contact_sheet(tiles, cols=4, scale=scale, labels=["frame", "segmentation", "frame", "segmentation"],
                         legend=list(info.canonical))
