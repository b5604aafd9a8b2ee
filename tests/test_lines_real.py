"""Line vision on the real ERS-7 frames from Tekkotsu (tests/data/tekkotsu): carpet, coloured tape,
white and striped objects and box edges, but no field lines. Segmented with the imported real
threshold map, the detector must report no field line and no centre circle, for any plausible pose of
the camera (the frames carry none): the green-side, interior and length checks hold on real pixels, and
so do the thin-line checks on the frames' own Y channel (real sensor noise and carpet texture).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cmdash_tools.colortable.segment import segmenter_for
from cmdash_tools.detect.frame import detect_robots, robot_boxes, robots_available
from cmdash_tools.detect.lines import detect_lines
from cmdash_tools.io.imageset import read_png
from cmdash_tools.model import camera_pose, load_camera

from .conftest import TEKKOTSU, run_cli


@pytest.fixture(scope="module")
def real_maps(tmp_path_factory):
    out = tmp_path_factory.mktemp("tk") / "tables"
    r = run_cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", out])
    assert r.exit_code == 0, r.output
    seg, info, _ = segmenter_for(out, 208, 160)
    maps, frames = [], []
    for k in range(1, 6):
        yuv = read_png(Path(TEKKOTSU / f"test{k}.png"), 3)
        seg.process(yuv)
        maps.append(np.array(seg.class_map()))
        frames.append(np.ascontiguousarray(yuv))
    return maps, info.canonical, frames


def test_real_frames_have_carpet_and_white(real_maps):
    # The test means something only if the frames hold both classes the checks are about.
    maps, classes, _ = real_maps
    green, white = classes.index("green"), classes.index("white")
    assert all((m == white).mean() > 0.05 for m in maps)
    assert sum((m == green).mean() > 0.05 for m in maps) >= 3


@pytest.mark.parametrize("height", [150.0, 220.0, 300.0])
@pytest.mark.parametrize("tilt", [0.2, 0.5, 0.8, 1.2])
def test_no_field_lines_and_no_circle_on_real_frames(real_maps, height, tilt):
    maps, classes, frames = real_maps
    for roll in (-0.08, 0.0, 0.08):
        cam = load_camera(T_robot_camera=camera_pose(height, tilt, roll=roll, x=120.0))
        for k, (m, yuv) in enumerate(zip(maps, frames), 1):
            # Robots' boxes change what the stage measures the paint's brightness on (and where lines are
            # cut): whatever robots the robot stage finds, and either half of the frame taken as one.
            boxes = [None, np.array([[0, 0, 103, 159]], np.int32), np.array([[104, 0, 207, 159]], np.int32)]
            if robots_available():
                boxes.append(robot_boxes(detect_robots(m, cam, classes)))
            for frame in (None, yuv):  # the class map alone, and with the thin-line path on Y
                for occ in boxes:
                    d = detect_lines(m, cam, classes, frame=frame, occluders=occ)
                    where = f"test{k}.png, height {height}, tilt {tilt}, roll {roll}, Y {frame is not None}, boxes {occ}"
                    assert d["lines"] == [], where
                    assert d["center_circle"] is None, where
