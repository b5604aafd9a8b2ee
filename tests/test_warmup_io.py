"""cmdash-warmup/1: the reader validates, names the file and the run, and round-trips what it reads."""

import json
import math

import numpy as np
import pytest

from cmdash_tools.errors import DataError
from cmdash_tools.io.warmup import (Run, Warmup, direction_of, load_warmup, parse_warmup, read_truth, truth_path_for,
                                    write_warmup)


def _run(kind="translate", **kw):
    t = np.arange(0.0, 3.0, 1 / 30)
    r = {"kind": kind, "command": [200.0, 0.0, 0.0], "target": [400.0, 0.0, 0.0], "duration": 2.0,
         "truth": [[float(x), 200.0 * min(max(x - 0.5, 0), 2.0), 0.0, 0.0] for x in t]}
    r.update(kw)
    if kind == "max_speed":
        r.pop("target", None)
    return r


def _doc(*runs):
    return {"format": "cmdash-warmup/1", "walk": "test", "runs": list(runs)}


def test_round_trip_keeps_extra_fields(tmp_path):
    doc = _doc(_run(label="x1"), _run("max_speed", command=[0, 0, -2.0]))
    doc["robot"] = "ers7-3"
    w = parse_warmup(doc, "mem")
    assert w.runs[1].direction == "turn_right"
    p = write_warmup(tmp_path / "w.json", w)
    back = load_warmup(p)
    assert back.extra == {"robot": "ers7-3"}
    assert back.runs[0].extra == {"label": "x1"}
    assert np.array_equal(back.runs[0].truth, w.runs[0].truth)
    with pytest.raises(DataError, match="already exists"):
        write_warmup(p, w)


@pytest.mark.parametrize("cmd, expected", [([300, 0, 0], "forward"), ([-1, -250, 0], "right"),
                                           ([0, 0, 2], "turn_left"), ([200, 100, 0], None), ([0, 0, 0], None)])
def test_direction_of(cmd, expected):
    assert direction_of(cmd) == expected


def _error(doc, tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(DataError) as e:
        load_warmup(p)
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg
    return msg


def test_nan_pose(tmp_path):
    r = _run()
    r["truth"][5][2] = math.nan
    msg = _error(_doc(_run(), r), tmp_path)
    assert "runs/1/truth/5/2: not a finite number" in msg  # named by read_json, before the run checks


def test_time_backwards(tmp_path):
    r = _run()
    r["truth"][10][0] = r["truth"][8][0]
    msg = _error(_doc(r), tmp_path)
    assert "run 0" in msg and "backwards" in msg and "sample 10" in msg


def test_under_one_second(tmp_path):
    r = _run()
    r["truth"] = r["truth"][:20]
    msg = _error(_doc(_run(), _run(), r), tmp_path)
    assert "run 2" in msg and "1 s" in msg


@pytest.mark.parametrize("patch, words", [
    ({"kind": "walk"}, "unknown kind"),
    ({"command": [1, 2]}, "command"),
    ({"target": None}, "needs a target"),
    ({"duration": -1}, "duration"),
    ({"truth": [[0, 0, 0, 0]]}, "at least two"),
    ({"truth": [[0, 0, 0], [1, 1, 1]]}, "sample 0"),
    ({"truth": [[0, 0, 0, None], [2, 1, 1, 0]]}, "non-number"),
])
def test_bad_fields(tmp_path, patch, words):
    msg = _error(_doc(_run(**patch)), tmp_path)
    assert "run 0" in msg and words in msg


def test_max_speed_direction_must_be_clear(tmp_path):
    assert "exactly one axis" in _error(_doc(_run("max_speed", command=[300, 100, 0])), tmp_path)
    assert "contradicts" in _error(_doc(_run("max_speed", command=[300, 0, 0], direction="left")), tmp_path)
    w = parse_warmup(_doc(_run("max_speed", command=[300, 100, 0], direction="forward")))
    assert w.runs[0].direction == "forward"


def test_file_level_errors(tmp_path):
    assert "no runs" in _error({"format": "cmdash-warmup/1", "walk": "w", "runs": []}, tmp_path)
    assert "unknown format" in _error({"format": "cmdash-warmup/2", "runs": [_run()]}, tmp_path)
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(DataError, match="not valid JSON"):
        load_warmup(p)


def test_truth_sidecar_path_and_check(tmp_path):
    assert truth_path_for(tmp_path / "a.json") == tmp_path / "a.truth.json"
    assert truth_path_for("b").name == "b.truth.json"
    p = tmp_path / "t.json"
    p.write_text(json.dumps({"format": "cmdash-warmup-truth/1", "max_speed": {}, "scale": {}, "strafe_turn": 0,
                             "accel": {}, "walk_range": {}}))
    with pytest.raises(DataError, match="max_speed.forward"):
        read_truth(p)


def test_objects_build_directly():
    w = Warmup("w", [Run(0, "rotate", np.zeros(3), np.array([0, 0, 1.0]), 2.0, np.array([[0, 0, 0, 0], [2, 0, 0, 1]]))])
    assert parse_warmup(w.to_json()).runs[0].kind == "rotate"
