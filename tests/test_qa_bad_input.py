"""QA: bad input to the finished commands, on data written from the contracts (tests/independent_data.py).

Each case: exit 1, exactly one line on stderr that names the offending file, nothing on stdout, no
output written (no output folder or file, no `.X.tmp`, no folders left above it); wrong usage: exit 2.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from cmdash_tools.cli import main

from . import independent_data as D
from .conftest import TEKKOTSU

TM, COL = TEKKOTSU / "7general.tm", TEKKOTSU / "default.col"


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("qa_base")
    D.uniform_set(d / "uni", 8, seed=7)
    D.field_set(d / "field", 4)
    D.uniform_set(d / "uni_small", 4, size=(176, 144), surfaces=["green_carpet", "grey_card"])
    for args in (["calibrate", "color", d / "uni", "-o", d / "T"],
                 ["calibrate", "color", d / "uni_small", "-o", d / "Tsmall"],
                 ["tables", "import", TM, "--colors", COL, "-o", d / "T", "--tables", d / "T"]):
        res = invoke(args)
        assert res.exit_code == 0, res.stderr
    return d


def edit_set(name, fn):
    def apply(d: Path):
        m = json.loads((d / name / "set.json").read_text())
        fn(m, d / name)
        (d / name / "set.json").write_text(json.dumps(m))
    return apply


def edit_manifest(fn):
    def apply(d: Path):
        p = d / "T" / "manifest.json"
        m = json.loads(p.read_text())
        fn(m)
        p.write_text(json.dumps(m))
    return apply


def edit_file(rel, fn):
    def apply(d: Path):
        p = d / rel
        p.write_bytes(fn(p.read_bytes()))
    return apply


def frame_file(m, root, k=1):
    return root / m["frames"][k]["image"]


CAL = ["calibrate", "color", "{d}/uni", "-o", "{out}"]
COR = ["correct", "--tables", "{d}/T", "{d}/field", "-o", "{out}"]
COR_U = ["correct", "--tables", "{d}/T", "{d}/uni", "-o", "{out}"]
TRAIN = ["train", "colortable", "{d}/field", "-o", "{out}"]
SEG = ["segment", "--tables", "{d}/T", "{d}/field", "-o", "{out}"]
INSPECT = ["tables", "inspect", "{d}/T"]
IMPORT = ["tables", "import", str(TM), "--colors", str(COL), "-o", "{out}"]
EXPORT = ["tables", "export", "{d}/T", "--to", "tm", "-o", "{out}.tm"]

# (id, command, mutation of the copied base data, the path the error must name (relative to the copy))
CASES = [
    ("missing-set", ["calibrate", "color", "{d}/nope", "-o", "{out}"], None, "nope"),
    ("missing-bundle", ["segment", "--tables", "{d}/nope", "{d}/field", "-o", "{out}"], None, "nope"),
    ("wrong-kind", ["calibrate", "color", "{d}/field", "-o", "{out}"], None, "field/set.json"),
    ("unlabelled", ["train", "colortable", "{d}/uni", "-o", "{out}"], None, "uni/set.json"),
    ("empty-cal", CAL, edit_set("uni", lambda m, r: m.update(frames=[])), "uni/set.json"),
    ("empty-correct", COR, edit_set("field", lambda m, r: m.update(frames=[])), "field/set.json"),
    ("empty-segment", SEG, edit_set("field", lambda m, r: m.update(frames=[])), "field/set.json"),
    ("empty-train", TRAIN, edit_set("field", lambda m, r: m.update(frames=[])), "field/set.json"),
    ("corrupt-png", SEG, edit_set("field", lambda m, r: frame_file(m, r).write_bytes(b"\x89PNG\r\n\x1a\nxx")),
     "field/frames/f01.png"),
    ("truncated-png", CAL, edit_file("uni/img/s003.png", lambda b: b[:len(b) // 2]), "uni/img/s003.png"),
    ("wrong-size", COR, edit_set("field", lambda m, r: cv2.imwrite(str(frame_file(m, r)), np.zeros((80, 104, 3),
                                                                                               np.uint8))),
     "field/frames/f01.png"),
    ("mask-class", TRAIN, edit_set("field", lambda m, r: cv2.imwrite(str(r / m["frames"][0]["mask"]),
                                                                     np.full((160, 208), 7, np.uint8))),
     "field/masks/f00.png"),
    ("set-format", COR, edit_set("field", lambda m, r: m.update(format="cmdash-imageset/2")), "field/set.json"),
    ("set-not-json", SEG, edit_file("field/set.json", lambda b: b[:20]), "field/set.json"),
    # Fixed by QA: these crashed or passed silently.
    ("width-float", CAL, edit_set("uni", lambda m, r: m["camera"].update(width=208.5)), "uni/set.json"),
    ("width-zero", SEG, edit_set("field", lambda m, r: m["camera"].update(width=0)), "field/set.json"),
    ("image-outside", COR_U, edit_set("uni", lambda m, r: m["frames"][0].update(image="../field/frames/f00.png")),
     "uni/set.json"),
    ("id-slash", SEG, edit_set("field", lambda m, r: m["frames"][0].update(id="a/b")), "field/set.json"),
    ("robot-pose", TRAIN, edit_set("field", lambda m, r: m["frames"][0].update(robot_pose=["a", 1, 2])),
     "field/set.json"),
    ("truth-not-object", COR, edit_set("field", lambda m, r: m["frames"][0].update(truth="x")), "field/set.json"),
    ("tiny-frames", CAL, edit_set("uni", lambda m, r: [cv2.imwrite(str(r / f["image"]), np.full((2, 3, 3), 99,
                                                                                               np.uint8))
                                                      for f in m["frames"]] and m["camera"].update(width=3, height=2)),
     "uni/set.json"),
    # Tables.
    ("truncated-table", COR, edit_file("T/correction_v.cmt", lambda b: b[:100]), "T/correction_v.cmt"),
    ("corrupt-colortable", SEG, edit_file("T/colortable.cmt", lambda b: b[:40] + bytes([b[40] ^ 1]) + b[41:]),
     "T/colortable.cmt"),
    ("corrupt-inspect", INSPECT, edit_file("T/radius.cmt", lambda b: b"XXXX" + b[4:]), "T/radius.cmt"),
    ("no-colortable", ["segment", "--tables", "{d}/Tsmall", "{d}/field", "-o", "{out}"], None, "Tsmall/manifest.json"),
    ("no-correction", ["correct", "--tables", "{d}/T", "{d}/field", "-o", "{out}"],
     edit_manifest(lambda m: m["tables"].pop("radius")), "T/manifest.json"),
    ("manifest-format", EXPORT, edit_manifest(lambda m: m.update(format="cmdash-tables/9")), "T/manifest.json"),
    ("manifest-missing", SEG, lambda d: (d / "T" / "manifest.json").unlink(), "T/manifest.json"),
    ("entry-not-object", INSPECT, edit_manifest(lambda m: m["tables"].update(colortable="x")), "T/manifest.json"),
    ("entry-no-file", SEG, edit_manifest(lambda m: m["tables"]["colortable"].pop("file")), "T/manifest.json"),
    ("entry-outside", COR, edit_manifest(lambda m: m["tables"]["radius"].update(file="../Tsmall/radius.cmt")),
     "T/manifest.json"),
    ("entry-kind", INSPECT, edit_manifest(lambda m: m["tables"]["radius"].update(kind="lens")), "T/manifest.json"),
    ("colortable-min-area", SEG, edit_manifest(lambda m: m["tables"]["colortable"].update(min_area=["x"] * 7)),
     "T/manifest.json"),
    ("carried-table-corrupt", ["tables", "import", str(TM), "--colors", str(COL), "-o", "{out}", "--tables", "{d}/T"],
     edit_file("T/correction_u.cmt", lambda b: b[:-1]), "T/correction_u.cmt"),
    ("correction-other-size", ["train", "colortable", "{d}/field", "-o", "{out}", "--tables", "{d}/Tsmall"], None,
     "field/set.json"),
    ("segment-other-size", ["segment", "--tables", "{d}/T", "{d}/uni_small", "-o", "{out}"], None,
     "uni_small/set.json"),
    # Issue 20: each of these gave a traceback or was accepted silently; now one line naming file, key, value.
    ("truth-lines-int", SEG, edit_set("field", lambda m, r: m["frames"][0].update(truth={"lines": 5})), "field/set.json"),
    ("truth-robots-bool", SEG, edit_set("field", lambda m, r: m["frames"][0].update(truth={"robots": True})),
     "field/set.json"),
    ("truth-radius-str", SEG, edit_set("field", lambda m, r: m["frames"][0].update(
        truth={"ball": {"image": [3, 4], "radius_px": "big"}})), "field/set.json"),
    ("truth-endpoint-huge", SEG, edit_set("field", lambda m, r: m["frames"][0].update(
        truth={"lines": [{"image": [[1, 2], [1e308, 3]]}]})), "field/set.json"),
    ("truth-bbox-reversed", SEG, edit_set("field", lambda m, r: m["frames"][0].update(
        truth={"robots": [{"bbox": [30, 2, 10, 40]}]})), "field/set.json"),
    ("camera-fx-nan", SEG, edit_file("field/set.json", lambda b: b.replace(b'"fx": 191.9', b'"fx": NaN')), "field/set.json"),
    ("camera-fx-zero", SEG, edit_set("field", lambda m, r: m["camera"].update(fx=0)), "field/set.json"),
    ("camera-fx-negative", COR, edit_set("field", lambda m, r: m["camera"].update(fx=-5.0)), "field/set.json"),
    ("camera-fx-overflow", SEG, edit_file("field/set.json", lambda b: b.replace(b'"fx": 191.9', b'"fx": 1e999')),
     "field/set.json"),
    ("camera-cx-huge", SEG, edit_set("field", lambda m, r: m["camera"].update(cx=1e300)), "field/set.json"),
    ("camera-cx-outside", SEG, edit_set("field", lambda m, r: m["camera"].update(cx=500.0)), "field/set.json"),
    ("camera-pose-zero", SEG, edit_set("field", lambda m, r: m["frames"][0].update(camera_pose=[[0] * 4] * 4)),
     "field/set.json"),
    ("col-min-area-huge", ["tables", "import", str(TM), "--colors", "{d}/bad.col", "-o", "{out}"],
     lambda d: (d / "bad.col").write_text(COL.read_text().replace('"green" 8', '"green" 100000000000000000000')),
     "bad.col"),
    ("col-merge-nan", ["tables", "import", str(TM), "--colors", "{d}/bad.col", "-o", "{out}"],
     lambda d: (d / "bad.col").write_text(COL.read_text().replace('"green" 8 0.75', '"green" 8 nan')), "bad.col"),
    ("cmvision-box-reversed", ["tables", "import", "{d}/colors.txt", "-o", "{out}"],
     lambda d: (d / "colors.txt").write_text("[Colors]\n(0,255,0) 0.5 1 green\n[Thresholds]\n(200:10,0:255,0:255)\n"),
     "colors.txt"),
    ("detect-empty", ["detect", "--tables", "{d}/T", "{d}/field", "-o", "{out}"],
     edit_set("field", lambda m, r: m.update(frames=[])), "field/set.json"),
    # Outputs that cannot be written.
    ("out-under-file", ["segment", "--tables", "{d}/T", "{d}/field", "-o", "{d}/field/set.json/x"], None,
     "field/set.json/x"),
    ("sheet-under-file", ["synth", "field", "{out}", "--frames", "1", "--sheet", "{d}/field/set.json/s.png"], None,
     "field/set.json/s.png"),
    ("export-onto-folder", ["tables", "export", "{d}/T", "--to", "tm", "-o", "{d}/field", "--force"], None, "field"),
]


@pytest.mark.parametrize("args,mutate,names", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input(base, tmp_path, args, mutate, names):
    d = tmp_path / "in"
    shutil.copytree(base, d)
    if mutate is not None:
        mutate(d)
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    out = tmp_path / "new" / "OUT"
    res = invoke([a.format(d=d, out=out) for a in args])
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit), (res.stderr, res.exception)
    # Progress lines may come first (a bad frame is found when it is reached); the error is one line, the last.
    lines = res.stderr.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("error: ")]
    assert errors == lines[-1:] and "Traceback" not in res.stderr, res.stderr
    assert str(d / names) in errors[0]
    assert res.stdout == ""
    after = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert after == before  # nothing written: no output, no temporary, no parent folder


@pytest.mark.parametrize("args", [
    ["segment", "--tables", "{d}/T", "{d}/field", "-o", "{out}", "--min-area", "-3"],
    ["train", "colortable", "{d}/field", "-o", "{out}", "--min-area", "-1"],
    ["train", "colortable", "{d}/field", "-o", "{out}", "--resolution", "30x64x64"],
    ["tables", "export", "{d}/T", "--to", "png", "-o", "{out}"],
    ["correct", "{d}/field", "-o", "{out}"],
    ["synth", "uniform", "{out}", "--frames", "0"],
    ["train", "colortable", "{d}/field", "-o", "{out}", "--smooth", "nan"],
    ["tables", "export", "{d}/T", "--to", "tm", "-o", "{out}", "--resolution", "0x64x64"],
    ["tables", "export", "{d}/T", "--to", "tm", "-o", "{out}", "--resolution", "-16x64x64"],
    ["bench", "--repeats", "0"],
    ["bench", "--only", "bogus"],
    ["synth", "field", "{out}", "--seed", "-1"],
    ["synth", "warmup", "{out}", "--seed", "-1"],
    ["synth", "uniform", "{out}", "--camera-seed", "-3"],
    ["overhead", "overlay", "{d}", "--align", "a.json", "--estimates", "e.json", "-o", "{out}", "--sigma", "-2"],
    ["overhead", "overlay", "{d}", "--align", "a.json", "--estimates", "e.json", "-o", "{out}", "--fov-deg", "nan"],
], ids=["segment-min-area", "train-min-area", "resolution", "export-to", "correct-no-tables", "synth-frames",
        "smooth-nan", "resolution-zero", "resolution-negative", "bench-repeats", "bench-only", "field-seed",
        "warmup-seed", "camera-seed", "sigma", "fov-nan"])
def test_wrong_usage_exits_2(base, tmp_path, args):
    out = tmp_path / "OUT"
    res = invoke([a.format(d=base, out=out) for a in args])
    assert res.exit_code == 2, res.stderr
    assert not out.exists()
