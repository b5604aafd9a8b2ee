"""Line vision through the binding: class maps made here by projecting ground geometry with model.Camera.

The oracle is the geometry itself (where the field line's centre projects), never the detector's
output from an earlier run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmdash_tools import _core
from cmdash_tools.detect.lines import (core_camera, default_params, detect_from_borders, detect_lines,
                                       line_classes)
from cmdash_tools.model import CANONICAL_CLASSES, camera_pose, load_camera

GREEN, WHITE = CANONICAL_CLASSES.index("green"), CANONICAL_CLASSES.index("white")
RED = CANONICAL_CLASSES.index("red")


def render(cam, classify, sub=3):
    """A class map: each pixel's ground points (robot frame, sub x sub per pixel) classified by
    `classify(x, y) -> class index array`, majority of the samples (else 0); above the horizon black."""
    H, W = cam.height, cam.width
    off = (np.arange(sub) + 0.5) / sub - 0.5
    v, u = np.mgrid[0:H, 0:W].astype(float)
    votes = np.zeros((len(CANONICAL_CLASSES), H, W), np.int32)
    ground = np.ones((H, W), bool)
    for a in off:
        for b in off:
            uv = np.column_stack([(u + a).ravel(), (v + b).ravel()])
            g, hit = cam.ground_points(uv)
            cls = np.where(hit, classify(g[:, 0], g[:, 1]), 0).reshape(H, W)
            ground &= hit.reshape(H, W)
            for c in np.unique(cls):
                votes[c] += cls == c
    best = votes.argmax(0)
    m = np.where(votes.max(0) * 2 > sub * sub, best, 0)
    return np.where(ground, m, CANONICAL_CLASSES.index("black")).astype(np.uint8)


def seg_dist(x, y, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    t = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / (d @ d), 0, 1)
    return np.hypot(x - a[0] - t * d[0], y - a[1] - t * d[1])


def line_px_error(cam, det_line, a, b):
    """Distances (px) of a detected line's ends from the image of the ground line a-b."""
    uv, _ = cam.project(np.array([[*a, 0.0], [*b, 0.0]]))
    d = uv[1] - uv[0]
    n = np.array([-d[1], d[0]]) / np.hypot(*d)
    return np.abs((np.asarray(det_line["image"], float) - uv[0]) @ n)


@pytest.fixture(scope="module")
def cam():
    return load_camera(T_robot_camera=camera_pose(230.0, 0.5, pan=0.2, roll=0.03, x=120.0))


def test_a_line_is_found_where_it_projects(cam):
    a, b = (550.0, -1500.0), (550.0, 1500.0)
    m = render(cam, lambda x, y: np.where(seg_dist(x, y, a, b) < 12.5, WHITE, GREEN))
    d = detect_lines(m, cam, CANONICAL_CLASSES)
    assert len(d["lines"]) == 1
    ln = d["lines"][0]
    assert line_px_error(cam, ln, a, b).max() < 0.5
    assert np.all(np.abs(np.asarray(ln["robot"])[:, 0] - 550.0) < 8.0)
    assert d["corners"] == [] and d["center_circle"] is None


def test_the_green_side_check_refuses_lines_off_the_carpet(cam):
    a, b = (550.0, -1500.0), (550.0, 1500.0)
    m = render(cam, lambda x, y: np.where(seg_dist(x, y, a, b) < 12.5, WHITE, RED))
    assert detect_lines(m, cam, CANONICAL_CLASSES)["lines"] == []


def test_an_l_corner_has_its_type_position_and_heading(cam):
    c = (650.0, 150.0)
    arms = [((650.0, -1500.0), c), (c, (-300.0, 150.0))]
    m = render(cam, lambda x, y: np.where(((seg_dist(x, y, *arms[0]) < 12.5) | (seg_dist(x, y, *arms[1]) < 12.5))
                                          & (x < 662.5) & (y < 162.5), WHITE, GREEN))
    d = detect_lines(m, cam, CANONICAL_CLASSES)
    assert len(d["corners"]) == 1
    k = d["corners"][0]
    uv, _ = cam.project(np.array([[*c, 0.0]]))
    assert k["type"] == "L"
    assert np.hypot(*(np.asarray(k["image"]) - uv[0])) < 2.0
    assert np.hypot(*(np.asarray(k["robot"]) - c)) < 0.05 * np.hypot(*c)
    assert abs(math.remainder(k["heading"] - math.atan2(-1, -1), 2 * math.pi)) < 0.1


