"""`cmdash log`'s library side: run the onboard pipeline over a run, frame by frame, and record every
layer's messages to an MCAP log (and, live, to whoever listens).

A run is an image set of kind "run" (spec/formats.md, "Runs"); a plain field set is taken too, its
frames then spaced at the set's `rate` (default 30 frames/s) and without odometry.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.imageset import ImageSet, load_imageset
from ..io.mcaplog import LogWriter, seconds_to_ns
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

    def __init__(self, imageset: ImageSet, src: Pixels, image_format: str = "jpeg"):
        self.set = imageset
        self.src = src
        self.times = frame_times(imageset)
        self.image_format = image_format  # of /camera/image: "jpeg" or "png" (/camera/segmented is always png)


def frame_times(imageset: ImageSet) -> list[float]:
    """Each frame's time (s): the run's `t`, or k / rate for a set without times. DataError when
    the times are not numbers increasing strictly (a log's frames are found by their time)."""
    fr = imageset.frames
    if not any("t" in f.extra for f in fr):
        rate = float(imageset.meta.get("rate", DEFAULT_RATE))
        return [k / rate for k in range(len(fr))]
    out = []
    for k, f in enumerate(fr):
        if "t" not in f.extra:
            raise DataError(imageset.json_path, f"frames/{k}: 't' is a required property (some frames have t, this one not)")
        t = f.extra.get("t")  # a number >= 0 (check_run)
        if out and seconds_to_ns(t) <= seconds_to_ns(out[-1]):
            raise DataError(imageset.json_path, f"frames/{k}/t: {t!r} is not after the previous frame's {out[-1]!r} "
                                                f"(a log's frame times are whole nanoseconds)")
        out.append(float(t))
    return out


def check_run(imageset: ImageSet) -> None:
    """DataError unless the set can be logged: kind run or field, frames, a camera pose on each, and a
    run's t and odometry (where a field set gives them, the same) as the validation layer checks them
    (io/runs.py)."""
    from ..io.runs import check_frames

    if imageset.kind not in ("run", "field"):
        raise DataError(imageset.json_path, f"is a set of kind {imageset.kind!r}, `cmdash log` needs a run (or a field set)")
    check_frames(imageset, run=imageset.kind == "run")


class Recorder:
    """The layers made for one run; `frame(k, yuv)` returns frame k's messages (topic -> dict)."""

    def __init__(self, ctx: Context):
        self.ctx = ctx
        self.fns = []
        self.schemas = {}
        for layer in LAYERS:
            fn = layer.make(ctx)
            if fn is not None:
                self.fns.append(fn)
                self.schemas.update(layer.topics)

    def frame(self, k: int, yuv: np.ndarray | None = None) -> dict:
        ctx = self.ctx
        if yuv is None:
            yuv = ctx.set.read_image(k)
        w = Work(k=k, t=ctx.times[k], yuv=yuv, camera=ctx.set.camera(k))
        out = {}
        for fn in self.fns:
            out.update(fn(ctx, w))
        return out


def open_run(run_path, tables, image_format: str = "jpeg") -> Context:
    imageset = load_imageset(run_path)
    check_run(imageset)
    return Context(imageset, Pixels(tables, imageset.width, imageset.height, imageset.json_path), image_format)


def log_meta(ctx: Context, tables) -> dict:
    from ..paths import CALIB_DATA

    im = ctx.set
    return {"run": str(im.root), "tables": str(tables), "kind": im.kind, "frames": len(im),
            "camera": im.camera_dict, "classes": ctx.src.classes, "image_format": ctx.image_format, "robot": im.meta.get("robot"),
            "field": str(CALIB_DATA / "field_2005.json")}


def record(run_path, tables, stream, sink=None, progress=None, pace: bool = False, image_format: str = "jpeg") -> dict:
    """Log every frame of the run at `run_path` into `stream` (an open binary file); returns a summary.

    `sink(k, t_ns, messages)`, when given, receives each frame's messages as they are written (the
    live stream). `pace`: wait between frames as the run's times say (a robot on the wireless).
    `progress(iterable)` may return a context manager yielding the iterable (click's progress bar).
    `image_format`: /camera/image as "jpeg" (quality 90) or "png" (lossless, ~9x bigger, slower).
    """
    ctx = open_run(run_path, tables, image_format)
    rec = Recorder(ctx)
    writer = LogWriter(stream, meta=log_meta(ctx, tables))
    if sink is not None and hasattr(sink, "start"):
        sink.start(writer.meta, rec.schemas)
    counts: dict[str, int] = {}
    it = range(len(ctx.set))
    bar = progress(it) if progress else contextlib.nullcontext(it)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    with bar as frames:
        for k in frames:
            msgs = rec.frame(k)
            for topic in msgs:
                if topic not in counts:
                    writer.channel(topic, *rec.schemas[topic])
                counts[topic] = counts.get(topic, 0) + 1
            t_ns = seconds_to_ns(ctx.times[k])
            writer.frame(t_ns, msgs)
            if sink is not None:
                if pace:
                    _wait_until(t_start, ctx.times[k] - ctx.times[0])
                sink(k, t_ns, msgs)
    writer.finish()
    seconds, cpu = time.perf_counter() - t_start, time.process_time() - cpu_start
    # Frames per CPU-second: what one free core does; on a shared, loaded host the wall rate is lower.
    return {"run": str(ctx.set.root), "frames": len(ctx.set), "topics": counts,
            "seconds": round(seconds, 3), "frames_per_second": round(len(ctx.set) / max(seconds, 1e-9), 1),
            "cpu_seconds": round(cpu, 3), "frames_per_cpu_second": round(len(ctx.set) / max(cpu, 1e-9), 1)}


def _wait_until(t_start: float, offset: float) -> None:
    d = t_start + offset - time.perf_counter()
    if d > 0:
        time.sleep(d)
