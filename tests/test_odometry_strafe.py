"""Issue 14: the odometry fit under a strong strafe turn, its 95 % intervals, its warnings and errors.

The independent check runs `cmdash fit odometry` on warm-ups of another simulator
(tests/independent_warmup.make_strafe_warmup: 0.3 s ramps, 30 Hz truth with 5 mm / 0.01 rad noise,
3 mm sway, +-1 % speed jitter per run, strafe turn 0.2-0.6 rad/s at full strafe).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from cmdash_tools.errors import DataError
from cmdash_tools.io.warmup import parse_warmup
from cmdash_tools.odometry import trajectory
from cmdash_tools.odometry.fit import fit_warmup
from cmdash_tools.synth.warmup import simulate_warmup

from . import independent_warmup as W
from .conftest import run_cli

PARAMS = [f"max_speed.{d}" for d in W.DIRS] + ["scale.x", "scale.y", "scale.theta", "strafe_turn"]


def _get(summary: dict, key: str, part: str | None = None):
    g, _, n = key.partition(".")
    src = summary if part is None else summary[part]
    return src[g][n] if n else src[g]


@pytest.mark.parametrize("seed", [7, 8])
def test_other_simulators_strong_strafe_turn(tmp_path, seed):
    doc, robot = W.make_strafe_warmup(seed)
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    r = run_cli(["fit", "odometry", p, "-o", tmp_path / "T", "--json"])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert not s["excluded_runs"] and not s["missing"], s
    truth = {f"max_speed.{d}": robot["max_speed"][d] for d in W.DIRS}
    truth.update({f"scale.{a}": robot["scale"][a] for a in ("x", "y", "theta")}, strafe_turn=robot["strafe_turn"])
    inside = 0
    for k in PARAMS:
        v, ci = _get(s, k), _get(s, k, "interval")
        # A run's speed is off by up to 1 % from its jitter, which no fit can remove from one run.
        limit = 0.05 if k == "strafe_turn" else 0.015
        assert abs(v / truth[k] - 1) < limit, (k, v, truth[k])
        assert ci[0] < v < ci[1]
        inside += ci[0] <= truth[k] <= ci[1]
    assert inside >= 9, s["interval"]


def test_the_summary_prints_intervals_beside_the_values(tmp_path):
    doc, _ = W.make_strafe_warmup(3)
    p = tmp_path / "w.json"
    p.write_text(json.dumps(doc))
    r = run_cli(["fit", "odometry", p, "-o", tmp_path / "T"])
    assert r.exit_code == 0, r.stderr
    assert "95 % intervals" in r.stdout and r.stdout.count("[") >= 10
    rep = json.loads((tmp_path / "T" / "reports" / "odometry" / "report.json").read_text())
    assert "95 % interval" in json.dumps(rep) or "interval" in json.dumps(rep)


def _arc_then_straight(turn_from: float):
    """A strafe left at 100 mm/s for 5 s whose turn (0.4 rad/s) starts only at `turn_from` s: the
    curvature changes on the way, which no single twist describes. Truth at 30 Hz, noise-free, 1 s rest each end."""
    t = np.arange(-1.0, 6.0, 1 / 30)
    x = y = th = 0.0
    rows, h = [], 1 / 600
    tt = -1.0
    k = 0
    while k < len(t):
        if tt >= t[k] - 1e-12:
            rows.append([t[k], x, y, th])
            k += 1
        on = 0.0 <= tt < 5.0
        vy = 100.0 if on else 0.0
        w = 0.4 if on and tt >= turn_from else 0.0
        mid = th + 0.5 * w * h
        x += -np.sin(mid) * vy * h
        y += np.cos(mid) * vy * h
        th += w * h
        tt += h
    return np.array(rows)


def test_path_travel_follows_any_curve_the_chord_does_not():
    truth = _arc_then_straight(2.5)
    tr = trajectory.make_track(truth)
    p0, p1 = trajectory.rest_pose(tr, False), trajectory.rest_pose(tr, True)
    along = trajectory.path_travel(tr, p0, p1)
    assert along[1] == pytest.approx(500.0, abs=1.0) and abs(along[0]) < 1.0 and along[2] == pytest.approx(1.0, abs=0.01)
    twist = trajectory.relative_twist(p0, p1, p1.theta - p0.theta)
    assert abs(twist[1] - 500.0) > 5.0        # one constant twist misreads a path whose curvature changes


def test_strong_coupling_sweep_robot():
    w, truth = simulate_warmup(5, case="strong")
    assert 0.2 <= abs(truth.strafe_turn) * truth.walk_range["left"] <= 0.6
    f = fit_warmup(w)
    assert not f.missing and not f.excluded
    for d, e in f.max_speed.items():
        assert abs(e.value / truth.max_speed[d] - 1) < 0.01, d
    for a, e in f.scale.items():
        assert abs(e.value / truth.scale[a] - 1) < 0.01, a
    assert abs(f.strafe_turn.value / truth.strafe_turn - 1) < 0.05


# --- warnings (exit 0) and errors (exit 1) -------------------------------------------------------------------

@pytest.fixture(scope="module")
def doc():
    return W.make_strafe_warmup(11)[0]


def _fit(tmp_path, d):
    p = tmp_path / "w.json"
    p.write_text(json.dumps(d))
    return run_cli(["fit", "odometry", p, "-o", tmp_path / "T", "--json"]), p


def test_no_sideways_run_warns_and_exits_0(doc, tmp_path):
    d = copy.deepcopy(doc)
    d["runs"] = [r for r in d["runs"] if not (r["kind"] == "translate" and r["command"][1] != 0)]
    r, _ = _fit(tmp_path, d)
    assert r.exit_code == 0
    s = json.loads(r.stdout)
    assert s["strafe_turn"] is None and "scale.y" in s["missing"] and s["interval"]["strafe_turn"] is None
    assert "warning: strafe_turn missing" in r.stderr


def test_saturated_translate_runs_are_excluded_with_a_warning(doc, tmp_path):
    """Sideways translations commanded at the walk's full range run at the body's limit: their travel is the
    limit's, not the scale's."""
    d = copy.deepcopy(doc)
    left = next(r for r in d["runs"] if r["kind"] == "max_speed" and r["command"][1] > 0)
    for r in d["runs"]:
        if r["kind"] == "translate" and r["command"][1] > 0:
            r["command"], r["duration"] = list(left["command"]), left["duration"]
            r["target"] = [0.0, left["command"][1] * left["duration"], 0.0]
            r["truth"] = copy.deepcopy(left["truth"])
    res, _ = _fit(tmp_path, d)
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    sat = [e for e in s["excluded_runs"] if "saturated throughout" in e["reason"]]
    assert len(sat) == 2 and s["scale"]["y"] is not None        # the runs to the right still give it


def test_too_short_runs_warn_that_a_parameter_is_not_pinned(doc, tmp_path):
    d = copy.deepcopy(doc)
    rng = np.random.default_rng(3)
    for r in d["runs"]:
        if r["kind"] == "translate" and r["command"][0] != 0:
            # 35 mm instead of 1 m: rest-pose noise alone is a large part of the travel.
            scale = 0.035
            r["target"] = [r["target"][0] * scale, 0.0, 0.0]
            x0, y0 = r["truth"][0][1], r["truth"][0][2]
            n = rng.normal(0.0, 5.0, (len(r["truth"]), 2))      # the camera's noise does not shrink with the run
            r["truth"] = [[s[0], x0 + (s[1] - x0) * scale + a, y0 + (s[2] - y0) * scale + b, s[3]]
                          for s, (a, b) in zip(r["truth"], n)]
    res, _ = _fit(tmp_path, d)
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert any(w.startswith("scale.x is not pinned") for w in s["warnings"]), s["warnings"]
    assert "warning: scale.x is not pinned" in res.stderr


def _one_error(res, path, *words):
    assert res.exit_code == 1
    err = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "Traceback" not in res.stderr, res.stderr
    assert err[0].startswith(f"error: {path}: run ")
    for w in words:
        assert w in err[0], err[0]
    return err[0]


def test_a_jump_no_walking_robot_makes_is_an_error(doc, tmp_path):
    d = copy.deepcopy(doc)
    run = d["runs"][6]
    for s in run["truth"][len(run["truth"]) // 2:]:
        s[1] += 600.0                       # the track switched to another robot and stayed there
    res, p = _fit(tmp_path, d)
    _one_error(res, p, "run 6", "jumps", "mm/s")
    assert not (tmp_path / "T").exists()


def test_a_max_speed_run_with_too_few_samples_is_an_error(doc, tmp_path):
    d = copy.deepcopy(doc)
    d["runs"][1]["truth"] = d["runs"][1]["truth"][::20]
    res, p = _fit(tmp_path, d)
    _one_error(res, p, "run 1", "dense track")


def test_a_gap_the_robot_could_turn_half_a_turn_in_is_an_error(doc, tmp_path):
    d = copy.deepcopy(doc)
    tr = d["runs"][4]["truth"]              # turning left at the walk's maximum
    d["runs"][4]["truth"] = [s for s in tr if not (1.0 < s[0] < 2.5)]
    res, p = _fit(tmp_path, d)
    _one_error(res, p, "run 4", "gap of")


def test_errors_name_the_run_in_the_library_too(doc):
    d = copy.deepcopy(doc)
    d["runs"][1]["truth"] = d["runs"][1]["truth"][::20]
    with pytest.raises(DataError) as e:
        fit_warmup(parse_warmup(d, "w.json"))
    assert e.value.path == "w.json" and e.value.problem.startswith("run 1 ")