def test_the_centre_circle_and_its_x_corners(cam):
    centre, heading = np.array([720.0, 60.0]), 0.5
    u = np.array([math.cos(heading), math.sin(heading)])

    def field(x, y):
        r = np.hypot(x - centre[0], y - centre[1])
        across = np.abs((x - centre[0]) * -u[1] + (y - centre[1]) * u[0])
        return np.where((np.abs(r - 180.0) < 12.5) | (across < 12.5), WHITE, GREEN)

    d = detect_lines(render(cam, field), cam, CANONICAL_CLASSES)
    c = d["center_circle"]
    assert c is not None
    uv, _ = cam.project(np.array([[*centre, 0.0]]))
    assert np.hypot(*(np.asarray(c["image"]) - uv[0])) < 3.0
    assert abs(math.remainder(c["heading"] - heading, math.pi)) < 0.1
    assert 0.0 <= c["heading"] < math.pi
    xs = [k for k in d["corners"] if k["type"] == "X"]
    assert len(xs) == 2
    for k in xs:
        assert abs(np.hypot(*(np.asarray(k["robot"]) - centre)) - 180.0) < 25.0


def test_no_circle_is_invented_from_a_ring_of_another_size(cam):
    def field(x, y):
        return np.where((np.abs(np.hypot(x - 800.0, y) - 360.0) < 12.5) | (np.abs(y) < 12.5), WHITE, GREEN)

    assert detect_lines(render(cam, field), cam, CANONICAL_CLASSES)["center_circle"] is None


def test_lsd_style_borders_use_the_same_pairing(cam):
    # The stripe's two borders as segments with white on their right: one line, where it projects.
    a, b = (550.0, -100.0), (550.0, 100.0)
    m = render(cam, lambda x, y: np.where(seg_dist(x, y, (550.0, -1500.0), (550.0, 1500.0)) < 12.5, WHITE, GREEN))
    near, _ = cam.project(np.array([[537.5, -100.0, 0], [537.5, 100.0, 0]]))
    far, _ = cam.project(np.array([[562.5, 100.0, 0], [562.5, -100.0, 0]]))

    def oriented(seg, other):
        d = seg[1] - seg[0]
        right = np.array([-d[1], d[0]])
        return seg if right @ (other.mean(0) - seg.mean(0)) > 0 else seg[::-1]

    borders = np.array([oriented(near, far).ravel(), oriented(far, near).ravel()], np.float32)
    d = detect_from_borders(m, cam, CANONICAL_CLASSES, borders)
    assert len(d["lines"]) == 1
    assert line_px_error(cam, d["lines"][0], a, b).max() < 0.5


def test_projected_width_is_the_geometry(cam):
    # Across the line at its middle, the 25 mm strip's two edges project exactly this far apart.
    c = core_camera(cam)
    p, _ = cam.project(np.array([[600.0, 0.0, 0.0]]))
    q, _ = cam.project(np.array([[600.0, 10.0, 0.0]]))
    t = (q[0] - p[0]) / np.hypot(*(q[0] - p[0]))
    w = _core.projected_line_width(c, float(p[0, 0]), float(p[0, 1]), float(t[0]), float(t[1]), 25.0)
    e, _ = cam.project(np.array([[587.5, 0.0, 0.0], [612.5, 0.0, 0.0]]))
    de = e[1] - e[0]
    expected = abs(t[0] * de[1] - t[1] * de[0])
    assert w == pytest.approx(expected, rel=0.02)


def test_parameters_by_name_and_bad_input(cam):
    p = default_params()
    assert p["line_width_mm"] == 25.0 and p["circle_radius_mm"] == 180.0
    with pytest.raises(ValueError, match="unknown line parameter"):
        detect_lines(np.zeros((160, 208), np.uint8), cam, CANONICAL_CLASSES, params={"no_such": 1})
    with pytest.raises(ValueError, match="H x W uint8"):
        detect_lines(np.zeros((160, 208), np.float32), cam, CANONICAL_CLASSES)
    with pytest.raises(ValueError, match="camera"):
        detect_lines(np.zeros((80, 104), np.uint8), cam, CANONICAL_CLASSES)
    det = _core.LineDetector(208, 160)
    with pytest.raises(ValueError, match="wrong size"):
        det.detect(np.zeros((80, 104), np.uint8), GREEN, WHITE, core_camera(cam))
    with pytest.raises(ValueError, match="outside 0..255"):
        det.detect(np.zeros((160, 208), np.uint8), 300, WHITE, core_camera(cam))


def test_class_names_and_overflow_reported(cam):
    assert line_classes(["unclassified", "unsaturated", "green"]) == (2, 1, 0)
    assert line_classes(["green"]) == (0, -1, -1)
    m = render(cam, lambda x, y: np.where(np.abs(np.hypot(x - 700, y) - 180) < 12.5, WHITE, GREEN))
    d = detect_lines(m, cam, CANONICAL_CLASSES, params={"max_points": 40}, stats=True)
    assert d["line_stats"]["overflow"] and "points" in d["line_stats"]["overflowed"]


