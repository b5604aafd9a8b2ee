"""`cmdash synth warmup` and `cmdash fit odometry` end to end, and each bad input."""

import json
import math

import numpy as np
import pytest

from cmdash_tools.io.tables import BundleWriter, load_bundle
from cmdash_tools.odometry.pipeline import PARAM_NAMES, load_table_bytes

from .conftest import run_cli

SUMMARY = {"max_speed": {"forward", "backward", "left", "right", "turn_left", "turn_right"},
           "scale": {"x", "y", "theta"}}


@pytest.fixture(scope="module")
def warmup(tmp_path_factory):
    d = tmp_path_factory.mktemp("odo")
    res = run_cli(["synth", "warmup", d / "w.json", "--seed", 1, "--json"])
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    # The plan: three max-speed runs a direction (18), four translations, two double turns.
    assert s["truth"] == str(d / "w.truth.json") and s["runs"] == 24 and s["max_speed_repeats"] == 3
    return d / "w.json"


def _load(p):
    return json.loads(p.read_text())


def _write(p, doc):
    p.write_text(json.dumps(doc))      # NaN stays NaN (json's own literal)
    return p


def test_synth_refuses_to_overwrite(warmup):
    res = run_cli(["synth", "warmup", warmup, "--seed", 2])
    assert res.exit_code == 1 and "already exists" in res.stderr
    truth = _load(warmup.with_name("w.truth.json"))
    assert truth["format"] == "cmdash-warmup-truth/1" and truth["seed"] == 1
    doc = _load(warmup)                      # the hidden truth is not in the fit's input
    assert not {"scale", "strafe_turn", "walk_range", "limit"} & (set(doc) | set(doc["runs"][0]))


def test_fit_end_to_end(warmup, tmp_path):
    out = tmp_path / "tables"
    res = run_cli(["fit", "odometry", warmup, "-o", out, "--json", "--truth", warmup.with_name("w.truth.json")])
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    for k, names in SUMMARY.items():
        assert set(s[k]) == names and all(isinstance(v, float) for v in s[k].values())
    assert isinstance(s["strafe_turn"], float) and s["strafe_turn"] != 0
    assert s["missing"] == {} and s["partial"] is False
    for q, e in s["truth_error"].items():
        if not q.startswith("accel"):
            assert abs(e["error_pct"]) < (3.0 if q.startswith("max") else 2.0 if q.startswith("scale") else 10.0), q
    for shape in ("forward", "sideways"):
        assert s["square_test"][shape]["ratio"] >= 5.0
    b = load_bundle(out)
    assert b.info("odometry")["kind"] == "odometry"
    assert b.info("odometry")["provenance"]["layout"] == list(PARAM_NAMES)
    params = load_table_bytes(b.raw("odometry"), b.path("odometry"))
    assert params[PARAM_NAMES.index("scale_theta")] == pytest.approx(s["scale"]["theta"], rel=1e-6)
    fitj = b.extra("odometry")
    assert fitj["format"] == "cmdash-odometry-fit/1" and fitj["param_order"] == list(PARAM_NAMES)
    rep = out / "reports" / "odometry"
    assert (rep / "index.html").is_file() and (rep / "square.png").is_file() and (rep / "max_speeds.png").is_file()
    assert len(list(rep.glob("run_*.png"))) == 6
    assert "square.png" in (rep / "index.html").read_text()
    # Human summary.
    res = run_cli(["fit", "odometry", warmup, "-o", out])
    assert res.exit_code == 1 and "already exists" in res.stderr
    res = run_cli(["fit", "odometry", warmup, "-o", out, "--force"])
    assert res.exit_code == 0 and "max speed" in res.stdout and "scale" in res.stdout


def test_tables_in_are_kept(warmup, tmp_path):
    base = tmp_path / "base"
    w = BundleWriter()
    w.add_table("kick", "kick", np.ones((2, 3), np.float32))
    w.write(base)
    res = run_cli(["fit", "odometry", warmup, "--tables", base, "-o", base, "--json"])
    assert res.exit_code == 0, res.stderr
    b = load_bundle(base)
    assert b.has("kick") and b.has("odometry")


def _bad(warmup, tmp_path, edit, *extra):
    doc = _load(warmup)
    edit(doc)
    p = _write(tmp_path / "bad.json", doc)
    out = tmp_path / "out"
    res = run_cli(["fit", "odometry", p, "-o", out, "--json", *extra])
    return res, p, out


def _assert_error(res, p, out, *words):
    assert res.exit_code == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(p) in lines[0], res.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert not out.exists() and res.stdout == ""


