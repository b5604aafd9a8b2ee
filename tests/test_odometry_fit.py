"""The odometry fit: accuracy on simulated robots with hidden errors, robustness, partial fits."""

import dataclasses
import functools

import numpy as np
import pytest

from cmdash_tools.io.warmup import Run, Warmup, parse_warmup
from cmdash_tools.odometry import trajectory
from cmdash_tools.odometry.fit import analyse_max_speed, fit_warmup, huber_line
from cmdash_tools.synth.warmup import simulate_warmup

SEEDS = (0, 1, 2, 3, 4)


@functools.lru_cache(maxsize=None)
def _sim(seed):
    return simulate_warmup(seed)


@functools.lru_cache(maxsize=None)
def _fit(seed):
    return fit_warmup(_sim(seed)[0])


@pytest.mark.parametrize("seed", SEEDS)
def test_accuracy_on_hidden_errors(seed):
    w, truth = _sim(seed)
    f = _fit(seed)
    assert not f.missing and not f.excluded
    for d, e in f.max_speed.items():
        assert abs(e.value / truth.max_speed[d] - 1) < 0.03, d
        assert e.sigma > 0
    for a, e in f.scale.items():
        assert abs(e.value / truth.scale[a] - 1) < 0.02, a
    assert abs(f.strafe_turn.value / truth.strafe_turn - 1) < 0.10
    # The accelerations feed the pipeline's bound: roughly right, never wildly high.
    for a, e in f.accel.items():
        assert 0.6 < e.value / truth.accel[a] < 1.3, a


def test_uncertainties_are_honest():
    z = []
    for seed in SEEDS:
        truth, f = _sim(seed)[1], _fit(seed)
        z += [(e.value - truth.max_speed[d]) / e.sigma for d, e in f.max_speed.items()]
        z += [(e.value - truth.scale[a]) / e.sigma for a, e in f.scale.items()]
    z = np.abs(z)
    assert np.sqrt(np.mean(z ** 2)) < 2.0 and np.mean(z > 3) < 0.1


def test_huber_line_ignores_outliers():
    t = np.linspace(0, 3, 90)
    s = 250.0 * t + 4.0 + np.random.default_rng(0).normal(0, 2, t.size)
    s[[10, 40, 41]] += 300.0
    slope, icpt, _ = huber_line(t, s)
    assert slope == pytest.approx(250.0, rel=3e-3)


def test_glitches_found_and_removed():
    w, _ = _sim(1)
    run = w.runs[0]
    truth = run.truth.copy()
    truth[50, 1] += 150.0
    truth[90, 3] += 2.0
    bad = trajectory.find_glitches(truth)
    assert bad[50] and bad[90] and bad.sum() <= 6


def test_ramps_are_left_out():
    w, truth = _sim(2)
    a = analyse_max_speed(w.runs[0], True)
    ramp_end = truth.max_speed["forward"] / truth.accel["x"]
    assert a.steady[0] >= ramp_end and a.steady[1] <= w.runs[0].duration


def _strip(seed, keep):
    w, _ = _sim(seed)
    return Warmup(w.walk, [r for r in w.runs if keep(r)], dict(w.extra))


def test_no_max_speed_runs_is_a_partial_fit():
    f = fit_warmup(_strip(0, lambda r: r.kind != "max_speed"))
    assert set(f.missing) >= {f"max_speed.{d}" for d in ("forward", "backward", "left", "right", "turn_left",
                                                          "turn_right")}
    assert all("no max-speed run" in f.missing[f"max_speed.{d}"] for d in ("forward", "turn_right"))
    assert all(e.ok for e in f.scale.values()) and f.strafe_turn.ok
    assert f.summary()["max_speed"]["left"] is None


def test_no_sideways_or_rotate_runs():
    f = fit_warmup(_strip(0, lambda r: not (r.kind == "translate" and r.target[1] != 0) and r.kind != "rotate"))
    assert "strafe_turn" in f.missing and "scale.theta" in f.missing and "scale.y" in f.missing
    assert f.scale["x"].ok


def test_robot_that_never_moved():
    w, _ = simulate_warmup(0, repeats=1)     # one max-speed run a direction: freezing one loses its direction
    runs = list(w.runs)
    for i in (0, 6):   # the forward max-speed run and the forward translate run
        r = runs[i]
        still = r.truth.copy()
        still[:, 1:] = still[0, 1:] + np.random.default_rng(i).normal(0, [2, 2, 0.005], (len(still), 3))
        runs[i] = dataclasses.replace(r, truth=still)
    f = fit_warmup(Warmup(w.walk, runs, dict(w.extra)))
    assert [e["run"] for e in f.excluded] == [0, 6]
    assert all("never moved" in e["reason"] for e in f.excluded)
    assert "run 0: the robot never moved" in f.missing["max_speed.forward"]
    assert f.scale["x"].ok and f.scale["x"].runs == [7]


def test_tape_measure_translate_runs():
    """Translate/rotate runs may carry only a start and an end pose (a tape measure)."""
    w, truth = _sim(3)
    runs = []
    for r in w.runs:
        if r.kind != "max_speed":
            k = trajectory.make_track(r.truth)
            p0, p1 = trajectory.rest_pose(k, False), trajectory.rest_pose(k, True)
            two = np.array([[k.t[0], p0.x, p0.y, p0.theta], [k.t[-1], p1.x, p1.y, trajectory.wrap(p1.theta)]])
            r = dataclasses.replace(r, truth=two)
        runs.append(r)
    doc = Warmup(w.walk, runs, dict(w.extra)).to_json()
    f = fit_warmup(parse_warmup(doc))
    for a, e in f.scale.items():
        assert abs(e.value / truth.scale[a] - 1) < 0.02, a
    assert abs(f.strafe_turn.value / truth.strafe_turn - 1) < 0.10
    assert any("nearest to the target" in m for m in f.warnings)   # the double turns were counted from the target


def test_truth_starting_at_zero_without_rest():
    """Records that start with the command (no standing samples, no time origin) still give speeds."""
    w, truth = _sim(4)
    runs = [dataclasses.replace(r, truth=r.truth[r.truth[:, 0] >= 0.0]) if r.kind == "max_speed" else r
            for r in w.runs]
    f = fit_warmup(Warmup(w.walk, runs, {}))
    for d, e in f.max_speed.items():
        assert abs(e.value / truth.max_speed[d] - 1) < 0.03, d


def test_moving_the_wrong_way():
    w, _ = _sim(1)
    r = w.runs[0]
    flipped = Run(r.index, "max_speed", -r.command, None, r.duration, r.truth, direction="backward")
    f = fit_warmup(Warmup(w.walk, [flipped], {}))
    assert "max_speed.backward" in f.missing and "not that way" in f.missing["max_speed.backward"]
