"""Max speeds from repeated runs (cmdash_tools/odometry/speeds.py): the wander pooled over directions, the
weights by length and noise, the one-run fallback, and translate/rotate runs at full command."""

import dataclasses
import types

import numpy as np
import pytest

from cmdash_tools.io.warmup import DIRECTIONS, Warmup
from cmdash_tools.odometry.fit import Estimate, fit_warmup
from cmdash_tools.odometry.speeds import bound_by_scaled_command, combine_max_speeds, slip_variance, t975
from cmdash_tools.synth.warmup import simulate_warmup


def _run(index, speed, span, meas, sigma=None):
    return types.SimpleNamespace(run=types.SimpleNamespace(index=index), speed=speed, span=span, meas_sigma=meas,
                                 sigma=sigma if sigma is not None else meas)


def _est(v, sg, ids, note):
    return Estimate(v, sg, ids, note)


def test_pooled_wander_is_recovered():
    """Runs whose speeds scatter by q / T about each direction's truth (plus camera noise): q comes back within
    its sampling error, and the combined standard error matches the combined speeds' scatter."""
    rng = np.random.default_rng(3)
    q, v0, meas = 4e-5, 300.0, 0.2          # relative variance x s (0.32 % over 4 s); mm/s
    qs, errs, ses = [], [], []
    for _ in range(300):
        by_dir, truth = {}, {}
        for j, d in enumerate(DIRECTIONS):
            span = np.array([4.0, 4.0, 6.0])
            v = v0 * (1 + 0.1 * j) * (1 + rng.normal(0, np.sqrt(q / span))) + rng.normal(0, meas, 3)
            by_dir[d] = [_run(10 * j + i, float(v[i]), float(span[i]), meas) for i in range(3)]
            truth[d] = v0 * (1 + 0.1 * j)
        qh, dof = slip_variance(by_dir)
        assert dof == 12
        qs.append(qh)
        out, info = combine_max_speeds(by_dir, 0.0, _est)
        assert info["source"] == "repeated max-speed runs"
        errs += [out[d].value / truth[d] - 1 for d in DIRECTIONS]
        ses += [out[d].sigma / truth[d] for d in DIRECTIONS]
    assert np.mean(qs) == pytest.approx(q, rel=0.1)
    z = np.array(errs) / np.array(ses)
    # q is estimated from 12 degrees of freedom; the standard error is widened to the Student-t interval's.
    assert np.std(z) == pytest.approx(1.0, abs=0.08) and abs(np.mean(z)) < 0.1
    assert 0.93 <= np.mean(np.abs(z) <= 1.96) <= 0.97


def test_t_quantile():
    assert t975(3) == pytest.approx(3.182, rel=1e-2)
    for dof, t in ((6, 2.447), (12, 2.179), (30, 2.042), (1000, 1.962)):
        assert t975(dof) == pytest.approx(t, rel=2e-3)


def test_longer_runs_weigh_more():
    by_dir = {d: [_run(0, 100.0, 8.0, 0.05), _run(1, 102.0, 2.0, 0.05)] for d in ("forward", "backward", "left")}
    by_dir["forward"] = [_run(0, 100.0, 8.0, 0.05), _run(1, 103.0, 2.0, 0.05)]
    out, info = combine_max_speeds(by_dir, 0.0, _est)
    assert info["dof"] == 3 and info["q"] > 0
    assert 100.0 < out["forward"].value < 100.0 + 3.0 / 5 + 0.05   # weights ~ 8 : 2 (q dominates the noise)


def test_one_run_per_direction_falls_back_to_its_own_error():
    by_dir = {d: [_run(i, 100.0, 4.0, 0.05, sigma=0.8)] for i, d in enumerate(DIRECTIONS)}
    out, info = combine_max_speeds(by_dir, 0.01, _est)
    assert info["dof"] == 0 and "too few" in info["source"]
    assert out["forward"].sigma == pytest.approx(np.hypot(0.8, 1.0))
    assert "one run" in out["forward"].note


def test_full_command_rotate_run_counts_as_a_max_speed_run():
    """A rotate run at the walk's full turn command is a max-speed measurement of its direction; its travel
    shows the limit, so it is excluded from scale.theta as saturated."""
    w, truth = simulate_warmup(0, repeats=1)
    src = next(r for r in w.runs if r.kind == "max_speed" and r.direction == "turn_left")
    extra = dataclasses.replace(src, index=len(w.runs), kind="rotate", direction=None,
                                target=src.command * src.duration)
    f = fit_warmup(Warmup(w.walk, list(w.runs) + [extra], dict(w.extra)))
    assert f.max_speed["turn_left"].runs == [src.index, extra.index]
    assert any(e["run"] == extra.index and "saturated" in e["reason"] for e in f.excluded)
    assert abs(f.max_speed["turn_left"].value / truth.max_speed["turn_left"] - 1) < 0.02


def test_runs_slightly_faster_than_the_scaled_command_are_combined_with_it():
    """Runs that read a little above scale x command (slip) and the scaled command both measure the max speed:
    inverse-variance mean. Runs far above it contradict the bound: the bound."""
    runs = [types.SimpleNamespace(run=types.SimpleNamespace(index=0, command=np.array([300.0, 0, 0])))]
    scale = {"x": Estimate(1.0, 0.002, [7])}                      # 300 +- 0.6 mm/s
    ms = {"forward": Estimate(301.0, 0.6, [0])}
    bound_by_scaled_command(ms, runs, scale)
    assert ms["forward"].value == pytest.approx(300.5) and ms["forward"].sigma == pytest.approx(0.6 / np.sqrt(2))
    assert "combined" in ms["forward"].note
    ms = {"forward": Estimate(310.0, 0.6, [0])}
    bound_by_scaled_command(ms, runs, scale)
    assert ms["forward"].value == pytest.approx(300.0) and "capped" in ms["forward"].note
    ms = {"forward": Estimate(299.0, 0.6, [0])}                   # slower: the body's limit; left alone
    bound_by_scaled_command(ms, runs, scale)
    assert ms["forward"].value == 299.0 and ms["forward"].note == ""
