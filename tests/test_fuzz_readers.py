"""Fuzz every reader with generated broken inputs (Hypothesis): a valid file, then one of its values
replaced by anything JSON can hold (NaN, 1e308, -2**70, a string, a list, null, ...), a key removed,
or the whole file replaced by bytes. The command (or, for the readers reached only through long
commands, the reader itself) must then succeed, or fail with exit 1, one line naming the file and
no traceback, and write nothing. A bounded budget: a few seconds per reader.

A new reader adds one entry to READERS (docs/formats.md, "Validating inputs").
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cmdash_tools.cli import main
from cmdash_tools.errors import DataError

from . import independent_data as D
from . import independent_warmup as W
from .conftest import TEKKOTSU

TM, COL = TEKKOTSU / "7general.tm", TEKKOTSU / "default.col"
BUDGET = settings(max_examples=25, deadline=None, derandomize=True,
                  suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e308, -1e308, 1e-308, 0.5, 255, 256, 1e20]), st.text(max_size=4),
    st.lists(st.integers(-3, 300), max_size=5), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _paths(doc, prefix=()):
    """Every key path in a JSON document (dict keys and list indices), the root excluded."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        yield prefix + (k,)
        yield from _paths(v, prefix + (k,))


@st.composite
def broken_json(draw, doc):
    """The text of `doc` with one value replaced or one key removed, or arbitrary bytes."""
    kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "bytes"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    doc = json.loads(json.dumps(doc))
    paths = list(_paths(doc))
    path = paths[draw(st.integers(0, len(paths) - 1))]
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if kind == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(VALUES)
    return json.dumps(doc).encode()


@st.composite
def broken_text(draw, text: str):
    """A text file with one line's token replaced by another token, or arbitrary bytes."""
    if draw(st.booleans()):
        return draw(st.binary(max_size=64))
    lines = text.splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    tokens = lines[i].split()
    if tokens:
        j = draw(st.integers(0, len(tokens) - 1))
        tokens[j] = draw(st.sampled_from(["nan", "inf", "-1", "1e20", "1e400", "x", "(", "999", "0", '""',
                                          "(255:0,0:255,0:255)", "-2"]))
    lines[i] = " ".join(tokens)
    return "\n".join(lines).encode()


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    D.uniform_set(d / "uni", 8, seed=7)
    D.field_set(d / "field", 2)
    W.write(d / "warmup.json", seed=1)
    for args in (["calibrate", "color", d / "uni", "-o", d / "T"],
                 ["tables", "import", TM, "--colors", COL, "-o", d / "T", "--tables", d / "T"],
                 ["tables", "export", d / "T", "--to", "cmvision", "-o", d / "colors.txt"]):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code == 0, res.stderr
    return d


def _run_command(base: Path, target: str, data: bytes, args: list[str]) -> None:
    """Copy the base data, write `data` over `target`, run the command: success, or one clean error."""
    with tempfile.TemporaryDirectory(prefix="cmdash-fuzz.") as tmp:
        root = Path(tmp)
        d = root / "in"
        shutil.copytree(base, d)
        (d / target).write_bytes(data)
        out = root / "out" / "OUT"
        before = sorted(p.name for p in root.rglob("*"))
        res = CliRunner().invoke(main, [a.format(d=d, out=out) for a in args])
        assert res.exception is None or isinstance(res.exception, SystemExit), (res.exception, data[:200])
        assert "Traceback" not in res.stderr
        if res.exit_code != 0:
            assert res.exit_code == 1, res.stderr
            errors = [ln for ln in res.stderr.strip().splitlines() if ln.startswith("error: ")]
            assert len(errors) == 1 and res.stderr.strip().splitlines()[-1] == errors[0], res.stderr
            assert res.stdout == ""
            assert sorted(p.name for p in root.rglob("*")) == before  # nothing written


def _set_json_reader(base: Path):
    """A reader that puts the broken file in as set.json of a copy of `base`'s field set and loads it."""
    from cmdash_tools.io.imageset import load_imageset

    def read(p: Path):
        d = p.parent / "set"
        shutil.copytree(base / "field", d)
        (d / "set.json").write_bytes(p.read_bytes())
        try:
            load_imageset(d)
        except DataError as e:
            raise DataError(p, str(e)) from None
    return read


