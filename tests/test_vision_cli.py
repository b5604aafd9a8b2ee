"""`cmdash detect` and `cmdash eval vision` end to end on a small rendered set, and on bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cmdash_tools.io.imageset import ImageSetWriter, load_imageset
from cmdash_tools.model import load_camera

from .conftest import run_cli

FRAMES = 8
SEED = 4


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("vision")
    s = root / "set"
    r = run_cli(["synth", "field", s, "--frames", FRAMES, "--seed", SEED, "--supersample", 1, "--no-distortion"])
    assert r.exit_code == 0, r.output
    t = root / "tables"
    r = run_cli(["train", "colortable", s, "-o", t, "--holdout", 0])
    assert r.exit_code == 0, r.output
    return root, s, t


def test_detect_with_masks_writes_detections(data, tmp_path):
    root, s, _ = data
    out = tmp_path / "det.json"
    r = run_cli(["detect", "--masks", s, "-o", out, "--json"])
    assert r.exit_code == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["frames"] == FRAMES and summary["source"] == "masks"
    doc = json.loads(out.read_text())
    assert doc["format"] == "cmdash-detections/1"
    ids = [f.id for f in load_imageset(s).frames]
    assert [f["id"] for f in doc["frames"]] == ids
    n_lines = 0
    for f in doc["frames"]:
        d = f["detections"]
        assert {"lines", "corners", "center_circle"} <= set(d)
        for ln in d["lines"]:
            assert np.asarray(ln["image"]).shape == (2, 2)
        n_lines += len(d["lines"])
    assert n_lines == summary["counts"]["lines"] > 0


def test_detect_with_tables_segments_on_the_core(data, tmp_path):
    _, s, t = data
    out = tmp_path / "det.json"
    r = run_cli(["detect", "--tables", t, s, "-o", out])
    assert r.exit_code == 0, r.stderr
    assert "frames (tables)" in r.stdout
    assert json.loads(out.read_text())["source"] == "tables"


def test_eval_vision_scores_against_truth_and_the_baseline(data, tmp_path):
    _, s, t = data
    rep = tmp_path / "rep"
    r = run_cli(["eval", "vision", "--tables", t, s, "-o", rep, "--baseline", "lsd", "--samples", 2, "--json"])
    assert r.exit_code == 0, r.stderr
    f = json.loads(r.stdout)
    assert f["frames"] == FRAMES
    for part in ("lines", "corners", "center_circle", "targets", "lines_by_width", "comparison_lsd", "speed"):
        assert part in f
    assert f["lines"]["true"] > 0 and 0 <= f["lines"]["precision"] <= 1
    assert f["speed"]["line_stage_ms_per_frame"] > 0 and f["speed"]["baseline_lsd_ms_per_frame"] > 0
    assert f["comparison_lsd"]["lines.precision"][0] == f["lines"]["precision"]
    for name in ("index.html", "report.json", "detections.json", "overlays.png"):
        assert (rep / name).is_file(), name
    assert len(list(rep.glob("overlay_*.png"))) == 2
    assert json.loads((rep / "report.json").read_text())["lines"]["true"] == f["lines"]["true"]


def test_eval_vision_summary_shows_the_targets_and_ratios(data, tmp_path):
    _, s, _ = data
    r = run_cli(["eval", "vision", "--masks", s, "-o", tmp_path / "rep", "--baseline", "lsd", "--samples", 0])
    assert r.exit_code == 0, r.stderr
    assert "lines.precision" in r.stdout and "target >= 0.95" in r.stdout
    assert "LSD baseline" in r.stdout and "faster" in r.stdout


def test_needs_tables_or_masks(data, tmp_path):
    _, s, t = data
    assert run_cli(["detect", s, "-o", tmp_path / "d.json"]).exit_code == 2
    assert run_cli(["eval", "vision", s, "-o", tmp_path / "r", "--masks", "--tables", t]).exit_code == 2


def _one_line_error(r, name):
    # Exit 1, one error line naming the file (progress lines may precede it), no traceback.
    assert r.exit_code == 1
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and str(name) in errors[0], r.stderr
    assert "Traceback" not in r.stderr


def test_refuses_to_overwrite_without_force(data, tmp_path):
    _, s, _ = data
    out = tmp_path / "d.json"
    out.write_text("keep")
    _one_line_error(run_cli(["detect", "--masks", s, "-o", out]), out)
    assert out.read_text() == "keep"
    assert run_cli(["detect", "--masks", s, "-o", out, "--force"]).exit_code == 0
    rep = tmp_path / "rep"
    rep.mkdir()
    _one_line_error(run_cli(["eval", "vision", "--masks", s, "-o", rep]), rep)


def test_bad_sets_and_bundles(data, tmp_path):
    root, s, t = data
    missing = tmp_path / "nope"
    _one_line_error(run_cli(["detect", "--masks", missing, "-o", tmp_path / "a.json"]), missing)
    assert not (tmp_path / "a.json").exists()
    # A bundle without a colour table.
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "manifest.json").write_text(json.dumps({"format": "cmdash-tables/1", "tables": {}}))
    r = run_cli(["detect", "--tables", empty, s, "-o", tmp_path / "b.json"])
    _one_line_error(r, empty)
    assert not (tmp_path / "b.json").exists()
    # A set without camera poses, and one without truth.
    cam = load_camera()
    img = np.zeros((cam.height, cam.width, 3), np.uint8)
    nopose = tmp_path / "nopose"
    with ImageSetWriter(nopose, kind="field", camera=cam.intrinsics_dict()) as w:
        w.add("000001", img, mask=np.zeros((cam.height, cam.width), np.uint8))
    _one_line_error(run_cli(["detect", "--masks", nopose, "-o", tmp_path / "c.json"]), nopose / "set.json")
    assert not (tmp_path / "c.json").exists()
    notruth = tmp_path / "notruth"
    with ImageSetWriter(notruth, kind="field", camera=cam.intrinsics_dict()) as w:
        w.add("000001", img, mask=np.zeros((cam.height, cam.width), np.uint8), camera_pose=np.eye(4))
    _one_line_error(run_cli(["eval", "vision", "--masks", notruth, "-o", tmp_path / "r"]), notruth / "set.json")
    assert not (tmp_path / "r").exists()
    # --masks on a set that has none.
    nomask = tmp_path / "nomask"
    with ImageSetWriter(nomask, kind="field", camera=cam.intrinsics_dict()) as w:
        w.add("000001", img, camera_pose=np.eye(4))
    _one_line_error(run_cli(["detect", "--masks", nomask, "-o", tmp_path / "e.json"]), nomask / "set.json")
