"""`--workers N` / `--dask ADDRESS` (cmdash_tools.parallel): the same bytes however the frames are spread,
one-line errors for a bad frame with nothing written, Ctrl-C leaves nothing behind."""

from __future__ import annotations

import json
import re
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from cmdash_tools import parallel
from cmdash_tools.chroma import model as M
from cmdash_tools.chroma.onboard import TABLE_NAMES
from cmdash_tools.chroma.sidecar import read_distortion
from cmdash_tools.errors import DataError
from cmdash_tools.io.tables import BundleWriter

from .conftest import run_cli

FRAMES = 6
BIG = 40            # frames of the "large" set (copies of the rendered ones)
BAD = 23            # its broken frame (0-based), in the middle


# --- the helper on its own --------------------------------------------------------------------------------

def _init(base, fail_at):
    return {"base": base, "fail_at": fail_at, "pid": os.getpid(), "inits": 1}


def _work(state, i):
    if i == state["fail_at"]:
        raise DataError(f"/frames/{i:06d}.png", "not a readable image")
    return i * state["base"], state["pid"]


def test_chunks_cover_every_frame_once_in_order():
    for n, parts in ((0, 2), (1, 4), (7, 2), (100, 3), (1000, 2)):
        c = parallel.chunks(n, parts)
        assert [i for r in c for i in r] == list(range(n))
        assert all(len(r) <= parallel.MAX_CHUNK for r in c)


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_in_frame_order(workers):
    with parallel.map_frames(37, _init, (3, -1), _work, workers=workers) as res:
        got = list(res)
    assert [i for i, _ in got] == list(range(37)) and [r[0] for _, r in got] == [3 * i for i in range(37)]
    pids = {r[1] for _, r in got}
    assert (pids == {os.getpid()}) if workers == 1 else (os.getpid() not in pids and 1 <= len(pids) <= 2)


@pytest.mark.parametrize("workers", [1, 2])
def test_the_first_failing_frame_is_the_error(workers):
    with pytest.raises(DataError) as e:
        with parallel.map_frames(200, _init, (1, 120), _work, workers=workers) as res:
            for _ in res:
                pass
    assert e.value.path == "/frames/000120.png" and e.value.problem == "not a readable image"


def test_data_error_survives_pickling():
    import pickle

    e = pickle.loads(pickle.dumps(DataError("/a/b.png", "broken")))
    assert (e.path, e.problem, str(e)) == ("/a/b.png", "broken", "/a/b.png: broken")


# --- the commands ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("parallel")
    s = root / "set"
    r = run_cli(["synth", "field", s, "--frames", FRAMES, "--seed", 5, "--supersample", 1, "--workers", 1])
    assert r.exit_code == 0, r.output
    t = root / "tables"
    r = run_cli(["train", "colortable", s, "-o", t, "--holdout", 0])
    assert r.exit_code == 0, r.output
    coeffs = read_distortion(root / "set.distortion.json")     # the set's own camera: a correction that fits
    w = BundleWriter()
    w.add_table("radius", "radius", M.radius_table(208, 160))
    for c, name in enumerate(TABLE_NAMES[1:]):
        w.add_table(name, "correction", M.correction_table(np.asarray(coeffs)[c], M.n_radii(208, 160)))
    w.write(root / "chroma", False)
    return root, s, t, root / "chroma"


