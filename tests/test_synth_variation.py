"""The renderer's variation (issue 13, docs/synth.md "Variation"): every factor is drawn within its
range, the defaults cover every body colour and posture, the plain renderer is unchanged, and a
dark robot's pixels are its own body colour in the masks."""

from __future__ import annotations

import math

import numpy as np

from cmdash_tools.model import CANONICAL_CLASSES, load_field
from cmdash_tools.model.camera import load_camera
from cmdash_tools.synth import poses
from cmdash_tools.synth.field import frame_rng, render_frame
from cmdash_tools.synth.render import FieldRenderer, field_from_robot, motion_kernel
from cmdash_tools.synth.scene import Robot, Scene, Surround


def _specs(n=300, seed=11, variation=True):
    fld = load_field()
    return [poses.sample_frame(frame_rng(seed, k), fld, math.radians(3), variation) for k in range(n)]


def test_factors_within_their_ranges_and_defaults_cover_all():
    specs = _specs()
    bodies = {r.body for s in specs for r in s.robots}
    postures = {r.posture for s in specs for r in s.robots}
    assert bodies == {"white", "black", "dark_grey", "silver"}
    assert postures == {"standing", "walking", "fallen"}
    for s in specs:
        lt = s.lighting
        assert poses.GAIN[0] <= lt.gain <= poses.GAIN[1]
        assert abs(lt.tint[0]) <= poses.TINT and abs(lt.tint[1]) <= poses.TINT
        assert poses.SHADOW_DEPTH[0] <= lt.shadow_depth <= poses.SHADOW_DEPTH[1]
        assert poses.LINE_WIDTH[0] <= s.line_width <= poses.LINE_WIDTH[1]
        assert s.motion_px == 0.0 or poses.MOTION_PX[0] <= s.motion_px <= poses.MOTION_PX[1]
        hx, hy = load_field().carpet_half_extent
        for it in s.surround:  # everything past the border stands off the carpet
            if it.kind == "person":
                assert abs(it.at[0]) > hx or abs(it.at[1]) > hy
            else:
                assert abs(it.at) > (hx, hy)[it.axis]
    assert any(s.factors["contact"] for s in specs)
    assert any(s.lighting.shadow_hard for s in specs) and not all(s.lighting.shadow_hard for s in specs)


def test_plain_frames_draw_no_variation():
    for s in _specs(40, variation=False):
        assert s.line_width is None and s.motion_px == 0.0 and not s.surround
        assert all(r.body == "white" and r.posture == "standing" for r in s.robots)


def _one_robot_render(body, posture="standing"):
    fld = load_field()
    cam = load_camera()
    scene = Scene(fld, [Robot(600.0, 0.0, math.pi / 2, "red", body=body, posture=posture)])
    T = field_from_robot([0.0, 0.0, 0.0]) @ poses.head_pose(250.0, 0.35, 0.0, 0.0)
    return FieldRenderer(cam, 1).render(scene, T)


def test_body_colours_label_the_robot():
    black = CANONICAL_CLASSES.index("black")
    white = CANONICAL_CLASSES.index("white")
    for body, cls in (("black", black), ("dark_grey", black), ("white", white), ("silver", white)):
        r = _one_robot_render(body)
        on = r.robot_map >= 0
        assert on.sum() > 200
        share = float((r.mask[on] == cls).mean())
        assert share > 0.4, (body, share)


def test_fallen_robot_is_lower_than_a_standing_one():
    up = _one_robot_render("white")
    down = _one_robot_render("white", "fallen")
    rows_up = np.nonzero((up.robot_map >= 0).any(axis=1))[0]
    rows_down = np.nonzero((down.robot_map >= 0).any(axis=1))[0]
    assert rows_down.min() > rows_up.min() + 3  # its top is nearer the ground


def test_people_past_the_border_are_rendered_and_throw_shadows():
    fld = load_field()
    hx, _ = fld.carpet_half_extent
    person = Surround("person", (hx + 300.0, 0.0), "cloth_orange", material2="cloth_white")
    light_from = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)  # behind the person: its shadow falls inwards
    from cmdash_tools.synth.scene import Lighting
    sc = Scene(fld, [], None, Lighting(direction=light_from, shadow_depth=0.8, shadow_hard=True), [person])
    x = np.array([hx - 200.0, 0.0])
    y = np.array([0.0, 0.0])
    f = sc._shadows(x, y)
    assert f[0] < 0.5 and f[1] == 1.0  # on the carpet in front of the person, and far from it


def test_motion_kernel_is_a_normalised_line():
    k = motion_kernel(3.0, 0.0)
    assert abs(k.sum() - 1.0) < 1e-12
    rows = np.nonzero(k.sum(axis=1) > 1e-9)[0]
    assert len(rows) <= 2  # horizontal smear: one row (two with the bilinear split)


def test_truth_robots_carry_body_and_posture():
    fld, cam = load_field(), load_camera()
    r = FieldRenderer(cam, 1)
    for k in range(30):
        _, _, spec, truth, _ = render_frame(fld, cam, r, frame_rng(5, k), None, math.radians(3))
        for t in truth["robots"]:
            assert t["body"] in ("white", "black", "dark_grey", "silver")
            assert t["posture"] in ("standing", "walking", "fallen")
        if truth["robots"]:
            return
    raise AssertionError("no robot in 30 frames")
