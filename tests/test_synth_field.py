"""`cmdash synth field`: a valid labelled set whose truth agrees with its pixels and its camera."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cmdash_tools.chroma.model import random_coefficients
from cmdash_tools.chroma.sidecar import read_distortion
from cmdash_tools.io.imageset import load_imageset
from cmdash_tools.model import CANONICAL_CLASSES, load_field

from .conftest import run_cli

FRAMES = 16
SEED = 3


@pytest.fixture(scope="module")
def synth_set(tmp_path_factory):
    out = tmp_path_factory.mktemp("field") / "set"
    res = run_cli(["synth", "field", out, "--frames", FRAMES, "--seed", SEED, "--json"])
    assert res.exit_code == 0, res.output
    return out, json.loads(res.stdout)


def _cls(name):
    return CANONICAL_CLASSES.index(name)


def test_summary_and_valid_set(synth_set):
    out, summary = synth_set
    assert summary["set"] == str(out) and summary["frames"] == FRAMES
    assert summary["frames_per_second"] > 0
    s = load_imageset(out)
    assert s.kind == "field" and len(s) == FRAMES and s.classes == CANONICAL_CLASSES
    assert s.has_masks()
    for i in range(len(s)):
        img, mask = s.read_image(i), s.read_mask(i)
        assert img.shape == (s.height, s.width, 3) and img.dtype == np.uint8
        assert mask.shape == (s.height, s.width) and int(mask.max()) < len(s.classes)
        f = s.frames[i]
        assert f.camera_pose is not None and f.robot_pose is not None
        assert set(f.truth) == {"lines", "corners", "center_circle", "robots", "ball", "goals", "beacons"}
    # The sampler puts each kind of subject into a set of this size.
    c = summary["counts"]
    assert c["lines"] > 0 and c["corners"] > 0 and c["circle_within_1500"] > 0
    assert c["robots_within_1200"] > 0 and c["ball_frames"] > 0


def test_truth_projects_onto_its_pixels(synth_set):
    out, _ = synth_set
    s = load_imageset(out)
    R = load_field().ball_diameter / 2
    n_items = 0
    for i in range(len(s)):
        cam, t = s.camera(i), s.frames[i].truth
        for ln in t["lines"]:
            uv, front = cam.project(np.array(ln["robot"]))
            assert front.all() and np.allclose(uv, ln["image"], atol=0.01)
            n_items += 1
        for c in t["corners"]:
            uv, front = cam.project(np.array([c["robot"]]))
            assert front[0] and np.allclose(uv[0], c["image"], atol=0.01)
            assert c["type"] in ("L", "T", "X")
        if t["center_circle"] is not None:
            uv, _ = cam.project(np.array([t["center_circle"]["robot"]]))
            assert np.allclose(uv[0], t["center_circle"]["image"], atol=0.01)
        for r in t["robots"]:
            u0, v0, u1, v1 = r["bbox"]
            uv, _ = cam.project(np.array([r["robot"]]))
            assert np.allclose(uv[0], [(u0 + u1) / 2, v1], atol=0.01)
            assert math.isclose(r["distance"], math.hypot(*r["robot"]), rel_tol=1e-9)
            assert r["team"] in ("red", "blue")
        b = t["ball"]
        if b is not None:
            uv, _ = cam.project(np.array([[b["robot"][0], b["robot"][1], R]]))
            assert np.allclose(uv[0], b["image"], atol=0.01)
    assert n_items > 0


def test_truth_frames_agree_with_the_field_model(synth_set):
    """Field corners taken through robot_pose and camera_pose by hand land on the truth's corners."""
    out, _ = synth_set
    s = load_imageset(out)
    fld = load_field()
    seen = 0
    for i in range(len(s)):
        x, y, th = s.frames[i].robot_pose
        cam = s.camera(i)
        for c in s.frames[i].truth["corners"]:
            # Field point of the truth's robot point, by the pose: p_f = R(th) p_r + (x, y).
            pr = np.array(c["robot"])
            pf = np.array([x + math.cos(th) * pr[0] - math.sin(th) * pr[1],
                           y + math.sin(th) * pr[0] + math.cos(th) * pr[1]])
            d = [np.hypot(*(k.point - pf)) for k in fld.corners]
            k = int(np.argmin(d))
            assert d[k] < 1e-6 and fld.corners[k].type == c["type"]
            h = (fld.corners[k].heading - th + math.pi) % (2 * math.pi) - math.pi
            assert math.isclose(math.cos(h - c["heading"]), 1.0, abs_tol=1e-9)
            # The camera frame by hand: p_c = R^T (p_r - t).
            T = cam.T_robot_camera
            pc = T[:3, :3].T @ (np.array([pr[0], pr[1], 0.0]) - T[:3, 3])
            u = cam.fx * pc[0] / pc[2] + cam.cx
            v = cam.fy * pc[1] / pc[2] + cam.cy
            assert np.allclose([u, v], c["image"], atol=1e-6)
            seen += 1
    assert seen > 0


