"""The world model: binding parity, scenarios, the Figure 6 regression, commands end to end, bad input."""

import json
import re
import math

import numpy as np
import pytest

from cmdash_tools.core import _core
from cmdash_tools.errors import DataError
from cmdash_tools.io.scenario import read_scenario, scenario_to_json
from cmdash_tools.model.camera import camera_pose, load_camera
from cmdash_tools.world.evaluate import errors, score
from cmdash_tools.world.synth import synth_scenario
from cmdash_tools.world.track import track

from .conftest import run_cli


# ---- binding parity: tiny NumPy oracles ----

def _kf_oracle(x, P, dt, a, qp, qv, z, R):
    sp = np.hypot(x[2], x[3])
    k = max(0.0, 1 - a * dt / sp) if sp > 0 else 0.0
    h = 0.5 * dt * (1 + k)
    F = np.array([[1, 0, h, 0], [0, 1, 0, h], [0, 0, k, 0], [0, 0, 0, k]], float)
    # The covariance's friction at the rms speed over the velocity's spread (docs/worldmodel.md).
    rms = math.sqrt(sp**2 + max(0.0, P[2, 2] + P[3, 3]))
    kc = max(0.0, 1 - a * dt / rms) if rms > 0 else 0.0
    hc = 0.5 * dt * (1 + kc)
    G = np.array([[1, 0, hc, 0], [0, 1, 0, hc], [0, 0, kc, 0], [0, 0, 0, kc]], float)
    if kc == 0.0 and sp > 0:
        G[0, 2] = G[1, 3] = 0.5 * sp / a
    Q = np.zeros((4, 4))
    for i in range(2):
        Q[i, i] = qp * dt + qv * dt**3 / 3
        Q[i + 2, i + 2] = qv * dt
        Q[i, i + 2] = Q[i + 2, i] = qv * dt**2 / 2
    x, P = F @ x, G @ P @ G.T + Q
    H = np.eye(2, 4)
    S = H @ P @ H.T + R
    d = z - H @ x
    m2 = d @ np.linalg.solve(S, d)
    K = P @ H.T @ np.linalg.inv(S)
    return x + K @ d, (np.eye(4) - K @ H) @ P, m2


def test_ball_filter_matches_a_numpy_kalman_filter(rng):
    for _ in range(20):
        x = np.array([*rng.uniform(-2000, 2000, 2), *rng.uniform(-800, 800, 2)])
        A = rng.normal(0, 1, (4, 4))
        P = A @ A.T * 1e4 + np.eye(4) * 100
        z = x[:2] + rng.normal(0, 100, 2)
        R = np.diag(rng.uniform(100, 1e4, 2))
        xs, Ps, m2 = _core.ball_filter_step(x, P, 1 / 30, 500.0, 3e4, 2e5, z, R)
        xo, Po, mo = _kf_oracle(x, P, 1 / 30, 500.0, 3e4, 2e5, z, R)
        assert np.allclose(xs, xo, atol=1e-6) and np.allclose(Ps, Po, rtol=1e-6, atol=1e-6)
        # The gate's distance is against the propagated filter, before the update.
        assert m2 == pytest.approx(mo, rel=1e-6)


def test_noise_state_agrees_with_the_python_camera_model(rng):
    cam = load_camera()
    for tilt, pan in ((0.3, 0.0), (0.6, 0.5), (1.1, -0.3)):
        T = camera_pose(240.0, tilt, pan, x=60.0)
        c = cam.with_pose(T)
        agree = 0
        for _ in range(200):
            x, y = rng.uniform(-1000, 4000), rng.uniform(-3000, 3000)
            st = _core.ball_noise_state(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, np.ascontiguousarray(T),
                                        x, y, np.zeros((0, 5)))
            uv, front = c.project(np.array([[x, y, 42.5]]))
            depth = ((np.array([x, y, 42.5]) - T[:3, 3]) @ T[:3, :3])[2]
            r = 0.5 * (c.fx + c.fy) * 42.5 / depth if depth > 0 else 0
            inside = front[0] and r >= 1.5 and 1.5 <= uv[0][0] <= c.width - 2.5 and 1.5 <= uv[0][1] <= c.height - 2.5
            agree += (st == 5) == bool(inside)
            assert st in (3, 5)
        assert agree == 200