def _big_set(root: Path, src: Path, name: str, broken: int | None = None) -> Path:
    """A BIG-frame set made of copies of `src`'s frames (new ids); frame `broken` gets a corrupt PNG."""
    out = root / name
    if out.exists():
        return out
    meta = json.loads((src / "set.json").read_text())
    frames = []
    (out / "frames").mkdir(parents=True)
    (out / "masks").mkdir()
    for k in range(BIG):
        f = dict(meta["frames"][k % len(meta["frames"])])
        fid = f"{k + 1:06d}"
        shutil.copy(src / f["image"], out / "frames" / f"{fid}.png")
        shutil.copy(src / f["mask"], out / "masks" / f"{fid}.png")
        f.update(id=fid, image=f"frames/{fid}.png", mask=f"masks/{fid}.png")
        frames.append(f)
    if broken is not None:
        (out / "frames" / f"{broken + 1:06d}.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    meta["frames"] = frames
    (out / "set.json").write_text(json.dumps(meta))
    return out


def _same_tree(a: Path, b: Path, skip=()):
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    fb = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    assert fa == fb
    for rel in fa:
        if rel.name in skip:
            continue
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def _commands(data, out):
    root, s, t, chroma = data
    return {"correct": (["correct", "--tables", chroma, s, "-o", out], None),
            "segment": (["segment", "--tables", t, s, "-o", out], None),
            "detect": (["detect", "--tables", t, s, "-o", out], None),
            "eval vision": (["eval", "vision", "--tables", t, s, "-o", out, "--samples", 2], "report.json"),
            "synth field": (["synth", "field", out, "--frames", FRAMES, "--seed", 5, "--supersample", 1], None),
            "synth run": (["synth", "run", out, "--seconds", 1.4, "--rate", 5, "--seed", 5, "--kidnaps", 1,
                           "--supersample", 1], None)}


def _compare(a: Path, b: Path, skip_report: str | None):
    if a.is_file():
        assert a.read_bytes() == b.read_bytes()
        return
    _same_tree(a, b, skip=("report.json", "index.html") if skip_report else ())
    if skip_report:
        # Only the timings may differ between two runs (they differ between two one-worker runs too).
        ra, rb = (json.loads((p / skip_report).read_text()) for p in (a, b))
        ra.pop("speed"), rb.pop("speed")
        assert ra == rb


def _same_sidecars(outs):
    # A rendered set's sidecar names the set, so compare it without that.
    a, b = (json.loads(Path(str(o) + ".distortion.json").read_text()) for o in outs)
    a.pop("set"), b.pop("set")
    assert a == b


@pytest.mark.parametrize("name", ["correct", "segment", "detect", "eval vision", "synth field", "synth run"])
def test_one_and_two_workers_write_the_same_bytes(data, tmp_path, name):
    outs = []
    for w in (1, 2):
        out = tmp_path / (f"out{w}.json" if name == "detect" else f"out{w}")
        args, skip = _commands(data, out)[name]
        r = run_cli([*args, "--workers", w])
        assert r.exit_code == 0, r.output
        outs.append(out)
    _compare(*outs, _commands(data, outs[0])[name][1])
    if name.startswith("synth"):
        _same_sidecars(outs)
    if name == "synth run":      # its motion is simulated once per worker, from the seed: the same run
        frames = json.loads((outs[0] / "set.json").read_text())["frames"]
        assert len(frames) == 7 and [f["t"] for f in frames] == pytest.approx([0.2 * k for k in range(7)])


@pytest.mark.parametrize("name", ["segment", "eval vision"])
def test_bad_frame_in_a_large_set_under_two_workers(data, tmp_path, name):
    root, s, t, _ = data
    big = _big_set(root, s, "big_bad", broken=BAD)
    out = tmp_path / "out"
    r = run_cli([*name.split(), "--tables", t, big, "-o", out, "--workers", 2])
    assert r.exit_code == 1
    lines = r.stderr.strip().splitlines()
    err = [ln for ln in lines if ln.startswith("error:")]
    assert err == [f"error: {big / 'frames' / f'{BAD + 1:06d}.png'}: not a readable image"], r.stderr
    assert "Traceback" not in r.stderr and not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("key,value,problem", [
    ("truth", {"lines": [{"image": [[0, 0], [1, "x"]]}]}, "truth/lines/0/image"),
    ("camera_pose", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, 0], [0, 0, 0, 1]], "camera_pose: not a rigid transform"),
])
def test_bad_frame_entry_is_found_by_the_worker_that_reads_it(data, tmp_path, key, value, problem):
    # eval vision reads set.json's header in the caller and checks each frame's entry in the worker that
    # detects it (ImageSet.check_frame): the error names set.json and the key, on 1 and 2 workers alike.
    root, s, t, _ = data
    big = _big_set(root, s, "big_ok")
    bad = tmp_path / "bad"
    shutil.copytree(big, bad)
    meta = json.loads((bad / "set.json").read_text())
    meta["frames"][BAD][key] = value
    (bad / "set.json").write_text(json.dumps(meta))
    errs = []
    for w in (1, 2):
        out = tmp_path / f"out{w}"
        r = run_cli(["eval", "vision", "--tables", t, bad, "-o", out, "--workers", w])
        assert r.exit_code == 1 and "Traceback" not in r.stderr and not out.exists()
        errs.append([ln for ln in r.stderr.strip().splitlines() if ln.startswith("error:")])
    assert errs[0] == errs[1] and len(errs[0]) == 1, errs
    assert errs[0][0].startswith(f"error: {bad / 'set.json'}: frames/{BAD}/") and problem in errs[0][0], errs