def _run_reader(read, suffix: str, data: bytes) -> None:
    """A reader on its own: returns, or raises DataError whose message is one line naming the file."""
    with tempfile.TemporaryDirectory(prefix="cmdash-fuzz.") as tmp:
        p = Path(tmp) / f"input{suffix}"
        p.write_bytes(data)
        try:
            read(p)
        except DataError as e:
            assert "\n" not in str(e) and str(p) in str(e), str(e)


def _json(path: Path):
    return json.loads(path.read_text())


# The readers and the command (or the reader function) each is fuzzed through.
SET_CMD = ["segment", "--tables", "{d}/T", "{d}/field", "-o", "{out}", "--json"]


@settings(BUDGET, max_examples=12)
@given(data=st.data())
def test_fuzz_image_set_and_truth(base, data):
    _run_command(base, "field/set.json", data.draw(broken_json(_json(base / "field" / "set.json"))), SET_CMD)


@BUDGET
@given(data=st.data())
def test_fuzz_set_truth_through_eval(base, data):
    """A frame's truth (the detections schema) through `detect --masks`, the scorer's reader."""
    doc = _json(base / "field" / "set.json")
    doc["frames"][0]["truth"] = {"lines": [{"image": [[1.0, 2.0], [50.0, 60.0]]}], "corners": [],
                                 "center_circle": None, "robots": [{"bbox": [1, 2, 30, 40], "team": "red"}],
                                 "ball": {"image": [5.0, 6.0], "radius_px": 4.0}}
    broken = data.draw(broken_json(doc))
    _run_reader(_set_json_reader(base), ".json", broken)


@BUDGET
@given(data=st.data())
def test_fuzz_detections(base, data):
    from cmdash_tools.io.detections import read_detections

    doc = {"format": "cmdash-detections/1", "set": "x", "frames": [{"id": "f00", "detections": {
        "lines": [{"image": [[1.0, 2.0], [50.0, 60.0]], "robot": [[100.0, 0.0], [200.0, 10.0]]}],
        "corners": [{"type": "L", "image": [3.0, 4.0], "heading": 0.5}], "center_circle": None,
        "robots": [{"bbox": [1, 2, 30, 40], "team": "red", "distance": 850.0, "robot": [800.0, 30.0]}],
        "ball": {"image": [5.0, 6.0], "radius_px": 4.0, "robot": [300.0, 0.0]}}}]}
    _run_reader(read_detections, ".json", data.draw(broken_json(doc)))


@BUDGET
@given(data=st.data())
def test_fuzz_manifest(base, data):
    _run_command(base, "T/manifest.json", data.draw(broken_json(_json(base / "T" / "manifest.json"))),
                 ["tables", "inspect", "{d}/T", "--json"])


@BUDGET
@given(data=st.data())
def test_fuzz_table_header(base, data):
    """Any header bytes over a valid payload (the checksum covers the header), or any bytes at all."""
    good = (base / "T" / "colortable.cmt").read_bytes()
    head = data.draw(st.one_of(st.binary(min_size=32, max_size=32),
                               st.builds(lambda i, b: good[:i] + bytes([b]) + good[i + 1:32],
                                         st.integers(0, 31), st.integers(0, 255))))
    _run_command(base, "T/colortable.cmt", head + good[32:], ["tables", "inspect", "{d}/T/colortable.cmt"])
    _run_command(base, "T/colortable.cmt", head + good[32:], SET_CMD)


@BUDGET
@given(data=st.data())
def test_fuzz_warmup(base, data):
    """The reader only: a fit of each valid variant would take seconds (the fit's own bad-input cases
    are in tests/test_qa2_odometry.py)."""
    from cmdash_tools.io.warmup import load_warmup

    _run_reader(load_warmup, ".json", data.draw(broken_json(_json(base / "warmup.json"))))


@BUDGET
@given(data=st.data())
def test_fuzz_col(base, data):
    text = COL.read_text()
    _run_command(base, "default.col", data.draw(broken_text(text)),
                 ["tables", "import", str(TM), "--colors", "{d}/default.col", "-o", "{out}", "--json"])


