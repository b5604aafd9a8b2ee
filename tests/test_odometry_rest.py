"""Issue 14, the accuracy work: rest poses from the whole still stretch, max speeds from the rest-to-rest travel,
the cap at scale x command, and the simulator's realised speeds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cmdash_tools.io.warmup import Run, Warmup
from cmdash_tools.odometry import trajectory
from cmdash_tools.odometry.fit import SCALED_COMMAND_NOTE, analyse_max_speed, fit_warmup
from cmdash_tools.synth.warmup import simulate_warmup


def _lagged_run(v=200.0, tau=0.25, duration=4.0, before=1.0, after=1.5, creep=0.0, sigma=2.0, seed=0):
    """A forward run whose speed follows the command with a first-order lag (not a constant-acceleration
    ramp), 30 Hz, `sigma` mm of camera noise; `creep` mm/s of motion during the rest before."""
    rng = np.random.default_rng(seed)
    h = 1.0 / 600.0
    t, x, vel, rows, nxt = -before, 0.0, 0.0, [], -before
    while t <= duration + after + 1e-9:
        if t >= nxt - 1e-12:
            rows.append([t, x + rng.normal(0, sigma), rng.normal(0, sigma), rng.normal(0, 0.005)])
            nxt += 1.0 / 30.0
        want = v if 0.0 <= t < duration else 0.0
        vel += (want - vel) * h / tau
        x += (vel + (creep if t < 0 else 0.0)) * h
        t += h
    return np.array(rows)


def test_rest_pose_uses_the_whole_still_stretch_and_nothing_of_the_motion():
    tr = trajectory.make_track(_lagged_run())
    p0, p1 = trajectory.rest_pose(tr, False), trajectory.rest_pose(tr, True)
    assert p0.stretch and p1.stretch
    # 1 s before (30 samples, less half a window): more than a 0.5 s window's 15; after the stop, what the
    # lag's tail (visible for ~0.9 s at 2 mm of noise) leaves of the 1.5 s.
    assert 20 <= p0.samples <= 31 and 12 <= p1.samples <= 25
    assert tr.t[p0.samples - 1] < 0.0 and tr.t[len(tr) - p1.samples] > 4.8
    assert abs(p0.x) < 1.5 and abs(p1.x - 800.0) < 1.5 and p0.sigma_mm < 2.0 / np.sqrt(19)


def test_a_creep_too_slow_for_a_window_shortens_the_stretch():
    still = trajectory.still_samples(trajectory.make_track(_lagged_run()), False)
    creeping = trajectory.still_samples(trajectory.make_track(_lagged_run(creep=15.0)), False)
    assert creeping < still


@pytest.mark.parametrize("tau", [0.1, 0.35])
def test_max_speed_from_the_rest_to_rest_travel_under_a_lag(tau):
    """A first-order lag loses on the start what it gains on the stop: travel / duration is the speed."""
    truth = _lagged_run(tau=tau, sigma=1.0)
    run = Run(index=0, kind="max_speed", command=np.array([200.0, 0, 0]), target=None, duration=4.0, truth=truth,
              direction="forward")
    a = analyse_max_speed(run)
    assert a.whole_run
    # The lag's tail is not over when the record ends (1.5 s is 4.3 time constants at 0.35 s): ~1 mm of 800
    # still to come, so the rest-to-rest travel is short by up to ~0.2 %.
    assert a.speed == pytest.approx(200.0, rel=1e-3 if tau < 0.2 else 2.5e-3)
    assert a.sigma < 0.01 * a.speed


def test_a_record_that_ends_moving_falls_back_to_the_steady_line():
    truth = _lagged_run(tau=0.3, after=0.2)
    run = Run(index=0, kind="max_speed", command=np.array([200.0, 0, 0]), target=None, duration=4.0, truth=truth,
              direction="forward")
    a = analyse_max_speed(run)
    assert not a.whole_run and a.speed == pytest.approx(200.0, rel=5e-3)


def test_a_max_speed_run_faster_than_scale_times_command_is_capped():
    w, truth = simulate_warmup(2)
    runs = []
    for r in w.runs:
        if r.kind == "max_speed" and r.direction == "forward":
            tr = r.truth.copy()
            # 15 % more travel than the run really made: beyond any body limit (0.8-1.1 x scale x range).
            tr[:, 1:3] = tr[0, 1:3] + 1.15 * (tr[:, 1:3] - tr[0, 1:3])
            r = dataclasses.replace(r, truth=tr)
        runs.append(r)
    f = fit_warmup(Warmup(w.walk, runs, dict(w.extra)))
    e = f.max_speed["forward"]
    assert "capped at the scaled command" in e.note           # 15 % is far beyond slip: the bound holds
    assert e.value == pytest.approx(f.scale["x"].value * w.runs[0].command[0], rel=1e-9)
    assert abs(e.value / truth.max_speed["forward"] - 1) < 0.1


@pytest.mark.parametrize("seed,case", [(0, "normal"), (3, "strong")])
def test_max_speeds_match_what_the_runs_really_walked(seed, case):
    """The simulator records each max-speed run's realised speed (slip included); the fit recovers it to a
    fraction of the slip it cannot see (directions faster than scale x command take in the scale's value)."""
    w, truth = simulate_warmup(seed, case=case)
    f = fit_warmup(w)
    assert set(truth.realised) == set(f.max_speed)
    for d, e in f.max_speed.items():
        assert abs(truth.realised[d] / truth.max_speed[d] - 1) < 0.03, d
        if SCALED_COMMAND_NOTE not in e.note:
            assert abs(e.value / truth.realised[d] - 1) < 0.004, d
