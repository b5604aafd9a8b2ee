"""`cmdash bench` suite "log": `cmdash log`'s rate (every stage on every frame) on a 30 frames/s run
made of 12 rendered frames (log/longrun.py; repeated pixels change none of the per-frame work), and
the viewer's step on a 10-minute, 30 frames/s log (an HTTP request for a random frame to the
viewer's server, read through the MCAP index).

The 10-minute log repeats the messages of a logged 12-frame run at new times (`replicate_log`):
the file the reader sees is a 10-minute log's (18,000 frames, every channel), made without running
the pipeline 18,000 times. The setup reports the step latencies over 200 random frames (`step_ms`:
median, 95th percentile, max); the cases are a 10 s run's logging and batches of 20 random steps.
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
    from ..log.longrun import make_long_run, replicate_log
    from ..log.record import record

    tmp = Path(tempfile.mkdtemp(prefix="cmdash-bench-log."))
    short = make_long_run(tmp / "short", minutes=10.0 / 60.0)
    seed_log = tmp / "seed.mcap"
    with open(seed_log, "wb") as f:
        s = record(short["run"], short["tables"], f)
    long = replicate_log(seed_log, tmp / "long.mcap", minutes=MINUTES)
    return tmp, long, short, Path(long["log"]), s, long["bytes"]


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

    tmp, long, short, log, first, size = _setup()
    server = ViewServer(LogSource(log)).start()  # lives for the process (the bench's)
    n = long["frames"]
    ms = sorted(_step_latencies(server.url, n, 200, random.Random(1)))
    step_notes = {"detail": f"{n} frames, {size / 2**20:.0f} MiB log; step ms over 200 random frames: median "
                            f"{statistics.median(ms):.1f}, p95 {ms[int(0.95 * len(ms)) - 1]:.1f}, max {ms[-1]:.1f}",
                  "step_ms": {"median": statistics.median(ms), "p95": ms[int(0.95 * len(ms)) - 1], "max": ms[-1]}}
    log_notes = {"detail": f"{short['frames']}-frame run; first pass {first['frames_per_second']:.0f} frames/s, "
                           f"{first['frames_per_cpu_second']:.0f} per CPU-second (on a loaded host the wall rate is lower)",
                 "frames_per_cpu_second": first["frames_per_cpu_second"]}
    rng = random.Random(2)

    def log_short() -> int:
        with tempfile.TemporaryFile() as f:
            return record(short["run"], short["tables"], f)["frames"]

    def steps() -> int:
        return len(_step_latencies(server.url, n, 20, rng))

    return [Case("log every stage (30 frames/s run)", log_short, target_rate=TARGET_LOG_RATE, notes=log_notes),
            Case("viewer step, random frame of the 10-min log", steps, unit="steps/s",
                 target_rate=TARGET_STEP_RATE, notes=step_notes)]


def step_figures(log_path: str | Path, steps: int = 200, seed: int = 1) -> dict:
    """The viewer's step on an existing log: `steps` HTTP requests for random frames through the
    viewer's own server (what the page's Left/Right does), then `steps` sequential ones from a random
    start; milliseconds (median, 95th percentile, max) and the time to open the log."""
    from ..view.server import LogSource, ViewServer

    t0 = time.perf_counter()
    source = LogSource(log_path)
    open_ms = 1000 * (time.perf_counter() - t0)
    rng = random.Random(seed)
    with ViewServer(source) as server:
        n = len(source.reader)
        rand = sorted(_step_latencies(server.url, n, steps, rng))
        start = rng.randrange(max(1, n - steps))
        seq = []
        for k in range(start, min(n, start + steps)):
            t = time.perf_counter()
            with urllib.request.urlopen(f"{server.url}api/frame/{k}") as r:
                r.read()
            seq.append(1000 * (time.perf_counter() - t))
    seq.sort()
    source.close()

    def fig(ms):
        return {"median": round(statistics.median(ms), 1), "p95": round(ms[int(0.95 * len(ms)) - 1], 1),
                "max": round(ms[-1], 1)}

    return {"log": str(log_path), "frames": n, "bytes": Path(log_path).stat().st_size, "open_ms": round(open_ms, 1),
            "random_step_ms": fig(rand), "sequential_step_ms": fig(seq)}


def main() -> None:
    """python -m cmdash_tools.bench.log LOG.mcap [--steps N]: the viewer's step figures on a log."""
    import argparse
    import json

    p = argparse.ArgumentParser(description=step_figures.__doc__.split("\n")[0])
    p.add_argument("log")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    print(json.dumps(step_figures(a.log, a.steps, a.seed)))


if __name__ == "__main__":
    main()