@BUDGET
@given(data=st.data())
def test_fuzz_cmvision_colors(base, data):
    text = (base / "colors.txt").read_text()
    _run_command(base, "colors.txt", data.draw(broken_text(text)),
                 ["tables", "import", "{d}/colors.txt", "-o", "{out}", "--json"])


@BUDGET
@given(data=st.data())
def test_fuzz_tm(base, data):
    good = TM.read_bytes()
    i = data.draw(st.integers(0, 40))
    bad = good[:i] + data.draw(st.binary(max_size=8)) + good[i + data.draw(st.integers(0, 8)):]
    (base / "x.col").write_bytes(COL.read_bytes())
    _run_command(base, "x.tm", bad, ["tables", "import", "{d}/x.tm", "--colors", "{d}/x.col", "-o", "{out}"])


@BUDGET
@given(data=st.data())
def test_fuzz_overhead_board_points_frames(base, data):
    from cmdash_tools.overhead.align import read_points
    from cmdash_tools.overhead.board import load_board
    from cmdash_tools.overhead.images import load_frames

    board = {"type": "chessboard", "inner_corners": [9, 6], "square_mm": 25.0}
    _run_reader(load_board, ".json", data.draw(broken_json(board)))
    points = {"image_points": [[1.0, 2.0], [3.0, 4.0], [5.0, 7.0], [9.0, 1.0]],
              "field_points": [[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [100.0, 100.0]]}
    _run_reader(read_points, ".json", data.draw(broken_json(points)))
    frames = {"format": "cmdash-overhead-frames/1", "frames": [{"image": "a.png", "t": 0.0}, {"image": "a.png", "t": 0.1}]}

    def read_frames(p: Path):
        import cv2

        cv2.imwrite(str(p.parent / "a.png"), np.zeros((4, 4, 3), np.uint8))
        (p.parent / "frames.json").write_bytes(p.read_bytes())
        try:
            load_frames(p.parent)
        except DataError as e:
            raise DataError(p, str(e)) from None
    _run_reader(read_frames, ".json", data.draw(broken_json(frames)))


# --- the readers added with runs, localization, the world model and logs (issue 20, second pass)

@pytest.fixture(scope="module")
def later(tmp_path_factory, base):
    """A 5-frame run, its pose estimates, a scenario and its world estimates, kick trials, a log."""
    d = tmp_path_factory.mktemp("fuzz_later")
    for args in (["synth", "run", d / "run", "--seconds", "1", "--rate", "5", "--supersample", "1"],
                 ["localize", "--tables", base / "T", d / "run", "-o", d / "poses.json"],
                 ["synth", "scenario", d / "scenario.json", "--kind", "figure6", "--seconds", "2", "--seed", "3"],
                 ["track", d / "scenario.json", "-o", d / "world.json"],
                 ["synth", "kicks", d / "trials.json", "--trials", "3", "--seed", "2"],
                 ["log", "--tables", base / "T", d / "run", "-o", d / "log.mcap"]):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code == 0, (args, res.stderr)
    return d


def _run_later(later: Path, target: str, data: bytes, args: list[str]) -> None:
    """_run_command on the `later` data (its own copy per example, as there)."""
    _run_command(later, target, data, args)


@BUDGET
@given(data=st.data())
def test_fuzz_run(later, data):
    """A run's own keys (t, odometry, camera_pose, events, rate, robot) through its reader, and the
    truth that scoring reads."""
    from cmdash_tools.io.runs import load_run, run_truth

    broken = data.draw(broken_json(_json(later / "run" / "set.json")))

    def read(p: Path):
        d = p.parent / "run"
        shutil.copytree(later / "run", d)
        (d / "set.json").write_bytes(p.read_bytes())
        try:
            run_truth(load_run(d))
        except DataError as e:
            raise DataError(p, str(e)) from None
    _run_reader(read, ".json", broken)


@settings(BUDGET, max_examples=6)
@given(data=st.data())
def test_fuzz_run_through_log(later, data, base):
    """The same through `cmdash log` (5 frames), which also takes field sets."""
    _run_later(later, "run/set.json", data.draw(broken_json(_json(later / "run" / "set.json"))),
               ["log", "--tables", str(base / "T"), "{d}/run", "-o", "{out}.mcap", "--json"])


@BUDGET
@given(data=st.data())
def test_fuzz_poses(later, data):
    from cmdash_tools.io.poses import read_poses

    _run_reader(read_poses, ".json", data.draw(broken_json(_json(later / "poses.json"))))


def _small_scenario(later: Path) -> dict:
    doc = _json(later / "scenario.json")
    doc["steps"] = doc["steps"][:4]
    return doc


@BUDGET
@given(data=st.data())
def test_fuzz_scenario(later, data):
    """Scenarios through `track` (four steps, so that every key path has a fair draw)."""
    _run_later(later, "scenario.json", data.draw(broken_json(_small_scenario(later))),
               ["track", "{d}/scenario.json", "-o", "{out}.json", "--json"])


@BUDGET
@given(data=st.data())
def test_fuzz_world(later, data):
    from cmdash_tools.io.scenario import read_world

    doc = _json(later / "world.json")
    doc["steps"] = doc["steps"][:4]
    _run_reader(read_world, ".json", data.draw(broken_json(doc)))


@BUDGET
@given(data=st.data())
def test_fuzz_kick_trials(later, data):
    doc = _json(later / "trials.json")
    _run_later(later, "trials.json", data.draw(broken_json(doc)), ["fit", "kicks", "{d}/trials.json", "-o", "{out}", "--json"])


def _log_with_metadata(frames_text: str, meta_text: str) -> bytes:
    """An MCAP file holding the two metadata records of a cmdash log with the given texts."""
    import io

    from mcap.writer import Writer

    from cmdash_tools.io.mcaplog import FRAMES_METADATA, LOG_METADATA

    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="cmdash", library="fuzz")
    w.add_metadata(FRAMES_METADATA, {"log_time_ns": frames_text})
    w.add_metadata(LOG_METADATA, {"json": meta_text})
    w.finish()
    return buf.getvalue()


