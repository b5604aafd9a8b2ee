"""A long run made cheaply, for measuring the log and the viewer at scale: a few rendered field frames,
repeated in time order for MINUTES at RATE frames/s (spec/formats.md "Runs": ids unique, `t`
increasing, `odometry` per frame, the frames' own truth), plus a colour table trained on them.

    python -m cmdash_tools.log.longrun OUT --minutes 10 --seed 5

writes OUT/run (the run) and OUT/tables (the bundle); `cmdash log --tables OUT/tables OUT/run -o
OUT/run.mcap` then logs it. Every stage runs on every frame: repeating the pixels changes no work.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import DataError


def _train(set_path: Path, tables: Path) -> None:
    from click.testing import CliRunner

    from ..cli import main

    r = CliRunner().invoke(main, ["train", "colortable", str(set_path), "-o", str(tables), "--holdout", "0", "--json"])
    if r.exit_code != 0:
        raise DataError(set_path, f"training the colour table failed: {r.output.strip()}")


def make_long_run(out: str | Path, minutes: float = 10.0, rate: float = 30.0, unique: int = 12,
                  seed: int = 5, force: bool = False) -> dict:
    """Write OUT/run (a run of minutes * 60 * rate frames cycling through `unique` rendered frames)
    and OUT/tables (a colour table trained on them); returns {"run", "tables", "frames"}."""
    import shutil

    from ..synth.field import render_field_set

    out = Path(out)
    if out.exists():
        if not force:
            raise DataError(out, "already exists (use --force to overwrite)")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    base = out / "frames_set"
    render_field_set(base, unique, seed, distortion=False, supersample=1)
    _train(base, out / "tables")
    meta = json.loads((base / "set.json").read_text())
    run = out / "run"
    shutil.copytree(base / "frames", run / "frames")
    src = meta["frames"]
    n = int(round(minutes * 60 * rate))
    frames = []
    for k in range(n):
        f = dict(src[k % len(src)])
        f.pop("mask", None)  # the run's frames are the robot's: no labels, only the truth
        f["id"] = f"{k:06d}"
        f["t"] = round(k / rate, 6)
        # A slow walk in the odometry frame: 100 mm/s forward while turning 0.1 rad/s.
        th = 0.1 * k / rate
        f["odometry"] = [round(1000.0 * math.sin(th), 3), round(1000.0 * (1 - math.cos(th)), 3), round(th, 6)]
        frames.append(f)
    meta.update({"kind": "run", "rate": rate, "robot": {"team": "red", "player": 2}, "frames": frames})
    (run / "set.json").write_text(json.dumps(meta))
    shutil.rmtree(base)
    return {"run": str(run), "tables": str(out / "tables"), "frames": n}


def replicate_log(log_in: str | Path, out: str | Path, minutes: float = 10.0, rate: float = 30.0) -> dict:
    """A log of minutes * 60 * rate frames made by repeating the frames of `log_in` (a log `cmdash log`
    wrote) at new times: the same channels, schemas, message sizes and file structure a long run's log
    has, without running the pipeline again (for measuring the reader and the viewer at scale; the
    logging rate is measured on the pipeline itself). Each copy's /frame index and time are its own."""
    from ..io.mcaplog import LogReader, LogWriter, seconds_to_ns

    n = int(round(minutes * 60 * rate))
    with LogReader(log_in) as r, open(out, "wb") as f:
        frames = [r.frame(k) for k in range(len(r))]
        w = LogWriter(f, meta={**{k: v for k, v in r.meta.items() if k != "format"}, "frames": n,
                               "replicated_from": str(log_in)})
        for topic, name in r.topics.items():
            w.channel(topic, name, r.schemas[name])
        for k in range(n):
            m = dict(frames[k % len(frames)])
            m["/frame"] = {**m["/frame"], "index": k, "t": round(k / rate, 6)}
            w.frame(seconds_to_ns(k / rate), m)
        w.finish()
    return {"log": str(out), "frames": n, "bytes": Path(out).stat().st_size}


def main() -> None:
    import argparse

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out")
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--rate", type=float, default=30.0)
    p.add_argument("--unique", type=int, default=12)
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--force", action="store_true")
    a = p.parse_args()
    print(json.dumps(make_long_run(a.out, a.minutes, a.rate, a.unique, a.seed, a.force)))


if __name__ == "__main__":
    main()
