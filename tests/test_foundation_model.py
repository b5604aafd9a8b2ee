"""The camera and field model, and its parity with the core's camera."""

import math

import numpy as np
import pytest

from cmdash_tools import core
from cmdash_tools.model import camera_pose, load_camera, load_field


def cam_for(height=250.0, tilt=0.4, pan=0.3, roll=0.1):
    return load_camera(T_robot_camera=camera_pose(height, tilt, pan, roll, x=60.0))


def test_intrinsics_follow_the_field_of_view():
    c = load_camera()
    assert c.fx == pytest.approx(104 / math.tan(math.radians(28.45)), rel=1e-5)
    assert c.fy == pytest.approx(80 / math.tan(math.radians(22.6)), rel=1e-5)
    assert (c.cx, c.cy) == (103.5, 79.5)


def test_level_camera_looks_forward():
    c = load_camera(T_robot_camera=camera_pose(200.0, 0.0))
    uv, front = c.project(np.array([[1000.0, 0.0, 200.0]]))
    assert front[0] and np.allclose(uv[0], [103.5, 79.5])
    uv, _ = c.project(np.array([[1000.0, 100.0, 200.0]]))
    assert uv[0, 0] < 103.5  # robot +y (left) is image left
    assert not c.project(np.array([[-1000.0, 0.0, 0.0]]))[1][0]


def test_ground_back_projection_inverts_projection(rng):
    c = cam_for()
    pts = np.column_stack([rng.uniform(300, 3000, 50), rng.uniform(-1000, 1000, 50), np.zeros(50)])
    uv, front = c.project(pts)
    g, hit = c.ground_points(uv[front])
    assert hit.all() and np.allclose(g, pts[front, :2], atol=1e-6)


def test_horizon_separates_ground_from_sky():
    c = cam_for(tilt=0.2, roll=0.2)
    p0, d = c.horizon()
    assert abs(c.below_horizon(*p0)) < 1e-9
    far, _ = c.project(np.array([[1e6, 0.0, 0.0]]))
    assert abs(c.below_horizon(*far[0])) < 0.5
    near, _ = c.project(np.array([[500.0, 0.0, 0.0]]))
    assert c.below_horizon(*near[0]) > 0
    sky, _ = c.project(np.array([[2000.0, 0.0, 2000.0]]))
    assert c.below_horizon(*sky[0]) < 0


def test_core_camera_matches_python(rng):
    c = cam_for()
    k = core._core.Camera(c.width, c.height, c.fx, c.fy, c.cx, c.cy, np.ascontiguousarray(c.T_robot_camera))
    for _ in range(20):
        p = np.array([rng.uniform(200, 3000), rng.uniform(-1500, 1500), 0.0])
        uv, _ = c.project(p[None])
        assert np.allclose(k.project(*p), uv[0])
        assert np.allclose(k.ground_point(*uv[0]), p[:2])
        assert k.below_horizon(*uv[0]) == pytest.approx(float(c.below_horizon(*uv[0])))


def test_field_model():
    f = load_field()
    assert f.length == 5400 and f.width == 3600 and f.line_width == 25
    assert len(f.lines) == 11 and f.arcs[0].radius == 180
    types = sorted(c.type for c in f.corners)
    assert types.count("L") == 8 and types.count("T") == 6 and types.count("X") == 2
    # Every corner lies on at least two line ends or crossings of the model.
    for c in f.corners:
        on = [s for s in f.lines if _dist_to_segment(c.point, s.start, s.end) < 1e-6]
        assert len(on) >= (1 if c.type == "X" else 2)


def _dist_to_segment(p, a, b):
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return float(np.linalg.norm(p - (a + t * (b - a))))
