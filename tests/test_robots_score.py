"""Scoring robots and the ball (evaluate/robots.py): matching, bands, team, distance, ball gates."""

from __future__ import annotations

import math

import pytest

from cmdash_tools.evaluate.robots import box_iou, match_boxes, score_ball, score_robots


def _robot(bbox, team="red", distance=800.0, **extra):
    return {"bbox": list(bbox), "team": team, "distance": distance, "robot": [distance, 0.0], **extra}


def test_box_iou_inclusive_bounds():
    assert box_iou([0, 0, 9, 9], [0, 0, 9, 9]) == 1.0
    assert box_iou([0, 0, 9, 9], [10, 0, 19, 9]) == 0.0
    # 10x10 boxes overlapping 5 columns: 50 / 150.
    assert box_iou([0, 0, 9, 9], [5, 0, 14, 9]) == pytest.approx(50 / 150)


def test_match_is_one_to_one_best_first():
    truth = [[0, 0, 9, 9], [20, 0, 29, 9]]
    det = [[1, 0, 10, 9], [0, 0, 9, 9], [40, 40, 45, 45]]
    m = match_boxes(truth, det, 0.5)
    assert {(i, j) for i, j, _ in m} == {(0, 1)}  # truth 0 takes its exact box; the other is spare


def test_bands_team_and_distance():
    t1 = _robot([0, 0, 19, 19], "red", 600.0)
    t2 = _robot([50, 0, 69, 19], "blue", 2000.0)
    d1 = _robot([0, 0, 19, 18], "red", 660.0)      # near, 10 % off
    d2 = _robot([50, 0, 69, 19], "red", 2000.0)    # far, wrong team
    fp = _robot([100, 100, 110, 110], "blue", 900.0)
    r = score_robots([({"robots": [t1, t2]}, {"robots": [d1, d2, fp]})])
    w, b = r["within"], r["beyond"]
    assert (w["truth"], w["matched"], w["false_positives"]) == (1, 1, 1)
    assert w["recall"] == 1.0 and w["precision"] == 0.5
    assert w["team_accuracy"] == 1.0
    assert w["distance_error_median_rel"] == pytest.approx(0.1)
    assert (b["truth"], b["matched"], b["false_positives"]) == (1, 1, 0)
    assert b["team_accuracy"] == 0.0
    assert r["all"]["recall"] == 1.0 and r["all"]["false_positives"] == 1


def test_unlabelled_frames_are_skipped_and_truncated_band():
    t = _robot([0, 0, 19, 19], distance=500.0, truncated=True)
    r = score_robots([({"lines": []}, {"robots": []}), ({"robots": [t]}, {"robots": []})])
    assert r["frames"] == 1
    assert r["within"]["recall"] == 0.0 and r["untruncated_within"]["truth"] == 0
    assert r["untruncated_within"]["recall"] is None


def test_ball_found_gate_and_target_set():
    near = {"image": [100.0, 80.0], "radius_px": 5.0, "robot": [800.0, 0.0]}
    occl = {**near, "occluded": True}
    far = {**near, "robot": [2500.0, 0.0]}
    good = {"image": [101.0, 80.0], "radius_px": 5.5, "robot": [810.0, 0.0]}
    off = {"image": [120.0, 80.0], "radius_px": 5.0, "robot": [800.0, 0.0]}
    pairs = [({"ball": near}, {"ball": good}), ({"ball": near}, {"ball": off}), ({"ball": occl}, {"ball": good}),
             ({"ball": far}, {"ball": None}), ({"ball": None}, {"ball": good}), ({"ball": None}, {"ball": None})]
    r = score_ball(pairs)
    assert r["frames"] == 6 and r["frames_without_ball"] == 2 and r["false_positive_frames"] == 1
    assert r["target"]["frames"] == 2 and r["target"]["found"] == 1
    assert r["target"]["centre_error_median_px"] == pytest.approx(1.0)
    assert r["target"]["centre_within_2px"] == 1.0
    assert r["target"]["radius_error_median_px"] == pytest.approx(0.5)
    assert r["target"]["ground_error_median_mm"] == pytest.approx(10.0)
    assert r["all"]["frames"] == 4 and r["all"]["found"] == 2


def test_distance_falls_back_to_robot_point():
    t = {"bbox": [0, 0, 9, 9], "team": "red", "robot": [300.0, 400.0]}
    d = {"bbox": [0, 0, 9, 9], "team": "red", "robot": [330.0, 440.0]}
    r = score_robots([({"robots": [t]}, {"robots": [d]})])
    assert r["within"]["distance_error_median_rel"] == pytest.approx((math.hypot(330, 440) - 500) / 500)