def test_kick_table_loader_agrees_with_the_python_container():
    from cmdash_tools.io.tables import encode_table

    rows = np.array([[1800, 0, 9e4, 0, 4e4, 20], [600, 900, 2e4, 1e3, 6e4, 10]], np.float32)
    status, msg, loaded = _core.kick_load_table(np.frombuffer(encode_table("kick", rows), np.uint8))
    assert status == 0 and np.allclose(loaded, rows)
    bad = rows.copy()
    bad[1, 2] = -1
    status, msg, loaded = _core.kick_load_table(np.frombuffer(encode_table("kick", bad), np.uint8))
    assert status != 0 and "row 1" in msg and loaded is None


# ---- scenarios ----

@pytest.mark.parametrize("kind", ["figure6", "occluded_roll", "mislocalized_teammate", "game_manager", "mixed"])
def test_percepts_agree_with_the_camera(kind):
    sc = synth_scenario(kind, 3, seconds=6.0)
    cam = load_camera()
    seen = 0
    for s in sc.steps:
        b = s["detections"]["ball"]
        if b is None:
            continue
        seen += 1
        c = cam.with_pose(np.asarray(s["camera_pose"]))
        uv, front = c.project(np.array([[*b["robot"], 42.5]]))
        assert front[0] and np.allclose(uv[0], b["image"], atol=1e-6)
        assert 0 <= b["image"][0] < cam.width and 0 <= b["image"][1] < cam.height
    if kind != "figure6":
        assert seen > 0
    json.dumps(scenario_to_json(sc), default=lambda o: o.tolist())


def test_a_hidden_ball_is_not_seen():
    sc = synth_scenario("occluded_roll", 5)
    # While the ball rests behind the robot (after rolling there, before it is pushed out) it is never seen.
    hidden = [s for s in sc.steps if 3.0 <= s["t"] < 6.4]
    assert hidden and all(s["detections"]["ball"] is None for s in hidden)
    assert all(s["truth"]["ball"] is not None for s in hidden)


# ---- the Figure 6 regression ----

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_figure6_kick_then_kick_failed_then_teammate(seed):
    sc = synth_scenario("figure6", seed)
    steps = track(sc)["steps"]
    order = []
    for w in steps:
        src = w["ball"]["source"] if w["ball"] else None
        if src in ("kick", "kick_failed", "teammate") and (not order or order[-1] != src):
            order.append(src)
    assert order == ["kick", "kick_failed", "teammate"]
    # The kick-failed hypothesis expires; within 3 s the chosen ball is within 500 mm of the truth.
    last_kf = max(i for i, w in enumerate(steps) if any(h["source"] == "kick_failed" for h in w["hypotheses"]))
    t_exp = steps[last_kf + 1]["t"]
    near = [s["t"] for s, w in zip(sc.steps, steps)
            if s["t"] >= t_exp and w["ball"] and s["truth"]["ball"] is not None
            and np.hypot(*(np.asarray(w["ball"]["field"]) - s["truth"]["ball"])) <= 500]
    assert near and near[0] - t_exp <= 3.0


# ---- commands end to end ----

@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    d = tmp_path_factory.mktemp("wm")
    res = run_cli(["synth", "scenario", d / "s.json", "--kind", "figure6", "--seed", 4, "--json"])
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["steps"] == 300
    return d / "s.json"


