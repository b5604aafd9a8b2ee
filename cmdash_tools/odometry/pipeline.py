"""The Python face of the onboard motion pipeline (firmware_core/include/cmdash/motion.h).

The parameters are a float vector in table order (PARAM_NAMES; docs/odometry.md): what
`cmdash fit odometry` writes as the odometry table and what the core loads. Every tick goes
through the core's own code, through the binding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import _core
from ..errors import DataError

PARAM_NAMES: tuple[str, ...] = tuple(_core.MOTION_PARAM_NAMES)
PARAM_COUNT = len(PARAM_NAMES)
INDEX = {n: i for i, n in enumerate(PARAM_NAMES)}
LAYOUT = int(_core.ODOMETRY_LAYOUT)
MAX_NAMES = {"forward": "max_forward", "backward": "max_backward", "left": "max_left", "right": "max_right",
             "turn_left": "max_turn_left", "turn_right": "max_turn_right"}
SCALE_NAMES = {"x": "scale_x", "y": "scale_y", "theta": "scale_theta"}
ACCEL_NAMES = {"x": "accel_x", "y": "accel_y", "theta": "accel_theta"}
FLAG_SPEED_CLAMPED, FLAG_ACCEL_BOUNDED, FLAG_BAD_REQUEST = 1, 2, 4


def default_params() -> np.ndarray:
    """The core's built-in parameters (nominal ERS-7 walk, identity conversion), float64 in table order."""
    return np.asarray(_core.motion_default_params(), np.float64)


def nominal_params(walk_range: dict | None = None, accel: dict | None = None, tick_dt: float | None = None) -> np.ndarray:
    """Uncalibrated parameters: identity conversion, the walk's claimed maxima (mm/s, rad/s) as max speeds."""
    p = default_params()
    for d, v in (walk_range or {}).items():
        p[INDEX[MAX_NAMES[d]]] = float(v)
    for a, v in (accel or {}).items():
        p[INDEX[ACCEL_NAMES[a]]] = float(v)
    if tick_dt is not None:
        p[INDEX["tick_dt"]] = float(tick_dt)
    return p


def as_dict(values) -> dict:
    return {n: float(v) for n, v in zip(PARAM_NAMES, values)}


def check_params(values, source: str | Path | None = None) -> np.ndarray:
    """The parameters as the core would accept them (float64), or DataError naming the bad one."""
    v = np.ascontiguousarray(values, np.float64)
    if v.shape != (PARAM_COUNT,):
        raise DataError(source, f"odometry parameters must be {PARAM_COUNT} values, got shape {v.shape}")
    code, msg, _ = _core.motion_check_params(v)
    if code != 0:
        raise DataError(source, msg)
    return v


def table_payload(values) -> np.ndarray:
    """The odometry table's payload: the checked parameters as float32, checked again after rounding."""
    v = check_params(values)
    f = v.astype(np.float32)
    check_params(f.astype(np.float64))
    return f


def load_table_bytes(data: bytes, source: str | Path | None = None) -> np.ndarray:
    """Parameters from an odometry table file's bytes, through the core's loader (DataError if refused)."""
    code, msg, _, values = _core.motion_load_table(np.frombuffer(data, np.uint8))
    if code != 0:
        raise DataError(source, msg)
    return np.asarray(values, np.float64)


class Pipeline:
    """The core's MotionPipeline: step(request) -> (odometry (x', y', a'), motor (x'', y'', a''), flags).

    Requests, motions and motor commands are (x mm/s forward, y mm/s left, a rad/s counter-clockwise)
    in the robot frame.
    """

    def __init__(self, params):
        self.params = check_params(params)
        self._p = _core.MotionPipeline(self.params)

    @property
    def tick_dt(self) -> float:
        return float(self.params[INDEX["tick_dt"]])

    @property
    def last(self) -> tuple[float, float, float]:
        return self._p.last

    def reset(self, x: float = 0.0, y: float = 0.0, a: float = 0.0) -> None:
        self._p.reset(x, y, a)

    def step(self, request):
        x, y, a = (float(r) for r in request)
        return self._p.step(x, y, a)

    def run(self, requests: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Many ticks: requests (N, 3) -> odometry (N, 3), motor (N, 3), flags (N,) uint8."""
        req = np.ascontiguousarray(requests, np.float64)
        if req.ndim != 2 or req.shape[1] != 3:
            raise ValueError(f"requests must be (N, 3), got {req.shape}")
        odo = np.empty_like(req)
        motor = np.empty_like(req)
        flags = np.empty(len(req), np.uint8)
        self._p.run(req, odo, motor, flags)
        return odo, motor, flags
