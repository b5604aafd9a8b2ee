"""Tekkotsu .tm/.col and CMVision colors.txt import/export: exact round trips, lossy warnings, bad input."""

import json

import numpy as np
import pytest

from cmdash_tools.colortable.interchange import (box_cube_disagreement, boxes_to_table, decode_tm, encode_tm,
                                                 parse_cmvision)
from cmdash_tools.colortable.onboard import load_colortable, numpy_lookup
from cmdash_tools.io.tables import load_bundle

from .conftest import TEKKOTSU

TM_HEADER = b"TMAP\nYUV'8\n16 64 64\n"


def _one_error_line(r, name):
    assert r.exit_code == 1, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:") and name in lines[0], r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("tm", ["7general.tm", "7red.tm"])
def test_tm_round_trip_is_byte_identical(cli, tmp_path, tm):
    src = TEKKOTSU / tm
    r = cli(["tables", "import", src, "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["shape"] == [16, 64, 64]
    assert s["classes"][0] == "unclassified" and s["canonical"][0] == "none"
    assert dict(zip(s["classes"], s["canonical"]))["blue"] == "skyblue"
    info = load_colortable(load_bundle(tmp_path / "b"))
    raw = src.read_bytes()
    assert np.array_equal(info.cells, decode_tm(raw, tm).cells)
    if tm == "7general.tm":  # YUV'8: the payload is the [y][u][v] cells themselves
        assert np.array_equal(info.cells.ravel(), np.frombuffer(raw[len(TM_HEADER):], np.uint8))
    r = cli(["tables", "export", tmp_path / "b", "--to", "tm", "-o", tmp_path / "out" / tm, "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["identical_to_imported"] is True
    assert (tmp_path / "out" / tm).read_bytes() == raw
    assert (tmp_path / "out" / tm).with_suffix(".col").read_bytes() == (TEKKOTSU / "default.col").read_bytes()


def test_tm_with_a_stray_trailing_byte_is_read_as_tekkotsu_does(cli, tmp_path):
    raw = (TEKKOTSU / "7red.tm").read_bytes()  # YUV8 (u, v swapped) and one byte after the cells
    r = cli(["tables", "import", TEKKOTSU / "7red.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    assert r.exit_code == 0 and "after the cells" in r.stderr
    info = load_colortable(load_bundle(tmp_path / "b"))
    header = b"TMAP\nYUV8\n16 64 64\n"
    stored = np.frombuffer(raw[len(header):len(header) + 65536], np.uint8).reshape(16, 64, 64)
    assert np.array_equal(info.cells, stored.transpose(0, 2, 1))


def test_tm_yuv8_variant_is_transposed_both_ways(rng):
    cells = rng.integers(0, 5, (16, 64, 32), dtype=np.uint8)
    data = encode_tm(cells, "YUV8")
    assert data.startswith(b"TMAP\nYUV8\n16 32 64\n")
    back = decode_tm(data, "x.tm")
    assert back.tm_type == "YUV8" and np.array_equal(back.cells, cells)
    assert encode_tm(back.cells, back.tm_type, back.header) == data


def test_tm_export_of_other_resolution_warns_and_resamples(cli, tmp_path):
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    r = cli(["tables", "export", tmp_path / "b", "--to", "tm", "-o", tmp_path / "c.tm", "--resolution", "16x32x32",
             "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["shape"] == [16, 32, 32] and 0 < s["lossy"]["fraction_changed"] < 0.5
    assert "resampled" in r.stderr
    assert (tmp_path / "c.tm").read_bytes().startswith(b"TMAP\nYUV'8\n16 32 32\n")


@pytest.mark.parametrize("mutate, expect", [
    (lambda d: b"TMAQ" + d[4:], "TMAP"),
    (lambda d: d.replace(b"YUV'8", b"RGB'8", 1), "type"),
    (lambda d: d.replace(b"16 64 64", b"16 64 x4", 1), "size line"),
    (lambda d: d.replace(b"16 64 64", b"16 48 64", 1), "power of two"),
    (lambda d: d[:-1], "truncated"),
    (lambda d: d + bytes(100), "padded"),
    (lambda d: b"TMAP\n", "header ends"),
])
def test_bad_tm_is_a_clear_error(cli, tmp_path, mutate, expect):
    bad = tmp_path / "bad.tm"
    bad.write_bytes(mutate((TEKKOTSU / "7general.tm").read_bytes()))
    r = cli(["tables", "import", bad, "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    _one_error_line(r, "bad.tm")
    assert expect in r.stderr
    assert not (tmp_path / "b").exists()


@pytest.mark.parametrize("text, expect", [
    ('0 (128 128 128) "none" 8 1.00\n1 (1 2) "green" 8 0.75\n', "line 2"),
    ('0 (128 128 128) "none" 8 1.00\n1 (1 2 3) green 8 0.75\n', "line 2"),
    ('0 (128 128 128) "none" 8 1.00\n2 (1 2 3) "green" 8 0.75\n', "without gaps"),
    ('0 (128 128 128) "none" 8 1.00\n0 (1 2 3) "green" 8 0.75\n', "given twice"),
    ('0 (128 128 128) "none" 8 x\n', "numbers"),
])
def test_bad_col_is_a_clear_error(cli, tmp_path, text, expect):
    col = tmp_path / "bad.col"
    col.write_text(text)
    r = cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", col, "-o", tmp_path / "b"])
    _one_error_line(r, "bad.col")
    assert expect in r.stderr
    assert not (tmp_path / "b").exists()


def test_col_with_too_few_classes_for_the_map(cli, tmp_path):
    col = tmp_path / "short.col"
    col.write_text('0 (128 128 128) "unclassified" 8 1.00\n1 (1 2 3) "green" 8 0.75\n')
    r = cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", col, "-o", tmp_path / "b"])
    _one_error_line(r, "7general.tm")
    assert "lists only 2 classes" in r.stderr


COLORS_TXT = """[Colors]
(255,128,  0) 0.5000 3 Ball
(255,255,  0) 0.6000 2 Yellow
(  0,128,255) 0.0000 1 "Sky"

[Thresholds]
( 20:220, 40:120,160:255)
( 100:255, 0:100,120:200)
( 40:200,150:255, 0:110)
"""


def test_cmvision_import_matches_the_boxes(cli, tmp_path):
    f = tmp_path / "colors.txt"
    f.write_text(COLORS_TXT)
    r = cli(["tables", "import", f, "-o", tmp_path / "b", "--resolution", "64x64x64", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["classes"] == ["none", "Ball", "Yellow", "Sky"]
    assert s["canonical"] == ["none", "orange", "yellow", "sky"]  # "ball" is an alias of orange
    info = load_colortable(load_bundle(tmp_path / "b"))
    cm = parse_cmvision(COLORS_TXT, "colors.txt")
    # The quantisation to cells is measured exactly over the 2^24 values and reported.
    lost = box_cube_disagreement(cm.boxes, [1, 2, 3], info.cells)
    assert lost == pytest.approx(s["cube_disagreement"])
    assert lost < 0.01
    # A pixel well inside a box gets its class, first box first (CMVision's order).
    frame = np.array([[[120, 80, 200], [240, 50, 150], [120, 200, 50], [0, 0, 0]]], np.uint8)
    assert list(numpy_lookup(info.cells, frame)[0]) == [1, 2, 3, 0]
    # Unchanged since import: export gives back the file itself.
    r = cli(["tables", "export", tmp_path / "b", "--to", "cmvision", "-o", tmp_path / "again.txt", "--json"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "again.txt").read_text() == COLORS_TXT


def test_cmvision_export_is_lossy_and_says_how_much(cli, tmp_path):
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    r = cli(["tables", "export", tmp_path / "b", "--to", "cmvision", "-o", tmp_path / "colors.txt", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    frac = s["lossy"]["fraction_changed"]
    assert 0 < frac < 1
    assert "warning:" in r.stderr and f"{100 * frac:.2f}%" in r.stderr
    # The boxes written are what the loss was measured on: importing them back reproduces that table.
    info = load_colortable(load_bundle(tmp_path / "b"))
    r = cli(["tables", "import", tmp_path / "colors.txt", "-o", tmp_path / "b2", "--resolution", "16x64x64"])
    assert r.exit_code == 0, r.output
    back = load_colortable(load_bundle(tmp_path / "b2"))
    remap = np.array([info.classes.index(n) if n in info.classes else 0 for n in back.classes], np.uint8)
    again = remap[back.cells]
    assert np.mean(again != info.cells) == pytest.approx(frac)


@pytest.mark.parametrize("text, expect", [
    ("[Colors]\n(255,0,0) 0.5 1 Ball\n[Thresholds]\n(1:2,3:4)\n", "line 4"),
    ("[Colors]\n(255,0,0) half 1 Ball\n[Thresholds]\n(1:2,3:4,5:6)\n", "line 2"),
    ("[Colors]\n(255,0,0) 0.5 1 Ball\n(0,0,255) 0.5 1 Sky\n[Thresholds]\n(1:2,3:4,5:6)\n", "2 colours but"),
    ("[Colours]\n(255,0,0) 0.5 1 Ball\n", "unknown section"),
    ("(255,0,0) 0.5 1 Ball\n", "before the [Colors]"),
    ("[Colors]\n(255,0,0) 0.5 1 Ball\n[Thresholds]\n(1:2,3:4,5:300)\n", "outside 0..255"),
])
def test_bad_colors_txt_is_a_clear_error(cli, tmp_path, text, expect):
    f = tmp_path / "colors.txt"
    f.write_text(text)
    r = cli(["tables", "import", f, "-o", tmp_path / "b"])
    _one_error_line(r, "colors.txt")
    assert expect in r.stderr
    assert not (tmp_path / "b").exists()


def test_boxes_to_table_first_box_wins():
    boxes = [(0, 255, 0, 127, 0, 255), (0, 255, 0, 255, 0, 255)]
    t = boxes_to_table(boxes, (8, 8, 8), [2, 1])
    assert (t[:, :4, :] == 2).all() and (t[:, 4:, :] == 1).all()


def test_export_refuses_to_overwrite(cli, tmp_path):
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    (tmp_path / "x.tm").write_bytes(b"keep")
    r = cli(["tables", "export", tmp_path / "b", "--to", "tm", "-o", tmp_path / "x.tm"])
    _one_error_line(r, "x.tm")
    assert (tmp_path / "x.tm").read_bytes() == b"keep"


def test_tm_export_writes_the_tm_and_col_together_or_neither(cli, tmp_path):
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    (tmp_path / "x.tm").write_bytes(b"keep")
    (tmp_path / "x.col").mkdir()  # the .col cannot be written: the .tm must not change either
    r = cli(["tables", "export", tmp_path / "b", "--to", "tm", "-o", tmp_path / "x.tm", "--force"])
    _one_error_line(r, "x.col")
    assert (tmp_path / "x.tm").read_bytes() == b"keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b", "x.col", "x.tm"]  # no temporary left
    (tmp_path / "x.col").rmdir()
    r = cli(["tables", "export", tmp_path / "b", "--to", "tm", "-o", tmp_path / "x.tm", "--force"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "x.tm").read_bytes() == (TEKKOTSU / "7general.tm").read_bytes()
    assert (tmp_path / "x.col").read_bytes() == (TEKKOTSU / "default.col").read_bytes()
