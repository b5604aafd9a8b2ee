"""Robots whatever their colour (issue 13, docs/robots.md steps 3 and 7): a black or dark grey
ERS-7 on the field is found; a flat dark patch on the carpet (a shadow) and a person past the
border are not. Class maps are the renderer's masks."""

from __future__ import annotations

import math

import numpy as np

from cmdash_tools.detect.robots import detect_robots_ball
from cmdash_tools.model import CANONICAL_CLASSES, load_field
from cmdash_tools.model.camera import load_camera
from cmdash_tools.synth.poses import head_pose
from cmdash_tools.synth.render import FieldRenderer, field_from_robot
from cmdash_tools.synth.scene import Lighting, Robot, Scene, Surround
from cmdash_tools.synth.truth import FrameTruth

POSE = [-1500.0, 0.0, 0.0]  # observer on the field's axis, looking along +x
T_RC = head_pose(250.0, 0.3, 0.0, 0.0)


def _render(robots=(), surround=()):
    fld, cam = load_field(), load_camera()
    scene = Scene(fld, list(robots), None, Lighting(), list(surround))
    rend = FieldRenderer(cam, 1).render(scene, field_from_robot(POSE) @ T_RC)
    c = cam.with_pose(T_RC)
    return rend, c, FrameTruth(fld, scene, c, POSE).robots(rend)


def test_dark_robots_are_found():
    for body in ("black", "dark_grey"):
        rend, cam, truth = _render([Robot(-800.0, 80.0, 0.4, "blue", body=body)])
        assert len(truth) == 1
        det = detect_robots_ball(rend.mask, cam, CANONICAL_CLASSES)["robots"]
        assert len(det) == 1, (body, det)
        assert abs(det[0]["distance"] - truth[0]["distance"]) / truth[0]["distance"] < 0.1


def test_a_flat_dark_patch_is_no_robot():
    rend, cam, _ = _render()
    mask = rend.mask.copy()
    # A shadow-like dark ellipse on the ground 700 mm ahead, 300 x 160 mm.
    H, W = mask.shape
    vv, uu = np.mgrid[0:H, 0:W]
    g, hit = cam.ground_points(np.column_stack([uu.ravel(), vv.ravel()]).astype(float))
    inside = hit & (((g[:, 0] - 700.0) / 150.0) ** 2 + (g[:, 1] / 80.0) ** 2 <= 1.0)
    assert inside.sum() > 50
    mask.ravel()[inside] = CANONICAL_CLASSES.index("black")
    assert detect_robots_ball(mask, cam, CANONICAL_CLASSES)["robots"] == []


def test_a_person_past_the_border_is_no_robot():
    hx, _ = load_field().carpet_half_extent
    person = Surround("person", (hx + 300.0, 150.0), "cloth_white", material2="cloth_orange")
    rend, cam, _ = _render(surround=[person])
    assert (rend.centre_obj == 5).sum() > 30  # the person is in view
    assert detect_robots_ball(rend.mask, cam, CANONICAL_CLASSES)["robots"] == []
