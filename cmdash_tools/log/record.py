"""`cmdash log`'s library side: run the onboard pipeline over a run, frame by frame, and record every
layer's messages to an MCAP log (and, live, to whoever listens).

A run is an image set of kind "run" (spec/formats.md, "Runs"); a plain field set is taken too, its
frames then spaced at the set's `rate` (default 30 frames/s) and without odometry.

Two halves (log/layers.py marks each layer): the per-frame layers (the frame's PNG decoded once,
segmentation, detection, both images encoded, the camera, the truth, every message JSON-encoded)
run through cmdash_tools.parallel on `workers` processes; the stateful ones (odometry's delta, the
localization, the world model, the debug text) run here, in frame order, on the gathered percepts.
Each frame's messages are written in LAYERS order whatever the spread, so the log's bytes do not
depend on `workers` (with `timings=False`; otherwise only the debug text's milliseconds differ).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import orjson

from ..errors import DataError
from ..io.imageset import ImageSet, load_imageset
from ..io.mcaplog import LogWriter, encode, seconds_to_ns
from .layers import LAYERS, Work

DEFAULT_RATE = 30.0


class Pixels:
    """The onboard segmentation of one bundle, fed with frames in memory (the log's frame source):
    the class map the detectors read and the corrected frame the line stage reads for thin lines."""

    def __init__(self, tables: str | Path, width: int, height: int, source):
        from ..chroma.onboard import has_correction, load_correction
        from ..colortable.segment import segmenter_for
        from ..detect.lines import check_classes
        from ..io.tables import load_bundle

        bundle = load_bundle(tables)
        self.segmenter, info, self.corrected = segmenter_for(tables, width, height, frames_source=source)
        self.classes = list(info.canonical)
        self._corr = load_correction(bundle) if has_correction(bundle) else None
        check_classes(self.classes, Path(tables) / "manifest.json")

    def classmap_of(self, yuv: np.ndarray) -> np.ndarray:
        self.segmenter.process(yuv)
        return np.asarray(self.segmenter.class_map(), np.uint8)

    def corrected_of(self, yuv: np.ndarray) -> np.ndarray:
        if self._corr is None:
            return yuv
        from ..chroma.onboard import correct_frame

        return correct_frame(self._corr, yuv)


class Context:
    """What the layers read for a whole run: the set, its frame times, the onboard frame source."""

    def __init__(self, imageset: ImageSet, src: Pixels, image_format: str = "jpeg", timings: bool = True):
        self.set = imageset
        self.src = src
        self.times = frame_times(imageset)
        self.image_format = image_format  # of /camera/image: "jpeg" or "png" (/camera/segmented is always png)
        self.timings = timings  # the stages' milliseconds in /debug/text (off: two logs of a run are the same bytes)


def frame_times(imageset: ImageSet) -> list[float]:
    """Each frame's time (s): the run's `t`, or k / rate for a set without times. DataError when
    the times are not numbers increasing strictly (a log's frames are found by their time)."""
    fr = imageset.frames
    if not any("t" in f.extra for f in fr):
        rate = float(imageset.meta.get("rate", DEFAULT_RATE))
        return [k / rate for k in range(len(fr))]
    out = []
    for f in fr:
        t = f.extra.get("t")
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not np.isfinite(t) or t < 0:
            raise DataError(imageset.json_path, f"frame {f.id}: t must be a non-negative number of seconds, got {t!r}")
        if out and seconds_to_ns(t) <= seconds_to_ns(out[-1]):
            raise DataError(imageset.json_path, f"frame {f.id}: t={t} is not after the previous frame's t={out[-1]}")
        out.append(float(t))
    return out


def check_run(imageset: ImageSet) -> None:
    """DataError unless the set can be logged: kind run or field, frames, a camera pose on each,
    odometry (where given) as three numbers."""
    if imageset.kind not in ("run", "field"):
        raise DataError(imageset.json_path, f"is a set of kind {imageset.kind!r}, `cmdash log` needs a run (or a field set)")
    imageset.require_frames()
    for f in imageset.frames:
        if f.camera_pose is None:
            raise DataError(imageset.json_path, f"frame {f.id} has no camera_pose (vision needs the camera's pose)")
        od = f.extra.get("odometry")
        if od is not None and (not isinstance(od, list) or len(od) != 3
                               or not all(isinstance(x, (int, float)) and np.isfinite(x) for x in od)):
            raise DataError(imageset.json_path, f"frame {f.id}: odometry must be [x, y, theta], finite numbers")


class Half:
    """The layers of one half (per-frame or stateful) made for one run, in LAYERS order."""

    def __init__(self, ctx: Context, per_frame: bool):
        self.ctx = ctx
        self.fns, self.schemas = [], {}
        for layer in LAYERS:
            if layer.per_frame != per_frame:
                continue
            fn = layer.make(ctx)
            if fn is not None:
                self.fns.append(fn)
                self.schemas.update(layer.topics)

    def run(self, w: Work) -> dict:
        out = {}
        for fn in self.fns:
            out.update(fn(self.ctx, w))
        return out


def frame_init(source, tables, image_format: str, timings: bool) -> Half:
    """The per-frame half: `source` is the caller's own Context (one worker: this process), or the
    path of a pickle of its validated ImageSet (a worker process: saves validating set.json again)."""
    if isinstance(source, Context):
        return Half(source, per_frame=True)
    with open(source, "rb") as f:
        imageset = pickle.load(f)
    return Half(_context(imageset, tables, image_format, timings), per_frame=True)


def frame_work(half: Half, k: int) -> dict:
    """Frame k's per-frame messages, JSON-encoded ({topic: bytes}), with what the stateful half reads:
    the percepts, the stages' milliseconds and notes."""
    ctx = half.ctx
    # The run's PNG decoded once, for every stage (the image layer renders these pixels, not the file).
    w = Work(k=k, t=ctx.times[k], yuv=ctx.set.read_image(k), camera=ctx.set.camera(k))
    msgs = half.run(w)
    t0 = time.perf_counter()
    enc = {topic: encode(m) for topic, m in msgs.items()}
    w.ms["encode"] = w.ms.get("encode", 0.0) + 1000 * (time.perf_counter() - t0)
    return {"messages": enc, "percepts": w.percepts, "ms": w.ms, "notes": w.notes}


def open_run(run_path, tables, image_format: str = "jpeg", timings: bool = True) -> Context:
    imageset = load_imageset(run_path)
    check_run(imageset)
    return _context(imageset, tables, image_format, timings)


def _context(imageset: ImageSet, tables, image_format: str, timings: bool) -> Context:
    return Context(imageset, Pixels(tables, imageset.width, imageset.height, imageset.json_path), image_format, timings)


def log_meta(ctx: Context, tables) -> dict:
    from ..paths import CALIB_DATA

    im = ctx.set
    return {"run": str(im.root), "tables": str(tables), "kind": im.kind, "frames": len(im),
            "camera": im.camera_dict, "classes": ctx.src.classes, "image_format": ctx.image_format, "robot": im.meta.get("robot"),
            "field": str(CALIB_DATA / "field_2005.json")}


def record(run_path, tables, stream, sink=None, progress=None, pace: bool = False, image_format: str = "jpeg",
           workers: int | None = 1, timings: bool = True) -> dict:
    """Log every frame of the run at `run_path` into `stream` (an open binary file); returns a summary.

    `sink(k, t_ns, messages)`, when given, receives each frame's messages as they are written (the
    live stream). `pace`: wait between frames as the run's times say (a robot on the wireless).
    `progress(iterable)` may return a context manager yielding the iterable (click's progress bar).
    `image_format`: /camera/image as "jpeg" (quality 90) or "png" (lossless, ~9x bigger, slower).
    `workers`: processes for the per-frame layers (1: this process; None: every core, see
    cmdash_tools.parallel). `timings`: the stages' milliseconds in the debug text.
    """
    from ..parallel import map_frames

    t_load = time.perf_counter()
    ctx = open_run(run_path, tables, image_format, timings)
    load_seconds = time.perf_counter() - t_load  # set.json read and validated, the tables loaded
    stateful = Half(ctx, per_frame=False)
    tmp = None
    try:
        args = (ctx, tables, image_format, timings)
        if workers != 1:
            # Worker processes get the validated set as a pickle (a path in `args`), not set.json to check again.
            tmp = tempfile.mkdtemp(prefix="cmdash-log-")
            path = os.path.join(tmp, "set.pickle")
            with open(path, "wb") as f:
                pickle.dump(ctx.set, f, protocol=pickle.HIGHEST_PROTOCOL)
            args = (path, tables, image_format, timings)
        children = _children_cpu()
        with map_frames(len(ctx.set), frame_init, args, frame_work, workers=workers) as results:
            summary = _write(ctx, stateful, results, stream, sink, progress, pace, tables)
        # The worker processes' CPU time (counted once they are joined, i.e. after the with block).
        workers_cpu = _children_cpu() - children
        n, cpu = summary["frames"], summary["cpu_seconds"] + workers_cpu
        summary.update({"load_seconds": round(load_seconds, 3), "workers_cpu_seconds": round(workers_cpu, 3),
                        "cpu_seconds": round(cpu, 3),
                        "frames_per_cpu_second": round(n / max(cpu, 1e-9), 1)})
        return summary
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _children_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _write(ctx: Context, stateful: Half, results, stream, sink, progress, pace: bool, tables) -> dict:
    """Gather the per-frame halves in frame order, run the stateful half on each, write the frame."""
    schemas = {**Half(ctx, per_frame=True).schemas, **stateful.schemas}
    order = [t for layer in LAYERS for t in layer.topics]  # each frame's messages in LAYERS order
    writer = LogWriter(stream, meta=log_meta(ctx, tables))
    if sink is not None and hasattr(sink, "start"):
        sink.start(writer.meta, schemas)
    counts: dict[str, int] = {}
    bar = progress(results) if progress else contextlib.nullcontext(results)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    with bar as frames:
        for k, r in frames:
            w = Work(k=k, t=ctx.times[k], yuv=None, camera=ctx.set.camera(k), percepts=r["percepts"],
                     ms=r["ms"], notes=r["notes"])
            enc = dict(r["messages"])
            enc.update({topic: encode(m) for topic, m in stateful.run(w).items()})
            msgs = {t: enc[t] for t in order if t in enc}
            for topic in msgs:
                if topic not in counts:
                    writer.channel(topic, *schemas[topic])
                counts[topic] = counts.get(topic, 0) + 1
            t_ns = seconds_to_ns(ctx.times[k])
            writer.frame(t_ns, msgs)
            if sink is not None:
                if pace:
                    _wait_until(t_start, ctx.times[k] - ctx.times[0])
                sink(k, t_ns, {t: orjson.loads(b) for t, b in msgs.items()})
    writer.finish()
    seconds, cpu = time.perf_counter() - t_start, time.process_time() - cpu_start
    n = len(ctx.set)
    # Frames per CPU-second (record() adds the workers' CPU): what free cores do; on a shared, loaded
    # host the wall rate is lower. Neither counts reading and validating set.json before the first frame.
    return {"run": str(ctx.set.root), "frames": n, "topics": counts, "workers": results.mode,
            "seconds": round(seconds, 3), "frames_per_second": round(n / max(seconds, 1e-9), 1),
            "cpu_seconds": round(cpu, 3), "logger_cpu_seconds": round(cpu, 3)}


def _wait_until(t_start: float, offset: float) -> None:
    d = t_start + offset - time.perf_counter()
    if d > 0:
        time.sleep(d)
