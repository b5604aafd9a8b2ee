"""Robot and ball detection through the binding (detect/robots.py): on rendered frames against their
truth, the core's team and distance steps against NumPy, the baseline's schema, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmdash_tools import _core
from cmdash_tools.detect.baseline_contours import detect_robots_contours
from cmdash_tools.detect.robots import core_camera, detect_robots_ball, detectors, robot_classes, robot_params
from cmdash_tools.evaluate.robots import score_ball, score_robots
from cmdash_tools.io.imageset import load_imageset
from cmdash_tools.model import CANONICAL_CLASSES
from cmdash_tools.model.camera import camera_pose, load_camera
from cmdash_tools.synth.field import render_field_set

FRAMES = 24
SEED = 17


@pytest.fixture(scope="module")
def field_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("robots") / "set"
    render_field_set(out, FRAMES, SEED, distortion=False, variation=False)  # the plain field: the
    # figures on the varied renderer (issue 13) are measured on held-out sets, docs/robots.md
    return load_imageset(out)


@pytest.fixture(scope="module")
def detections(field_set):
    s = field_set
    return [detect_robots_ball(s.read_mask(i), s.camera(i), s.classes) for i in range(len(s))]


def test_schema_and_ground_points(field_set, detections):
    s = field_set
    for i, d in enumerate(detections):
        assert set(d) == {"robots", "ball"}
        cam = s.camera(i)
        dists = [r["distance"] for r in d["robots"]]
        assert dists == sorted(dists)  # nearest first
        for r in d["robots"]:
            u0, v0, u1, v1 = r["bbox"]
            assert 0 <= u0 <= u1 < s.width and 0 <= v0 <= v1 < s.height
            assert r["team"] in ("red", "blue")
            # The ground point is the model camera's ground point under the bottom centre.
            g, hit = cam.ground_points(np.array([[(u0 + u1) / 2.0, float(v1)]]))
            assert hit[0]
            np.testing.assert_allclose(r["robot"], g[0], atol=1e-6)
            assert r["distance"] == pytest.approx(math.hypot(*r["robot"]))


def test_finds_the_truth_on_rendered_frames(field_set, detections):
    s = field_set
    pairs = [(f.truth, d) for f, d in zip(s.frames, detections)]
    r = score_robots(pairs)
    w = r["within"]
    assert w["truth"] > 0
    # A small set: well clear of chance, not the targets (those are shown on held-out sets).
    assert w["recall"] >= 0.6 and w["precision"] >= 0.6
    assert w["team_accuracy"] >= 0.8
    assert w["distance_error_median_rel"] <= 0.08
    b = score_ball(pairs)
    if b["target"]["frames"]:
        assert b["target"]["found_rate"] >= 0.8
        assert b["target"]["centre_error_median_px"] <= 2.0


def test_beats_the_contour_baseline(field_set, detections):
    s = field_set
    base = [detect_robots_contours(s.read_mask(i), s.camera(i), s.classes) for i in range(len(s))]
    for d in base:
        assert d["ball"] is None
        for r in d["robots"]:
            assert set(r) >= {"bbox", "team", "distance", "robot"}
    ours = score_robots([(f.truth, d) for f, d in zip(s.frames, detections)])["within"]
    theirs = score_robots([(f.truth, d) for f, d in zip(s.frames, base)])["within"]
    assert ours["recall"] > theirs["recall"]


def test_team_step_matches_numpy():
    rng = np.random.default_rng(3)
    m = rng.integers(0, 10, (160, 208)).astype(np.uint8)
    rc = robot_classes(CANONICAL_CLASSES)
    rp = robot_params()
    for box in ([0, 0, 207, 159], [30, 20, 60, 90], [100, 100, 100, 100]):
        team, red, blue = _core.robot_team(m, box, 1000.0, 192.0, 192.0, rp, rc)
        sub = m[box[1]:box[3] + 1, box[0]:box[2] + 1]
        assert red == int((sub == CANONICAL_CLASSES.index("red")).sum())
        assert blue == int((sub == CANONICAL_CLASSES.index("blue")).sum())
        need = max(rp.min_red_pixels, rp.min_red_area_mm2 * (192.0 / 1000.0) ** 2)
        assert team == ("red" if red >= need and red >= blue else "blue")


def test_ground_step_matches_the_model_camera():
    cam = load_camera(T_robot_camera=camera_pose(250.0, 0.3, 0.2, 0.1))
    c = core_camera(cam)
    for box in ([10, 80, 40, 120], [100, 60, 150, 159]):
        x, y, d = _core.box_ground_point(c, box)
        g, hit = cam.ground_points(np.array([[(box[0] + box[2]) / 2.0, float(box[3])]]))
        assert hit[0]
        np.testing.assert_allclose([x, y], g[0], atol=1e-6)
        assert d == pytest.approx(math.hypot(x, y))
    assert _core.box_ground_point(c, [10, 0, 20, 2]) is None  # above the horizon


def test_rolled_view_of_the_same_scene(tmp_path):
    """The same scenes rendered level and rolled up to 15 degrees: the rolled recall is within a
    few points of the level one (the issue's bound is 5 points on held-out sets)."""
    figs = []
    for roll in (0.0, 15.0):
        out = tmp_path / f"roll{roll:g}"
        render_field_set(out, 16, 23, roll_deg=roll, distortion=False, variation=False)
        s = load_imageset(out)
        pairs = [(f.truth, detect_robots_ball(s.read_mask(i), s.camera(i), s.classes)) for i, f in enumerate(s.frames)]
        figs.append(score_robots(pairs)["within"])
    assert figs[0]["truth"] == figs[1]["truth"] > 0
    assert figs[1]["recall"] >= figs[0]["recall"] - 0.2


def test_no_ground_no_robots():
    cam = load_camera(T_robot_camera=camera_pose(250.0, -0.9))  # looking up
    m = np.full((160, 208), CANONICAL_CLASSES.index("black"), np.uint8)
    assert detect_robots_ball(m, cam, CANONICAL_CLASSES) == {"robots": [], "ball": None}


def test_parameters_reach_the_core(field_set):
    s = field_set
    i = next(k for k, f in enumerate(s.frames) if f.truth["robots"])
    m, cam = s.read_mask(i), s.camera(i)
    assert detect_robots_ball(m, cam, s.classes, max_robots=0)["robots"] == []
    rdet, _, rp, _ = detectors(s.width, s.height, s.classes, grid_step=2)
    assert rp.grid_step == 2
    rdet.detect(m, core_camera(cam))
    assert rdet.grid().shape[1] >= 100  # twice as many columns as at step 4


def test_bad_input():
    cam = load_camera(T_robot_camera=camera_pose(250.0, 0.3))
    with pytest.raises(ValueError, match="uint8"):
        detect_robots_ball(np.zeros((160, 208), np.int32), cam, CANONICAL_CLASSES)
    with pytest.raises(ValueError, match="208x160|class map"):
        detect_robots_ball(np.zeros((80, 104), np.uint8), cam, CANONICAL_CLASSES)
    with pytest.raises(TypeError, match="unknown"):
        detect_robots_ball(np.zeros((160, 208), np.uint8), cam, CANONICAL_CLASSES, no_such_param=1)
    rdet, _, _, _ = detectors(208, 160, CANONICAL_CLASSES)
    with pytest.raises(ValueError, match="size"):
        rdet.detect(np.zeros((80, 104), np.uint8), core_camera(cam))
