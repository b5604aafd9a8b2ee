"""The overhead commands end to end on a small rendered set, and every bad input."""

import json
import shutil

import cv2
import numpy as np
import pytest

from .conftest import run_cli


@pytest.fixture(scope="module")
def synth_set(tmp_path_factory):
    d = tmp_path_factory.mktemp("ovh") / "set"
    res = run_cli(["synth", "overhead", d, "--frames", 3, "--boards", 8, "--width", 480, "--height", 360,
                   "--seed", 7, "--json"])
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["frames"] == 3 and len(list((d / "boards").glob("*.png"))) == 8
    return d


@pytest.fixture(scope="module")
def calibrated(synth_set):
    out = synth_set / "overhead.json"
    res = run_cli(["calibrate", "overhead", synth_set / "boards", "--board", synth_set / "board.json", "-o", out,
                   "--json"])
    assert res.exit_code == 0, res.stderr
    return out, json.loads(res.stdout)


def _load(p):
    return json.loads(p.read_text())


def _field_error(align_json, truth_json):
    """Median error (mm) of a field grid mapped from the image through ALIGN.json, against the truth."""
    from cmdash_tools.overhead.align import load_alignment
    from cmdash_tools.overhead.intrinsics import intrinsics_from_dict
    from cmdash_tools.synth.overhead import OverheadCamera

    t = _load(truth_json)
    cam = OverheadCamera(intrinsics_from_dict(t["intrinsics"]).lens, np.asarray(t["T_field_camera"]))
    g = np.mgrid[-2700:2701:300, -1800:1801:300].reshape(2, -1).T.astype(float)
    uv = cam.project(np.column_stack([g, np.zeros(len(g))]))
    return float(np.median(np.linalg.norm(load_alignment(align_json).image_to_field(uv) - g, axis=1)))


def test_calibrate_recovers_the_camera(synth_set, calibrated):
    out, s = calibrated
    truth = _load(synth_set / "intrinsics_truth.json")
    K, Kt = np.asarray(s["camera_matrix"]), np.asarray(truth["camera_matrix"])
    for i, j in ((0, 0), (1, 1), (0, 2), (1, 2)):
        assert abs(K[i, j] - Kt[i, j]) / Kt[i, j] < 0.005
    assert s["rms_px"] < 0.3 and s["views_used"] >= 5
    doc = _load(out)
    assert doc["format"] == "cmdash-overhead-intrinsics/1" and doc["image_size"] == [480, 360]
    assert len(doc["views"]) == 8 and all("rms_px" in v for v in doc["views"])
    rep = out.with_name("overhead_report")
    assert (rep / "index.html").is_file() and (rep / "view_undistorted.png").is_file()


def test_align_track_overlay_end_to_end(synth_set, calibrated, tmp_path):
    intr, _ = calibrated
    a_pts, a_auto = tmp_path / "a_pts.json", tmp_path / "a_auto.json"
    res = run_cli(["overhead", "align", "--intrinsics", intr, "--points", synth_set / "points.json", "-o", a_pts,
                   "--json"])
    assert res.exit_code == 0, res.stderr
    assert len(json.loads(res.stdout)["residuals_mm"]) == 16
    res = run_cli(["overhead", "align", "--intrinsics", intr, "--auto", synth_set / "frames", "-o", a_auto,
                   "--json"])
    assert res.exit_code == 0, res.stderr
    for a in (a_pts, a_auto):
        assert _field_error(a, synth_set / "truth.json") < 10.0
    tracks = tmp_path / "tracks.json"
    truth_out = tmp_path / "truth.json"
    res = run_cli(["overhead", "track", synth_set / "frames", "--align", a_auto, "-o", tracks, "--truth-out",
                   truth_out, "--json"])
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["errors"]["robot_mm"]["median"] < 20.0 and s["errors"]["ball_mm"]["median"] < 15.0
    doc = _load(tracks)
    assert doc["format"] == "cmdash-tracks/1" and len(doc["frames"]) == 3
    rows = _load(truth_out)
    assert len(rows) >= 2 and all(len(r) == 4 for r in rows)
    out = tmp_path / "overlay"
    res = run_cli(["overhead", "overlay", synth_set / "frames", "--align", a_auto, "--estimates",
                   synth_set / "estimates.json", "-o", out, "--json"])
    assert res.exit_code == 0, res.stderr
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) == 3
    img = cv2.imread(str(pngs[0]))
    assert img.shape == (360, 480, 3)
    # the estimate's ellipse is drawn in cyan (B=255, G=255, R=0)
    assert ((img[..., 0] > 200) & (img[..., 1] > 200) & (img[..., 2] < 60)).sum() > 20
    res = run_cli(["overhead", "overlay", synth_set / "frames", "--align", a_auto, "--estimates",
                   synth_set / "estimates.json", "-o", out])
    assert res.exit_code == 1 and "already exists" in res.stderr


