"""A frame's scoring records, computed where the frame was detected, and summed in frame order.

Every scorer of `cmdash eval vision` (vision.py, bands.py, robots.py) takes `pairs`, one (truth,
detections) pair of dicts per frame, and is two steps: a per-frame step `step(truth, det) -> record`
(the matching, and the frame's counts and error values: a small dict of ints and short lists) and a
sum of the records over the frames in frame order. The report scores the same frames many times
(all of them, each range band, each bin of each variation factor), and the per-frame steps were most
of the command's time in the main process: under `--workers N` the frames' steps run in the workers.

- `@per_frame` registers a step and memoizes it by the identity of (truth, det): the record is
  computed once per pair of dicts, whichever scorer asks first.
- `frame_records(truth, det)` (in a worker, beside the detectors) computes every registered step for
  one frame; what comes back is its records, a few hundred bytes.
- `seed(truth, det, records)` (in the caller, for its own truth and detections dicts of that frame)
  stores them, so the scorers only add them up. A record is what the step computes from equal dicts
  with the same code, so the figures are byte for byte those of a one-process run.
- `clear()` drops every record (the caller, once its figures are written).

A step that is not seeded is computed where it is asked for, so a scorer called on its own (a test,
`eval vision --detections`) works unchanged.
"""

from __future__ import annotations

import functools
from typing import Callable

_STEPS: dict[str, Callable] = {}
MAX_ENTRIES = 1_000_000     # per step: bounds what a long-lived process holds if nobody clears


def per_frame(step: Callable) -> Callable:
    """Register `step(truth, det) -> record` (picklable, small) and memoize it by (truth, det) identity."""
    name = f"{step.__module__}.{step.__qualname__}"
    cache: dict = {}

    @functools.wraps(step)
    def wrapper(truth, det):
        hit = cache.get((id(truth), id(det)))
        if hit is not None and hit[0] is truth and hit[1] is det:
            return hit[2]
        record = step(truth, det)
        _store(cache, truth, det, record)
        return record

    wrapper.cache = cache
    wrapper.step_name = name
    _STEPS[name] = wrapper
    return wrapper


def _store(cache: dict, truth, det, record) -> None:
    if len(cache) >= MAX_ENTRIES:
        cache.clear()
    # The entry holds the dicts themselves, so their ids cannot be reused while it lives.
    cache[(id(truth), id(det))] = (truth, det, record)


_LOADED: list = []


def _load_steps() -> None:
    # The modules that register steps: a worker that imported only the detectors still computes them all.
    if not _LOADED:
        from . import bands, robots, vision  # noqa: F401

        _LOADED.append(True)


def frame_records(truth: dict, det: dict) -> dict:
    """{step name: record} of every registered step for one frame; memoizes nothing (a worker sees
    each frame once; the caller seeds what it needs)."""
    _load_steps()
    from .vision import match_corners, match_lines

    out = {name: step.__wrapped__(truth, det) for name, step in _STEPS.items()}
    # The steps share the frame's line and corner matching through these memos; hold nothing past it.
    match_lines.cache_clear()
    match_corners.cache_clear()
    return out


def seed(truth: dict, det: dict, records: dict) -> None:
    """Store a frame's records (from frame_records on equal dicts) for the caller's truth and det."""
    _load_steps()
    key = (id(truth), id(det))
    for name, record in records.items():
        step = _STEPS.get(name)
        if step is not None:
            cache = step.cache
            if len(cache) >= MAX_ENTRIES:
                cache.clear()
            cache[key] = (truth, det, record)     # as _store, inline: the caller seeds every frame


def clear() -> None:
    for step in _STEPS.values():
        step.cache.clear()
