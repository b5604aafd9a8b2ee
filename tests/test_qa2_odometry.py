"""QA (qa2): `fit odometry` on a warm-up written by an independent generator (tests/independent_warmup.py:
first-order velocity lag, 15/60 Hz camera, faster backward, runs anywhere in any order, extra fields, no
optional fields), and its bad-input behaviour (docs/odometry.md "Bad input")."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from click.testing import CliRunner

from cmdash_tools.cli import main

from . import independent_warmup as W


def fit(path, out, *extra):
    return CliRunner().invoke(main, ["fit", "odometry", str(path), "-o", str(out), "--json", *map(str, extra)])


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    d = tmp_path_factory.mktemp("qa2_warm")
    doc, robot = W.make_warmup(4)
    (d / "w.json").write_text(json.dumps(doc))
    return d, doc, robot


@pytest.mark.parametrize("seed,hard", [(4, False), (6, True)])
def test_independent_warmup_meets_targets(warm, tmp_path, seed, hard):
    if seed == 4 and not hard:
        doc, robot = warm[1], warm[2]
    else:
        doc, robot = W.make_warmup(seed, hard)
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    res = fit(p, tmp_path / "T")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert not s["partial"] and not s["excluded_runs"], s
    e = W.errors(s, robot)
    for k, v in e.items():
        limit = 0.03 if k.startswith("max_speed") else 0.02 if k.startswith("scale") else 0.10
        assert v < limit, (k, v, s)


def _write(tmp_path, doc):
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    return p


def _flip(run):
    """The run's path mirrored through its start: the robot went the other way."""
    x0 = run["truth"][0]
    run["truth"] = [[s[0], 2 * x0[1] - s[1], 2 * x0[2] - s[2], s[3]] for s in run["truth"]]


def test_translate_run_the_wrong_way_is_excluded_not_fatal(warm, tmp_path):
    doc = copy.deepcopy(warm[1])
    i = next(k for k, r in enumerate(doc["runs"]) if r["kind"] == "translate" and r["target"][0] > 0)
    _flip(doc["runs"][i])
    res = fit(_write(tmp_path, doc), tmp_path / "T")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert [e["run"] for e in s["excluded_runs"]] == [i] and "wrong way" in s["excluded_runs"][0]["reason"]
    assert abs(s["scale"]["x"] / warm[2]["scale"]["x"] - 1) < 0.02     # the backward run still gives scale.x


def test_rotate_runs_the_wrong_way_leave_scale_theta_missing(warm, tmp_path):
    doc = copy.deepcopy(warm[1])
    for r in doc["runs"]:
        if r["kind"] == "rotate":
            r["truth"] = [[s[0], s[1], s[2], -s[3]] for s in r["truth"]]
    res = fit(_write(tmp_path, doc), tmp_path / "T")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["partial"] and s["scale"]["theta"] is None and "scale.theta" in s["missing"]
    res = fit(_write(tmp_path, doc), tmp_path / "T2", "--strict")
    assert res.exit_code == 1 and not (tmp_path / "T2").exists()


def test_never_moved_max_speed_run_is_missing(warm, tmp_path):
    doc = copy.deepcopy(warm[1])
    i = next(k for k, r in enumerate(doc["runs"]) if r["kind"] == "max_speed" and r["command"][0] > 0)
    x0 = doc["runs"][i]["truth"][0]
    doc["runs"][i]["truth"] = [[s[0], x0[1], x0[2], x0[3]] for s in doc["runs"][i]["truth"]]
    res = fit(_write(tmp_path, doc), tmp_path / "T")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["max_speed"]["forward"] is None and "never moved" in s["missing"]["max_speed.forward"]
    assert s["partial"] and s["filled_from"]["max_speed.forward"]


def test_no_max_speed_runs_is_a_partial_fit(warm, tmp_path):
    doc = copy.deepcopy(warm[1])
    doc["runs"] = [r for r in doc["runs"] if r["kind"] != "max_speed"]
    res = fit(_write(tmp_path, doc), tmp_path / "T")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert all(v is None for v in s["max_speed"].values()) and s["partial"]
    assert all(f"max_speed.{d}" in s["missing"] for d in W.DIRS)


def _short(doc):
    r = doc["runs"][2]
    r["truth"] = [s for s in r["truth"] if s[0] < r["truth"][0][0] + 0.5]


def _backwards(doc):
    doc["runs"][3]["truth"][40][0] = doc["runs"][3]["truth"][38][0]


def _nan(doc):
    doc["runs"][4]["truth"][5][2] = float("nan")


@pytest.mark.parametrize("mutate,words", [(_short, "run 2: truth covers only"), (_backwards, "run 3: time goes backwards"),
                                          (_nan, "runs/4/truth/5/2: not a finite number")],
                         ids=["short", "backwards", "nan"])
def test_bad_truth_exits_1_one_line(warm, tmp_path, mutate, words):
    doc = copy.deepcopy(warm[1])
    mutate(doc)
    p = _write(tmp_path, doc)
    res = fit(p, tmp_path / "new" / "T")
    assert res.exit_code == 1 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and str(p) in lines[0] and words in lines[0], res.stderr
    assert sorted(x.name for x in tmp_path.iterdir()) == ["w.json"]


def test_bad_tick_is_usage(warm, tmp_path):
    res = fit(warm[0] / "w.json", tmp_path / "T", "--tick", "-1")
    assert res.exit_code == 2 and not (tmp_path / "T").exists()
