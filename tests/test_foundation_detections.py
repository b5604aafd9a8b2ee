"""Detections (`cmdash-detections/1`): the reader's checks, and scoring a file gives the core's figures."""

import json

import pytest

from cmdash_tools.errors import DataError
from cmdash_tools.io.detections import read_detections
from cmdash_tools.paths import CALIB_DATA

SAMPLE = CALIB_DATA / "samples" / "field_heldout"


@pytest.mark.parametrize("doc,needle", [
    ({"format": "cmdash-detections/2", "frames": []}, "unknown format"),
    ({"format": "cmdash-detections/1"}, "missing frames"),
    ({"format": "cmdash-detections/1", "frames": [{"id": 3}]}, "string id"),
    ({"format": "cmdash-detections/1", "frames": [{"id": "a", "detections": {}}, {"id": "a", "detections": {}}]},
     "duplicate"),
    ({"format": "cmdash-detections/1", "frames": [{"id": "a", "detections": {"corners": [{"type": "Y", "image": [1, 2]}]}}]},
     "corners/0/type: .Y. is not one of"),
    ({"format": "cmdash-detections/1", "frames": [{"id": "a", "detections": {"robots": [{"bbox": [1, 2, 3]}]}}]},
     "bbox"),
    ({"format": "cmdash-detections/1", "frames": [{"id": "a", "detections": {"ball": {"image": [1, float("nan")]}}}]},
     "ball"),
])
def test_bad_detections(tmp_path, doc, needle):
    p = tmp_path / "d.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(DataError, match=needle) as e:
        read_detections(p)
    assert str(p) in str(e.value)


def test_scoring_a_detections_file_matches_the_core(tmp_path, cli):
    # Masks as the class map: no tables needed, the same detectors run either way.
    r = cli(["detect", "--masks", SAMPLE, "-o", tmp_path / "d.json", "--json"])
    assert r.exit_code == 0, r.stderr
    a = cli(["eval", "vision", "--masks", SAMPLE, "-o", tmp_path / "a", "--json"])
    b = cli(["eval", "vision", "--detections", tmp_path / "d.json", SAMPLE, "-o", tmp_path / "b", "--json"])
    assert a.exit_code == 0 and b.exit_code == 0, b.stderr
    fa, fb = json.loads(a.stdout), json.loads(b.stdout)
    for part in ("lines", "corners", "center_circle", "robots", "ball"):
        assert fa[part] == fb[part], part
    # A file missing a frame of the set is refused, nothing written.
    doc = json.loads((tmp_path / "d.json").read_text())
    doc["frames"] = doc["frames"][1:]
    (tmp_path / "short.json").write_text(json.dumps(doc))
    r = cli(["eval", "vision", "--detections", tmp_path / "short.json", SAMPLE, "-o", tmp_path / "c"])
    assert r.exit_code == 1 and "short.json" in r.stderr and "has no detections" in r.stderr
    assert not (tmp_path / "c").exists()
    r = cli(["eval", "vision", "--detections", tmp_path / "d.json", "--masks", SAMPLE, "-o", tmp_path / "c"])
    assert r.exit_code == 2
