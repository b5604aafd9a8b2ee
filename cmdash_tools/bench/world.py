"""Bench suite "world": one world-model step (propagate, update with the frame's readings, select)
with 10 hypotheses, through the binding (so the figure includes the Python call's overhead; the core's
own bench, firmware_core/bench/bench_world.cc, measures the step alone). Target: <= 20 us per step,
i.e. >= 50,000 steps/s on one core."""

from __future__ import annotations

import numpy as np

from . import Case, suite

STEPS = 300


@suite("world")
def cases() -> list[Case]:
    from ..core import _core
    from ..model.camera import camera_pose, load_camera

    cam = load_camera()
    intr = np.array([cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy], float)
    T = np.ascontiguousarray(camera_pose(240.0, 0.3, 0.0, x=60.0))
    pose = np.zeros(3)
    robots = np.zeros((0, 8))
    mates = np.array([[1, 1, 1, 0.0, 0.0, 1e4, 0, 1e4, 0.3], [3, 2, 1, 500.0, 0.0, 1e4, 0, 1e4, 0.3]])
    mopp = np.zeros((0, 4))
    balls = [np.array([-1000.0, -1800.0 + 400.0 * i]) for i in range(10)]
    # Readings precise enough that ten balls 400 mm apart stay ten hypotheses.
    wm = _core.WorldModel(kicks=np.array([[1800.0, 0, 9e4, 0, 4e4, 20]]),
                          params={"radial_sigma_per_mm": 0.02, "tangential_sigma_per_mm": 0.01})

    def seed():
        wm.reset()
        for i, b in enumerate(balls):
            wm.step(0.01 * i, pose, None, intr, T, b, robots, False, -1, None, mates, mopp)

    seed()
    n_hyp = sum(h["source"] != "teammate" for h in wm.hypotheses())
    assert n_hyp == 10, f"bench set-up made {n_hyp} hypotheses, not 10"

    def run():
        seed()
        step = wm.step
        for k in range(STEPS):
            step(0.1 + k / 30.0, pose, None, intr, T, balls[k % 10], robots, False, -1, None, mates, mopp)
        return STEPS + 10

    return [Case("world model step, 10 hypotheses (binding)", run, unit="steps/s", target_rate=50_000.0,
                 notes={"detail": "propagate 10 filters, gate and update one reading, 2 teammates, select"})]
