"""The onboard motion pipeline through the binding: parity with a tiny oracle, tables, refusals."""

import numpy as np
import pytest

from cmdash_tools.core import _core
from cmdash_tools.errors import DataError
from cmdash_tools.io.tables import BundleWriter, encode_table, load_bundle
from cmdash_tools.odometry.pipeline import (FLAG_ACCEL_BOUNDED, FLAG_BAD_REQUEST, FLAG_SPEED_CLAMPED, INDEX,
                                            PARAM_NAMES, Pipeline, check_params, default_params, load_table_bytes,
                                            nominal_params, table_payload)


def _params():
    p = default_params()
    p[INDEX["scale_x"]], p[INDEX["scale_y"]], p[INDEX["scale_theta"]] = 0.9, 1.12, 1.05
    p[INDEX["strafe_turn"]] = -4e-4
    p[INDEX["max_left"]] = 180.0
    return p


def _oracle(p, requests):
    """Clamp (direction kept), bound the change (direction kept), convert."""
    q = dict(zip(PARAM_NAMES, p))
    hi = np.array([q["max_forward"], q["max_left"], q["max_turn_left"]])
    lo = np.array([q["max_backward"], q["max_right"], q["max_turn_right"]])
    acc = np.array([q["accel_x"], q["accel_y"], q["accel_theta"]]) * q["tick_dt"]
    last = np.zeros(3)
    odo, motor = [], []
    for r in requests:
        lim = np.where(r >= 0, hi, lo)
        r = r * min(1.0, np.min(lim / np.maximum(np.abs(r), 1e-300)))
        d = r - last
        last = last + d * min(1.0, np.min(acc / np.maximum(np.abs(d), 1e-300)))
        my = last[1] / q["scale_y"]
        odo.append(last.copy())
        motor.append([last[0] / q["scale_x"], my, (last[2] - q["strafe_turn"] * my) / q["scale_theta"]])
    return np.array(odo), np.array(motor)


def test_parity_with_oracle_and_step_equals_run():
    p = _params()
    rng = np.random.default_rng(3)
    req = rng.uniform([-600, -400, -5], [600, 400, 5], (400, 3))
    req[100:150] = [150.0, 0.0, 0.0]       # held requests: reached, then no bounding
    odo, motor, flags = Pipeline(p).run(req)
    o2, m2 = _oracle(p, req)
    assert np.allclose(odo, o2, atol=1e-9) and np.allclose(motor, m2, atol=1e-9)
    pipe = Pipeline(p)
    steps = [pipe.step(r) for r in req]
    assert np.allclose([s[0] for s in steps], odo) and np.allclose([s[1] for s in steps], motor)
    assert [s[2] for s in steps] == flags.tolist()
    assert flags[140] == 0 and np.all(flags[:5] & FLAG_ACCEL_BOUNDED)
    assert np.any(flags & FLAG_SPEED_CLAMPED)


def test_strafe_is_cancelled_by_the_conversion():
    p = _params()
    pipe = Pipeline(p)
    pipe.reset(0.0, 120.0, 0.0)
    odo, motor, _ = pipe.step((0.0, 120.0, 0.0))
    # The walk model: true turn = scale_theta * motor_a + strafe_turn * motor_y must be 0.
    assert p[INDEX["scale_theta"]] * motor[2] + p[INDEX["strafe_turn"]] * motor[1] == pytest.approx(0.0, abs=1e-12)
    assert motor[1] * p[INDEX["scale_y"]] == pytest.approx(120.0)


def test_bad_request_stops():
    pipe = Pipeline(_params())
    pipe.reset(50.0, 0.0, 0.0)
    odo, _, flags = pipe.step((float("nan"), 0.0, 0.0))
    assert flags & FLAG_BAD_REQUEST and odo[0] < 50.0


def test_table_round_trip_through_the_core(tmp_path):
    p = _params()
    w = BundleWriter()
    w.add_table("odometry", "odometry", table_payload(p))
    w.write(tmp_path / "b")
    b = load_bundle(tmp_path / "b")
    got = load_table_bytes(b.raw("odometry"), b.path("odometry"))
    assert np.allclose(got, p.astype(np.float32))
    assert b.read("odometry").dtype == np.float32 and b.read("odometry").shape == (len(PARAM_NAMES),)


@pytest.mark.parametrize("name, value, words", [("scale_x", 0.0, "scale_x"), ("max_left", -5.0, "max_left"),
                                                ("tick_dt", float("nan"), "tick_dt"), ("layout", 2.0, "layout")])
def test_refused_parameters(name, value, words):
    p = _params()
    p[INDEX[name]] = value
    with pytest.raises(DataError, match=words):
        check_params(p, "x.cmt")
    with pytest.raises(ValueError, match=words):
        _core.MotionPipeline(p)
    data = encode_table("odometry", p.astype(np.float32))
    with pytest.raises(DataError, match=words):
        load_table_bytes(data, "x.cmt")


def test_refused_tables():
    p = _params()
    good = encode_table("odometry", p.astype(np.float32))
    with pytest.raises(DataError, match="checksum"):
        load_table_bytes(good[:-4] + bytes(4), "t")
    with pytest.raises(DataError, match="wrong table kind"):
        load_table_bytes(encode_table("kick", p.astype(np.float32)), "t")
    with pytest.raises(DataError, match="number of parameters"):
        load_table_bytes(encode_table("odometry", np.r_[p, 0.0].astype(np.float32)), "t")


def test_nominal_params():
    n = nominal_params({"forward": 350.0, "turn_left": 2.0}, tick_dt=0.01)
    assert n[INDEX["max_forward"]] == 350.0 and n[INDEX["scale_x"]] == 1.0 and n[INDEX["tick_dt"]] == 0.01
