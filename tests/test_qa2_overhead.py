"""QA (qa2): the overhead commands on boards and field views made independently of `synth overhead`
(tests/independent_overhead.py: 800 x 600, non-square pixels, off-centre principal point, strong barrel
distortion with tangential terms), and their bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from cmdash_tools.cli import main
from cmdash_tools.overhead.align import load_alignment

from . import independent_overhead as O


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def cal(tmp_path_factory):
    O.SS = 2          # 2 x 2 supersampling keeps the rendering fast; edges are still antialiased
    d = tmp_path_factory.mktemp("qa2_overhead")
    O.write_boards(d / "cb", "chessboard", 6, seed=3)
    res = invoke("calibrate", "overhead", "--board", d / "cb" / "board.json", d / "cb" / "images",
                 "-o", d / "overhead.json", "--no-report", "--json")
    assert res.exit_code == 0, res.stderr
    return d, json.loads(res.stdout)


def test_calibration_recovers_an_independent_lens(cal):
    _, s = cal
    K = np.array(s["camera_matrix"])
    for (i, j) in ((0, 0), (1, 1), (0, 2), (1, 2)):
        assert abs(K[i, j] / O.K[i, j] - 1) < 0.005, (i, j, K, O.K)
    assert s["rms_px"] < 0.3 and s["views_used"] == 6


def _held_out_error(align_path, cam, seed=0):
    al = load_alignment(align_path)
    rng = np.random.default_rng(seed)
    fp = np.column_stack([rng.uniform(-2700, 2700, 300), rng.uniform(-1800, 1800, 300)])
    uv = O.field_to_raw(cam, fp)
    W, H = O.SIZE
    m = (uv[:, 0] > 0) & (uv[:, 0] < W - 1) & (uv[:, 1] > 0) & (uv[:, 1] < H - 1)
    return np.linalg.norm(al.image_to_field(uv[m]) - fp[m], axis=1)


def test_align_points_on_a_chosen_camera(cal, tmp_path):
    d, _ = cal
    cam = O.overhead_camera(0.4, 3300.0, centre=(150.0, -80.0), tilt=(0.06, -0.04))
    rng = np.random.default_rng(1)
    fp = np.column_stack([rng.uniform(-2000, 2000, 14), rng.uniform(-1300, 1300, 14)])
    uv = O.field_to_raw(cam, fp) + rng.normal(0, 0.5, (14, 2))
    uv[0] += (40.0, -25.0)                                    # one wrong click for RANSAC to drop
    (tmp_path / "p.json").write_text(json.dumps({"image_points": uv.tolist(), "field_points": fp.tolist()}))
    res = invoke("overhead", "align", "--intrinsics", d / "overhead.json", "--points", tmp_path / "p.json",
                 "-o", tmp_path / "a.json", "--json")
    assert res.exit_code == 0, res.stderr
    s = json.loads(res.stdout)
    assert s["inliers"] == 13
    assert np.median(_held_out_error(tmp_path / "a.json", cam)) < 10.0


def test_align_auto_and_a_cut_off_field(cal, tmp_path):
    d, _ = cal
    cam = O.overhead_camera(0.05, 4600.0)
    cv2.imwrite(str(tmp_path / "full.png"), O.render_field(cam))
    res = invoke("overhead", "align", "--intrinsics", d / "overhead.json", "--auto", tmp_path / "full.png",
                 "-o", tmp_path / "a.json", "--json")
    assert res.exit_code == 0, res.stderr
    assert np.median(_held_out_error(tmp_path / "a.json", cam)) < 10.0
    # Turned so that one end of the field is out of view: the carpet's outline misleads the first
    # guess; the fit used to sit on a few real lines and report a sub-mm residual, 260 mm wrong.
    cut = O.overhead_camera(-1.2, 4800.0)
    cv2.imwrite(str(tmp_path / "cut.png"), O.render_field(cut))
    res = invoke("overhead", "align", "--intrinsics", d / "overhead.json", "--auto", tmp_path / "cut.png",
                 "-o", tmp_path / "b.json", "--json")
    assert res.exit_code == 1 and res.stdout == "" and not (tmp_path / "b.json").exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "cut.png") in lines[0] and "--points" in lines[0]


def test_corrupt_board_image_is_one_line(cal, tmp_path):
    d, _ = cal
    shutil.copytree(d / "cb" / "images", tmp_path / "imgs")
    bad = tmp_path / "imgs" / "view_02.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 30)
    # a subprocess, so that what OpenCV's decoder logs on the real stderr is seen too
    res = subprocess.run([sys.executable, "-c", "from cmdash_tools.cli import main; main()", "calibrate", "overhead", "--board",
                          str(d / "cb" / "board.json"), str(tmp_path / "imgs"), "-o", str(tmp_path / "o.json"),
                          "--json"], capture_output=True, text=True)
    assert res.returncode == 1 and res.stdout == ""
    lines = [ln for ln in res.stderr.strip().splitlines() if not ln.startswith("detecting board")]  # progress first
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(bad) in lines[0], res.stderr
    assert not (tmp_path / "o.json").exists() and not (tmp_path / "o_report").exists()
