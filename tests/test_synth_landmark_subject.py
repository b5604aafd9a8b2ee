"""The sampler's "landmark" subject (issue 16) and the one home of the beacon and goal geometry.

The digests pin renders and their goal / beacon truth byte for byte: they were taken before the
beacon geometry moved into synth/scene.py (one home for the renderer and the truth), so a change to
either side that alters a pixel, a mask label or a truth number fails here. Issue 16's sixth session
changed the posts' in-view rule (a post's front end: the face's centre line or an edge of it) and
added `face_visible_fraction`; the truth read under the old rule still gives the old digests.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

from cmdash_tools.model.camera import load_camera
from cmdash_tools.model.field import load_field
from cmdash_tools.synth import poses
from cmdash_tools.synth.field import frame_rng, render_frame
from cmdash_tools.synth.render import FieldRenderer

# (seed, frames, landmark_share) -> sha256 over each frame's YUV, mask and goal / beacon truth
# (supersample 1, no distortion). Seed 6 at share 1 holds 3 beacons and 7 posts in view.
DIGESTS = {
    (3, 3, 0.0): "db696abd090ccc4d3190e84bd5fc2baa08b69c70ebde03dcdc655a67580570b5",
    (6, 6, 1.0): "d7d532ccf79e5d5c6896f67db95a230aa0c794d27e0a750fba925dc6a343b672",
}
# The same under the posts' old in-view rule (the face's centre line alone), pinned before it changed.
DIGESTS_FACE_RULE = {
    (3, 3, 0.0): "53476916ad36423252b45021ae5ac6683b8fc7ca1f80e340f892a36ff4d6d2f4",
    (6, 6, 1.0): "09feb16f72cd637b7c1cbb5b5512f9912f428ecc39b3c3bbfefc65a86f52ff0b",
}


def _face_rule(goals):
    if goals is None:
        return None
    return [dict(g, posts=[{k: (p["face_visible_fraction"] if k == "visible_fraction" else v)
                            for k, v in p.items() if k != "face_visible_fraction"}
                           for p in g["posts"] if p["face_visible_fraction"] > 0]) for g in goals]


def _digest(seed: int, frames: int, share: float) -> tuple[str, str, list]:
    fld, cam = load_field(), load_camera()
    r = FieldRenderer(cam, 1)
    h, h_face = hashlib.sha256(), hashlib.sha256()
    subjects = []
    for k in range(frames):
        yuv, mask, spec, truth, _ = render_frame(fld, cam, r, frame_rng(seed, k), None, math.radians(3), True, share)
        for hh, goals in ((h, truth.get("goals")), (h_face, _face_rule(truth.get("goals")))):
            hh.update(yuv.tobytes())
            hh.update(mask.tobytes())
            hh.update(json.dumps({"goals": goals, "beacons": truth.get("beacons")}, sort_keys=True).encode())
        subjects.append(spec.subject)
    return h.hexdigest(), h_face.hexdigest(), subjects


@pytest.mark.parametrize("key", sorted(DIGESTS))
def test_renders_and_landmark_truth_are_unchanged(key):
    digest, digest_face, subjects = _digest(*key)
    assert digest == DIGESTS[key]
    assert digest_face == DIGESTS_FACE_RULE[key]
    assert (set(subjects) == {"landmark"}) == (key[2] == 1.0)


def test_share_zero_draws_nothing_extra():
    """At share 0 the sampler makes no draw for the option: every later draw is as without it."""
    fld = load_field()
    for k in range(20):
        a, b = frame_rng(9, k), frame_rng(9, k)
        sa = poses.sample_frame(a, fld, math.radians(3), True)
        sb = poses.sample_frame(b, fld, math.radians(3), True, 0.0)
        assert sa.to_json() == sb.to_json() and a.uniform() == b.uniform()


def test_landmark_subject_looks_at_a_post_or_beacon_in_range():
    fld = load_field()
    targets = [np.asarray(p, float) for g in fld.goals for p in fld.goal_posts(g)]
    targets += [np.asarray(b["position"], float) for b in fld.beacons]
    seen = 0
    for k in range(40):
        s = poses.sample_frame(frame_rng(12, k), fld, math.radians(3), True, 1.0)
        if s.subject != "landmark":  # no placement found: a free look
            continue
        seen += 1
        obs = np.asarray(s.robot_pose[:2])
        d = min(float(np.hypot(*(t - obs))) for t in targets)
        assert poses.LANDMARK_RANGE[0] - 1 <= d <= poses.LANDMARK_RANGE[1] + 1
    assert seen >= 30


def test_cli_option_records_the_share_and_refuses_bad_values(tmp_path):
    from .conftest import run_cli

    out = tmp_path / "lm"
    res = run_cli(["synth", "field", out, "--frames", 2, "--seed", 6, "--landmark-share", 1, "--supersample", 1,
                   "--no-distortion", "--json"])
    assert res.exit_code == 0, res.stderr
    meta = json.loads((out / "set.json").read_text())
    assert meta["generator"]["landmark_share"] == 1.0
    assert all(f["synth"]["subject"] == "landmark" for f in meta["frames"])
    plain = tmp_path / "plain"
    assert run_cli(["synth", "field", plain, "--frames", 1, "--seed", 6, "--supersample", 1, "--no-distortion"]).exit_code == 0
    assert "landmark_share" not in json.loads((plain / "set.json").read_text())["generator"]
    res = run_cli(["synth", "field", tmp_path / "bad", "--frames", 1, "--landmark-share", 1.5])
    assert res.exit_code != 0 and not (tmp_path / "bad").exists()
