"""UMBmark-style square test through the onboard pipeline: the fitted parameters shrink the error >= 5x."""

import dataclasses

import numpy as np
import pytest

from cmdash_tools.odometry.fit import fit_warmup
from cmdash_tools.odometry.pipeline import INDEX, MAX_NAMES, default_params, nominal_params
from cmdash_tools.odometry.square import drive_square, square_test, summary
from cmdash_tools.odometry.workflow import params_from_fit
from cmdash_tools.synth.warmup import RobotTruth, simulate_warmup


def _true_params(truth):
    p = default_params()
    for d, n in MAX_NAMES.items():
        p[INDEX[n]] = truth.max_speed[d]
    for a in ("x", "y", "theta"):
        p[INDEX[f"scale_{a}"]] = truth.scale[a]
        p[INDEX[f"accel_{a}"]] = truth.accel[a]
    p[INDEX["strafe_turn"]] = truth.strafe_turn
    return p


@pytest.mark.parametrize("shape", ["forward", "sideways"])
def test_exact_parameters_close_the_square(shape):
    truth = RobotTruth.draw(6)
    for d in ("cw", "ccw"):
        r = drive_square(truth, _true_params(truth), shape, noise=False, direction=d)
        assert r["end_error_mm"] < 5.0
        # The odometry's own square closes.
        assert np.hypot(*r["odometry_path"][-1, :2]) < 5.0


@pytest.mark.parametrize("seed", [1, 2])
def test_fitted_parameters_shrink_the_error(seed):
    w, truth = simulate_warmup(seed)
    params, filled = params_from_fit(fit_warmup(w), default_params())
    assert not filled
    res = square_test(truth, params, nominal_params(truth.walk_range), seed=seed, repeats=4)
    s = summary(res)
    for shape in ("forward", "sideways"):
        assert s[shape]["ratio"] >= 5.0, s[shape]
        assert s[shape]["with"]["end_error_mm"] < 40.0
        assert s[shape]["noise_free_ratio"] >= 5.0
        assert "paths" not in s[shape]["with"]


def test_uncorrected_strafing_walks_a_curve():
    truth = dataclasses.replace(RobotTruth.draw(3), slip_sigma=0.0)
    r = drive_square(truth, nominal_params(truth.walk_range), "sideways", noise=False)
    first_leg_end = r["true_path"][np.argmax(r["odometry_path"][:, 1] >= 999.0)]
    assert abs(first_leg_end[2]) > 0.1     # the heading drifted while strafing
