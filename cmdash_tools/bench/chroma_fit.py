"""Bench suite "chroma_fit": the distortion fit of 3 channels on 30 uniform frames.

Ours: the objective from per-(radius, value) sufficient statistics (radius x 256 terms per
evaluation). Baseline: the same objective summed pixel by pixel (frames x 33,280 terms), minimised
by the same simplex from the same kind of start point. Both include building their objective from
the frames in memory. The detail line shows both fits' SSE, which must agree within 1%.
"""

from __future__ import annotations

import contextlib
import ctypes
import time

import numpy as np

from . import Case, suite

FRAMES = 30


def _blas_threads():
    """(get, set) of NumPy's OpenBLAS thread count, or None when it cannot be found."""
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and line.rstrip().endswith(".so")}
    except OSError:
        return None
    for path in libs:
        lib = ctypes.CDLL(path)
        for suffix in ("scipy_openblas_{}_num_threads64_", "openblas_{}_num_threads64_", "openblas_{}_num_threads"):
            try:
                return getattr(lib, suffix.format("get")), getattr(lib, suffix.format("set"))
            except AttributeError:
                continue
    return None


@contextlib.contextmanager
def single_threaded():
    """The bench is single-threaded: keep NumPy's BLAS (the baseline's big products) on one thread."""
    gs = _blas_threads()
    if gs is None:
        yield
        return
    get, put = gs
    before = get()
    put(1)
    try:
        yield
    finally:
        put(before)


@suite("chroma_fit")
def cases() -> list[Case]:
    from ..chroma import fit as chroma_fit
    from ..chroma import model
    from ..synth.uniform import camera_coefficients, render_uniform_frames

    w, h = 208, 160
    frames = [f for _, _, f in render_uniform_frames(FRAMES, 3, camera_coefficients(3, w, h), w, h)]
    notes: dict = {}
    sse = {}

    def run(naive: bool):
        t0 = time.perf_counter()
        with single_threaded():
            fits = chroma_fit.fit_frames(frames, w, h, naive=naive)
        key = "naive" if naive else "stats"
        sse[key] = np.array([f.sse_after for f in fits])
        sse[key + "_s"] = time.perf_counter() - t0
        sse[key + "_evals"] = sum(f.evaluations for f in fits)
        if "stats" in sse and "naive" in sse:
            rel = np.abs(sse["stats"] - sse["naive"]) / sse["naive"]
            notes["sse_relative_difference"] = float(rel.max())
            notes["detail"] = (
                f"SSE per channel {', '.join(f'{ch} {a:.6g}/{b:.6g}' for ch, a, b in zip(model.CHANNELS, sse['stats'], sse['naive']))}"
                f" (stats/naive), max relative difference {rel.max():.1e}: "
                f"{'same within 1%' if rel.max() <= 0.01 else 'NOT within 1%'}; last fit {sse['stats_s']:.3f} s "
                f"({sse['stats_evals']} evaluations) vs {sse['naive_s']:.1f} s ({sse['naive_evals']} evaluations)")
        return 1

    return [Case(f"fit 3 channels on {FRAMES} frames (sufficient statistics)", lambda: run(False), unit="fits/s",
                 baseline=lambda: run(True), baseline_name="naive per-pixel objective", target_rate=0.5,
                 target_ratio=20, lower_is_better=True, notes=notes, baseline_repeats=1, baseline_warmup=False)]
