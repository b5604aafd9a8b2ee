"""Overhead camera: lens model, board detection and intrinsic calibration against known truth."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from cmdash_tools.overhead.board import board_from_dict, load_board
from cmdash_tools.overhead.intrinsics import (calibrate_folder, calibrate_views, detect_views, opencv_reference_rms,
                                              project_board)
from cmdash_tools.overhead.lens import Lens
from cmdash_tools.synth.overhead import DEFAULT_BOARDS, BoardRenderer, random_lens

REAL = Path(__file__).parent / "data" / "overhead" / "opencv_left"


@pytest.mark.parametrize("model,dist", [("standard", [-0.2, 0.03, 1e-3, -8e-4, -0.01]),
                                        ("standard", [-0.2, 0.03, 1e-3, -8e-4, 0.01, 0.02, 0.004, 0.001]),
                                        ("fisheye", [0.05, -0.01, 0.002, -5e-4])])
def test_lens_matches_opencv_both_ways(model, dist):
    K = np.array([[330.0, 0, 321.3], [0, 331.0, 238.7], [0, 0, 1]])
    L = Lens(model, 640, 480, K, dist)
    # within the range where the distortion is one to one
    P = np.random.default_rng(0).uniform([-900, -700, 1000], [900, 700, 3000], (500, 3))
    if model == "standard":
        ref, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, np.array(dist))
    else:
        ref, _ = cv2.fisheye.projectPoints(P.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, np.array(dist))
    uv = L.project(P)
    assert np.abs(uv - ref.reshape(-1, 2)).max() < 1e-8
    assert np.abs(L.pixels_to_normalized(uv) - P[:, :2] / P[:, 2:]).max() < 1e-10


def _render_boards(tmp_path, model, board_type, n, width, height, seed):
    rng = np.random.default_rng(seed)
    lens = random_lens(rng, model, width, height)
    board = board_from_dict(DEFAULT_BOARDS[board_type])
    br = BoardRenderer(lens, board, seed=seed, ss=3)
    poses = []
    for k in range(n):
        R, t = br.random_pose()
        cv2.imwrite(str(tmp_path / f"b{k:02d}.png"), br.render(R, t)[..., ::-1])
        poses.append((R, t))
    return lens, board, poses


def _check_intrinsics(truth: Lens, got: Lens, tol=0.005):
    for (i, j) in ((0, 0), (1, 1), (0, 2), (1, 2)):
        assert abs(got.K[i, j] - truth.K[i, j]) / truth.K[i, j] < tol, (i, j, got.K[i, j], truth.K[i, j])


@pytest.mark.parametrize("model,board_type,seed", [("standard", "chessboard", 3), ("fisheye", "chessboard", 4),
                                                   ("standard", "charuco", 5)])
def test_rendered_boards_recover_the_known_camera(tmp_path, model, board_type, seed):
    lens, board, poses = _render_boards(tmp_path, model, board_type, 9, 480, 360, seed)
    intr = calibrate_folder(board, tmp_path, model)
    used = [v for v in intr.views if v.found]
    assert len(used) >= 6
    assert intr.rms_px < 0.3
    _check_intrinsics(lens, intr.lens)
    # the detections themselves are sub-pixel true (up to the board's own symmetry)
    errs = []
    for v in used:
        k = int(v.image[1:3])
        R, t = poses[k]
        rv, _ = cv2.Rodrigues(R)
        truth = project_board(lens, v.detection.object_points, rv.ravel(), t)
        e = np.linalg.norm(truth - v.detection.image_points, axis=1)
        flipped = np.linalg.norm(truth[::-1] - v.detection.image_points, axis=1)
        errs.append(np.minimum(e, flipped) if board_type == "chessboard" else e)
    assert np.median(np.concatenate(errs)) < 0.1


def test_undistorted_view_is_a_pinhole(tmp_path):
    rng = np.random.default_rng(1)
    lens = random_lens(rng, "standard", 320, 240)
    K_u = lens.undistorted_matrix(1.0)
    P = rng.uniform([-500, -400, 800], [500, 400, 1500], (50, 3))
    und = lens.raw_to_undistorted(lens.project(P), K_u)
    pin = (P[:, :2] / P[:, 2:]) * [K_u[0, 0], K_u[1, 1]] + K_u[:2, 2]
    assert np.abs(und - pin).max() < 1e-8
    mx, my = lens.undistort_maps(K_u)
    raw = lens.undistorted_to_raw(und, K_u)
    i = np.clip(np.round(und).astype(int), 0, [319, 239])
    assert np.abs(np.column_stack([mx[i[:, 1], i[:, 0]], my[i[:, 1], i[:, 0]]]) - raw).max() < 2.0


def test_real_opencv_images_reach_opencv_own_rms():
    board = load_board(REAL / "board.json")
    views, size = detect_views(board, REAL)
    assert size == (640, 480) and sum(v.found for v in views) >= 10
    intr = calibrate_views(views, size, "standard", 1.0, board, REAL)
    ref = opencv_reference_rms(views, size)
    assert abs(intr.rms_px - ref) / ref < 0.01
    assert intr.rms_px < 0.3


def test_views_without_a_board_are_listed_not_fatal(tmp_path):
    lens, board, _ = _render_boards(tmp_path, "standard", "chessboard", 6, 320, 240, 8)
    cv2.imwrite(str(tmp_path / "zz_blank.png"), np.full((240, 320, 3), 120, np.uint8))
    views, size = detect_views(board, tmp_path)
    blank = [v for v in views if v.image == "zz_blank.png"][0]
    assert not blank.found
    if sum(v.found for v in views) >= 3:
        intr = calibrate_views(views, size, "standard", 1.0, board, tmp_path)
        assert "zz_blank.png" in intr.to_json()["not_found"]
