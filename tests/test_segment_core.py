"""The onboard segmentation through the binding: exact class maps and regions against independent
oracles (NumPy lookup, scikit-image labelling), on random images and the real ERS-7 frames; the
`cmdash segment` command end to end; bad input."""

import json

import numpy as np
import pytest
from skimage.measure import label, regionprops

from cmdash_tools import _core
from cmdash_tools.colortable.interchange import read_tm
from cmdash_tools.colortable.onboard import make_segmenter, numpy_lookup
from cmdash_tools.io.imageset import ImageSetWriter, read_png

from .conftest import TEKKOTSU


def regions_of(seg):
    r = seg.regions()
    return {(int(r["cls"][k]), int(r["x0"][k]), int(r["y0"][k]), int(r["x1"][k]), int(r["y1"][k]), int(r["area"][k])):
            (float(r["cx"][k]), float(r["cy"][k])) for k in range(seg.num_regions)}


def skimage_regions(m):
    out = {}
    for c in range(1, int(m.max()) + 1):
        for rp in regionprops(label(m == c, connectivity=1)):
            y0, x0, y1, x1 = rp.bbox
            out[(c, x0, y0, x1 - 1, y1 - 1, int(rp.area))] = (rp.centroid[1], rp.centroid[0])
    return out


def assert_same_regions(seg, m):
    got, want = regions_of(seg), skimage_regions(m)
    assert set(got) == set(want)
    for k, (cx, cy) in want.items():
        assert got[k] == pytest.approx((cx, cy), abs=1e-3)


@pytest.fixture(scope="module")
def tekkotsu():
    cells = read_tm(TEKKOTSU / "7general.tm").cells
    frames = [read_png(TEKKOTSU / f"test{k}.png", 3) for k in range(1, 6)]
    return cells, frames


def test_real_frames_class_map_and_regions_exact(cli, tmp_path, tekkotsu):
    """The imported 7general.tm, loaded by the core's loader from the bundle, on the real frames."""
    from cmdash_tools.colortable.onboard import load_colortable
    from cmdash_tools.io.tables import load_bundle

    cells, frames = tekkotsu
    r = cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    assert r.exit_code == 0, r.output
    info = load_colortable(load_bundle(tmp_path / "b"))
    seg = make_segmenter(info, 208, 160, min_area=[1] * 7, use_merge=False, max_runs=208 * 160,
                         max_regions=208 * 160)
    for f in frames:
        seg.process(f)
        m = seg.class_map()
        assert np.array_equal(m, numpy_lookup(cells, f))
        assert not seg.overflow
        assert_same_regions(seg, m)


def test_random_frames_and_tables(rng):
    for shape in [(16, 64, 64), (32, 64, 64), (64, 64, 64), (4, 8, 256)]:
        cells = rng.integers(0, 6, shape, dtype=np.uint8)
        seg = make_segmenter(cells, 97, 61, max_runs=97 * 61, max_regions=97 * 61)
        f = rng.integers(0, 256, (61, 97, 3), dtype=np.uint8)
        seg.process(f)
        assert np.array_equal(seg.class_map(), numpy_lookup(cells, f))
        assert_same_regions(seg, seg.class_map())


def test_random_class_maps_regions_and_lists(rng):
    seg = _core.Segmenter(64, 48, 64 * 48, 64 * 48, [1, 1, 5, 1])
    for p in (0.03, 0.3, 0.9):
        noise = rng.random((48, 64)) < p
        m = np.repeat(np.repeat(rng.integers(0, 4, (12, 16)), 4, 0), 4, 1).astype(np.uint8)
        m[noise] = rng.integers(0, 4, int(noise.sum()))
        seg.process_class_map(m)
        assert_same_regions(seg, m)
        r = seg.regions()
        for c in range(1, 4):
            lst = seg.class_list(c)
            assert all(r["cls"][k] == c for k in lst)
            assert list(r["area"][lst]) == sorted(r["area"][lst], reverse=True)
            assert len(lst) == int(np.sum((r["cls"] == c) & (r["area"] >= (5 if c == 2 else 1))))
        runs = seg.runs()
        back = np.full_like(m, 255)
        for x0, x1, y, c, _ in runs:
            back[y, x0:x1 + 1] = c
        assert np.array_equal(back, m)


