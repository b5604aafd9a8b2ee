"""Goal and beacon vision: the truth of `synth field`, the core's stage through the binding, the
scorer of `eval vision`, the commands end to end, and the real ERS-7 frames (no landmarks there)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cmdash_tools import _core
from cmdash_tools.detect.landmarks import detect_landmarks, detector
from cmdash_tools.detect.robots import core_camera
from cmdash_tools.evaluate.landmarks import score_beacons, score_posts, score_posts_face_rule
from cmdash_tools.io.imageset import load_imageset, read_png
from cmdash_tools.model import camera_pose, load_camera

from .conftest import TEKKOTSU, run_cli


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    # Seed 1001's first frames show both goals and several beacons (development seed).
    out = tmp_path_factory.mktemp("lm") / "set"
    r = run_cli(["synth", "field", str(out), "--frames", "16", "--seed", "1001", "--supersample", "1",
                 "--no-distortion"])
    assert r.exit_code == 0, r.output
    return out


def test_truth_has_goals_and_beacons_per_the_spec(small_set):
    s = load_imageset(small_set)
    n_posts = n_beacons = 0
    for i, f in enumerate(s.frames):
        cam = s.camera(i)
        for g in f.truth["goals"]:
            assert g["color"] in ("yellow", "skyblue")
            for p in g["posts"]:
                uv, front = cam.project(np.array([p["robot"]]))
                assert front[0] and np.allclose(uv[0], p["image"], atol=1e-6)
                assert 0 <= p["visible_fraction"] <= 1
                n_posts += 1
        for b in f.truth["beacons"]:
            assert b["bands"] in (["pink", "yellow"], ["yellow", "pink"], ["pink", "skyblue"], ["skyblue", "pink"])
            # Pink on top on the left half (y > 0); the nearer goal's colour with it.
            x, y = b["field"]
            assert (b["bands"][0] == "pink") == (y > 0)
            assert ("yellow" in b["bands"]) == (x > 0)
            uv, _ = cam.project(np.array([[b["robot"][0], b["robot"][1], 300.0]]))
            assert np.allclose(uv[0], b["image"], atol=1e-6)
            assert 0 <= b["visible_fraction"] <= 1
            n_beacons += 1
    assert n_posts >= 5 and n_beacons >= 5


def test_binding_returns_what_the_core_computes(small_set):
    s = load_imageset(small_set)
    for i in range(len(s)):
        m = s.read_mask(i)
        cam = s.camera(i)
        raw = detector(cam.width, cam.height, s.classes).detect(np.ascontiguousarray(m), core_camera(cam))
        ours = detect_landmarks(m, cam, s.classes)
        assert len(raw["beacons"]) == len(ours["beacons"]) and len(raw["goals"]) == len(ours["goals"])
        for a, b in zip(raw["beacons"], ours["beacons"]):
            assert list(a["bands"]) == b["bands"] and list(a["robot"]) == b["robot"]
            # The image point is the projection of the ground point's axis at the band border.
            uv, _ = cam.project(np.array([[b["robot"][0], b["robot"][1], 300.0]]))
            assert np.allclose(uv[0], b["image"], atol=1e-6)
        for a, b in zip(raw["goals"], ours["goals"]):
            assert [list(p["robot"]) for p in a["posts"]] == [p["robot"] for p in b["posts"]]


def test_vertical_range_matches_a_numpy_oracle():
    cam = load_camera(T_robot_camera=camera_pose(210.0, 0.1, pan=0.2, roll=0.02, x=100.0))
    rng = np.random.default_rng(3)
    z = np.array([0.0, 200.0, 300.0])
    # A vertical line 1500 mm from the camera, seen with pixel noise.
    c = cam.T_robot_camera[:3, 3]
    pts = np.column_stack([np.full(3, c[0] + 1500 * math.cos(0.25)), np.full(3, c[1] + 1500 * math.sin(0.25)), z])
    uv = cam.project(pts)[0] + rng.normal(0, 0.4, (3, 2))
    d, bearing, rms = _core.vertical_range(core_camera(cam), list(uv[:, 0]), list(uv[:, 1]), list(z))
    r = cam.rays(uv[:, 0], uv[:, 1])
    t = r[:, 2] / np.hypot(r[:, 0], r[:, 1])
    h = cam.T_robot_camera[2, 3]
    want = float(t @ (z - h) / (t @ t))
    assert d == pytest.approx(want, rel=1e-12)
    assert np.allclose(bearing, r[0, :2] / np.hypot(*r[0, :2]))
    assert rms == pytest.approx(math.sqrt(np.mean((z - h - want * t) ** 2)), rel=1e-9)


def test_detections_on_perfect_masks_find_the_near_landmarks(small_set):
    s = load_imageset(small_set)
    pairs = [(f.truth, detect_landmarks(s.read_mask(i), s.camera(i), s.classes)) for i, f in enumerate(s.frames)]
    posts, beacons = score_posts(pairs), score_beacons(pairs)
    assert posts["true"] > 0 and beacons["true"] > 0
    assert posts["precision"] >= 0.8 and beacons["precision"] >= 0.8
    assert posts["recall"] >= 0.6 and beacons["recall"] >= 0.6
    assert posts["distance_error_median_rel"] < 0.08 and beacons["distance_error_median_rel"] < 0.08


def _post(u, v, x, y, color="yellow", **kw):
    return {"color": color, "posts": [dict({"image": [u, v], "robot": [x, y]}, **kw)]}


def test_scorer_rules():
    truth = {"goals": [_post(50, 80, 1000, 0), _post(150, 80, 4000, 0, color="skyblue"),
                       _post(100, 70, 1500, 300, visible_fraction=0.3)],
             "beacons": [{"bands": ["pink", "yellow"], "image": [20, 30], "robot": [2000, 500]},
                         {"bands": ["skyblue", "pink"], "image": [120, 30], "robot": [2500, -500]}]}
    det = {"goals": [_post(54, 80, 1050, 0), _post(100, 71, 1500, 300), _post(180, 90, 1200, 0, color="skyblue")],
           "beacons": [{"bands": ["pink", "yellow"], "image": [21, 31], "robot": [1900, 480]},
                       {"bands": ["pink", "skyblue"], "image": [120, 31], "robot": [2500, -500]}]}
    p = score_posts([(truth, det)])
    # One hit (4 px), the far post is not scored, the half-hidden one's match counts for nothing,
    # the skyblue detection near nothing is a false positive.
    assert (p["true"], p["matched"], p["false_positives"]) == (1, 1, 1)
    assert p["distance_error_median_rel"] == pytest.approx(0.05)
    b = score_beacons([(truth, det)])
    assert (b["true"], b["matched"], b["false_positives"], b["identity_errors"]) == (2, 1, 1, 1)
    assert b["recall"] == 0.5
    # 7 px away: no match.
    det2 = {"goals": [_post(57.1, 80, 1000, 0)], "beacons": []}
    assert score_posts([(truth, det2)])["matched"] == 0


def test_face_rule_drops_posts_seen_only_by_their_edge():
    # A post seen from behind the goal line: its face hidden (face share 0), its edge in view.
    truth = {"goals": [_post(50, 80, 1000, 0, visible_fraction=1.0, face_visible_fraction=0.0),
                       _post(120, 80, 1200, 0, color="skyblue", visible_fraction=0.9, face_visible_fraction=0.3)]}
    det = {"goals": [_post(51, 80, 1010, 0), _post(121, 80, 1210, 0, color="skyblue")]}
    now = score_posts([(truth, det)])
    assert (now["true"], now["matched"], now["false_positives"]) == (2, 2, 0)
    old = score_posts_face_rule([(truth, det)])
    # Under the old rule the first post is not in the truth (its detection a false post) and the
    # second is under half in view (its match counts for nothing).
    assert (old["true"], old["matched"], old["false_positives"]) == (0, 0, 1)


def test_detect_and_eval_commands_write_landmarks(small_set, tmp_path):
    out = tmp_path / "det.json"
    r = run_cli(["detect", "--masks", str(small_set), "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    dets = [f["detections"] for f in doc["frames"]]
    assert all("goals" in d and "beacons" in d for d in dets)
    assert sum(len(d["beacons"]) for d in dets) > 0
    summary = json.loads(r.stdout)
    assert summary["counts"]["beacons"] == sum(len(d["beacons"]) for d in dets)
    r = run_cli(["eval", "vision", "--masks", str(small_set), "-o", str(tmp_path / "rep"), "--json", "--samples", "2"])
    assert r.exit_code == 0, r.output
    f = json.loads(r.stdout)
    for key in ("goal_posts.precision", "goal_posts.recall", "goal_posts.distance_error_median_rel",
                "beacons.precision", "beacons.recall", "beacons.distance_error_median_rel"):
        assert key in f["targets"]
    assert f["beacons"]["true"] > 0
    # Scoring the written detections gives the same figures as detecting in the run.
    r2 = run_cli(["eval", "vision", "--detections", str(out), str(small_set), "-o", str(tmp_path / "rep2"), "--json",
                  "--samples", "0"])
    assert r2.exit_code == 0, r2.output
    f2 = json.loads(r2.stdout)
    assert f2["beacons"] == f["beacons"] and f2["goal_posts"] == f["goal_posts"]


@pytest.fixture(scope="module")
def real_maps(tmp_path_factory):
    from cmdash_tools.colortable.segment import segmenter_for

    out = tmp_path_factory.mktemp("tk") / "tables"
    r = run_cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", out])
    assert r.exit_code == 0, r.output
    seg, info, _ = segmenter_for(out, 208, 160)
    maps = []
    for k in range(1, 6):
        seg.process(read_png(Path(TEKKOTSU / f"test{k}.png"), 3))
        maps.append(np.array(seg.class_map()))
    return maps, info.canonical


def test_real_frames_give_only_plausible_landmarks(real_maps):
    # Real ERS-7 frames of coloured tape and objects: sky-blue and pink enough to tempt the stage
    # (so the test means something), but no goal and no beacon in any of them. No beacon may be
    # reported; a sky-blue tape's edge seen from some pose can look like a post, so a post is only
    # required to be a plausible one: its base on the ground below the horizon, its colour rising
    # above the horizon in its column, its ground point where its base pixel sees the ground (the top
    # cue moves it by at most 10%), its image height that of a 300 mm post there within 1.5x.
    maps, classes = real_maps
    assert any((m == classes.index("skyblue")).mean() > 0.1 for m in maps)
    assert any((m == classes.index("pink")).mean() > 0.05 for m in maps)
    posts = 0
    for height in (150.0, 220.0, 300.0):
        for tilt in (0.0, 0.2, 0.5, 0.8):
            for roll in (-0.05, 0.0, 0.05):
                cam = load_camera(T_robot_camera=camera_pose(height, tilt, roll=roll, x=120.0))
                for m in maps:
                    d = detect_landmarks(m, cam, classes)
                    assert d["beacons"] == []
                    for g in d["goals"]:
                        assert len(g["posts"]) <= 2
                        k = classes.index(g["color"])
                        for p in g["posts"]:
                            posts += 1
                            u, v = p["image"]
                            assert cam.below_horizon(u, v) > 0
                            col = np.nonzero(m[:, int(round(u))] == k)[0]
                            assert cam.below_horizon(u, col.min() - 0.5) < 0
                            gp, hit = cam.ground_points(np.array([[u, v]]))
                            c = cam.T_robot_camera[:2, 3]
                            r0 = float(np.hypot(*(gp[0] - c)))
                            assert hit[0] and abs(float(np.hypot(*(np.array(p["robot"]) - c))) - r0) <= 0.1 * r0 + 1e-6
                            top = cam.project(np.array([[p["robot"][0], p["robot"][1], 300.0]]))[0][0]
                            want = float(np.hypot(*(top - np.array([u, v]))))
                            assert v - (col.min() - 0.5) <= 1.5 * want + 1.0
    assert posts < 0.2 * 36 * 5  # rare: a few poses of one frame
