"""QA: the finished commands on data another team brings (tests/independent_data.py), with the
numbers checked independently of the toolkit: tables decoded from their documented 32-byte header,
correction and segmentation recomputed as NumPy lookups, regions recomputed with skimage."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from skimage.measure import label, regionprops

from . import independent_data as D
from .conftest import TEKKOTSU, run_cli


def cmd(*args) -> dict:
    """Run a command with --json: exit 0 and exactly one JSON object on stdout."""
    res = run_cli([*args, "--json"])
    assert res.exit_code == 0, res.stderr
    assert res.stdout.count("\n") == 1 and res.stdout.endswith("\n")
    out = json.loads(res.stdout)
    assert isinstance(out, dict)
    return out


def table(path: Path, shape=None) -> np.ndarray:
    """A cmdash table read from its documented header (magic, version, kind, 3 dims, dtype, reserved,
    length, CRC-32 of header bytes 0-27 and the payload), not through the toolkit."""
    b = path.read_bytes()
    magic, _version, _kind, d0, d1, d2, dtype, _res, length, crc = struct.unpack("<4sHH3IHHII", b[:32])
    assert magic == b"CMDT" and dtype == 1 and length == len(b) - 32 and zlib.crc32(b[32:], zlib.crc32(b[:28])) == crc
    a = np.frombuffer(b[32:], np.uint8).reshape(d0, d1, d2)
    return a.reshape(shape) if shape is not None else a


def bundle_tables(root: Path) -> dict:
    man = json.loads((root / "manifest.json").read_text())
    assert man["format"] == "cmdash-tables/1"
    return {n: table(root / e["file"], e["shape"]) for n, e in man["tables"].items()}


def yuv(path: Path) -> np.ndarray:
    return cv2.imread(str(path), cv2.IMREAD_UNCHANGED)[:, :, ::-1]


def corrected(t: dict, img: np.ndarray) -> np.ndarray:
    r = t["radius"]
    return np.stack([t[f"correction_{c}"][r, img[..., k]] for k, c in enumerate("yuv")], -1)


def lookup(cells: np.ndarray, img: np.ndarray) -> np.ndarray:
    sy, su, sv = (8 - int(np.log2(n)) for n in cells.shape)
    return cells[img[..., 0] >> sy, img[..., 1] >> su, img[..., 2] >> sv]


def energy(frames) -> np.ndarray:
    return sum(((f.reshape(-1, 3) - f.reshape(-1, 3).mean(0)) ** 2).sum(0) for f in
               (x.astype(np.float64) for x in frames))


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("qa")
    D.uniform_set(d / "uni", 8, seed=7)
    D.uniform_set(d / "held", 4, seed=99)
    D.field_set(d / "field", 6, classes=("none", "white", "green", "orange"))
    D.field_set(d / "fieldx", 6, seed=5, classes=("none", "green", "pink", "white", "yellow", "orange"),
                distorted=True)
    D.tekkotsu_set(d / "tek")
    cal = cmd("calibrate", "color", d / "uni", "-o", d / "T")
    return d, cal


def test_calibrate_removes_an_independent_distortion(data):
    """Our own vignetting and V bias (not the toolkit's model family): Y and V mostly removed on a
    held-out set of the same camera, U (only a non-radial tilt) not made worse."""
    d, cal = data
    assert set(cal["tables"]) == {"radius", "correction_y", "correction_u", "correction_v"}
    t = bundle_tables(d / "T")
    assert t["radius"].shape == (160, 208) and t["correction_y"].shape[1] == 256
    v, u = np.mgrid[0:160, 0:208]
    np.testing.assert_array_equal(t["radius"], np.floor(np.hypot(u - 103.5, v - 79.5) + 0.5))
    meta = json.loads((d / "held" / "set.json").read_text())
    before = [yuv(d / "held" / f["image"]) for f in meta["frames"]]
    e0, e1 = energy(before), energy([corrected(t, f) for f in before])
    floor = sum(f[..., 0].size for f in before) * (1.0 + 1 / 12)  # the noise (sigma 1) and rounding left
    removable = e0 - floor
    assert e0[0] - e1[0] > 0.97 * removable[0]
    assert e0[2] - e1[2] > 0.9 * removable[2]
    assert e1[1] <= 1.01 * e0[1]
    # The summary's figures are the energies of its own training set, after the tables.
    train = [yuv(p) for p in sorted((d / "uni" / "img").glob("*.png"))]
    np.testing.assert_allclose([cal["channels"][c]["energy_after"] for c in "YUV"],
                               energy([corrected(t, f) for f in train]), rtol=1e-9)


def test_correct_is_the_table_lookup_and_keeps_the_set(data):
    d, _ = data
    s = cmd("correct", "--tables", d / "T", d / "fieldx", "-o", d / "fx_c")
    assert s["frames"] == 6
    src, out = (json.loads((d / n / "set.json").read_text()) for n in ("fieldx", "fx_c"))
    assert out["classes"] == src["classes"] and out["venue"] == src["venue"] and "camera_pose" not in out
    t = bundle_tables(d / "T")
    for a, b in zip(src["frames"], out["frames"]):
        assert (a["id"], a["image"], a["mask"], a["lighting"]) == (b["id"], b["image"], b["mask"], b["lighting"])
        np.testing.assert_array_equal(yuv(d / "fx_c" / b["image"]), corrected(t, yuv(d / "fieldx" / a["image"])))
        np.testing.assert_array_equal(cv2.imread(str(d / "fx_c" / b["mask"]), cv2.IMREAD_UNCHANGED),
                                      cv2.imread(str(d / "fieldx" / a["mask"]), cv2.IMREAD_UNCHANGED))


def regions_by_label(mask: np.ndarray, classes: list[str], min_area: int) -> list:
    want = []
    for c in range(1, len(classes)):
        for p in regionprops(label(mask == c, connectivity=1)):
            if p.area >= min_area:
                y0, x0, y1, x1 = p.bbox
                want.append((classes[c], int(p.area), (x0, y0, x1 - 1, y1 - 1),
                             (round(p.centroid[1], 3), round(p.centroid[0], 3))))
    return sorted(want)


def check_segmentation(seg_dir: Path, set_dir: Path, cells: np.ndarray, classes: list[str], min_area: int,
                       correction: dict | None = None):
    reg = json.loads((seg_dir / "regions.json").read_text())
    assert reg["classes"] == classes
    meta = json.loads((set_dir / "set.json").read_text())
    assert [f["id"] for f in reg["frames"]] == [f["id"] for f in meta["frames"]]
    for f, rf in zip(meta["frames"], reg["frames"]):
        img = yuv(set_dir / f["image"])
        if correction is not None:
            img = corrected(correction, img)
        mask = cv2.imread(str(seg_dir / "masks" / f"{f['id']}.png"), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(mask, lookup(cells, img))
        assert not rf["overflow"]
        got = sorted((r["class"], r["area"], tuple(r["bbox"]), tuple(r["centroid"])) for r in rf["regions"])
        assert got == regions_by_label(mask, classes, min_area)


def test_train_and_segment_with_another_class_order(data):
    d, _ = data
    classes = ["none", "white", "green", "orange"]
    s = cmd("train", "colortable", d / "field", "-o", d / "CT")
    assert s["classes"] == classes and s["figures"]["table"]["accuracy"] > 0.95
    cmd("segment", "--tables", d / "CT", d / "field", "-o", d / "seg", "--no-merge", "--min-area", "1")
    check_segmentation(d / "seg", d / "field", bundle_tables(d / "CT")["colortable"], classes, 1)


def test_imported_tekkotsu_table_on_the_real_frames(data):
    """The .tm's own bytes ([y>>4][u>>2][v>>2]) are the table; regions below the .col's min area go."""
    d, _ = data
    cmd("tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", d / "TK")
    raw = (TEKKOTSU / "7general.tm").read_bytes()
    cells = np.frombuffer(raw[len(b"TMAP\nYUV'8\n16 64 64\n"):][:16 * 64 * 64], np.uint8).reshape(16, 64, 64)
    cmd("segment", "--tables", d / "TK", d / "tek", "-o", d / "segtek", "--no-merge")
    names = ["unclassified", "unsaturated", "green", "yellow", "orange", "pink", "blue"]
    check_segmentation(d / "segtek", d / "tek", cells, names, 8)
    out = cmd("tables", "export", d / "TK", "--to", "tm", "-o", d / "back.tm")
    assert (d / "back.tm").read_bytes() == raw and out["warnings"] == []


def test_in_place_add_keeps_every_table(data):
    """`-o` naming the `--tables` bundle adds to it: correction onto an imported table, then a trained
    table (trained on corrected pixels) onto both."""
    d, _ = data
    cmd("tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", d / "B")
    cmd("calibrate", "color", d / "uni", "-o", d / "B", "--tables", d / "B")
    t = bundle_tables(d / "B")
    assert set(t) == {"colortable", "radius", "correction_y", "correction_u", "correction_v"}
    s = cmd("train", "colortable", d / "fieldx", "-o", d / "B", "--tables", d / "B", "--resolution", "32x64x1")
    assert s["corrected"] is True
    t = bundle_tables(d / "B")
    assert t["colortable"].shape == (32, 64, 1)
    np.testing.assert_array_equal(t["radius"], bundle_tables(d / "T")["radius"])
    assert sorted(p.name for p in (d / "B" / "reports").iterdir()) == ["color", "colortable"]
    info = cmd("tables", "inspect", d / "B")
    assert set(info["tables"]) == set(t)
    # A table with a dimension of 1 keeps its rank: the segmentation runs and is the lookup.
    cmd("segment", "--tables", d / "B", d / "fieldx", "-o", d / "segB", "--no-merge", "--min-area", "1")
    check_segmentation(d / "segB", d / "fieldx", t["colortable"], s["classes"], 1, correction=t)
    assert not list(d.rglob(".*.tmp"))