def test_track_writes_world_estimates(scenario, tmp_path):
    out = tmp_path / "w.json"
    res = run_cli(["track", scenario, "-o", out, "--json"])
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    w = json.loads(out.read_text())
    assert w["format"] == "cmdash-world/1" and len(w["steps"]) == s["steps"] == 300
    for st in w["steps"]:
        for h in st["hypotheses"]:
            assert h["source"] in ("vision", "possession", "kick", "kick_failed", "game_manager", "teammate")
            assert 1 <= h["noise"] <= 5 and len(h["state"]) == 4 and np.shape(h["cov"]) == (4, 4)
    assert run_cli(["track", scenario, "-o", out]).exit_code == 1     # exists, no --force
    assert run_cli(["track", scenario, "-o", out, "--force"]).exit_code == 0


def test_eval_worldmodel_report(scenario, tmp_path):
    out = tmp_path / "rep"
    res = run_cli(["eval", "worldmodel", scenario, "-o", out, "--json"])
    assert res.exit_code == 0, res.stderr
    r = json.loads(res.stdout)
    assert set(r["ball"]) >= {"median", "p90", "within_300"} and r["ball"]["steps"] > 0
    for f in ("index.html", "error.png", "hypotheses.png", "report.json", "world.json"):
        assert (out / f).is_file()
    srcs = [s for _, s in r["chosen_sources"]]
    assert "kick" in srcs and "teammate" in srcs


def test_fit_kicks_recovers_the_simulated_table(tmp_path):
    trials = tmp_path / "k.json"
    assert run_cli(["synth", "kicks", trials, "--seed", 11]).exit_code == 0
    truth = json.loads((tmp_path / "k.truth.json").read_text())["kicks"]
    res = run_cli(["fit", "kicks", trials, "-o", tmp_path / "T", "--json"])
    assert res.exit_code == 0, res.stderr
    fitted = json.loads(res.stdout)["kicks"]
    for name, t in truth.items():
        f = fitted[name]
        assert np.hypot(*(np.subtract(f["mean"], t["mean"]))) <= 0.05 * np.hypot(*t["mean"])
        for a, b in zip(np.linalg.eigvalsh(f["cov"]), np.linalg.eigvalsh(t["cov"])):
            assert abs(math.sqrt(a) - math.sqrt(b)) <= 0.15 * math.sqrt(b)
    # The table is deployable and the world model uses it in place of the scenario's kicks.
    from cmdash_tools.io.tables import load_bundle

    b = load_bundle(tmp_path / "T")
    assert b.info("kicks")["kind"] == "kick" and b.info("kicks")["kicks"] == list(fitted)
    assert (tmp_path / "T" / "reports" / "kicks" / "kicks.png").is_file()


def test_track_uses_the_bundles_kick_table(scenario, tmp_path):
    from cmdash_tools.io.tables import BundleWriter

    w = BundleWriter()
    w.add_table("kicks", "kick", np.array([[600.0, 0, 1e4, 0, 1e4, 5]], np.float32), kicks=["forward"])
    w.write(tmp_path / "T")
    sc = read_scenario(scenario)
    r = track(sc, tmp_path / "T")
    assert r["kick_origin"] == {"forward": "table"}
    kick_step = next(i for i, s in enumerate(sc.steps) if s.get("kick"))
    k = next(h for h in r["steps"][kick_step]["hypotheses"] if h["source"] == "kick")
    # Rolling at sqrt(2 a d): the 600 mm kick starts slower than the scenario's 1800 mm one.
    assert np.hypot(*k["state"][2:]) == pytest.approx(math.sqrt(2 * 500 * 600), rel=1e-6)


# ---- bad input ----