def test_pixels_agree_with_truth(synth_set):
    out, _ = synth_set
    s = load_imageset(out)
    white, orange = _cls("white"), _cls("orange")
    checked_lines = checked_robots = 0
    for i in range(len(s)):
        mask, t = s.read_mask(i), s.frames[i].truth
        # Where the truth says a line is visible and at least 2 px wide, the mask is white.
        for ln in t["lines"]:
            if min(ln["width_px"]) < 2.0:
                continue
            (u0, v0), (u1, v1) = ln["image"]
            n = max(int(math.hypot(u1 - u0, v1 - v0)), 2)
            a = np.linspace(0.05, 0.95, n)
            uu = np.rint(u0 + a * (u1 - u0)).astype(int)
            vv = np.rint(v0 + a * (v1 - v0)).astype(int)
            assert np.mean(mask[vv, uu] == white) > 0.9, (i, ln["name"])
            checked_lines += 1
        for r in t["robots"]:
            u0, v0, u1, v1 = r["bbox"]
            box = mask[v0:v1 + 1, u0:u1 + 1]
            team = np.count_nonzero(box == _cls(r["team"]))
            other = np.count_nonzero(box == _cls("blue" if r["team"] == "red" else "red"))
            if r["pixels"] >= 200:
                assert team > 0 and team >= other
                checked_robots += 1
        b = t["ball"]
        if b is not None and not b["occluded"] and b["radius_px"] >= 2.0 and not b["truncated"]:
            u, v = np.rint(b["image"]).astype(int)
            assert mask[v, u] == orange
    assert checked_lines > 0 and checked_robots > 0


def test_distortion_sidecar_outside_the_set(synth_set):
    out, summary = synth_set
    side = out.with_name(out.name + ".distortion.json")
    assert summary["distortion"] == str(side) and side.is_file()
    assert not any(p.name.endswith(".distortion.json") for p in out.rglob("*"))
    assert "coefficients" not in (out / "set.json").read_text()
    a = read_distortion(side)
    assert a.shape == (3, 6)
    d = json.loads(side.read_text())
    assert d["format"] == "cmdash-distortion/1" and set(d["coefficients"]) == {"Y", "U", "V"}
    # Blue bias towards the corners: U's radial term grows with the radius.
    assert a[1, 2] > 0 and a[0, 2] < 0


def test_same_seed_same_set(tmp_path):
    from cmdash_tools.synth.field import render_field_set

    a = render_field_set(tmp_path / "a", 3, seed=7)
    b = render_field_set(tmp_path / "b", 3, seed=7)
    c = render_field_set(tmp_path / "c", 3, seed=8, distortion=False)
    assert a["counts"] == b["counts"]
    for f in ("frames/000001.png", "frames/000003.png", "masks/000002.png"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
        assert (tmp_path / "a" / f).read_bytes() != (tmp_path / "c" / f).read_bytes()
    ja = json.loads((tmp_path / "a" / "set.json").read_text())["frames"]
    jb = json.loads((tmp_path / "b" / "set.json").read_text())["frames"]
    assert ja == jb
    assert np.array_equal(read_distortion(tmp_path / "a.distortion.json"),
                          read_distortion(tmp_path / "b.distortion.json"))
    assert c["distortion"] is None and not (tmp_path / "c.distortion.json").exists()


def test_refuses_existing_output(tmp_path):
    out = tmp_path / "set"
    assert run_cli(["synth", "field", out, "--frames", 1, "--seed", 1]).exit_code == 0
    before = (out / "set.json").read_bytes()
    res = run_cli(["synth", "field", out, "--frames", 2, "--seed", 2])
    assert res.exit_code == 1
    assert str(out) in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert (out / "set.json").read_bytes() == before
    res = run_cli(["synth", "field", out, "--frames", 2, "--seed", 2, "--force", "--no-distortion", "--json"])
    assert res.exit_code == 0
    assert len(load_imageset(out)) == 2
    # The earlier run's sidecar would describe a set that no longer exists.
    assert not out.with_name("set.distortion.json").exists()
    assert run_cli(["synth", "field", tmp_path / "x", "--frames", 0]).exit_code == 2
    # A sidecar left beside a missing set is an output too.
    (tmp_path / "y.distortion.json").write_text("{}")
    res = run_cli(["synth", "field", tmp_path / "y", "--frames", 1])
    assert res.exit_code == 1 and "y.distortion.json" in res.stderr and not (tmp_path / "y").exists()


def test_rolled_camera(tmp_path):
    from cmdash_tools.synth.field import render_field_set

    render_field_set(tmp_path / "r", 4, seed=5, roll_deg=15.0, distortion=False)
    s = load_imageset(tmp_path / "r")
    rolls = [abs(f.extra["synth"]["head"]["roll"]) for f in s.frames]
    assert max(rolls) <= math.radians(15.0) and max(rolls) > math.radians(3.0)


def test_adaptive_supersampling_matches_full():
    """Casting s*s rays only at mixed pixels labels every pixel as casting them everywhere does."""
    from cmdash_tools.model import load_camera
    from cmdash_tools.synth.field import frame_rng
    from cmdash_tools.synth.poses import sample_frame
    from cmdash_tools.synth.render import FieldRenderer, field_from_robot
    from cmdash_tools.synth.scene import Scene

    fld, cam = load_field(), load_camera()
    r = FieldRenderer(cam, 3)
    for k in range(4):
        spec = sample_frame(frame_rng(11, k), fld)
        scene = Scene(fld, spec.robots, spec.ball, spec.lighting)
        T = field_from_robot(spec.robot_pose) @ spec.T_robot_camera
        a, b = r.render(scene, T, adaptive=True), r.render(scene, T, adaptive=False)
        assert np.mean(a.mask != b.mask) < 1e-3
        assert np.count_nonzero(a.robot_map != b.robot_map) <= 2
        assert np.count_nonzero(a.ball_pixels != b.ball_pixels) <= 1
        # Colours differ only by the shading and texture within a pixel.
        assert np.median(np.abs(a.true_yuv - b.true_yuv)) < 2.0
