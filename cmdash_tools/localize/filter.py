"""The Python face of the core's localization (firmware_core/include/cmdash/localization.h).

`Filter` holds one core Localizer built from named parameters and the calib_data field; `step` runs one
frame's update (odometry [x, y, theta] in the robot's own odometry frame; percept arrays in the robot
frame from localize.percepts) and returns the estimate: field-frame pose [x mm, y mm, theta rad], its
3x3 covariance, and how many samples sensor resetting replaced.
"""

from __future__ import annotations

import numpy as np

from ..core import _core
from ..errors import DataError
from .field import core_field

DEFAULTS: dict = dict(_core.localization_default_params())


def check_params(params: dict | None, source=None) -> dict:
    """The core's defaults overridden by `params` (unknown names are refused)."""
    out = dict(DEFAULTS)
    for k, v in (params or {}).items():
        if k not in DEFAULTS:
            raise DataError(source, f"unknown localization parameter {k!r}")
        out[k] = v
    return out


class Filter:
    """One robot's Monte Carlo localization (the core's), started at a pose or anywhere."""

    def __init__(self, params: dict | None = None, start=None, start_sigma=(100.0, 0.1)):
        self.params = check_params(params)
        f = core_field()
        try:
            self._loc = _core.Localizer(self.params, f["segments"], f["corners"], f["posts"], f["beacons"], f["sizes"])
        except ValueError as e:
            raise DataError(None, f"localization parameters refused by the core: {e}") from None
        if start is None:
            self._loc.reset_uniform()
        else:
            self._loc.reset_to(float(start[0]), float(start[1]), float(start[2]), float(start_sigma[0]),
                               float(start_sigma[1]))

    def step(self, odometry, percepts: dict | None) -> dict:
        p = percepts or _NO_PERCEPTS
        return self._loc.update(float(odometry[0]), float(odometry[1]), float(odometry[2]), p["lines"],
                                p["corners"], p["circle"], p["posts"], p["beacons"])

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples (n, 3) [x, y, theta] and their weights (n,)."""
        return self._loc.samples()


_NO_PERCEPTS = {"lines": np.zeros((0, 4)), "corners": np.zeros((0, 4)), "circle": np.zeros(0),
                "posts": np.zeros((0, 3)), "beacons": np.zeros((0, 4))}
