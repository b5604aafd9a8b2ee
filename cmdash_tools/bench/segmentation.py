"""`cmdash bench` suite "segmentation": correction + classification + runs + regions of 208x160
frames, the core beside the OpenCV/NumPy pipeline a user would write (fancy-indexing lookups, then
cv2.connectedComponentsWithStats per class), both on one thread.

Frames: synthetic field frames (rendered with distortion, table trained on them, the oracle
correction of their camera), and the five real ERS-7 frames of ../shared/data/tekkotsu (else the
copy in tests/data/tekkotsu) with Tekkotsu's 7general.tm and the minimum areas and merge densities
of its default.col, as a bundle imported from them holds: without and with a correction (their own
camera's distortion is unknown, so the rendered camera's tables stand in: the cost is the same),
without and with the noise filter. Each case prints the core's split: CPU us a frame of classify,
runs, union-find, regions, lists and merging, each timed alone inside one call by the thread CPU
clock, medians over many calls (`Segmenter.profile`), and the fused whole.
"""

from __future__ import annotations


import numpy as np

from ..paths import ROOT
from . import Case, opencv_single_thread, suite

TEKKOTSU_DIRS = [ROOT.parent / "shared" / "data" / "tekkotsu", ROOT / "tests" / "data" / "tekkotsu"]
STEPS = ["classify", "runs", "union_find", "regions", "lists", "merging"]
TARGET_RATE = 10_000.0
TARGET_RATIO = 5.0


def baseline_pipeline(cells: np.ndarray, correction=None, ncls: int | None = None):
    """The user's version: per-pixel lookups by NumPy fancy indexing (correction through the radius
    table), then cv2.connectedComponentsWithStats (4-connected) on each class's mask."""
    import cv2

    ny, nu, nv = cells.shape
    sy, su, sv = (8 - int(np.log2(n)) for n in (ny, nu, nv))
    ncls = int(cells.max()) + 1 if ncls is None else ncls
    if correction is not None:
        radius, ly, lu, lv = correction
        base = radius.astype(np.intp) * 256
        luts = [np.ascontiguousarray(t).ravel() for t in (ly, lu, lv)]

    def run(frame):
        if correction is not None:
            y = luts[0][base + frame[..., 0]]
            u = luts[1][base + frame[..., 1]]
            v = luts[2][base + frame[..., 2]]
        else:
            y, u, v = frame[..., 0], frame[..., 1], frame[..., 2]
        cls = cells[y >> sy, u >> su, v >> sv]
        n = 0
        for c in range(1, ncls):
            k, _, _, _ = cv2.connectedComponentsWithStats((cls == c).view(np.uint8), connectivity=4)
            n += k - 1
        return cls, n

    return run


def _synthetic_setup(frames: int = 8, seed: int = 7):
    """Rendered field frames, a table trained on them (corrected), and their camera's oracle correction
    tables (the pipeline suite's `field_frames`)."""
    from ..chroma.calibrate import build_tables
    from .pipeline import field_frames

    ff = field_frames(frames, seed)
    h, w = ff.frames.shape[1:3]
    t = build_tables(ff.coeffs, w, h)
    correction = (t["radius"], t["correction_y"], t["correction_u"], t["correction_v"])
    return ff.frames, ff.cells, correction, len(ff.classes)


def _tekkotsu_setup():
    """(frames, cells, min_area, merge) of the real frames with 7general.tm and default.col, or None."""
    from ..colortable.convert import import_file
    from ..io.imageset import read_png

    for d in TEKKOTSU_DIRS:
        pngs = [d / f"test{k}.png" for k in range(1, 6) if (d / f"test{k}.png").is_file()]
        if pngs and (d / "7general.tm").is_file() and (d / "default.col").is_file():
            cells, meta, _ = import_file(d / "7general.tm", d / "default.col", None)
            return np.stack([read_png(p, 3) for p in pngs]), cells, meta["min_area"], meta["merge"]
    return None


def split_of(seg, frames, passes: int = 60) -> dict:
    """CPU us a frame of each step alone and of the fused whole (the core's `profile`: each step
    timed by the thread CPU clock inside one call, median over `passes` calls a frame, mean over
    the frames). `steps_sum` is the steps run one after another; `total` is process() itself."""
    t = seg.profile(frames, passes=passes)
    out = {k: t[i] for i, k in enumerate(STEPS)}
    out["steps_sum"] = sum(t[:len(STEPS)])
    out["total"] = t[len(STEPS)]
    return {k: round(v, 1) for k, v in out.items()}


def _case(name: str, frames: np.ndarray, cells: np.ndarray, correction, ncls: int, min_area, merge=None,
          noise: bool = False) -> Case:
    from ..colortable.onboard import make_segmenter, memory_bytes

    areas = [min_area] * ncls if isinstance(min_area, int) else list(min_area)
    seg = make_segmenter(cells, frames.shape[2], frames.shape[1], correction=correction, min_area=areas,
                         merge=merge, noise_filter=noise)
    base = baseline_pipeline(cells, correction, ncls)

    def ours() -> int:
        seg.process_many(frames)
        return len(frames)

    def theirs() -> int:
        for f in frames:
            base(f)
        return len(frames)

    # Exactness first: a benchmark of a wrong answer is worthless. (The noise filter changes the
    # class map on purpose; its runs must still rebuild it.)
    runs, regions, listed = [], [], []
    for f in frames:
        seg.process(f)
        if not noise:
            cls, _ = base(f)
            if not np.array_equal(seg.class_map(), cls):
                raise RuntimeError(f"{name}: core and baseline class maps differ")
        runs.append(seg.num_runs)
        regions.append(seg.num_regions)
        listed.append(sum(len(seg.class_list(c)) for c in range(1, ncls)))
    split = split_of(seg, frames)
    mem = memory_bytes(seg)
    return Case(name=name, run=ours, baseline=opencv_single_thread(theirs),
                baseline_name="numpy lookups + cv2.connectedComponentsWithStats per class",
                target_rate=TARGET_RATE, target_ratio=TARGET_RATIO, thread_cpu=True,
                notes={"memory_bytes": mem, "split_us": split,
                       "runs": float(np.mean(runs)), "regions": float(np.mean(regions)),
                       "listed_regions": float(np.mean(listed)),
                       "detail": f"table {cells.shape[0]}x{cells.shape[1]}x{cells.shape[2]}, "
                                 f"{'with' if correction is not None else 'no'} correction, "
                                 f"noise filter {'on' if noise else 'off'}, {len(frames)} frames, "
                                 f"mean {np.mean(runs):.0f} runs, {np.mean(regions):.0f} regions, "
                                 f"{np.mean(listed):.0f} listed (min area, merged) per frame; core CPU us/frame: "
                                 + ", ".join(f"{k} {v}" for k, v in split.items())
                                 + f" ({1e6 / max(split['total'], 1e-9):,.0f} frames/s of CPU)"})


@suite("segmentation")
def segmentation_suite() -> list[Case]:
    frames, cells, correction, ncls = _synthetic_setup()
    cases = [_case("segment 208x160 field frame (corr+class+runs+regions)", frames, cells, correction, ncls, 4)]
    tk = _tekkotsu_setup()
    if tk is not None:
        tframes, tcells, tmin, tmerge = tk
        n = len(tmin)
        for corr in (None, correction):
            for noise in (False, True):
                label = f"real ERS-7 7general.tm .col, {'corr' if corr is not None else 'no corr'}" \
                        f"{', noise filter' if noise else ''}"
                cases.append(_case(label, tframes, tcells, corr, n, tmin, tmerge, noise))
    return cases
