"""The validation layer (io/schema.py) and the issue-20 rough edges: one line naming file, key and value."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from cmdash_tools.cli import main
from cmdash_tools.errors import DataError
from cmdash_tools.io import schema as S

from . import independent_data as D
from . import independent_warmup as W
from .conftest import TEKKOTSU

TM, COL = TEKKOTSU / "7general.tm", TEKKOTSU / "default.col"


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_error(res) -> str:
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit), (res.stderr, res.exception)
    errors = [ln for ln in res.stderr.strip().splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in res.stderr, res.stderr
    return errors[0]


@pytest.mark.parametrize("doc,key,value", [
    ({"lines": 5}, "frames/0/truth/lines", "5"),
    ({"robots": True}, "frames/0/truth/robots", "True"),
    ({"ball": {"image": [1, 2], "radius_px": "big"}}, "frames/0/truth/ball/radius_px", "'big'"),
    ({"lines": [{"image": [[1, 2], [1e308, 3]]}]}, "frames/0/truth/lines/0/image/1/0", "1e+308"),
    ({"ball": {"image": [1, float("nan")]}}, "frames/0/truth/ball/image/1", "nan"),
    ({"corners": [{"type": "Y", "image": [1, 2]}]}, "frames/0/truth/corners/0/type", "'Y'"),
])
def test_a_bad_value_is_named_by_file_key_and_value(doc, key, value):
    with pytest.raises(DataError) as e:
        S.validate(doc, S.ITEMS, "set.json", "frames/0/truth")
    msg = str(e.value)
    assert msg.startswith(f"set.json: {key}: ") and value in msg and "\n" not in msg, msg


def test_detections_refuse_reversed_boxes_and_nan(tmp_path):
    from cmdash_tools.io.detections import read_detections

    def doc(det):
        p = tmp_path / "d.json"
        p.write_text(json.dumps({"format": "cmdash-detections/1", "set": "x", "frames": [{"id": "a", "detections": det}]}))
        return p
    with pytest.raises(DataError, match="robots/0/bbox.*u1 < u0"):
        read_detections(doc({"robots": [{"bbox": [30, 2, 10, 40]}]}))
    with pytest.raises(DataError, match="frames/0/detections/ball/image/0: not a finite number"):
        read_detections(doc({"ball": {"image": [math.nan, 1]}}))
    assert read_detections(doc({"robots": [{"bbox": [3, 2, 10, 40], "team": "red"}]}))["a"]["robots"]


def test_overhead_frames_refuse_a_nan_time(tmp_path):
    import cv2

    from cmdash_tools.overhead.images import load_frames

    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((4, 4, 3), np.uint8))
    (tmp_path / "frames.json").write_text('{"format": "cmdash-overhead-frames/1", "frames": [{"image": "a.png", "t": NaN}]}')
    with pytest.raises(DataError, match="frames/0/t: not a finite number"):
        load_frames(tmp_path)


def test_inspect_a_table_beside_a_broken_manifest_still_reads_the_table(tmp_path):
    res = invoke(["tables", "import", TM, "--colors", COL, "-o", tmp_path / "T"])
    assert res.exit_code == 0, res.stderr
    for manifest in (b"[1]", b"\x00\xff\xfe binary"):
        (tmp_path / "T" / "manifest.json").write_bytes(manifest)
        res = invoke(["tables", "inspect", tmp_path / "T" / "colortable.cmt"])
        assert res.exit_code == 0 and "no provenance" in res.stdout, (res.stdout, res.stderr)


def test_export_to_tm_of_a_table_tekkotsu_cannot_load_is_an_error(tmp_path):
    D.field_set(tmp_path / "field", 3)
    assert invoke(["train", "colortable", tmp_path / "field", "-o", tmp_path / "T"]).exit_code == 0
    msg = one_error(invoke(["tables", "export", tmp_path / "T", "--to", "tm", "-o", tmp_path / "x.tm"]))
    assert "32x64x64" in msg and "--resolution 16x64x64" in msg and not (tmp_path / "x.tm").exists()
    res = invoke(["tables", "export", tmp_path / "T", "--to", "tm", "-o", tmp_path / "x.tm", "--resolution", "16x64x64"])
    assert res.exit_code == 0 and (tmp_path / "x.tm").is_file(), res.stderr


def test_fit_odometry_on_a_robot_that_never_moves_is_an_error(tmp_path):
    W.write(tmp_path / "w.json", seed=1)
    doc = json.loads((tmp_path / "w.json").read_text())
    for run in doc["runs"]:
        run["truth"] = [[t, 0.0, 0.0, 0.0] for t, *_ in run["truth"]]
    (tmp_path / "still.json").write_text(json.dumps(doc))
    msg = one_error(invoke(["fit", "odometry", tmp_path / "still.json", "-o", tmp_path / "T"]))
    assert "still.json" in msg and not (tmp_path / "T").exists()


def test_bench_help_lists_the_suites():
    res = invoke(["bench", "--help"])
    assert res.exit_code == 0 and "correction" in res.stdout and "segmentation" in res.stdout


def test_calibrate_color_prints_short_coefficients(tmp_path):
    D.uniform_set(tmp_path / "uni", 8, seed=7)
    res = invoke(["calibrate", "color", tmp_path / "uni", "-o", tmp_path / "T"])
    assert res.exit_code == 0, res.stderr
    coeff_lines = [ln for ln in res.stdout.splitlines() if "radial [" in ln]
    assert coeff_lines and all(len(tok.strip("[],")) <= 11 for ln in coeff_lines
                               for tok in ln.split("radial ")[1].split())


# --- a set corrected by `cmdash correct` is not corrected again; one synthetic camera by default

@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("cameras")
    for args in (["synth", "uniform", d / "U", "--frames", "9", "--json"],
                 ["synth", "field", d / "F", "--frames", "2", "--supersample", "1", "--json"],
                 ["synth", "field", d / "F3", "--frames", "1", "--supersample", "1", "--camera-seed", "3"],
                 ["calibrate", "color", d / "U", "-o", d / "T"],
                 ["train", "colortable", d / "F", "--tables", d / "T", "-o", d / "T", "--holdout", "0"],
                 ["correct", "--tables", d / "T", d / "F", "-o", d / "C"]):
        res = invoke(args)
        assert res.exit_code == 0, (args, res.stderr)
    return d


def test_every_renderer_uses_the_same_camera_by_default(synthetic):
    from cmdash_tools.chroma.sidecar import synthetic_camera
    from cmdash_tools.cli.common import CAMERA_SEED

    metas = [json.loads((synthetic / n / "set.json").read_text()) for n in ("U", "F", "F3")]
    assert [synthetic_camera(m) for m in metas] == [CAMERA_SEED, CAMERA_SEED, 3]
    u = json.loads((synthetic / "U.distortion.json").read_text())["coefficients"]
    f = json.loads((synthetic / "F.distortion.json").read_text())["coefficients"]
    assert u == f


def test_tables_of_one_camera_on_another_cameras_set_warn(synthetic, tmp_path):
    res = invoke(["correct", "--tables", synthetic / "T", synthetic / "F3", "-o", tmp_path / "C3"])
    assert res.exit_code == 0 and "fitted on synthetic camera 7" in res.stderr and "camera 3" in res.stderr
    res = invoke(["correct", "--tables", synthetic / "T", synthetic / "F", "-o", tmp_path / "C7"])
    assert res.exit_code == 0 and "warning" not in res.stderr


def test_synth_run_uses_the_shared_camera_and_its_tables_warn_on_another(synthetic, tmp_path):
    """`synth run` renders camera CAMERA_SEED by default (the distortion of `synth field`'s default set);
    tables fitted on camera 7 used on a run of camera 3 warn, in localize and log as in correct."""
    from cmdash_tools.chroma.sidecar import synthetic_camera
    from cmdash_tools.cli.common import CAMERA_SEED

    short = ["--seconds", "1", "--rate", "5", "--supersample", "1", "--json"]
    for name, extra in (("R", []), ("R3", ["--camera-seed", "3"])):
        res = invoke(["synth", "run", tmp_path / name, *short, *extra])
        assert res.exit_code == 0, res.stderr
    meta = json.loads((tmp_path / "R" / "set.json").read_text())
    assert synthetic_camera(meta) == CAMERA_SEED
    assert (json.loads((tmp_path / "R.distortion.json").read_text())["coefficients"]
            == json.loads((synthetic / "F.distortion.json").read_text())["coefficients"])
    for args in (["localize", "--tables", synthetic / "T", tmp_path / "R3", "-o", tmp_path / "p3.json"],
                 ["log", "--tables", synthetic / "T", tmp_path / "R3", "-o", tmp_path / "l3.mcap"]):
        res = invoke(args)
        assert res.exit_code == 0, res.stderr
        assert "fitted on synthetic camera 7" in res.stderr and "camera 3" in res.stderr, (args[0], res.stderr)
    res = invoke(["localize", "--tables", synthetic / "T", tmp_path / "R", "-o", tmp_path / "p7.json"])
    assert res.exit_code == 0 and "warning" not in res.stderr, res.stderr


def test_a_corrected_set_is_never_corrected_again(synthetic, tmp_path):
    msg = one_error(invoke(["correct", "--tables", synthetic / "T", synthetic / "C", "-o", tmp_path / "CC"]))
    assert "already corrected" in msg and str(synthetic / "C") in msg
    res = invoke(["segment", "--tables", synthetic / "T", synthetic / "C", "-o", tmp_path / "S", "--json"])
    assert res.exit_code == 0 and "already corrected" in res.stderr
    assert json.loads(res.stdout)["corrected"] is False
    # The same frames through segment from the raw set, corrected once, give the same masks.
    res = invoke(["segment", "--tables", synthetic / "T", synthetic / "F", "-o", tmp_path / "S_raw", "--json"])
    assert json.loads(res.stdout)["corrected"] is True
    for m in (tmp_path / "S" / "masks").iterdir():
        assert m.read_bytes() == (tmp_path / "S_raw" / "masks" / m.name).read_bytes()


def test_segment_writes_a_colour_preview_of_each_mask(synthetic, tmp_path):
    import cv2

    res = invoke(["segment", "--tables", synthetic / "T", synthetic / "F", "-o", tmp_path / "S", "--json"])
    assert res.exit_code == 0, res.stderr
    regions = json.loads((tmp_path / "S" / "regions.json").read_text())
    for fr in regions["frames"]:
        mask = cv2.imread(str(tmp_path / "S" / fr["mask"]), cv2.IMREAD_UNCHANGED)
        prev = cv2.imread(str(tmp_path / "S" / fr["preview"]), cv2.IMREAD_COLOR)
        assert prev.shape[1] == 2 * mask.shape[1] and prev.shape[0] > 2 * mask.shape[0]  # the key below
        assert prev[: 2 * mask.shape[0]].std() > 10  # not black


# --- the readers of runs, poses, scenarios, world estimates, kick trials, logs and landmark truth

@pytest.mark.parametrize("doc,key,value", [
    ({"goals": [{"color": "green", "posts": []}]}, "frames/0/truth/goals/0/color", "'green'"),
    ({"beacons": [{"bands": ["pink"], "image": [1, 2]}]}, "frames/0/truth/beacons/0/bands", "['pink']"),
    ({"beacons": [{"bands": ["pink", "yellow"], "image": [1, 2], "visible_fraction": 2}]},
     "frames/0/truth/beacons/0/visible_fraction", "2"),
    ({"goals": [{"color": "yellow", "posts": [{"image": [1, 2], "side": "middle"}]}]},
     "frames/0/truth/goals/0/posts/0/side", "'middle'"),
])
def test_landmark_truth_is_checked_by_the_layer(doc, key, value):
    with pytest.raises(DataError) as e:
        S.validate(doc, S.ITEMS, "set.json", "frames/0/truth")
    msg = str(e.value)
    assert msg.startswith(f"set.json: {key}: ") and value in msg, msg


@pytest.fixture(scope="module")
def later(tmp_path_factory, synthetic):
    d = tmp_path_factory.mktemp("later")
    for args in (["synth", "run", d / "R", "--seconds", "1", "--rate", "5", "--supersample", "1"],
                 ["synth", "scenario", d / "s.json", "--kind", "figure6", "--seconds", "2"],
                 ["track", d / "s.json", "-o", d / "w.json"],
                 ["synth", "kicks", d / "k.json", "--trials", "3"]):
        res = invoke(args)
        assert res.exit_code == 0, (args, res.stderr)
    return d


def _broken(src, dst, mutate):
    doc = json.loads(src.read_text())
    mutate(doc)
    dst.write_text(json.dumps(doc))
    return dst


@pytest.mark.parametrize("mutate,message", [
    (lambda d: d["frames"][1].update(t="soon"), "frames/1/t: 'soon' is not of type 'number'"),
    (lambda d: d["frames"][2].update(t=-1.0), "frames/2/t: -1.0 is less than the minimum of 0"),
    (lambda d: d["frames"][3].update(odometry=[1, 2]), "frames/3/odometry: has 2 items, expected 3"),
    (lambda d: d["frames"][0].update(odometry=[1e300, 0, 0]), "frames/0/odometry/0: 1e+300 is outside"),
    (lambda d: d["frames"][4].update(events="kidnapped"), "frames/4/events: 'kidnapped' is not of type 'array'"),
    (lambda d: d["frames"][2].update(t=d["frames"][1]["t"]), "frames/2/t"),
    (lambda d: d.update(rate=0), "rate: 0 is less than or equal to the minimum of 0"),
])
def test_bad_runs_are_one_line_errors_in_every_command(later, synthetic, tmp_path, mutate, message):
    import shutil

    bad = tmp_path / "R"
    shutil.copytree(later / "R", bad)
    _broken(later / "R" / "set.json", bad / "set.json", mutate)
    for args in (["localize", "--tables", synthetic / "T", bad, "-o", tmp_path / "p.json"],
                 ["eval", "localization", "--tables", synthetic / "T", bad, "-o", tmp_path / "E"],
                 ["log", "--tables", synthetic / "T", bad, "-o", tmp_path / "l.mcap"]):
        msg = one_error(invoke(args))
        assert msg.startswith(f"error: {bad / 'set.json'}: ") and message in msg, (args[0], msg)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["R"]


def test_bad_poses_world_and_trials_name_key_and_value(later, tmp_path):
    from cmdash_tools.io.poses import read_poses
    from cmdash_tools.io.scenario import read_world

    p = tmp_path / "p.json"
    p.write_text(json.dumps({"format": "cmdash-poses/1", "run": "r", "frames": [
        {"id": "1", "t": 0.0, "pose": [0, 0, 0], "cov": [[1, 0, 0], [0, 1, 0], [0, 0, "x"]]}]}))
    with pytest.raises(DataError, match=r"frames/0/cov/2/2: 'x' is not a finite number"):
        read_poses(p)
    w = _broken(later / "w.json", tmp_path / "w.json", lambda d: d["steps"][1]["ball"].update(source="radar"))
    with pytest.raises(DataError, match=r"steps/1/ball/source: 'radar' is not one of"):
        read_world(w)
    k = _broken(later / "k.json", tmp_path / "k.json", lambda d: d["trials"][2].update(ball_after=[0, math.inf]))
    assert "trials/2/ball_after" in one_error(invoke(["fit", "kicks", k, "-o", tmp_path / "T"]))
    assert not (tmp_path / "T").exists()


def test_bad_scenarios_name_key_and_value(later, tmp_path):
    s = _broken(later / "s.json", tmp_path / "s.json",
                lambda d: d["steps"][3]["teammates"][0].update(player=0) if d["steps"][3].get("teammates")
                else d["steps"][3].update(teammates=[{"player": 0}]))
    msg = one_error(invoke(["track", s, "-o", tmp_path / "w.json"]))
    assert "steps/3/teammates/0/player: 0 is less than the minimum of 1" in msg and str(s) in msg
    s = _broken(later / "s.json", tmp_path / "s2.json", lambda d: d["kicks"]["forward"].update(mean=[1.0, "far"]))
    msg = one_error(invoke(["eval", "worldmodel", s, "-o", tmp_path / "E"]))
    assert "kicks/forward/mean/1: 'far' is not a finite number" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "s2.json"]


def test_a_damaged_log_index_is_named(tmp_path):
    from cmdash_tools.io.mcaplog import LOG_FORMAT

    from .test_fuzz_readers import _log_with_metadata

    p = tmp_path / "l.mcap"
    p.write_bytes(_log_with_metadata("[0, 5, 5]", json.dumps({"format": LOG_FORMAT})))
    msg = one_error(invoke(["view", p, "--port", "0", "--seconds", "0"]))
    assert "cmdash.frames/log_time_ns/2: 5 is not after the previous frame's 5" in msg and str(p) in msg
    p.write_bytes(_log_with_metadata("[0, 5.5]", json.dumps({"format": LOG_FORMAT})))
    assert "cmdash.frames/log_time_ns/1: 5.5 is not an integer" in one_error(invoke(["view", p, "--port", "0", "--seconds", "0"]))
    p.write_bytes(_log_with_metadata("[0, 5]", json.dumps({"format": LOG_FORMAT, "frames": 3})))
    assert "cmdash.log/frames: 3 frames" in one_error(invoke(["view", p, "--port", "0", "--seconds", "0"]))


@pytest.mark.parametrize("args", [
    ["localize", "--tables", "T", "R", "-o", "p.json", "--start", "nan,0,0"],
    ["localize", "--tables", "T", "R", "-o", "p.json", "--start", "1e400,0,0"],
    ["synth", "run", "R", "--seed", "-1"], ["synth", "run", "R", "--camera-seed", "-3"],
    ["synth", "scenario", "s.json", "--kind", "figure6", "--seed", "-1"],
    ["synth", "kicks", "k.json", "--seed", "-2"], ["synth", "run", "R", "--seconds", "nan"],
    ["view", "l.mcap", "--seconds", "inf"], ["log", "--tables", "T", "R", "-o", "l.mcap", "--linger", "nan"],
])
def test_numeric_options_of_the_later_commands_are_usage_errors(args, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke(args)
    assert res.exit_code == 2 and "Traceback" not in res.stderr and "Invalid value" in res.stderr, res.stderr
    assert list(tmp_path.iterdir()) == []


def test_track_refuses_a_bundle_without_a_kick_table(later, synthetic, tmp_path):
    for cmd in (["track", later / "s.json", "-o", tmp_path / "w.json"],
                ["eval", "worldmodel", later / "s.json", "-o", tmp_path / "E"]):
        msg = one_error(invoke([*cmd, "--tables", synthetic / "T"]))
        assert "has no kick table" in msg and str(synthetic / "T" / "manifest.json") in msg
    assert list(tmp_path.iterdir()) == []


def test_a_log_damaged_anywhere_is_one_line_error(later, synthetic, tmp_path):
    """16 bad bytes at 100 places across a real log (header, chunks, their lengths, the summary): opening
    it and reading every frame returns or raises DataError naming the file (a damaged chunk raised the
    decompressor's error, a damaged length OverflowError, a damaged schema UnicodeDecodeError)."""
    from cmdash_tools.io.mcaplog import LogReader

    good_path = tmp_path / "l.mcap"
    assert invoke(["log", "--tables", synthetic / "T", later / "R", "-o", good_path]).exit_code == 0
    good = good_path.read_bytes()
    bad_path = tmp_path / "bad.mcap"
    for i in np.linspace(0, len(good) - 1, 100).astype(int):
        bad_path.write_bytes(good[:i] + b"\xff\x00\x13\x77" * 4 + good[i + 16:])
        try:
            with LogReader(bad_path) as r:
                for k in range(len(r)):
                    r.frame(k)
        except DataError as e:
            assert str(bad_path) in str(e) and "\n" not in str(e), (i, str(e))
