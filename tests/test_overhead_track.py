"""Overhead camera: robots and ball tracked on rendered sequences, and warm-up truth from the tracks."""

import math

import cv2
import numpy as np
import pytest

from cmdash_tools.io.warmup import Run, Warmup, parse_warmup
from cmdash_tools.overhead.align import align_auto
from cmdash_tools.overhead.images import Frame
from cmdash_tools.overhead.intrinsics import Intrinsics
from cmdash_tools.overhead.track import TrackerParams, detect_frame, robot_truth, score_tracks, track_frames
from cmdash_tools.synth.overhead import (OverheadRenderer, RobotState, SceneState, keep_on_field,
                                         random_overhead_camera, simulate, warmup_states)


def _sequence(tmp_path, model, seed, n, width=480, height=360, states=None):
    rng = np.random.default_rng(seed)
    cam = random_overhead_camera(rng, model, width, height)
    rend = OverheadRenderer(cam, ss=2, seed=seed)
    states = states if states is not None else [(None, k / 10, s) for k, s in enumerate(simulate(rng, n, 10.0, 4))]
    frames = []
    for k, (run, t, st) in enumerate(states):
        p = tmp_path / f"{k:04d}.png"
        cv2.imwrite(str(p), rend.render(st)[..., ::-1])
        frames.append(Frame(p, t, run, st.truth()))
    intr = Intrinsics(cam.lens, cam.lens.undistorted_matrix(1.0))
    al = align_auto(intr, cv2.imread(str(frames[0].image)))
    return cam, al, frames


@pytest.mark.parametrize("model,seed", [("standard", 21), ("fisheye", 22)])
def test_robots_and_ball_on_a_rendered_sequence(tmp_path, model, seed):
    _, al, frames = _sequence(tmp_path, model, seed, 6)
    tracks = track_frames(frames, al)
    s = score_tracks(tracks, frames)
    assert s["robots_missed"] == 0 and s["balls_missed"] == 0
    assert s["robot_mm"]["median"] < 20.0
    assert s["ball_mm"]["median"] < 15.0
    assert s["heading_rad"]["n"] >= 0.9 * s["robot_mm"]["n"] and s["heading_rad"]["median"] < math.radians(6)
    # ids hold from frame to frame: four robots, four tracks, each seen in every frame
    assert len(tracks["tracks"]) == 4 and all(t["frames"] == len(frames) for t in tracks["tracks"].values())


def test_parallax_matters(tmp_path):
    """Mapping the robots' backs as if they lay on the carpet puts them far out: the height is used."""
    _, al, frames = _sequence(tmp_path, "standard", 23, 2)
    good = score_tracks(track_frames(frames, al), frames)["robot_mm"]["median"]
    flat = score_tracks(track_frames(frames, al, TrackerParams(robot_height=0.0)), frames)["robot_mm"]["median"]
    assert good < 20.0 and flat > 2 * good + 20.0


def test_no_ball_is_reported_when_there_is_none(tmp_path):
    states = [(None, k / 10, SceneState([RobotState("red_1", "red", -800.0 + 60 * k, 300.0, 0.4 + 0.2 * k)], None))
              for k in range(3)]
    _, al, frames = _sequence(tmp_path, "standard", 24, 0, states=states)
    tracks = track_frames(frames, al)
    assert all(f["ball"] is None for f in tracks["frames"])
    assert score_tracks(tracks, frames)["robot_mm"]["median"] < 20.0


def test_warmup_truth_from_tracks(tmp_path):
    """A translate and a rotate run filmed from above: the tracked truth follows the true path."""
    t = np.arange(0, 2.01, 0.25)
    walk = np.column_stack([t, 2000 + 400 * t, 1500 - 100 * t, np.full(len(t), 0.1)])   # leaves the field
    turn = np.column_stack([t, np.full(len(t), -600.0), np.full(len(t), 200.0), 1.2 * t - 1.0])
    wu = Warmup("test walk", [Run(0, "translate", np.array([400.0, 0, 0]), np.array([800.0, 0, 0]), 2.0, walk),
                              Run(1, "rotate", np.array([0, 0, 1.2]), np.array([0, 0, 2.4]), 2.0, turn)])
    moved = keep_on_field(wu)
    assert moved.runs[0].truth[:, 1].max() <= 2400.0 + 1e-9
    states = warmup_states(moved, 4.0)
    _, al, frames = _sequence(tmp_path, "standard", 25, 0, states=states)
    tracks = track_frames(frames, al)
    for k, run in enumerate(moved.runs):
        rid, rows = robot_truth(tracks, run=k)
        assert len(rows) == len([s for s in states if s[0] == k])
        x = np.interp(rows[:, 0], run.truth[:, 0], run.truth[:, 1])
        y = np.interp(rows[:, 0], run.truth[:, 0], run.truth[:, 2])
        th = np.interp(rows[:, 0], run.truth[:, 0], run.truth[:, 3])
        assert np.median(np.hypot(rows[:, 1] - x, rows[:, 2] - y)) < 20.0
        assert np.median(np.abs((rows[:, 3] - th + np.pi) % (2 * np.pi) - np.pi)) < math.radians(5)
        run.truth = rows
    parse_warmup(moved.to_json())  # still a valid cmdash-warmup/1


def test_detect_frame_on_a_blank_image_finds_nothing(tmp_path):
    _, al, _ = _sequence(tmp_path, "standard", 26, 1)
    robots, ball = detect_frame(np.full((360, 480, 3), 100, np.uint8), al, TrackerParams())
    assert robots == [] and ball is None
