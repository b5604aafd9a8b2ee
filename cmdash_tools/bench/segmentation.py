"""`cmdash bench` suite "segmentation": correction + classification + runs + regions of 208x160
frames, the core beside the OpenCV/NumPy pipeline a user would write (fancy-indexing lookups, then
cv2.connectedComponentsWithStats per class), both on one thread.

Frames: synthetic field frames (rendered with distortion, table trained on them, the oracle
correction of their camera), and the real ERS-7 frames with Tekkotsu's 7general.tm (no correction:
their camera's distortion is unknown) when tests/data/tekkotsu is present.
"""

from __future__ import annotations


import numpy as np

from ..paths import ROOT
from . import Case, opencv_single_thread, suite

TEKKOTSU = ROOT / "tests" / "data" / "tekkotsu"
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
    from ..colortable.interchange import read_tm
    from ..io.imageset import read_png

    frames = [read_png(TEKKOTSU / f"test{k}.png", 3) for k in range(1, 6) if (TEKKOTSU / f"test{k}.png").is_file()]
    if not frames or not (TEKKOTSU / "7general.tm").is_file():
        return None
    return np.stack(frames), read_tm(TEKKOTSU / "7general.tm").cells


def _case(name: str, frames: np.ndarray, cells: np.ndarray, correction, ncls: int, min_area: int) -> Case:
    import cv2

    from ..colortable.onboard import make_segmenter, memory_bytes

    seg = make_segmenter(cells, frames.shape[2], frames.shape[1], correction=correction,
                         min_area=[min_area] * ncls)
    base = baseline_pipeline(cells, correction, ncls)

    def ours() -> int:
        seg.process_many(frames)
        return len(frames)

    def theirs() -> int:
        for f in frames:
            base(f)
        return len(frames)

    # Exactness first: a benchmark of a wrong answer is worthless.
    for f in frames:
        seg.process(f)
        cls, _ = base(f)
        if not np.array_equal(seg.class_map(), cls):
            raise RuntimeError(f"{name}: core and baseline class maps differ")
    runs = []
    for f in frames:
        seg.process(f)
        runs.append((seg.num_runs, seg.num_regions))
    mem = memory_bytes(seg)
    # CPU time of the core's call, beside the harness's wall-clock rate: on a shared machine the
    # latter also counts time the process waited for a core.
    import time

    reps = max(1, 2000 // len(frames))
    c0 = time.process_time()
    for _ in range(reps):
        seg.process_many(frames)
    cpu_us = (time.process_time() - c0) / (reps * len(frames)) * 1e6
    return Case(name=name, run=ours, baseline=opencv_single_thread(theirs),
                baseline_name="numpy lookups + cv2.connectedComponentsWithStats per class",
                target_rate=TARGET_RATE, target_ratio=TARGET_RATIO,
                notes={"memory_bytes": mem,
                       "detail": f"table {cells.shape[0]}x{cells.shape[1]}x{cells.shape[2]}, "
                                 f"{'with' if correction is not None else 'no'} correction, {len(frames)} frames, "
                                 f"mean {np.mean([r for r, _ in runs]):.0f} runs and "
                                 f"{np.mean([g for _, g in runs]):.0f} regions per frame; core CPU time "
                                 f"{cpu_us:.1f} us/frame ({1e6 / cpu_us:,.0f} frames/s of CPU)"})


@suite("segmentation")
def segmentation_suite() -> list[Case]:
    frames, cells, correction, ncls = _synthetic_setup()
    cases = [_case("segment 208x160 field frame (corr+class+runs+regions)", frames, cells, correction, ncls, 4)]
    tk = _tekkotsu_setup()
    if tk is not None:
        tframes, tcells = tk
        cases.append(_case("segment 208x160 real ERS-7 frame (7general.tm)", tframes, tcells, None,
                           int(tcells.max()) + 1, 4))
    return cases