def test_demo_overlay_function(tmp_path):
    from cmdash_tools.overhead.demo import overlay_demo

    r = overlay_demo(tmp_path / "o.png", seed=3, width=320, height=240)
    assert (tmp_path / "o.png").is_file() and r["rgb"].shape == (240, 320, 3)
    assert r["align_median_mm"] < 10.0 and r["robot_error_mm"] < 30.0


# ----------------------------------------------------------------------------- bad input

def _one_line_error(res, name):
    assert res.exit_code == 1, (res.exit_code, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not ln.startswith(("detecting", "tracking",
                                                                                        "overlay"))]
    assert len(lines) == 1 and str(name) in lines[0] and "Traceback" not in res.stderr, res.stderr


def test_no_board_in_any_image(tmp_path, synth_set):
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    for k in range(3):
        cv2.imwrite(str(imgs / f"{k}.png"), np.full((120, 160, 3), 60 + 40 * k, np.uint8))
    out = tmp_path / "o.json"
    res = run_cli(["calibrate", "overhead", imgs, "--board", synth_set / "board.json", "-o", out])
    _one_line_error(res, imgs)
    assert "not found in any" in res.stderr and not out.exists() and not (tmp_path / "o_report").exists()


def test_images_of_different_sizes(tmp_path, synth_set):
    imgs = tmp_path / "imgs"
    shutil.copytree(synth_set / "boards", imgs)
    odd = imgs / "board_999.png"
    cv2.imwrite(str(odd), np.zeros((200, 300, 3), np.uint8))
    out = tmp_path / "o.json"
    res = run_cli(["calibrate", "overhead", imgs, "--board", synth_set / "board.json", "-o", out])
    _one_line_error(res, odd)
    assert not out.exists()


def test_bad_board_file(tmp_path, synth_set):
    b = tmp_path / "b.json"
    b.write_text('{"type": "chessboard", "inner_corners": [9], "square_mm": 25}')
    res = run_cli(["calibrate", "overhead", synth_set / "boards", "--board", b, "-o", tmp_path / "o.json"])
    _one_line_error(res, b)


@pytest.mark.parametrize("points,msg", [
    ({"image_points": [[1, 2], [30, 4], [5, 60]], "field_points": [[0, 0], [100, 0], [0, 100]]}, "at least four"),
    ({"image_points": [[1, 2], [30, 4], [5, 60], [70, 80]],
      "field_points": [[0, 0], [1000, 0], [2000, 0], [2700, 0]]}, "one line"),
    ({"image_points": [[1, 2], [30, 4]], "field_points": [[0, 0], [1000, 0], [2000, 0]]}, "field points"),
])
def test_bad_points(tmp_path, calibrated, points, msg):
    intr, _ = calibrated
    p = tmp_path / "points.json"
    p.write_text(json.dumps(points))
    out = tmp_path / "a.json"
    res = run_cli(["overhead", "align", "--intrinsics", intr, "--points", p, "-o", out])
    _one_line_error(res, p)
    assert msg in res.stderr and not out.exists()


def test_frames_of_another_size_than_the_alignment(tmp_path, synth_set, calibrated):
    intr, _ = calibrated
    a = tmp_path / "a.json"
    assert run_cli(["overhead", "align", "--intrinsics", intr, "--points", synth_set / "points.json",
                    "-o", a]).exit_code == 0
    frames = tmp_path / "frames"
    frames.mkdir()
    small = frames / "x.png"
    cv2.imwrite(str(small), np.zeros((240, 320, 3), np.uint8))
    out = tmp_path / "t.json"
    res = run_cli(["overhead", "track", frames, "--align", a, "-o", out])
    _one_line_error(res, small)
    assert not out.exists()
    res = run_cli(["overhead", "overlay", frames, "--align", a, "--estimates", synth_set / "estimates.json",
                   "-o", tmp_path / "ov"])
    _one_line_error(res, synth_set / "estimates.json")
    assert not (tmp_path / "ov").exists()


def test_auto_alignment_of_a_non_field_image(tmp_path, calibrated):
    intr, _ = calibrated
    img = tmp_path / "grey.png"
    cv2.imwrite(str(img), np.full((360, 480, 3), 128, np.uint8))
    res = run_cli(["overhead", "align", "--intrinsics", intr, "--auto", img, "-o", tmp_path / "a.json"])
    _one_line_error(res, img)
