"""Figures per range band and per robot body colour (cmdash_tools/evaluate/bands.py)."""

from __future__ import annotations

from cmdash_tools.evaluate import bands


def _robot(bbox, d, body="white", team="red"):
    return {"bbox": bbox, "distance": d, "robot": [d, 0.0], "team": team, "body": body}


def _line(x0, x1, y=0.0):
    # A line across the image at v = 50, its ground points at x0..x1 mm ahead.
    return {"image": [[10.0, 50.0], [60.0, 50.0]], "robot": [[x0, y], [x1, y]]}


def test_robots_by_body_separates_colours_and_false_detections():
    truth = {"robots": [_robot([0, 0, 20, 20], 800, "black"), _robot([50, 0, 70, 20], 900, "white")]}
    det = {"robots": [_robot([0, 0, 20, 20], 810, team="red"), _robot([100, 50, 120, 70], 700)]}
    s = bands.score_robots_by_body([(truth, det)])
    assert s["black"]["within"]["recall"] == 1.0 and s["black"]["within"]["precision"] == 1.0
    assert s["white"]["within"]["recall"] == 0.0
    assert s["silver"]["within"]["truth"] == 0
    fr = bands.false_robots([(truth, det)])
    assert fr["false"] == 1 and fr["per_50_frames"] == 50.0


def test_robots_by_body_untruncated_band_leaves_out_robots_cut_by_the_border():
    cut = dict(_robot([0, 10, 20, 30], 600, "dark_grey"), truncated=True)
    whole = dict(_robot([60, 10, 80, 30], 700, "dark_grey"), truncated=False)
    det = {"robots": [_robot([60, 10, 80, 30], 705, team="red")]}
    s = bands.score_robots_by_body([({"robots": [cut, whole]}, det)])["dark_grey"]
    assert s["within"]["truth"] == 2 and s["within"]["recall"] == 0.5
    assert s["untruncated_within"]["truth"] == 1 and s["untruncated_within"]["recall"] == 1.0


def test_line_bands_attribute_items_by_range():
    near, far = _line(500, 900), _line(2000, 2500)
    far["image"] = [[10.0, 20.0], [60.0, 20.0]]
    truth = {"lines": [near, far], "corners": []}
    det = {"lines": [dict(near)], "corners": []}
    b = bands.score_lines_bands([(truth, det)])
    assert b["0-1.5m"]["lines"]["recall"] == 1.0 and b["0-1.5m"]["lines"]["precision"] == 1.0
    assert b["1.5-3m"]["lines"]["recall"] == 0.0 and b["1.5-3m"]["lines"]["detected"] == 0


def test_recall_by_distance_bins_and_plot():
    truth = {"robots": [_robot([0, 0, 20, 20], 300), _robot([50, 0, 70, 20], 1300)]}
    det = {"robots": [_robot([0, 0, 20, 20], 300)]}
    r = bands.recall_by_distance([(truth, det)] * 3, "robots", step_mm=500.0)
    assert r["truth"][0] == 3 and r["found"][0] == 3 and r["truth"][2] == 3 and r["found"][2] == 0
    img = bands.plot_recall({"robots": r})
    assert img.shape == (360, 640, 3) and (img != 255).any()


def test_by_factor_splits_frames():
    truth = {"robots": [_robot([0, 0, 20, 20], 300)]}
    pairs = [(truth, {"robots": []}), (truth, truth)]
    out = bands.by_factor(pairs, [{"gain": 0.7}, {"gain": 1.0}], "gain", (0.6, 0.8, 1.2),
                          lambda p: bands.score_robots_by_body(p)["white"]["within"]["recall"])
    assert [b["frames"] for b in out["bins"]] == [1, 1]
    assert [b["figures"] for b in out["bins"]] == [0.0, 1.0]
