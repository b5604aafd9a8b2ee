"""The benchmark harness behind `cmdash bench`.

A capability registers a suite: a function that sets up its data once and returns `Case`s. Each case
runs the core's code beside the baseline a user would write, in the same process, alternating, for
several repeats; the harness reports medians and the ratio. Targets are printed beside the figures,
never asserted in tests.
"""

from __future__ import annotations

import importlib
import statistics
import time
from dataclasses import dataclass, field
from typing import Callable

SUITES: dict[str, Callable[[], list["Case"]]] = {}
# Modules that register suites; each one is the home of its capability's measurements.
SUITE_MODULES = ["correction", "segmentation", "lines", "robots", "pipeline", "chroma_fit", "motion", "landmarks", "world",
                 "localization", "log"]


@dataclass
class Case:
    """One measurement. `run` (and `baseline`) do a fixed batch of work and return the item count."""

    name: str
    run: Callable[[], int]
    unit: str = "frames/s"
    baseline: Callable[[], int] | None = None
    baseline_name: str = ""
    target_rate: float | None = None      # ours must reach at least this rate
    target_ratio: float | None = None     # ours / baseline must reach at least this
    lower_is_better: bool = False          # for cases measured in seconds (a fit)
    notes: dict = field(default_factory=dict)
    baseline_repeats: int | None = None    # a slow baseline (seconds per call) measured in fewer repeats
    baseline_warmup: bool = True           # False: no untimed warm-up call of the baseline
    # True: time ours and the baseline by this thread's CPU time (both single-threaded), not the
    # wall clock, so other processes on a shared host do not count against either.
    thread_cpu: bool = False


def opencv_single_thread(fn: Callable[[], int]) -> Callable[[], int]:
    """Run a baseline with OpenCV on one thread, as the core's stages run (a fair, single-core comparison)."""
    def wrapped() -> int:
        import cv2

        old = cv2.getNumThreads()
        cv2.setNumThreads(1)
        try:
            return fn()
        finally:
            cv2.setNumThreads(old)

    return wrapped


def suite(name: str):
    def deco(fn):
        SUITES[name] = fn
        return fn
    return deco


def load_suites() -> None:
    for m in SUITE_MODULES:
        try:
            importlib.import_module(f"{__name__}.{m}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{m}":
                raise


def _time_once(fn: Callable[[], int], min_time: float, clock=time.perf_counter) -> tuple[float, int]:
    """Seconds and items for running fn repeatedly for at least min_time (of `clock`)."""
    items, t0 = 0, clock()
    while True:
        items += fn()
        dt = clock() - t0
        if dt >= min_time:
            return dt, items


def measure(case: Case, repeats: int = 5, min_time: float = 0.2) -> dict:
    """Median rate (items/s) of ours and the baseline, alternating repeats in one process."""
    ours, base = [], []
    case.run()  # warm caches and lazy imports
    if case.baseline and case.baseline_warmup:
        case.baseline()
    clock = time.thread_time if case.thread_cpu else time.perf_counter
    for i in range(repeats):
        dt, n = _time_once(case.run, min_time, clock)
        ours.append(n / dt)
        if case.baseline and (case.baseline_repeats is None or i < case.baseline_repeats):
            dt, n = _time_once(case.baseline, min_time, clock)
            base.append(n / dt)
    r = {"name": case.name, "unit": case.unit, "ours": statistics.median(ours), "repeats": repeats}
    if base:
        r["baseline_name"] = case.baseline_name
        r["baseline"] = statistics.median(base)
        r["ratio"] = r["ours"] / r["baseline"]
    if case.lower_is_better:
        r["seconds"] = 1.0 / r["ours"]
    met = []
    if case.target_rate is not None:
        r["target_rate"] = case.target_rate
        met.append(r["ours"] >= case.target_rate)
    if case.target_ratio is not None and base:
        r["target_ratio"] = case.target_ratio
        met.append(r["ratio"] >= case.target_ratio)
    if met:
        r["targets_met"] = all(met)
    r.update(case.notes)
    return r
