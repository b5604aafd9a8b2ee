"""What the log's layers share: one frame in flight (`Work`), a layer's declaration (`Layer`), and the
timing of a stage's call (`timed`), which the debug text reports."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass
class Work:
    """One frame in flight: what the layers share. Images are H x W x 3 uint8 Y, U, V."""

    k: int
    t: float
    yuv: np.ndarray
    classmap: np.ndarray | None = None
    corrected: np.ndarray | None = None
    camera: object = None
    percepts: dict | None = None
    estimate: tuple | None = None  # the localization's (pose, cov) after this frame, when it ran
    ms: dict = field(default_factory=dict)  # stage -> milliseconds
    notes: dict = field(default_factory=dict)  # stage -> one line of debug text


@dataclass
class Layer:
    name: str
    topics: dict  # topic -> (schema name, schema)
    make: Callable  # make(ctx) -> (fn(ctx, work) -> {topic: msg}) | None
    per_frame: bool = False  # reads only its own frame (no state between frames): may run on a worker


def timed(w: Work, stage: str, fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    w.ms[stage] = w.ms.get(stage, 0.0) + 1000 * (time.perf_counter() - t0)
    return out


