"""The warm-up simulator: deterministic, hidden truth consistent with what the robot does."""

import dataclasses

import numpy as np
import pytest

from cmdash_tools.io.warmup import DIRECTIONS, parse_warmup
from cmdash_tools.synth.warmup import RobotTruth, SimRobot, simulate_run, simulate_warmup, warmup_plan


def test_deterministic_and_valid():
    a, ta = simulate_warmup(4)
    b, tb = simulate_warmup(4)
    assert ta == tb
    assert all(np.array_equal(x.truth, y.truth) for x, y in zip(a.runs, b.runs))
    c, tc = simulate_warmup(5)
    assert tc != ta
    back = parse_warmup(a.to_json())          # what the writer writes, the reader accepts
    kinds = [r.kind for r in back.runs]
    assert kinds.count("max_speed") == 18 and kinds.count("translate") == 4 and kinds.count("rotate") == 2
    assert {r.direction for r in back.runs if r.kind == "max_speed"} == set(DIRECTIONS)
    assert [r.direction for r in back.runs[12:]] == 2 * list(DIRECTIONS)


def test_repeated_max_speed_runs_come_last():
    """The extra rounds of max-speed runs follow the one-run plan, which they leave as it was; the realised
    speed per direction is the runs' travel over their summed durations."""
    one, t1 = simulate_warmup(6, repeats=1)
    three, t3 = simulate_warmup(6, repeats=3)
    assert len(one.runs) == 12 and len(three.runs) == 24
    assert all(np.array_equal(a.truth, b.truth) for a, b in zip(one.runs, three.runs[:12]))
    for d in DIRECTIONS:
        assert len(t1.realised_runs[d]) == 1 and len(t3.realised_runs[d]) == 3
        assert t1.realised[d] == pytest.approx(t3.realised_runs[d][0], rel=1e-12)
        assert t3.realised[d] == pytest.approx(np.mean(t3.realised_runs[d]), rel=1e-12)   # equal durations


def test_hidden_errors_are_drawn_away_from_zero():
    for seed in range(20):
        t = RobotTruth.draw(seed)
        assert all(0.04 <= abs(s - 1) <= 0.15 for s in t.scale.values())
        assert 1.5e-4 <= abs(t.strafe_turn) <= 6e-4
        assert RobotTruth.from_json(t.to_json()) == t


def _quiet(truth):
    cam = dict(truth.camera, sigma_mm=0.0, sigma_rad=0.0, dropout=0.0, burst_per_run=0.0, outlier=0.0)
    return dataclasses.replace(truth, slip_sigma=0.0, camera=cam, sway={"x": 0, "y": 0, "theta": 0, "hz": 2.0})


@pytest.mark.parametrize("d, axis", [("forward", 0), ("right", 1), ("turn_left", 2)])
def test_steady_speed_is_the_truths_max_speed(d, axis):
    truth = _quiet(RobotTruth.draw(8))
    plan = next(p for p in warmup_plan(truth) if p.get("direction") == d)
    rng = np.random.default_rng(0)
    s = simulate_run(truth, plan["command"], plan["duration"], (0.0, 0.0, 0.0), rng)
    mid = (s[:, 0] > 2.0) & (s[:, 0] < 3.5)
    if axis == 2:
        speed = np.polyfit(s[mid, 0], np.unwrap(s[mid, 3]), 1)[0]
    else:
        # Along the body axis at the current heading (a strafe turns).
        c, sn = np.cos(s[mid, 3]), np.sin(s[mid, 3])
        v = np.gradient(s[mid, 1], s[mid, 0]), np.gradient(s[mid, 2], s[mid, 0])
        body = c * v[0] + sn * v[1] if axis == 0 else -sn * v[0] + c * v[1]
        speed = np.median(body)
    assert abs(abs(speed) - truth.max_speed[d]) < 1e-3 * truth.max_speed[d]


def test_strafing_turns_at_strafe_turn_per_mm_s_of_command():
    truth = _quiet(RobotTruth.draw(2))
    r = SimRobot(truth, noise=False)
    cmd = (0.0, 100.0, 0.0)
    for _ in range(600):
        r.step(cmd, 1 / 120)
    th0 = r.th
    for _ in range(120):
        r.step(cmd, 1 / 120)
    assert (r.th - th0) == pytest.approx(truth.strafe_turn * 100.0, rel=1e-9)


def test_camera_drops_samples_and_adds_noise():
    truth = RobotTruth.draw(1)
    s = simulate_run(truth, (200.0, 0, 0), 3.0, (0, 0, 0), np.random.default_rng(1))
    assert np.all(np.diff(s[:, 0]) > 0)
    expected = (1.0 + 3.0 + 1.5) * truth.camera["hz"]
    assert 0.85 * expected < len(s) < expected + 2
    rest = s[s[:, 0] < -0.1]
    assert 0.5 < np.std(rest[:, 1]) < 3 * truth.camera["sigma_mm"]
