"""`cmdash localize`'s library side: the onboard vision and localization over a run, frame by frame.

Per frame the localizer reads only what the robot knows: the image (through the bundle's colour
correction and colour table, the core's segmentation and detectors: detect.frame), the camera pose and
the odometry. Start: a given field pose [x, y, theta] (sigma 100 mm, 0.1 rad), or anywhere (samples
spread uniformly over the carpet, every heading).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from ..io.poses import poses_doc
from ..io.runs import Run, load_run
from .filter import Filter
from .percepts import count, percept_arrays


def run_percepts(run: Run, tables: str | Path, progress=None) -> list[dict]:
    """Each frame's percept arrays from the onboard vision (detect.frame.detect_frame)."""
    from ..detect.frame import FrameSource, detect_frame

    src = FrameSource(run.set, tables=tables)
    out = []
    it = range(len(run))
    bar = progress(it) if progress else contextlib.nullcontext(it)
    with bar as frames:
        for i in frames:
            det = detect_frame(src.classmap(i), run.set.camera(i), src.classes, frame=src.frame(i))
            out.append(percept_arrays(det))
    return out


def truth_percepts(run: Run) -> list[dict]:
    """Each frame's percepts from its truth (what a perfect vision would report): for development and to
    tell the filter's errors from the vision's. Never used by `cmdash localize`."""
    return [percept_arrays(f.truth or {}) for f in run.set.frames]


def localize(run: Run, percepts: list[dict], start=None, params: dict | None = None) -> dict:
    """Run one filter over the run. Returns arrays: pose (N, 3), cov (N, 3, 3), resets (N,), terms (N,)."""
    flt = Filter(params, start=start)
    pose = np.zeros((len(run), 3))
    cov = np.zeros((len(run), 3, 3))
    resets = np.zeros(len(run), int)
    terms = np.zeros(len(run), int)
    for i in range(len(run)):
        r = flt.step(run.odometry[i], percepts[i])
        pose[i], cov[i], resets[i], terms[i] = r["pose"], r["cov"], r["resets"], r["terms"]
    return {"pose": pose, "cov": cov, "resets": resets, "terms": terms}


def localize_file(run_path: str | Path, tables: str | Path, start=None, params: dict | None = None,
                  progress=None) -> tuple[dict, dict]:
    """The cmdash-poses/1 document for the run at `run_path`, and the command's summary."""
    run = load_run(run_path)
    perc = run_percepts(run, tables, progress)
    est = localize(run, perc, start, params)
    doc = poses_doc(str(run.set.root), [f.id for f in run.set.frames], run.t, est["pose"], est["cov"], est["resets"])
    summary = {"run": str(run.set.root), "frames": len(run), "start": "anywhere" if start is None else list(start),
               "frames_with_percepts": int(sum(count(p) > 0 for p in perc)), "resets": int(est["resets"].sum()),
               "final_pose": [float(v) for v in est["pose"][-1]]}
    return doc, summary
