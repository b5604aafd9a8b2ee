"""Bench suite "localization": one update of the core's Monte Carlo localization (motion and every
percept of a frame) with 200 samples, through the binding. Target (issue 16): <= 0.2 ms per update on
one core, i.e. >= 5,000 updates/s. The core's own loop, without the binding's call, is
`cmdash_core_bench localization`; both measure the same two frames:

- "busy": what a perfect vision sees from (1300, 0, 0) near the yellow penalty area: the penalty area's
  three lines, the goal line and the left sideline (5 lines), the penalty area's two L corners and the
  centre's two X corners (within 1.5 m), both yellow posts and the beacon at (1350, 1950): 12 percepts,
  more than the vision reports in 99 % of a rendered run's frames (the issue's "busier case");
- "typical": two lines, one corner and one beacon from the same pose, about the 90th percentile of the
  vision's percepts per frame on rendered runs (mean 1.3 lines, 0.5 corners, 0.3 posts, 0.3 beacons).
"""

from __future__ import annotations

import numpy as np

from . import Case, suite

UPDATES = 200
POSE = np.array([1300.0, 0.0])


def busy_frame() -> dict:
    lines = np.array([[2050, -650, 2050, 650], [2050, 650, 2700, 650], [2050, -650, 2700, -650],
                      [2700, -1200, 2700, 1200], [300, 1800, 2700, 1800]], float)
    lines[:, [0, 2]] -= POSE[0]
    # L corners (type 0) of the penalty area, the centre's X corners (type 2); headings in the robot frame.
    corners = np.array([[0, 2050 - 1300, 650, -0.785398], [0, 2050 - 1300, -650, 0.785398],
                        [2, -1300, 180, 1.570796], [2, -1300, -180, 1.570796]])
    posts = np.array([[1, 2712.5 - 1300, 410], [1, 2712.5 - 1300, -410]])
    beacons = np.array([[0, 1, 1350 - 1300, 1950]], float)
    return {"lines": np.ascontiguousarray(lines), "corners": corners, "circle": np.zeros(0), "posts": posts,
            "beacons": beacons}


def typical_frame() -> dict:
    b = busy_frame()
    return {"lines": np.ascontiguousarray(b["lines"][[0, 1]]), "corners": np.ascontiguousarray(b["corners"][:1]),
            "circle": np.zeros(0), "posts": np.zeros((0, 3)), "beacons": b["beacons"]}


def _case(name: str, frame: dict, detail: str) -> Case:
    from ..localize.filter import Filter

    flt = Filter(start=[POSE[0], POSE[1], 0.0])
    k = [0]

    def run():
        for _ in range(UPDATES):
            k[0] += 1
            flt.step([0.1 * k[0], 0.0, 0.0], frame)
        return UPDATES

    return Case(name, run, unit="updates/s", target_rate=5000.0, notes={"detail": detail})


@suite("localization")
def cases() -> list[Case]:
    return [_case("localization update, 200 samples, busy frame (core via binding)", busy_frame(),
                  "the issue's busier case: motion + 5 lines, 4 corners, 2 posts, 1 beacon per update (more "
                  "percepts than 99 % of the vision's frames), tracking; the core's own loop: "
                  "cmdash_core_bench localization"),
            _case("localization update, 200 samples, typical frame (core via binding)", typical_frame(),
                  "about the 90th percentile of the vision's frames: motion + 2 lines, 1 corner, 1 beacon per update")]
