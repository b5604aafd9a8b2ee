"""`cmdash bench` suite "log": `cmdash log` on a 10-minute, 30 frames/s run (every stage on every frame),
and the viewer's step on that log (an HTTP request for a random frame to the viewer's server, read
through the MCAP index).

The run repeats 12 rendered frames (log/longrun.py); repeated pixels change none of the per-frame
work. The setup logs the whole run once and reports that rate (`full_run_frames_per_second`) and
the step latencies over 200 random frames (`step_ms`: median, 95th percentile, max); the cases
repeat a 300-frame run's logging and batches of 20 random steps for the harness's medians.
"""

from __future__ import annotations

import functools
import random
import statistics
import tempfile
import time
import urllib.request
from pathlib import Path

from . import Case, suite

TARGET_LOG_RATE = 100.0   # frames/s, every stage
TARGET_STEP_RATE = 10.0   # steps/s: a step in under 100 ms
MINUTES = 10.0


@functools.lru_cache(maxsize=1)
def _setup():
    from ..log.longrun import make_long_run
    from ..log.record import record

    tmp = Path(tempfile.mkdtemp(prefix="cmdash-bench-log."))
    long = make_long_run(tmp / "long", minutes=MINUTES)
    short = make_long_run(tmp / "short", minutes=10.0 / 60.0)
    log = tmp / "long.mcap"
    t0 = time.perf_counter()
    with open(log, "wb") as f:
        s = record(long["run"], long["tables"], f)
    full = s["frames"] / (time.perf_counter() - t0)
    return tmp, long, short, log, full, log.stat().st_size


def _step_latencies(url: str, n_frames: int, steps: int, rng: random.Random) -> list[float]:
    out = []
    for _ in range(steps):
        k = rng.randrange(n_frames)
        t0 = time.perf_counter()
        with urllib.request.urlopen(f"{url}api/frame/{k}") as r:
            r.read()
        out.append(1000 * (time.perf_counter() - t0))
    return out


@suite("log")
def cases() -> list[Case]:
    from ..log.record import record
    from ..view.server import LogSource, ViewServer

    tmp, long, short, log, full, size = _setup()
    server = ViewServer(LogSource(log)).start()  # lives for the process (the bench's)
    n = long["frames"]
    ms = sorted(_step_latencies(server.url, n, 200, random.Random(1)))
    step_notes = {"detail": f"{n} frames, {size / 2**20:.0f} MiB log; step ms over 200 random frames: median "
                            f"{statistics.median(ms):.1f}, p95 {ms[int(0.95 * len(ms)) - 1]:.1f}, max {ms[-1]:.1f}",
                  "step_ms": {"median": statistics.median(ms), "p95": ms[int(0.95 * len(ms)) - 1], "max": ms[-1]}}
    log_notes = {"detail": f"the whole {MINUTES:g}-minute run ({n} frames) logged at {full:.0f} frames/s; "
                           f"repeats on a {short['frames']}-frame run",
                 "full_run_frames_per_second": full}
    rng = random.Random(2)

    def log_short() -> int:
        with tempfile.TemporaryFile() as f:
            return record(short["run"], short["tables"], f)["frames"]

    def steps() -> int:
        return len(_step_latencies(server.url, n, 20, rng))

    return [Case("log every stage (30 frames/s run)", log_short, target_rate=TARGET_LOG_RATE, notes=log_notes),
            Case("viewer step, random frame of the 10-min log", steps, unit="steps/s",
                 target_rate=TARGET_STEP_RATE, notes=step_notes)]
