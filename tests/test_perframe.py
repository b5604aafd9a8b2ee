"""evaluate/perframe.py: records computed elsewhere (a worker: pickled copies) give the same figures."""

import copy
import json
import pickle

import numpy as np
import pytest

from cmdash_tools.evaluate import perframe
from cmdash_tools.evaluate.bands import band_figures, factor_figures
from cmdash_tools.evaluate.robots import score_robots
from cmdash_tools.evaluate.vision import lines_by_width, score_corners, score_lines


def _frame(rng, k):
    """A frame's truth and a noisy detection of it: lines, corners, robots (in and out of range)."""
    truth = {"lines": [], "corners": [], "robots": []}
    det = {"lines": [], "corners": [], "robots": []}
    for _ in range(int(rng.integers(0, 6))):
        a = rng.uniform(0, 200, 2)
        b = a + rng.uniform(-80, 80, 2)
        ra = rng.uniform(-3500, 3500, 2)
        rb = ra + rng.uniform(-500, 500, 2)
        tl = {"image": [a.tolist(), b.tolist()], "robot": [ra.tolist(), rb.tolist()],
              "width_px": rng.uniform(0.5, 6, 2).tolist()}
        truth["lines"].append(tl)
        if rng.random() < 0.8:
            n = rng.normal(0, 1.5, (2, 2))
            det["lines"].append({"image": (np.array(tl["image"]) + n).tolist(),
                                 "robot": (np.array(tl["robot"]) + 10 * n).tolist()})
    for _ in range(int(rng.integers(0, 4))):
        p = rng.uniform(0, 200, 2)
        r = rng.uniform(-3200, 3200, 2)
        t = str(rng.choice(["L", "T", "X"]))
        truth["corners"].append({"type": t, "image": p.tolist(), "robot": r.tolist(), "heading": 0.3})
        if rng.random() < 0.7:
            det["corners"].append({"type": t if rng.random() < 0.8 else "L", "image": (p + rng.normal(0, 2, 2)).tolist(),
                                   "robot": (r + rng.normal(0, 40, 2)).tolist(), "heading": 0.35})
    for _ in range(int(rng.integers(0, 3))):
        u, v = rng.uniform(0, 150, 2)
        d = float(rng.uniform(300, 3000))
        body = str(rng.choice(["white", "black", "dark_grey", "silver"]))
        truth["robots"].append({"bbox": [u, v, u + 40, v + 30], "team": "red", "distance": d, "body": body})
        if rng.random() < 0.8:
            det["robots"].append({"bbox": [u + 2, v, u + 41, v + 31], "team": "red", "distance": d * 1.05})
    if rng.random() < 0.3:
        det["robots"].append({"bbox": [1, 1, 20, 20], "team": "blue", "distance": 900.0})
    factors = {"gain": float(rng.uniform(0.6, 1.15)), "people": int(rng.integers(0, 6))}
    return truth, det, factors


def _figures(pairs, factors):
    out = {"lines": score_lines(pairs), "corners": score_corners(pairs), "widths": lines_by_width(pairs),
           "robots": score_robots(pairs)}
    out.update(band_figures(pairs, True))
    out["by_factor"] = factor_figures(pairs, factors, True)
    return json.dumps(out, sort_keys=True)


def test_seeded_records_from_pickled_copies_give_the_same_figures():
    rng = np.random.default_rng(3)
    frames = [_frame(rng, k) for k in range(60)]
    pairs = [(t, d) for t, d, _ in frames]
    factors = [f for _, _, f in frames]
    perframe.clear()
    local = _figures(pairs, factors)
    perframe.clear()
    # A worker's copies of the frame, and its records through a pickle round trip (what comes back).
    for t, d in pairs:
        recs = pickle.loads(pickle.dumps(perframe.frame_records(copy.deepcopy(t), copy.deepcopy(d))))
        perframe.seed(t, d, recs)
    seeded = _figures(pairs, factors)
    perframe.clear()
    assert seeded == local


def test_the_scorers_use_the_seeded_record():
    truth = {"lines": [{"image": [[0, 0], [50, 0]], "robot": [[500, 0], [1000, 0]]}]}
    det = {"lines": [{"image": [[0, 0.5], [50, 0.5]], "robot": [[500, 5], [1000, 5]]}]}
    perframe.clear()
    assert score_lines([(truth, det)])["matched"] == 1
    perframe.clear()
    recs = perframe.frame_records(truth, {"lines": []})     # another frame's records, seeded for this pair
    perframe.seed(truth, det, recs)
    assert score_lines([(truth, det)])["matched"] == 0
    perframe.clear()
    assert score_lines([(truth, det)])["matched"] == 1


def test_frame_records_are_small_and_hold_nothing():
    rng = np.random.default_rng(5)
    t, d, _ = _frame(rng, 0)
    perframe.clear()
    recs = perframe.frame_records(t, d)
    assert len(recs) == len(perframe._STEPS) and len(pickle.dumps(recs)) < 4000
    assert all(not step.cache for step in perframe._STEPS.values())


@pytest.mark.parametrize("iou", [0.3, 0.7])
def test_non_default_parameters_are_computed_not_seeded(iou):
    rng = np.random.default_rng(7)
    frames = [_frame(rng, k) for k in range(20)]
    pairs = [(t, d) for t, d, _ in frames]
    perframe.clear()
    for t, d in pairs:
        perframe.seed(t, d, perframe.frame_records(t, d))
    a = score_robots(pairs, iou_threshold=iou)
    perframe.clear()
    assert a == score_robots(pairs, iou_threshold=iou) and a["iou_threshold"] == iou


@pytest.mark.parametrize("have_robots", [True, False])
def test_factor_figures_from_counts_are_by_factor_with_the_summary(have_robots):
    # factor_figures sums one row of counts per frame; by_factor runs _summary on each bin's frames.
    from cmdash_tools.evaluate.bands import FACTOR_BINS, _summary, by_factor

    rng = np.random.default_rng(11)
    frames = [_frame(rng, k) for k in range(80)]
    pairs = [(t, d) for t, d, _ in frames]
    factors = [f for _, _, f in frames]
    factors[3] = None                       # a frame the renderer did not vary
    factors[4] = {"gain": 0.7}              # and one without "people"
    perframe.clear()
    want = {name: by_factor(pairs, factors, name, edges, lambda p: _summary(p, have_robots))
            for name, edges in FACTOR_BINS.items()}
    got = factor_figures(pairs, factors, have_robots)
    perframe.clear()
    assert json.dumps(got) == json.dumps(want)
    assert any(b["figures"] for b in got["people"]["bins"])