def test_bad_under_one_second(warmup, tmp_path):
    def edit(d):
        d["runs"][3]["truth"] = d["runs"][3]["truth"][:20]
    _assert_error(*_bad(warmup, tmp_path, edit), "run 3", "at least 1 s")


def test_bad_time_backwards(warmup, tmp_path):
    def edit(d):
        d["runs"][7]["truth"][40][0] = d["runs"][7]["truth"][38][0]
    _assert_error(*_bad(warmup, tmp_path, edit), "run 7", "time goes backwards", "sample 40")


def test_bad_nan_pose(warmup, tmp_path):
    def edit(d):
        d["runs"][10]["truth"][5][3] = math.nan
    _assert_error(*_bad(warmup, tmp_path, edit), "runs/10/truth/5/3", "not a finite number")


def test_no_max_speed_runs_is_partial(warmup, tmp_path):
    def edit(d):
        d["runs"] = [r for r in d["runs"] if r["kind"] != "max_speed"]
    res, p, out = _bad(warmup, tmp_path, edit)
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["partial"] and s["max_speed"]["forward"] is None
    assert {k for k in s["missing"] if k.startswith("max_speed")} == {f"max_speed.{d}" for d in SUMMARY["max_speed"]}
    assert s["filled_from"]["max_speed.left"] == "core defaults"
    assert s["scale"]["x"] is not None and "max_speed.forward" in res.stderr
    assert load_bundle(out).info("odometry")["provenance"]["missing"]
    out.rename(tmp_path / "partial")
    res, p, out = _bad(warmup, tmp_path, edit, "--strict")
    _assert_error(res, p, out, "max_speed.forward missing", "no max-speed run")


def test_robot_never_moved(warmup, tmp_path):
    def freeze(r):
        x0 = r["truth"][0]
        r["truth"] = [[s[0], x0[1], x0[2], x0[3]] for s in r["truth"]]

    def edit_one(d):
        freeze(d["runs"][2])       # the first max-speed run to the left; two more follow (runs 14 and 20)

    res, p, out = _bad(warmup, tmp_path, edit_one)
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["excluded_runs"][0]["run"] == 2 and "never moved" in s["excluded_runs"][0]["reason"]
    truth = _load(warmup.with_name("w.truth.json"))["max_speed"]["left"]
    assert "max_speed.left" not in s["missing"] and abs(s["max_speed"]["left"] / truth - 1) < 0.03
    out.rename(tmp_path / "one")

    def edit(d):
        for r in d["runs"]:
            if r["kind"] == "max_speed" and r["direction"] == "left":
                freeze(r)
    res, p, out = _bad(warmup, tmp_path, edit)
    assert res.exit_code == 0
    s = json.loads(res.stdout)
    assert [e["run"] for e in s["excluded_runs"]] == [2, 14, 20] and "never moved" in s["missing"]["max_speed.left"]
    assert s["max_speed"]["right"] is not None
    out.rename(tmp_path / "partial")
    _assert_error(*_bad(warmup, tmp_path, edit, "--strict"), "run 2", "never moved")


def test_one_run_per_direction_is_accepted(tmp_path):
    """A warm-up with one max-speed run a direction (the old plan) still fits; its max speeds' intervals
    carry the run-to-run variation that one run cannot measure, so they are wider than with three."""
    width = {}
    for n in (1, 3):
        w = tmp_path / f"w{n}.json"
        res = run_cli(["synth", "warmup", w, "--seed", 4, "--repeats", n, "--json"])
        assert res.exit_code == 0 and json.loads(res.stdout)["runs"] == 6 * n + 6, res.stderr
        res = run_cli(["fit", "odometry", w, "-o", tmp_path / f"t{n}", "--json"])
        assert res.exit_code == 0, res.stderr
        s = json.loads(res.stdout)
        assert s["missing"] == {} and s["max_speed_wander"]["dof"] == 6 * (n - 1)
        width[n] = np.median([(hi - lo) / s["max_speed"][d] for d, (lo, hi) in s["interval"]["max_speed"].items()])
    assert width[1] > 1.3 * width[3]


def test_bad_files(tmp_path):
    out = tmp_path / "out"
    for content, words in (("[1, 2]", "format"), ("{", "not valid JSON")):
        p = tmp_path / "x.json"
        p.write_text(content)
        _assert_error(run_cli(["fit", "odometry", p, "-o", out]), p, out, words)
    p = tmp_path / "missing.json"
    _assert_error(run_cli(["fit", "odometry", p, "-o", out]), p, out, "no such file")
