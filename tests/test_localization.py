"""Localization: the core's filter through the binding, the run reader, and `synth run` / `localize` /
`eval localization` end to end on a short rendered run."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from cmdash_tools.errors import DataError

from .conftest import ROOT, run_cli


def _to_robot(pose, pts):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = np.asarray(pts, float) - pose[:2]
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def _ideal(pose, rng=None, noise=0.0):
    """A tiny oracle: what a perfect vision reports from `pose` (robot frame): the corners, posts and
    beacons within 2.5 m, with relative range noise."""
    from cmdash_tools.localize.field import core_field

    f = core_field()
    pose = np.asarray(pose, float)

    def keep(field_xy):
        r = _to_robot(pose, field_xy)
        ok = np.hypot(r[:, 0], r[:, 1]) < 2500
        if noise:
            r = r * (1 + noise * rng.standard_normal((len(r), 1)))
        return r, ok

    r, ok = keep(f["corners"][:, 1:3])
    heads = (f["corners"][:, 3] - pose[2] + math.pi) % (2 * math.pi) - math.pi
    corners = np.column_stack([f["corners"][:, 0], r, heads])[ok]
    r, ok = keep(f["posts"][:, 1:3])
    posts = np.column_stack([f["posts"][:, 0], r])[ok]
    r, ok = keep(f["beacons"][:, 2:4])
    beacons = np.column_stack([f["beacons"][:, :2], r])[ok]
    return {"lines": np.zeros((0, 4)), "corners": np.ascontiguousarray(corners.reshape(-1, 4)), "circle": np.zeros(0),
            "posts": np.ascontiguousarray(posts.reshape(-1, 3)), "beacons": np.ascontiguousarray(beacons.reshape(-1, 4))}


def test_core_field_is_calib_data():
    from cmdash_tools.core import _core
    from cmdash_tools.localize.field import core_field

    f, c = core_field(), _core.field_2005()
    assert np.allclose(f["segments"], np.array(c["segments"]), atol=1e-3)
    assert np.allclose(f["corners"][:, 1:], np.array([x[1:] for x in c["corners"]]), atol=1e-4)
    assert ["LTX"[int(r[0])] for r in f["corners"]] == [x[0] for x in c["corners"]]
    assert np.allclose(f["posts"], np.array(c["posts"]), atol=1e-3)
    assert np.allclose(f["beacons"], np.array(c["beacons"]), atol=1e-3)
    for k, v in f["sizes"].items():
        assert c[k] == pytest.approx(v)


def test_filter_tracks_and_starts_anywhere(rng):
    from cmdash_tools.localize.filter import Filter

    truth = np.array([900.0, -700.0, 2.2])
    anywhere = Filter(start=None)
    for _ in range(40):
        r = anywhere.step([0, 0, 0], _ideal(truth, rng, 0.03))
    assert math.hypot(r["pose"][0] - truth[0], r["pose"][1] - truth[1]) < 120
    assert abs((r["pose"][2] - truth[2] + math.pi) % (2 * math.pi) - math.pi) < 0.1
    cov = np.array(r["cov"])
    assert cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(cov) >= -1e-9)
    known = Filter(start=truth)
    r = known.step([0, 0, 0], _ideal(truth))
    assert math.hypot(r["pose"][0] - truth[0], r["pose"][1] - truth[1]) < 60


def _blocked_on_corners(params):
    """A robot that stands still while its odometry walks 25 mm and turns 0.08 rad per frame (blocked),
    seeing only corners (the same from the field's mirror image). Frames at the true pose and at the
    mirror image (-x, -y)."""
    from cmdash_tools.localize.filter import Filter

    truth = np.array([-1500.0, 500.0, 0.6])
    flt = Filter(params, start=truth)
    p = {**_ideal(truth), "posts": np.zeros((0, 3)), "beacons": np.zeros((0, 4))}
    assert len(p["corners"]) >= 4
    near = mirror = 0
    odo = np.zeros(3)
    for _ in range(60):
        odo = odo + [25 * math.cos(odo[2]), 25 * math.sin(odo[2]), 0.08]
        r = flt.step(odo, p)
        near += math.hypot(r["pose"][0] - truth[0], r["pose"][1] - truth[1]) < 300
        mirror += math.hypot(r["pose"][0] + truth[0], r["pose"][1] + truth[1]) < 500
    return near, mirror


@pytest.mark.parametrize("seed", [1, 2])
def test_blocked_robot_keeps_its_side_of_the_mirror_image(seed):
    # Without the stuck samples and without the mirror guard, corner resets jump to the mirror image.
    assert _blocked_on_corners({"seed": seed, "stuck_share": 0.0, "mirror_guard": 0})[1] > 5
    # The guard alone keeps the side; the stuck samples alone follow the robot that does not move.
    assert _blocked_on_corners({"seed": seed, "stuck_share": 0.0})[1] == 0
    assert _blocked_on_corners({"seed": seed, "mirror_guard": 0}) == (60, 0)


def test_perturbation_adds_false_lines_and_blind_stretches():
    from cmdash_tools.localize.perturb import perturb

    t = np.arange(300) / 5.0
    base = [{**_ideal([0.0, 0.0, 0.0]), "lines": np.array([[500.0, -300, 500, 300]])} for _ in t]
    out, info = perturb(base, t, false_lines=2.0, blind=0.2, seed=4)
    assert info["blind_frames"] == sum(p is None for p in out)
    assert 0.2 <= info["blind_frames"] / len(t) < 0.3
    seen = [p for p in out if p is not None]
    added = sum(len(p["lines"]) - 1 for p in seen)
    assert added == info["false_lines_added"] and abs(added / len(seen) - 2.0) < 0.3
    assert all(np.array_equal(p["lines"][0], base[0]["lines"][0]) for p in seen)
    again, _ = perturb(base, t, false_lines=2.0, blind=0.2, seed=4)
    assert all((a is None and b is None) or np.array_equal(a["lines"], b["lines"]) for a, b in zip(out, again))
    assert perturb(base, t)[0] == base


def test_filter_is_reproducible_and_refuses_bad_params():
    from cmdash_tools.localize.filter import Filter

    a, b = Filter(start=[0, 0, 0]), Filter(start=[0, 0, 0])
    p = _ideal([0.0, 0.0, 0.0])
    assert a.step([1, 2, 0.01], p) == b.step([1, 2, 0.01], p)
    with pytest.raises(DataError):
        Filter({"samples": 0})
    with pytest.raises(DataError):
        Filter({"no_such_parameter": 1})


def test_percept_arrays_read_the_schema():
    from cmdash_tools.localize.percepts import count, percept_arrays

    det = {"lines": [{"image": [[0, 0], [1, 1]], "robot": [[100, 0], [200, 50]]}, {"image": [[0, 0], [1, 1]]}],
           "corners": [{"type": "T", "image": [0, 0], "robot": [300, 10], "heading": 0.5}],
           "center_circle": {"image": [0, 0], "robot": [800, 0], "heading": 1.0},
           "goals": [{"color": "skyblue", "posts": [{"image": [1, 2], "robot": [1500, 400]}]}],
           "beacons": [{"bands": ["pink", "yellow"], "image": [3, 4], "robot": [900, 900]}], "robots": [], "ball": None}
    a = percept_arrays(det)
    assert a["lines"].shape == (1, 4) and a["corners"].tolist() == [[1, 300, 10, 0.5]]
    assert a["circle"].tolist() == [800, 0, 1.0]
    assert a["posts"].tolist() == [[2, 1500, 400]] and a["beacons"].tolist() == [[0, 1, 900, 900]]
    assert count(a) == 5
    assert count(percept_arrays({})) == 0


# --- end to end on a short rendered run


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("loc")
    run = root / "run"
    r = run_cli(["synth", "run", run, "--seconds", 12, "--seed", 3, "--kidnaps", 1, "--rate", 5,
                 "--supersample", 1, "--coefficients-seed", 7, "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["frames"] == 60 and s["kidnaps"] == 1 and s["blocked_frames"] > 0
    tables = root / "tables"
    r = run_cli(["train", "colortable", ROOT / "calib_data" / "samples" / "field", "-o", tables, "--holdout", 0])
    assert r.exit_code == 0, r.output
    return root, run, tables


def test_synth_run_follows_the_runs_format(short_run):
    from cmdash_tools.io.runs import load_run, run_truth

    _, run, _ = short_run
    r = load_run(run)
    assert r.set.kind == "run" and np.all(np.diff(r.t) > 0)
    truth, events = run_truth(r)
    assert sum("kidnapped" in e for e in events) == 1
    # Odometry carries error against the truth: the dead-reckoned path drifts from it.
    k = next(i for i, e in enumerate(events) if "kidnapped" in e)
    step_true = np.hypot(*np.diff(truth[:k, :2], axis=0).T).sum()
    step_odo = np.hypot(*np.diff(r.odometry[:k, :2], axis=0).T).sum()
    assert step_true > 200 and abs(step_odo - step_true) > 1.0


def test_localize_reads_only_what_the_robot_knows(short_run, tmp_path):
    root, run, tables = short_run
    mine = tmp_path / "run"
    shutil.copytree(run, mine)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    r = run_cli(["localize", "--tables", tables, mine, "-o", a, "--start", "0,0,0", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(a.read_text())
    assert doc["format"] == "cmdash-poses/1" and len(doc["frames"]) == 60
    sj = mine / "set.json"
    meta = json.loads(sj.read_text())
    for f in meta["frames"]:
        for k in ("robot_pose", "events", "truth", "mask", "synth"):
            f.pop(k, None)
    sj.write_text(json.dumps(meta))
    shutil.rmtree(mine / "masks")
    r = run_cli(["localize", "--tables", tables, mine, "-o", b, "--start", "0,0,0"])
    assert r.exit_code == 0, r.output
    assert a.read_bytes() == b.read_bytes()
    # Refuses to overwrite without --force.
    r = run_cli(["localize", "--tables", tables, mine, "-o", b])
    assert r.exit_code == 1 and "exists" in r.output


def test_eval_localization_reports(short_run):
    root, run, tables = short_run
    rep = root / "report"
    r = run_cli(["eval", "localization", "--tables", tables, run, "-o", rep, "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert set(s["filters"]) == {"mcl", "no_resetting", "anywhere", "dead_reckoning"}
    assert s["kidnaps"] == 1 and len(s["filters"]["mcl"]["kidnaps"]) == 1
    for k in ("settled_median_mm", "settled_p90_deg", "kidnap_recovered_share"):
        assert k in s["figures"]
    for name in ("index.html", "error.png", "trajectory.png", "report.json"):
        assert (rep / name).is_file()
    m = s["filters"]["mcl"]
    for k in ("blocked_max_mm", "blocked_max_deg", "no_percept_frames", "no_percept_longest_s", "no_percept_max_mm"):
        assert k in m
    # Harder percepts: false lines and blind stretches, said in the summary.
    r = run_cli(["eval", "localization", "--tables", tables, run, "-o", root / "r3", "--json", "--false-lines", "1",
                 "--blind", "0.3"])
    assert r.exit_code == 0, r.output
    s3 = json.loads(r.stdout)
    assert s3["perturbation"]["blind_frames"] >= 0.3 * s3["frames"] and s3["perturbation"]["false_lines_added"] > 0
    assert s3["filters"]["mcl"]["no_percept_frames"] >= s3["perturbation"]["blind_frames"]
    # The filter with the truth's percepts beats dead reckoning on this run.
    r = run_cli(["eval", "localization", "--tables", tables, run, "-o", root / "r2", "--percepts", "truth", "--json"])
    s = json.loads(r.stdout)
    assert s["filters"]["mcl"]["all"]["median_mm"] < s["filters"]["dead_reckoning"]["all"]["median_mm"]


def test_bad_runs_are_one_line_errors(short_run, tmp_path):
    root, run, tables = short_run
    r = run_cli(["localize", "--tables", tables, ROOT / "calib_data" / "samples" / "field", "-o", tmp_path / "p.json"])
    assert r.exit_code == 1 and "kind" in r.output and len(r.output.strip().splitlines()) == 1
    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    meta = json.loads((bad / "set.json").read_text())
    meta["frames"][3]["odometry"] = [0, "x", 0]
    (bad / "set.json").write_text(json.dumps(meta))
    r = run_cli(["localize", "--tables", tables, bad, "-o", tmp_path / "p.json"])
    assert r.exit_code == 1 and "odometry" in r.output and not (tmp_path / "p.json").exists()
    meta["frames"][3]["odometry"] = [0, 0, 0]
    meta["frames"][5]["t"] = meta["frames"][4]["t"]
    (bad / "set.json").write_text(json.dumps(meta))
    r = run_cli(["eval", "localization", "--tables", tables, bad, "-o", tmp_path / "rep"])
    assert r.exit_code == 1 and "does not increase" in r.output and not (tmp_path / "rep").exists()