def render_y(cam, lines, rng, contrast=90.0, carpet=80.0, noise=2.0, sub=5):
    """A Y plane: carpet plus `contrast` times each pixel's covered fraction of 25 mm ground strips
    (segments a-b), plus Gaussian noise; above the horizon dark."""
    H, W = cam.height, cam.width
    off = (np.arange(sub) + 0.5) / sub - 0.5
    v, u = np.mgrid[0:H, 0:W].astype(float)
    cover = np.zeros((H, W))
    for da in off:
        for db in off:
            uv = np.column_stack([(u + da).ravel(), (v + db).ravel()])
            g, hit = cam.ground_points(uv)
            on = np.zeros(len(uv), bool)
            for a, b in lines:
                on |= hit & (seg_dist(g[:, 0], g[:, 1], a, b) < 12.5)
            cover += on.reshape(H, W)
    y = carpet + contrast * cover / sub**2 + rng.normal(0, noise, (H, W))
    return np.clip(y, 0, 255).astype(np.uint8)


def test_a_line_too_thin_for_the_class_map_is_found_on_y(cam):
    # A near line the class map shows, and a far one projected under a pixel wide that it does not
    # (the colour table calls its mixed pixels green): with the frame's Y the far one is found too, where
    # it projects, and pure carpet noise gives nothing.
    near, far = ((550.0, -1500.0), (550.0, 1500.0)), ((1400.0, -1500.0), (1400.0, 1500.0))
    c = core_camera(cam)
    p, _ = cam.project(np.array([[1400.0, 0.0, 0.0], [1400.0, 100.0, 0.0]]))
    t = (p[1] - p[0]) / np.hypot(*(p[1] - p[0]))
    w = _core.projected_line_width(c, float(p[0, 0]), float(p[0, 1]), float(t[0]), float(t[1]), 25.0)
    assert 0.5 < w < 1.0  # the premise: a sub-pixel line
    m = render(cam, lambda x, y: np.where(seg_dist(x, y, *near) < 12.5, WHITE, GREEN))
    m = np.where(m == WHITE, WHITE, np.where(m == 0, 0, GREEN)).astype(np.uint8)
    rng = np.random.default_rng(5)
    yuv = np.zeros((cam.height, cam.width, 3), np.uint8)
    yuv[..., 0] = render_y(cam, [near, far], rng)
    alone = detect_lines(m, cam, CANONICAL_CLASSES)["lines"]
    assert len(alone) == 1 and line_px_error(cam, alone[0], *near).max() < 0.5
    both = detect_lines(m, cam, CANONICAL_CLASSES, frame=yuv, stats=True)
    assert both["line_stats"]["thin_candidates"] >= 1
    errs = sorted(line_px_error(cam, ln, *far).max() for ln in both["lines"])
    assert len(both["lines"]) == 2 and errs[0] < 0.7
    yuv[..., 0] = render_y(cam, [near], rng, noise=6.0)
    assert len(detect_lines(m, cam, CANONICAL_CLASSES, frame=yuv)["lines"]) == 1
    with pytest.raises(ValueError):
        detect_lines(m, cam, CANONICAL_CLASSES, frame=yuv[:80])


def test_a_near_piece_of_the_ring_bending_on_the_ground_is_no_line():
    # A rendered frame (the field renderer, its own label mask as the class map) looking down at the
    # centre circle from inside it: a stretch of the ring near the image edge is straight enough in the
    # image to pair as a line, but on the ground its middle bends by the ring's sagitta. With the bend
    # check it is dropped; the halfway line stays found either way.
    from cmdash_tools.evaluate.vision import line_match
    from cmdash_tools.model import load_field
    from cmdash_tools.synth.field import frame_rng, render_frame
    from cmdash_tools.synth.render import FieldRenderer

    cam = load_camera()
    _, mask, spec, truth, _ = render_frame(load_field(), cam, FieldRenderer(cam, 1), frame_rng(126, 58), None,
                                           math.radians(3.0))
    frame_cam = cam.with_pose(spec.T_robot_camera)
    cm = np.ascontiguousarray(mask, np.uint8)

    def split(params):
        d = detect_lines(cm, frame_cam, CANONICAL_CLASSES, params=params)
        hits = [dl for dl in d["lines"] if any(line_match(dl, tl) for tl in truth["lines"])]
        return len(hits), len(d["lines"]) - len(hits)

    assert split({"ring_bend_check": 0}) == (1, 1)
    assert split(None) == (1, 0)
