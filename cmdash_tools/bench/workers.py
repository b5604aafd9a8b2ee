"""`eval vision` on 1 and 2 (or more) workers: frames/s, the speed-up, and what a frame costs outside the core.

    python -m cmdash_tools.bench.workers --frames 2000 --workers 1 2        # docs/parallel.md
    python -m cmdash_tools.bench.workers --frames 200 --json

Renders `--unique` frames once (synth field, supersample 1), trains a colour table on them, and
builds a set of `--frames` frames out of hard links to them (the per-frame work is the same as on
fresh frames; rendering 2,000 would take longer than the measurement). Then runs
`evaluate_vision(..., workers=N)` end to end for each N, wall clock, and, in this process on a
sample of frames, splits one frame's time into what runs in the core (segmentation, the detectors:
robots, lines, landmarks) and what runs outside it: reading set.json (its share per frame: the JSON
parse and the header, done by the caller and by every worker), the check of the frame's entry (in the
worker that detects it), PNG decoding, scoring the frame against its truth (perframe.frame_records)
and the JSON the command writes (per frame of detections.json, by io/jsontext.py). The caller's CPU
per frame with N workers is printed beside each run: with N > 1 all of it is outside the core. Not a `cmdash bench` suite: one measurement takes minutes, not the harness's
fractions of a second. Run it under `taskset -c 0,1` to measure on two cores.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import os
import sys
import tempfile
import time
from pathlib import Path


def build_set(root: Path, frames: int, unique: int, seed: int = 21) -> tuple[Path, Path]:
    """(the big set, the colour-table bundle) under root."""
    from ..cli import main as cli_main
    from ..synth.field import render_field_set

    small = root / "unique"
    render_field_set(small, unique, seed, distortion=False, supersample=1, workers=None)
    tables = root / "tables"
    with contextlib.redirect_stdout(sys.stderr):      # the trainer's summary is a log here, not the result
        cli_main(["train", "colortable", str(small), "-o", str(tables), "--holdout", "0"], standalone_mode=False)
    meta = json.loads((small / "set.json").read_text())
    big = root / "big"
    (big / "frames").mkdir(parents=True)
    (big / "masks").mkdir()
    out = []
    for k in range(frames):
        f = dict(meta["frames"][k % len(meta["frames"])])
        fid = f"{k + 1:06d}"
        os.link(small / f["image"], big / "frames" / f"{fid}.png")
        os.link(small / f["mask"], big / "masks" / f"{fid}.png")
        f.update(id=fid, image=f"frames/{fid}.png", mask=f"masks/{fid}.png")
        out.append(f)
    meta["frames"] = out
    (big / "set.json").write_text(json.dumps(meta))
    return big, tables


def split_frame_time(set_path: Path, tables: Path, sample: int = 50) -> dict:
    """Milliseconds per frame, in this process: set.json's share (the caller's read of it, per frame), the
    check of the frame's entry (a worker's), PNG decoding, segmentation (core), detectors (core and
    their Python wrappers), scoring, JSON of the frame's detections (io/jsontext.py, detections.json's writer)."""
    from ..detect.frame import FrameSource, detect_lines, detect_robots, robot_boxes
    from ..detect.landmarks import detect_landmarks
    from ..evaluate.perframe import frame_records
    from ..io.imageset import load_imageset

    from ..io.jsontext import dumps

    t0 = time.perf_counter()
    s = load_imageset(set_path, validate="frames-later")     # what the caller reads (eval vision)
    load = (time.perf_counter() - t0) / max(1, len(s))
    src = FrameSource(s, tables=tables)
    n = min(sample, len(s))
    t = {"check_frame": 0.0, "png_decode": 0.0, "segment": 0.0, "detect": 0.0, "score": 0.0, "json": 0.0}
    for i in range(n):
        t00 = time.perf_counter()
        s.check_frame(i)                                        # what a worker checks of the frame's entry
        t0 = time.perf_counter()
        img = s.read_image(i)
        t1 = time.perf_counter()
        src._seg.process(img)
        cm = src._seg.class_map()
        t2 = time.perf_counter()
        cam = s.camera(i)
        rb = detect_robots(cm, cam, src.classes)
        det = detect_lines(cm, cam, src.classes, occluders=robot_boxes(rb), frame=img)
        det.update(rb)
        det.update(detect_landmarks(cm, cam, src.classes))
        t3 = time.perf_counter()
        frame_records(s.frames[i].truth or {}, det)
        t4 = time.perf_counter()
        dumps({"id": s.frames[i].id, "detections": det})        # the writer of detections.json
        t5 = time.perf_counter()
        t["check_frame"] += t0 - t00
        t["png_decode"] += t1 - t0
        t["segment"] += t2 - t1
        t["detect"] += t3 - t2
        t["score"] += t4 - t3
        t["json"] += t5 - t4
    return {k: round(1000 * v / n, 3) for k, v in t.items()} | {"load_set": round(1000 * load, 3), "frames": n}


OUTSIDE_CORE = ("load_set", "check_frame", "png_decode", "score", "json")


def _cpu() -> tuple[float, float]:
    """CPU seconds (user + system) of this process, and of its children that have ended (pool workers)."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def run(frames: int, workers: list[int], unique: int, log=None, seed: int = 21) -> dict:
    from ..evaluate.vision import evaluate_vision

    log = log or (lambda m: None)
    with tempfile.TemporaryDirectory(prefix="cmdash-bench-workers.") as tmp:
        root = Path(tmp)
        log(f"building a {frames}-frame set from {unique} rendered frames ...")
        big, tables = build_set(root, frames, unique, seed)
        out = {"frames": frames, "unique_frames": unique, "seed": seed, "cores": os.cpu_count(), "runs": [],
               "cores_allowed": len(os.sched_getaffinity(0)), "load_average_before": round(os.getloadavg()[0], 1)}
        for w in workers:
            log(f"eval vision, {w} worker(s) ...")
            c0 = _cpu()
            t0 = time.perf_counter()
            f = evaluate_vision(big, root / f"report{w}", tables=tables, samples=2, workers=w)
            dt = time.perf_counter() - t0
            main_cpu, workers_cpu = (b - a for a, b in zip(c0, _cpu()))
            out["runs"].append({"workers": w, "seconds": round(dt, 2), "frames_per_s": round(frames / dt, 2),
                                "line_stage_ms_per_frame": round(f["speed"]["line_stage_ms_per_frame"], 3),
                                "main_cpu_s": round(main_cpu, 2), "workers_cpu_s": round(workers_cpu, 2),
                                # the caller's CPU per frame: all of it is outside the core when w > 1
                                "caller_ms_per_frame": round(1000 * main_cpu / frames, 3)})
        out["load_average_after"] = round(os.getloadavg()[0], 1)    # others' processes share the cores
        base = out["runs"][0]
        for r in out["runs"]:
            r["speedup"] = round(base["seconds"] / r["seconds"], 3)
            # What the CPU time allows on r's workers' own idle cores: the caller's CPU is one process's, the
            # rest is spread over the workers (a bound: it assumes the spread is perfect and nothing waits).
            cpu = r["main_cpu_s"] + r["workers_cpu_s"]
            ideal = max(r["main_cpu_s"], cpu / r["workers"])
            r["idle_bound_speedup"] = round((base["main_cpu_s"] + base["workers_cpu_s"]) / max(ideal, 1e-9), 3)
        a = (root / f"report{workers[0]}" / "detections.json").read_bytes()
        out["same_detections"] = all((root / f"report{w}" / "detections.json").read_bytes() == a for w in workers)
        # What one worker process costs before its first frame: a fresh interpreter importing what it runs.
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import cmdash_tools.evaluate.vision, cmdash_tools.detect.frame"],
                       check=True)
        out["worker_start_s"] = round(time.perf_counter() - t0, 2)
        log("splitting one frame's time ...")
        out["ms_per_frame"] = split_frame_time(big, tables)
        ms = out["ms_per_frame"]
        outside = sum(ms[k] for k in OUTSIDE_CORE)
        out["outside_core_ms_per_frame"] = round(outside, 3)
        out["outside_core_share"] = round(outside / max(1e-9, outside + ms["segment"] + ms["detect"]), 3)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cmdash_tools.bench.workers", description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--unique", type=int, default=40, help="frames actually rendered (the set repeats them)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seed", type=int, default=21, help="seed of the rendered frames")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    res = run(a.frames, a.workers, a.unique, log=lambda m: print(m, file=sys.stderr), seed=a.seed)
    if a.json:
        print(json.dumps(res))
        return 0
    print(f"eval vision over {res['frames']} frames ({res['unique_frames']} distinct, seed {res['seed']}), "
          f"{res['cores_allowed']} of {res['cores']} cores, load average {res['load_average_before']} before, "
          f"{res['load_average_after']} after:")
    for r in res["runs"]:
        print(f"  {r['workers']} worker(s): {r['seconds']:.1f} s, {r['frames_per_s']:.1f} frames/s, x{r['speedup']:.2f}; "
              f"CPU: caller {r['main_cpu_s']:.1f} s ({r['caller_ms_per_frame']:.2f} ms a frame), workers "
              f"{r['workers_cpu_s']:.1f} s; on idle cores at most x{r['idle_bound_speedup']:.2f}")
    ms = res["ms_per_frame"]
    print(f"  one frame in one process, in the core: segmentation {ms['segment']:.2f} ms, detectors {ms['detect']:.2f} ms")
    print(f"  outside the core: set.json {ms['load_set']:.2f} ms, the frame's entry {ms['check_frame']:.2f} ms, "
          f"PNG decoding {ms['png_decode']:.2f} ms, "
          f"scoring {ms['score']:.2f} ms, JSON {ms['json']:.2f} ms; {res['outside_core_ms_per_frame']:.2f} ms, "
          f"{100 * res['outside_core_share']:.0f} % of the frame")
    print(f"  a worker process takes {res['worker_start_s']:.1f} s to start (spawn and imports) before its first frame")
    print(f"  detections byte-identical across the runs: {res['same_detections']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