def test_workers_and_dask_together_is_wrong_usage(data, tmp_path):
    _, s, t, _ = data
    from click.testing import CliRunner

    from cmdash_tools.cli import main

    r = CliRunner().invoke(main, ["detect", "--tables", str(t), str(s), "-o", str(tmp_path / "d.json"),
                                  "--workers", "2", "--dask", "tcp://127.0.0.1:1"])
    assert r.exit_code == 2 and "not both" in r.output


def test_unreachable_scheduler_is_one_line(data, tmp_path):
    _, s, t, _ = data
    r = run_cli(["detect", "--tables", t, s, "-o", tmp_path / "d.json", "--dask", "tcp://127.0.0.1:9"])
    err = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert r.exit_code == 1 and len(err) == 1 and err[0].startswith("error: tcp://127.0.0.1:9: cannot reach")
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "d.json").exists()


# --- a Dask cluster on this machine ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c.scheduler_address


@pytest.mark.parametrize("name", ["segment", "detect", "eval vision", "synth run"])
def test_dask_writes_the_same_bytes(data, cluster, tmp_path, name):
    outs = []
    for extra in (["--workers", 1], ["--dask", cluster]):
        out = tmp_path / (f"out{len(outs)}.json" if name == "detect" else f"out{len(outs)}")
        args, _ = _commands(data, out)[name]
        r = run_cli([*args, *extra])
        assert r.exit_code == 0, r.output
        outs.append(out)
    _compare(*outs, _commands(data, outs[0])[name][1])
    if name.startswith("synth"):
        _same_sidecars(outs)


def test_bad_frame_under_dask(data, cluster, tmp_path):
    root, s, t, _ = data
    big = _big_set(root, s, "big_bad", broken=BAD)
    out = tmp_path / "det.json"
    r = run_cli(["detect", "--tables", t, big, "-o", out, "--dask", cluster])
    assert r.exit_code == 1, r.output
    err = [ln for ln in r.stderr.strip().splitlines() if ln.startswith("error:")]
    assert err == [f"error: {big / 'frames' / f'{BAD + 1:06d}.png'}: not a readable image"], r.stderr
    assert "Traceback" not in r.stderr and not out.exists() and not list(tmp_path.iterdir())


# --- Ctrl-C ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["eval vision", "synth run"])
def test_ctrl_c_stops_every_worker_and_leaves_nothing(data, tmp_path, name):
    root, s, t, _ = data
    out = tmp_path / "out"
    if name == "eval vision":
        args = ["eval", "vision", "--tables", str(t), str(_big_set(root, s, "big_good")), "-o", str(out)]
    else:   # long enough that it is still rendering when interrupted
        args = ["synth", "run", str(out), "--seconds", "20", "--rate", "5", "--supersample", "1"]
    cmd = [sys.executable, "-c", "from cmdash_tools.cli import main; main()", *args, "--workers", "2"]
    # SIGINT back to its default in the child, as in a terminal (a shell's background job would ignore it).
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # Interrupt once the progress on stderr counts the first frames done: the pool has started and frames
    # are on the way, however fast or loaded the machine is.
    err: list[str] = []
    started = threading.Event()

    def read_stderr():
        for raw in p.stderr:
            err.append(raw.decode())
            if re.search(r"\b\d+/\d+\b", err[-1]):
                started.set()
        started.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    assert started.wait(120) and p.poll() is None, "the command ended before it could be interrupted"
    os.killpg(p.pid, signal.SIGINT)
    try:
        p.wait(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode != 0
    reader.join(10)
    assert "Traceback" not in "".join(err)
    for _ in range(40):                          # no worker of the group is left (give them a moment)
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.25)
    else:
        pytest.fail("a worker outlived the command")
    assert not out.exists() and not list(tmp_path.iterdir())