@BUDGET
@given(data=st.data())
def test_fuzz_log(later, data):
    """Logs through `cmdash view` (opened, served for no time): any bytes spliced into a real log, or
    its frame index and header broken as JSON documents."""
    from cmdash_tools.io.mcaplog import LogReader

    good = (later / "log.mcap").read_bytes()
    with LogReader(later / "log.mcap") as r:
        times, meta = r.times, r.meta
    kind = data.draw(st.sampled_from(["splice", "index", "header"]))
    if kind == "splice":
        i = data.draw(st.integers(0, len(good) - 1))
        bad = good[:i] + data.draw(st.binary(max_size=16)) + good[i + data.draw(st.integers(0, 16)):]
    elif kind == "index":
        idx = data.draw(broken_json({"t": times}))
        try:
            idx = json.dumps(json.loads(idx)["t"])
        except (ValueError, KeyError, TypeError):
            idx = idx.decode("latin-1")
        bad = _log_with_metadata(idx, json.dumps(meta))
    else:
        bad = _log_with_metadata(json.dumps(times), data.draw(broken_json(meta)).decode("latin-1"))
    _run_later(later, "log.mcap", bad, ["view", "{d}/log.mcap", "--port", "0", "--seconds", "0", "--json"])

    def read_every_frame(p: Path):  # what the viewer's page asks for, frame by frame
        with LogReader(p) as r:
            for k in range(len(r)):
                r.frame(k)
    _run_reader(read_every_frame, ".mcap", bad)


@BUDGET
@given(data=st.data())
def test_fuzz_landmark_truth(base, data):
    """Goals and beacons in a frame's truth (the truth's extras included) through the set's reader."""
    doc = _json(base / "field" / "set.json")
    doc["frames"][0]["truth"] = {
        "goals": [{"color": "yellow", "posts": [{"image": [20.0, 90.0], "robot": [2700.0, 300.0], "side": "left",
                                                 "visible_fraction": 0.8}]}],
        "beacons": [{"bands": ["pink", "yellow"], "image": [150.0, 40.0], "robot": [1350.0, 1950.0],
                     "visible_fraction": 1.0, "band_pixels": [40, 38], "base_visible": 0.5, "field": [1350.0, 1950.0]}]}
    broken = data.draw(broken_json(doc))
    _run_reader(_set_json_reader(base), ".json", broken)
