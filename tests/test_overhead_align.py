"""Overhead camera: field alignment from clicked points and from the field's own lines."""

import numpy as np
import pytest

from cmdash_tools.errors import DataError
from cmdash_tools.overhead.align import align_auto, align_points, alignment_from_dict
from cmdash_tools.overhead.intrinsics import Intrinsics
from cmdash_tools.synth.overhead import OverheadRenderer, field_landmarks, random_overhead_camera, simulate


def _scene(model, seed, turned=None, width=480, height=360):
    rng = np.random.default_rng(seed)
    for _ in range(50):
        cam = random_overhead_camera(rng, model, width, height)
        # the camera's x axis along +x or -x of the field: is the rig turned round?
        is_turned = cam.T_field_camera[0, 0] < 0
        if turned is None or is_turned == turned:
            break
    img = OverheadRenderer(cam, ss=2, seed=seed).render(simulate(rng, 1, 10, 4)[0])
    return cam, np.ascontiguousarray(img[..., ::-1]), rng


def _field_error_mm(align, cam):
    """Median and max error of field points (a 150 mm grid over the field) mapped from the image."""
    g = np.mgrid[-2700:2701:150, -1800:1801:150].reshape(2, -1).T.astype(float)
    uv = cam.project(np.column_stack([g, np.zeros(len(g))]))
    e = np.linalg.norm(align.image_to_field(uv) - g, axis=1)
    return float(np.median(e)), float(e.max())


@pytest.fixture(scope="module")
def standard_scene():
    return _scene("standard", 11, turned=False)


def _truth_intrinsics(cam):
    return Intrinsics(cam.lens, cam.lens.undistorted_matrix(1.0))


def test_points_alignment_with_a_wrong_click(standard_scene):
    cam, _, rng = standard_scene
    lm = field_landmarks()
    uv = cam.project(np.column_stack([lm, np.zeros(len(lm))])) + rng.normal(0, 0.5, (len(lm), 2))
    uv[3] += [25.0, -18.0]   # one careless click
    al = align_points(_truth_intrinsics(cam), uv, lm)
    assert not al.inliers[3] and al.inliers.sum() == len(lm) - 1
    med, mx = _field_error_mm(al, cam)
    assert med < 10.0 and mx < 30.0
    assert np.linalg.norm(al.camera_center - cam.center) < 80.0
    # the file round trip keeps the mapping
    al2 = alignment_from_dict(al.to_json())
    p = np.array([[100.0, 200.0], [300.0, 50.0]])
    assert np.allclose(al2.image_to_field(p), al.image_to_field(p))


def test_four_points_fit_exactly(standard_scene):
    cam, _, _ = standard_scene
    lm = np.array([[-2700.0, -1800.0], [2700.0, -1800.0], [2700.0, 1800.0], [-2700.0, 1800.0]])
    uv = cam.project(np.column_stack([lm, np.zeros(4)]))
    al = align_points(_truth_intrinsics(cam), uv, lm)
    assert np.max(al.residuals_mm) < 1e-6
    assert _field_error_mm(al, cam)[0] < 1.0


@pytest.mark.parametrize("bad,msg", [
    ([[0, 0], [100, 0], [0, 100]], "at least four"),
    ([[0, 0], [1000, 0], [2000, 0], [500, 0], [-700, 0]], "one line"),
    ([[0, 0], [1000, 0], [2000, 0], [0, 1000]], "collinear"),
])
def test_degenerate_points_are_refused(standard_scene, bad, msg):
    cam, _, _ = standard_scene
    fp = np.asarray(bad, float)
    uv = cam.project(np.column_stack([fp, np.zeros(len(fp))]))
    with pytest.raises(DataError, match=msg):
        align_points(_truth_intrinsics(cam), uv, fp, source="P.json")


@pytest.mark.parametrize("model,seed,turned", [("standard", 11, False), ("standard", 12, True), ("fisheye", 13, None)])
def test_auto_alignment_from_the_field_lines(model, seed, turned, standard_scene):
    cam, bgr, _ = standard_scene if (model, seed) == ("standard", 11) else _scene(model, seed, turned)
    al = align_auto(_truth_intrinsics(cam), bgr)
    med, mx = _field_error_mm(al, cam)
    assert med < 10.0 and mx < 30.0, (med, mx)
    assert np.median(al.residuals_mm) < 10.0
    assert np.linalg.norm(al.camera_center - cam.center) < 80.0
    # the yellow goal (+x) is where the camera truly sees it
    uv = cam.project(np.array([[2700.0, 0, 0]]))
    assert np.linalg.norm(al.image_to_field(uv)[0] - [2700, 0]) < 30.0


def test_parallax_is_removed_for_raised_points(standard_scene):
    cam, bgr, _ = standard_scene
    al = align_auto(_truth_intrinsics(cam), bgr)
    p = np.array([[2000.0, 1200.0, 200.0], [-2500.0, -1500.0, 42.5]])
    uv = cam.project(p)
    for q, h, u in zip(p, p[:, 2], uv):
        got = al.image_to_field(u[None], height=h)[0]
        flat = al.image_to_field(u[None])[0]
        assert np.linalg.norm(got - q[:2]) < 10.0
        # without the correction the robot's back would be placed far out
        assert np.linalg.norm(flat - q[:2]) > 20.0 * h / 200.0
        assert np.allclose(al.field_to_image(got[None], height=h)[0], u, atol=1e-6)


def test_auto_refuses_an_image_without_a_field(standard_scene):
    cam, _, _ = standard_scene
    grey = np.full((360, 480, 3), 90, np.uint8)
    with pytest.raises(DataError, match="carpet"):
        align_auto(_truth_intrinsics(cam), grey, source="x.png")
    with pytest.raises(DataError, match="480x360"):
        align_auto(_truth_intrinsics(cam), np.zeros((100, 100, 3), np.uint8), source="x.png")
