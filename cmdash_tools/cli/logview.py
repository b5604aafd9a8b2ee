"""`cmdash log` (record every onboard stage over a run to MCAP, live on --serve, or a .rrd with --to rerun)
and `cmdash view` (the browser viewer of a log)."""

from __future__ import annotations

import time
from pathlib import Path

import click

from ..errors import DataError
from .common import emit, force_option, json_option, log, progress, run_command
from .groups import main


def _serve_until(server, seconds: float | None) -> None:
    """Keep the server up for `seconds` (None: until Ctrl-C)."""
    try:
        if seconds is None:
            while True:
                time.sleep(3600)
        elif seconds > 0:
            time.sleep(seconds)
    except KeyboardInterrupt:
        pass


@main.command("log")
@click.argument("run", type=click.Path())
@click.option("--tables", required=True, type=click.Path(), help="Bundle with the colour table (and correction tables).")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Output log: LOG.mcap (or LOG.rrd with --to rerun).")
@click.option("--to", "to", type=click.Choice(["mcap", "rerun"]), default="mcap", show_default=True,
              help="mcap: the log itself; rerun: a Rerun recording (.rrd) of the same layers (needs rerun-sdk).")
@click.option("--images", "images", type=click.Choice(["jpeg", "png"]), default="jpeg", show_default=True,
              help="Encoding of the frame as seen (/camera/image): jpeg (quality 90) or png (lossless, ~9x bigger).")
@click.option("--serve", "serve", type=click.IntRange(0, 65535), default=None, metavar="PORT",
              help="Also stream every frame live on 127.0.0.1:PORT (0: any free port) for `cmdash view`'s page.")
@click.option("--pace", is_flag=True, help="With --serve: send frames at the run's own rate, as a robot would.")
@click.option("--linger", type=click.FloatRange(0), default=None,
              help="With --serve: keep serving this many seconds after the run (default: until Ctrl-C).")
@click.option("--workers", "workers", type=click.IntRange(min=1), default=None,
              help="Processes for the per-frame stages (decode, segment, detect, encode; default: every core); "
                   "localization and the world model run in frame order here; the log does not depend on it.")
@click.option("--no-timings", "no_timings", is_flag=True,
              help="Leave the stages' milliseconds out of /debug/text, so two logs of one run are the same bytes.")
@force_option
@json_option
@run_command
def log_cmd(run, tables, out, to, images, serve, pace, linger, workers, no_timings, force, as_json):
    """Run the onboard pipeline over RUN and record every stage, frame by frame, to an MCAP log.

    Channels (docs/logs.md): the frame as seen and as segmented (foxglove.CompressedImage), the
    percepts, the camera and its footprint, odometry, debug text, and the run's truth on /truth/*;
    the localization and world-model layers where their stages are in this build.
    """
    from ..io.atomic import atomic_stream, check_output
    from ..log.record import record

    check_output(out, force)
    if to == "rerun":
        from ..log.rerun_export import require_rerun

        require_rerun()
    server = sink = None
    if serve is not None:
        from ..view.server import LiveSource, ViewServer

        sink = LiveSource()
        try:
            server = ViewServer(sink, port=serve).start()
        except OSError as e:
            raise DataError(None, f"cannot serve on port {serve}: {e.strerror or e}") from None
        log(f"live: {server.url}")
    bar = lambda it: progress(it, "logging", length=len(it))  # noqa: E731
    try:
        if to == "mcap":
            with atomic_stream(out, force) as f:
                summary = record(run, tables, f, sink=sink, progress=bar, pace=pace, image_format=images,
                                 workers=workers, timings=not no_timings)
        else:
            summary = _record_rerun(run, tables, out, force, sink, bar, pace, images, workers, not no_timings)
    finally:
        if sink is not None:
            sink.finish()
    summary.update({"out": str(out), "to": to})
    if server is not None:
        summary["url"] = server.url
    human = [f"{summary['frames']} frames logged at {summary['frames_per_second']} frames/s ({summary['workers']}): {out}",
             f"  topics: {', '.join(sorted(summary['topics']))}"]
    if to == "mcap":
        human.append(f"  view it: cmdash view {out}")
    emit(summary, as_json, human)
    if server is not None:
        if linger != 0:
            log(f"still serving at {server.url} (Ctrl-C to stop)")
        _serve_until(server, linger)
        server.stop()


def _record_rerun(run, tables, out, force, sink, bar, pace, images, workers, timings) -> dict:
    import shutil
    import tempfile

    from ..io.atomic import atomic_stream
    from ..log.record import record
    from ..log.rerun_export import export_rerun

    with tempfile.TemporaryDirectory(prefix="cmdash-log-") as tmp:
        mcap = Path(tmp) / "log.mcap"
        with open(mcap, "wb") as f:
            summary = record(run, tables, f, sink=sink, progress=bar, pace=pace, image_format=images,
                             workers=workers, timings=timings)
        rrd = Path(tmp) / "log.rrd"
        export_rerun(mcap, rrd)
        with atomic_stream(out, force) as f, open(rrd, "rb") as src:
            shutil.copyfileobj(src, f)
    return summary


@main.command("view")
@click.argument("log_path", metavar="LOG.mcap", type=click.Path())
@click.option("--port", type=click.IntRange(0, 65535), default=8765, show_default=True,
              help="Port on 127.0.0.1 (0: any free port).")
@click.option("--seconds", type=click.FloatRange(0), default=None, help="Stop after this many seconds (default: Ctrl-C).")
@json_option
@run_command
def view_cmd(log_path, port, seconds, as_json):
    """Serve the browser viewer of LOG.mcap on a local address and print it.

    The page steps back and forth through the frames (Left/Right arrows, Space plays), with the
    frame as seen and segmented, the percepts on both, the top-down field (pose, ellipse, samples,
    camera view, ball hypotheses, players), debug text, and a filter per layer. Frames are read
    by time index from the MCAP file, never the whole file.
    """
    from ..view.server import LogSource, ViewServer

    source = LogSource(log_path)
    try:
        server = ViewServer(source, port=port).start()
    except OSError as e:
        source.close()
        raise DataError(None, f"cannot serve on port {port}: {e.strerror or e}") from None
    emit({"url": server.url, "log": str(log_path), "frames": len(source.reader), "topics": source.reader.topics},
         as_json, [f"viewing {log_path} ({len(source.reader)} frames) at {server.url}", "  Ctrl-C to stop"])
    import sys

    sys.stdout.flush()
    _serve_until(server, seconds)
    server.stop()
