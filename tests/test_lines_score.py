"""The scoring rules of docs/vision.md, each at its boundary."""

from __future__ import annotations

import math

import pytest

from cmdash_tools.evaluate.vision import line_match, score_circle, score_corners, score_lines


def line(u1, v1, u2, v2, rng=1000.0):
    # Robot-frame ends at `rng` mm (only the range matters to the scorer's 3 m rule).
    return {"image": [[u1, v1], [u2, v2]], "robot": [[rng, -100.0], [rng, 100.0]]}


def test_line_match_rules():
    t = line(10, 50, 110, 50)
    assert line_match(line(20, 51, 100, 51), t)["endpoint_px"] == pytest.approx(1.0)
    # Endpoints 4 px off: still a match; 4.5 px: not.
    assert line_match(line(20, 54, 100, 54), t) is not None
    assert line_match(line(20, 54.5, 100, 54.5), t) is None
    # Angle: 4.9 degrees matches, 5.1 does not (endpoints kept within 4 px).
    for deg, ok in ((4.9, True), (5.1, False)):
        dv = 20 * math.tan(math.radians(deg))
        assert (line_match(line(40, 50 - dv, 80, 50 + dv), t) is not None) is ok
    # Overlap: at least half the shorter.
    assert line_match(line(100, 50, 140, 50), t) is None       # overlap 10 of 40
    assert line_match(line(90, 50, 130, 50), t) is not None    # overlap 20 of 40


def test_score_lines_counts_only_the_scored_range():
    truth = {"lines": [line(10, 50, 110, 50), line(10, 90, 14, 90), line(10, 120, 110, 120, rng=3500.0)]}
    det = {"lines": [line(12, 50.5, 108, 50.5), line(10, 90, 14, 90), line(10, 120, 110, 120, rng=3500.0),
                     line(10, 10, 100, 12)]}
    s = score_lines([(truth, det)])
    # One scored truth line, matched; the short and the far ones count for nothing; one false positive.
    assert (s["true"], s["matched"], s["detected"]) == (1, 1, 2)
    assert s["precision"] == 0.5 and s["recall"] == 1.0
    assert s["endpoint_error_px"] == pytest.approx(0.5)


def test_an_unscored_detection_takes_no_true_line():
    # A 6 px detection on a true line is neither a hit nor a false positive: the true line it lies on
    # is not found by it, and it does not take the line from the scored detection that matches it less
    # closely (which would then count as a false positive).
    t = line(10, 50, 20, 50)
    short = line(12, 50, 18, 50)
    longer = line(10, 51.5, 20, 51.5)
    s = score_lines([({"lines": [t]}, {"lines": [short]})])
    assert (s["true"], s["matched"], s["detected"]) == (1, 0, 0)
    s = score_lines([({"lines": [t]}, {"lines": [short, longer]})])
    assert (s["true"], s["matched"], s["detected"]) == (1, 1, 1)
    assert s["precision"] == 1.0 and s["endpoint_error_px"] == pytest.approx(1.5)


def test_score_corners_and_circle():
    truth = {"corners": [{"type": "L", "image": [50, 50], "robot": [800.0, 0.0], "heading": 1.0},
                         {"type": "T", "image": [150, 60], "robot": [1400.0, 200.0], "heading": 0.0}]}
    det = {"corners": [{"type": "L", "image": [54, 53], "robot": [820.0, 0.0], "heading": 1.05},
                       {"type": "L", "image": [150, 67], "robot": [1400.0, 200.0], "heading": 0.0}]}
    s = score_corners([(truth, det)])
    assert (s["matched"], s["true"], s["detected"]) == (1, 2, 2)   # the second is 7 px away
    assert s["type_accuracy"] == 1.0
    assert s["robot_error_rel_within_1500"] == pytest.approx(20.0 / 800.0)
    circle = {"image": [100.0, 80.0], "robot": [1000.0, 0.0], "heading": 0.5}
    pairs = [({"center_circle": circle}, {"center_circle": {"image": [107.0, 80.0], "robot": [1000.0, 0.0]}}),
             ({"center_circle": circle}, {"center_circle": {"image": [109.0, 80.0], "robot": [1000.0, 0.0]}}),
             ({"center_circle": None}, {"center_circle": None}),
             ({"center_circle": None}, {"center_circle": {"image": [1.0, 1.0], "robot": [300.0, 0.0]}})]
    c = score_circle(pairs)
    assert c["found_rate"] == 0.5 and c["false_rate"] == 0.5 and c["misplaced"] == 1
