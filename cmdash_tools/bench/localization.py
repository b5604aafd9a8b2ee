"""Bench suite "localization": one update of the core's Monte Carlo localization (motion and every
percept of a busy frame) with 200 samples, through the binding. Target (issue 16): <= 0.2 ms per
update on one core, i.e. >= 5,000 updates/s; the core's own figure without the binding's call is
`cmdash_core_bench localization`.

The frame: what a perfect vision sees from (1300, 0, 0) near the yellow penalty area, within 2 m:
the penalty area's lines, the goal line and the sideline, the penalty area's corners, both yellow
posts and the beacon at (1350, 1950) (a busy frame; most frames have fewer percepts).
"""

from __future__ import annotations

import numpy as np

from . import Case, suite

UPDATES = 200


def busy_frame() -> dict:
    pose = np.array([1300.0, 0.0])
    lines = np.array([[2050, -650, 2050, 650], [2050, 650, 2700, 650], [2050, -650, 2700, -650],
                      [2700, -1200, 2700, 1200], [300, 1800, 2700, 1800]], float)
    lines[:, [0, 2]] -= pose[0]
    corners = np.array([[0, 2050 - 1300, 650, -0.785398], [0, 2050 - 1300, -650, 0.785398]])
    posts = np.array([[1, 2712.5 - 1300, 410], [1, 2712.5 - 1300, -410]])
    beacons = np.array([[0, 1, 1350 - 1300, 1950]], float)
    return {"lines": np.ascontiguousarray(lines), "corners": corners, "circle": np.zeros(0), "posts": posts,
            "beacons": beacons}


@suite("localization")
def cases() -> list[Case]:
    from ..localize.filter import Filter

    frame = busy_frame()
    flt = Filter(start=[1300.0, 0.0, 0.0])
    k = [0]

    def run():
        for _ in range(UPDATES):
            k[0] += 1
            flt.step([0.1 * k[0], 0.0, 0.0], frame)
        return UPDATES

    return [Case("localization update, 200 samples (core via binding)", run, unit="updates/s", target_rate=5000.0,
                 notes={"detail": "motion + 5 lines, 2 corners, 2 posts, 1 beacon per update"})]
