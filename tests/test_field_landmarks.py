"""The shipped field's goals and beacons against the fixed layout of ../shared/spec/formats.md, and
the renderer drawing them that way (band order, band heights, post positions)."""

from __future__ import annotations

import numpy as np
import pytest

from cmdash_tools.model.field import load_field
from cmdash_tools.synth.scene import M, OBJ_BEACON, OBJ_GOAL, Scene


@pytest.fixture(scope="module")
def fld():
    return load_field()


def test_beacons_follow_the_spec(fld):
    assert len(fld.beacons) == 4
    for b in fld.beacons:
        x, y = b["position"]
        assert abs(x) == 1350.0 and abs(y) == 1950.0
        near_goal = "yellow" if x > 0 else "skyblue"   # yellow goal at +x
        # Pink is the top band on the left half (y > 0), the bottom one on the right half.
        assert b["bands"] == (["pink", near_goal] if y > 0 else [near_goal, "pink"])
    assert fld.beacon_diameter == 100.0 and fld.beacon_height == 400.0
    assert fld.beacon_base_height == 200.0 and fld.beacon_band_height == 100.0
    assert fld.beacon_border_height == 300.0


def test_goal_posts_follow_the_spec(fld):
    colours = {g["color"]: g for g in fld.goals}
    assert set(colours) == {"yellow", "skyblue"}
    for colour, sx in (("yellow", 1.0), ("skyblue", -1.0)):
        posts = fld.goal_posts(colours[colour])
        np.testing.assert_allclose(posts, [[sx * 2712.5, 410.0], [sx * 2712.5, -410.0]])
        # The same points follow from the mouth, the width and the wall thickness.
        derived = fld.goal_posts({k: v for k, v in colours[colour].items() if k != "posts"})
        np.testing.assert_allclose(derived, posts)


def _hit(scene: Scene, origin, target):
    o = np.asarray(origin, float)
    hits = scene.cast(o, (np.asarray(target, float) - o)[None, :])
    return int(hits.obj[0]), int(hits.mat[0])


@pytest.mark.parametrize("z, want", [(350.0, 0), (250.0, 1), (150.0, "beacon_white"), (50.0, "beacon_white")])
def test_renderer_draws_the_bands_top_first(fld, z, want):
    scene = Scene(fld)
    for b in fld.beacons:
        x, y = b["position"]
        # Look at the beacon horizontally from the field's inside, at height z.
        origin = [x * 0.6, y * 0.6, z]
        obj, mat = _hit(scene, origin, [x, y, z])
        assert obj == OBJ_BEACON
        name = want if isinstance(want, str) else {"pink": "pink", "yellow": "yellow_goal",
                                                   "skyblue": "skyblue_goal"}[b["bands"][want]]
        assert mat == M[name], (b, z)


def test_renderer_draws_the_posts_where_the_spec_puts_them(fld):
    scene = Scene(fld)
    for g in fld.goals:
        for px, py in fld.goal_posts(g):
            sx = np.sign(px)
            # Straight at the post's front face, 150 mm up: the goal, at the face's x.
            o = np.array([px - sx * 1000.0, py, 150.0])
            hits = scene.cast(o, np.array([[sx * 1000.0, 0.0, 0.0]]))
            assert hits.obj[0] == OBJ_GOAL
            assert abs(o[0] + hits.t[0] * sx * 1000.0 - px) < 1e-6
            # 12 mm beside the face, outside the 20 mm wall: the ray passes the goal's side.
            o2 = o + np.array([0.0, np.sign(py) * 12.0, 0.0])
            hits = scene.cast(o2, np.array([[sx * 1000.0, 0.0, 0.0]]))
            assert hits.obj[0] != OBJ_GOAL or abs(o2[0] + hits.t[0] * sx * 1000.0 - px) > 1.0