def _doc(scenario):
    return json.loads(scenario.read_text())


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d["steps"][3].pop("pose"), "steps/3: 'pose' is a required property"),
    (lambda d: d["steps"][5].update(kick="chip"), "steps/5/kick: 'chip'"),
    (lambda d: d["steps"][7].update(t=-5.0), "goes back in time"),
    (lambda d: d["steps"][2].update(camera_pose=[[1, 0], [0, 1]]), "camera_pose"),
    (lambda d: d["steps"][2]["teammates"][0].update(role="striker"), "steps/2/teammates/0/role: 'striker' is not one of"),
    (lambda d: d.update(format="cmdash-scenario/9"), "unknown format"),
    (lambda d: d["steps"][1]["teammates"][0].update(ball={"field": [0, 0], "cov": [[1, 2], [2, 1]], "age": 0}),
     "positive semi-definite"),
    (lambda d: d.update(steps=[]), "steps: [] should be non-empty"),
    (lambda d: d["steps"][4].update(t=float("nan")), "steps/4/t"),
    (lambda d: d["camera"].update(fx=0), "camera/fx: 0"),
    (lambda d: d["steps"][6]["detections"].update(ball={"robot": [1e300, 0]}), "steps/6/detections/ball/robot"),
    (lambda d: d["steps"][6].update(possession="yes"), "steps/6/possession: 'yes' is not of type 'boolean'"),
])
def test_bad_scenarios_are_one_line_errors(scenario, tmp_path, mutate, words):
    d = _doc(scenario)
    mutate(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(DataError, match=re.escape(words)):
        read_scenario(p)
    res = run_cli(["track", p, "-o", tmp_path / "w.json"])
    assert res.exit_code == 1 and len(res.stderr.strip().splitlines()) == 1 and str(p) in res.stderr
    assert not (tmp_path / "w.json").exists()


def test_bad_trials_are_one_line_errors(tmp_path):
    p = tmp_path / "t.json"
    p.write_text(json.dumps({"format": "cmdash-kick-trials/1", "trials": [
        {"kick": "forward", "pose": [0, 0, 0], "ball_before": [0, 0], "ball_after": [1000, 0]}] * 2}))
    res = run_cli(["fit", "kicks", p, "-o", tmp_path / "T"])
    assert res.exit_code == 1 and "at least 3" in res.stderr and not (tmp_path / "T").exists()
    p.write_text(json.dumps({"format": "cmdash-kick-trials/1", "trials": [{"kick": "forward", "pose": [0, 0]}]}))
    res = run_cli(["fit", "kicks", p, "-o", tmp_path / "T"])
    assert res.exit_code == 1 and "trials/0: 'ball_before' is a required property" in res.stderr
    p.write_text(json.dumps({"format": "cmdash-kick-trials/1", "trials": [
        {"kick": "for ward", "pose": [0, 0, 0], "ball_before": [0, 0], "ball_after": [1000, 0]}]}))
    res = run_cli(["fit", "kicks", p, "-o", tmp_path / "T"])
    assert res.exit_code == 1 and "trials/0/kick: 'for ward' does not match" in res.stderr


# ---- teammates against the robot's own camera; the baseline's readings ----

def _wm_step(wm, t, ball, mates, pose=(0.0, 0.0, 0.0), tilt=0.3):
    cam = load_camera()
    intr = np.array([cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy], float)
    T = np.ascontiguousarray(camera_pose(240.0, tilt, 0.0, x=60.0))
    rows = np.array([[p, r, 1, x, y, 2500.0, 0.0, 2500.0, age] for p, r, x, y, age in mates], float).reshape(-1, 9)
    wm.step(t, np.array(pose, float), None, intr, T, None if ball is None else np.array(ball, float),
            np.zeros((0, 8)), False, -1, None, rows, np.zeros((0, 4)))


def test_a_teammate_the_camera_tracks_the_ball_away_from_is_not_chosen():
    from cmdash_tools.io.scenario import ROLES

    defender, supporter = ROLES.index("defender"), ROLES.index("supporter")
    wm = _core.WorldModel(kicks=None, role="attacker", params={})
    # The robot tracks the ball 800 mm ahead; the defender reports it there, the supporter (whom an
    # attacker prefers) 900 mm to the side, confidently.
    t = 0.0
    for _ in range(20):
        _wm_step(wm, t, (800.0, 0.0), [(1, defender, 800.0, 0.0, 0.1), (3, supporter, 800.0, 900.0, 0.1)])
        t += 1 / 30
    assert wm.selection()["branch"] == "seen_recently"
    mates = {h["player"]: h for h in wm.hypotheses() if h["source"] == "teammate"}
    assert mates[3]["disagreed"] > 0.3 and mates[1]["disagreed"] == 0.0
    # The ball lost from view (the camera up, away from both reports) past own_trust: Table 4's teammate
    # branch takes the defender, though its report moves (kicked) and the role ranks the supporter first.
    for k in range(150):
        _wm_step(wm, t, None, [(1, defender, 800.0 + 5 * k, 0.0, 0.1), (3, supporter, 800.0 + 5 * k, 900.0, 0.1)],
                 tilt=-0.6)
        t += 1 / 30
    sel = wm.selection()
    assert sel["branch"] == "teammate" and sel["hypothesis"]["player"] == 1


def test_the_baseline_takes_each_teammate_sighting_once():
    wm = _core.WorldModel(kicks=None, role="attacker", params={})
    pxx = []
    for t, age in ((0.0, 0.1), (0.1, 0.2), (0.2, 0.1)):   # a sighting, the same one repeated, a new one
        _wm_step(wm, t, None, [(1, 1, 1500.0, 0.0, age)], tilt=-0.6)
        pxx.append(wm.baseline()[1][0][0])
    assert pxx[1] > pxx[0]   # the repeat is no new reading: the filter only propagates
    assert pxx[2] < pxx[1]   # a new sighting updates it


# ---- the sweep over seeds (the results table) ----

def test_sweep_parses_seed_ranges_and_counts_ties_at_the_ceiling_apart():
    from cmdash_tools.world.sweep import parse_seeds, tally

    assert parse_seeds("300-303") == [300, 301, 302, 303]
    assert parse_seeds("0,2-3,9") == [0, 2, 3, 9]

    def row(ours, base, better):
        return {"ball": {"within_300": ours}, "baseline": {"within_300": base},
                "better_than_baseline": {"median": better, "p90": better, "within_300": ours > base}}

    t = tally([row(1.0, 1.0, True), row(0.9, 0.8, False), row(0.95, 1.0, True)])
    assert t == {"seeds": 3, "median": 2, "p90": 2, "within_300": 1, "within_300_tie_at_1": 1}


def test_sweep_rows_are_what_eval_worldmodel_scores():
    from cmdash_tools.world.sweep import run

    sc = synth_scenario("figure6", 7)
    assert run("figure6", 7) == score(sc, track(sc)["steps"])


def test_with_every_filter_deleted_the_world_model_answers_what_it_last_knew():
    cam = load_camera()
    intr = np.array([cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy], float)
    T = np.ascontiguousarray(camera_pose(240.0, 0.3, 0.0, x=60.0))
    none8, none9, none4 = np.zeros((0, 8)), np.zeros((0, 9)), np.zeros((0, 4))
    wm = _core.WorldModel()
    for k in range(5):   # the ball seen 1 m ahead
        wm.step(k / 30.0, np.zeros(3), None, intr, T, np.array([1000.0, 0.0]), none8, False, -1, None, none9, none4)
    # The robot turns its back on it (out of view: state 3) until Table 1 deletes the filter.
    back = np.array([0.0, 0.0, math.pi])
    k = 5
    while any(h["source"] != "teammate" and not h.get("last_known") for h in wm.hypotheses()) and k < 3000:
        wm.step(k / 30.0, back, None, intr, T, None, none8, False, -1, None, none9, none4)
        k += 1
    assert k < 3000
    sel = wm.selection()
    assert sel["branch"] == "last_known"
    h = sel["hypothesis"]
    assert np.hypot(h["state"][0] - 1000.0, h["state"][1]) < 50.0
    assert math.sqrt(max(np.linalg.eigvalsh(np.array(h["cov"])[:2, :2]))) > 1000.0
    # Listed with the hypotheses, so the chosen ball is one of them.
    assert [x["id"] for x in wm.hypotheses() if x.get("last_known")] == [h["id"]]