def test_fused_correction_equals_correct_then_lookup(rng):
    from cmdash_tools.chroma.calibrate import build_tables
    from cmdash_tools.chroma.model import random_coefficients

    t = build_tables(random_coefficients(rng), 208, 160)
    corr = (t["radius"], t["correction_y"], t["correction_u"], t["correction_v"])
    cells = rng.integers(0, 8, (32, 64, 64), dtype=np.uint8)
    seg = make_segmenter(cells, 208, 160, correction=corr)
    f = rng.integers(0, 256, (160, 208, 3), dtype=np.uint8)
    seg.process(f)
    r = t["radius"].astype(np.intp)
    fixed = np.stack([t[n][r, f[..., k]] for k, n in enumerate(["correction_y", "correction_u", "correction_v"])], -1)
    assert np.array_equal(seg.class_map(), numpy_lookup(cells, fixed))


def test_overflow_is_reported(tekkotsu):
    cells, frames = tekkotsu
    seg = make_segmenter(cells, 208, 160, max_runs=500, max_regions=100)
    seg.process(frames[2])
    assert seg.overflow and seg.num_runs == 500 and seg.runs_dropped > 0
    assert seg.num_regions <= 100


def test_bad_arguments_raise(rng):
    seg = _core.Segmenter(32, 24)
    with pytest.raises(ValueError, match="no colour table"):
        seg.process(np.zeros((24, 32, 3), np.uint8))
    with pytest.raises(ValueError, match="power of two"):
        seg.set_table(np.zeros((3, 64, 64), np.uint8))
    seg.set_table(np.zeros((16, 64, 64), np.uint8))
    with pytest.raises(ValueError, match="size"):
        seg.process(np.zeros((24, 31, 3), np.uint8))
    with pytest.raises(ValueError, match="beyond"):
        seg.set_correction(np.full((24, 32), 9, np.uint8), *(np.zeros((5, 256), np.uint8),) * 3)
    code, name = seg.load_table(np.frombuffer(b"CMDT" + bytes(40), np.uint8))
    assert code != 0 and "version" in name


def _tiny_set(path, rng, n=3):
    with ImageSetWriter(path, kind="field", camera={"width": 208, "height": 160, "fx": 191.9, "fy": 192.2,
                                                     "cx": 103.5, "cy": 79.5}) as w:
        for k in range(n):
            blocks = rng.integers(0, 256, (40, 52, 3), dtype=np.uint8)  # 4x4-pixel blocks: regions of all sizes
            w.add(f"{k:06d}", np.repeat(np.repeat(blocks, 4, 0), 4, 1))


def test_segment_command_writes_masks_and_regions(cli, tmp_path, rng, tekkotsu):
    cells, _ = tekkotsu
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    _tiny_set(tmp_path / "set", rng)
    r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "set", "-o", tmp_path / "seg", "--no-merge", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["frames"] == 3 and s["memory_bytes"]["table"] == 16 * 64 * 64
    doc = json.loads((tmp_path / "seg" / "regions.json").read_text())
    assert doc["format"] == "cmdash-regions/1" and doc["classes"][0] == "unclassified"
    for k, fr in enumerate(doc["frames"]):
        assert fr["overflow"] is False
        mask = read_png(tmp_path / "seg" / "masks" / f"{fr['id']}.png", 1)
        frame = read_png(tmp_path / "set" / "frames" / f"{fr['id']}.png", 3)
        assert np.array_equal(mask, numpy_lookup(cells, frame))
        want = skimage_regions(mask)
        # Without merging, regions.json lists each class's components of at least the .col's min_area (8).
        for reg in fr["regions"]:
            c = doc["classes"].index(reg["class"])
            u0, v0, u1, v1 = reg["bbox"]
            assert (c, u0, v0, u1, v1, reg["area"]) in want
            assert reg["area"] >= 8
        assert len(fr["regions"]) == sum(1 for key in want if key[5] >= 8)
    # Refuses to overwrite; --force replaces.
    r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "set", "-o", tmp_path / "seg"])
    assert r.exit_code == 1 and "already exists" in r.stderr


def test_segment_without_colortable_is_an_error(cli, tmp_path, rng):
    from cmdash_tools.io.tables import BundleWriter

    b = BundleWriter()
    b.add_table("radius", "radius", np.zeros((160, 208), np.uint8))
    b.write(tmp_path / "b")
    _tiny_set(tmp_path / "set", rng, 1)
    r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "set", "-o", tmp_path / "seg"])
    assert r.exit_code == 1 and "no colortable" in r.stderr and "manifest.json" in r.stderr
    assert not (tmp_path / "seg").exists()
