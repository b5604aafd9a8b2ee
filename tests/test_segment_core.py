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


def _real_correction():
    from cmdash_tools.chroma.calibrate import build_tables
    from cmdash_tools.chroma.model import random_coefficients

    t = build_tables(random_coefficients(np.random.default_rng(4)), 208, 160)
    return (t["radius"], t["correction_y"], t["correction_u"], t["correction_v"])


def _everything(seg):
    return seg.class_map(), seg.runs(), seg.regions(), [seg.class_list(c) for c in range(7)]


def _assert_same(a, b):
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[2].keys() == b[2].keys() and all(np.array_equal(a[2][k], b[2][k]) for k in a[2])
    assert a[3] == b[3]


@pytest.mark.parametrize("corrected", [False, True])
def test_run_scans_identical_and_exact_on_the_real_frames(tekkotsu, corrected):
    """Vector, word and scalar run scans: byte-identical runs, regions and lists on the five real
    frames, with and without the fused correction and the noise filter; without the filter each
    path's regions equal scikit-image's labelling of its class map."""
    cells, frames = tekkotsu
    corr = _real_correction() if corrected else None
    for noise, merge in [(False, None), (True, None), (False, [0.75] * 7), (True, [0.75] * 7)]:
        segs = {scan: make_segmenter(cells, 208, 160, correction=corr, min_area=[8] * 7, merge=merge,
                                     max_runs=208 * 160, max_regions=208 * 160, run_scan=scan, noise_filter=noise)
                for scan in ("scalar", "word", "vector")}
        for f in frames:
            got = {}
            for scan, seg in segs.items():
                seg.process(f)
                got[scan] = _everything(seg)
                if merge is None:  # merging changes regions on purpose
                    assert_same_regions(seg, seg.class_map())
            _assert_same(got["vector"], got["scalar"])
            _assert_same(got["word"], got["scalar"])


def test_run_scans_identical_on_random_class_maps(rng):
    for w, h in [(208, 160), (17, 5), (64, 9), (1, 1)]:
        for p in (0.05, 0.5, 1.0):
            m = rng.integers(0, 5, (h, w), dtype=np.uint8)
            keep = rng.random((h, w)) >= p
            m[keep] = np.repeat(np.arange(w)[None, :] // 6 % 5, h, 0)[keep].astype(np.uint8)
            for noise, merge in [(False, []), (True, []), (True, [0.0, 0.6])]:
                out = {}
                for scan in ("scalar", "word", "vector"):
                    seg = _core.Segmenter(w, h, w * h, w * h, [1, 1, 3, 1, 1], merge, run_scan=scan,
                                          noise_filter=noise)
                    seg.process_class_map(m)
                    out[scan] = (seg.class_map(), seg.runs(), seg.regions(), [seg.class_list(c) for c in range(5)])
                    if not merge:
                        assert_same_regions(seg, seg.class_map())
                _assert_same(out["vector"], out["scalar"])
                _assert_same(out["word"], out["scalar"])


def test_noise_filter_on_the_real_frames(tekkotsu):
    """Fewer runs and regions; the runs rebuild the filtered class map, which differs from the
    table lookup only where speckle was dropped (to class 0) or a gap bridged: a pixel given a class
    lies between two unchanged pixels of that class in its row."""
    cells, frames = tekkotsu
    plain = make_segmenter(cells, 208, 160, max_runs=208 * 160, max_regions=208 * 160)
    filt = make_segmenter(cells, 208, 160, max_runs=208 * 160, max_regions=208 * 160, noise_filter=True)
    assert filt.noise_filter and not plain.noise_filter
    for f in frames:
        plain.process(f)
        filt.process(f)
        assert filt.num_runs < 0.8 * plain.num_runs and filt.num_regions < plain.num_regions
        m, raw = filt.class_map(), numpy_lookup(cells, f)
        changed = m != raw
        assert changed.any()
        for y, x in np.argwhere(changed & (m != 0)):
            left = [u for u in range(x - 1, -1, -1) if not changed[y, u]]
            right = [u for u in range(x + 1, 208) if not changed[y, u]]
            assert left and right and m[y, left[0]] == m[y, x] == m[y, right[0]]
        back = np.full_like(m, 255)
        for x0, x1, y, c, _ in filt.runs():
            back[y, x0:x1 + 1] = c
        assert np.array_equal(back, m)


def test_segment_command_noise_filter(cli, tmp_path):
    from .independent_data import tekkotsu_set

    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    entry = manifest["tables"]["colortable"]
    assert entry["noise_filter"] == {"enabled": False, "max_run": 4, "min_burst": 4, "max_gap": 4}
    tekkotsu_set(tmp_path / "set")
    outs = {}
    for flag in ("--no-noise-filter", "--noise-filter"):
        r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "set", "-o", tmp_path / flag, flag, "--json"])
        assert r.exit_code == 0, r.output
        outs[flag] = json.loads(r.stdout)
        doc = json.loads((tmp_path / flag / "regions.json").read_text())
        assert doc["noise_filter"]["enabled"] is (flag == "--noise-filter")
    assert outs["--noise-filter"]["runs"] < outs["--no-noise-filter"]["runs"]
    assert outs["--noise-filter"]["regions"] < outs["--no-noise-filter"]["regions"]


def test_bad_noise_filter_entry_is_one_line(cli, tmp_path):
    cli(["tables", "import", TEKKOTSU / "7general.tm", "--colors", TEKKOTSU / "default.col", "-o", tmp_path / "b"])
    path = tmp_path / "b" / "manifest.json"
    text = path.read_text().replace('"min_burst": 4', '"min_burst": "four"')
    assert text != path.read_text()
    path.write_text(text)
    _tiny_set(tmp_path / "set", np.random.default_rng(1), 1)
    r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "set", "-o", tmp_path / "seg"])
    assert r.exit_code == 1 and "noise_filter.min_burst" in r.stderr and "manifest.json" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "seg").exists()


def test_profile_times_every_step_and_leaves_the_outputs_of_process(tekkotsu):
    """The bench's split: a CPU time for each step alone and for process() itself; the segmenter's
    outputs after profiling equal a plain process() of the same frame."""
    from cmdash_tools.bench.segmentation import STEPS, split_of

    cells, frames = tekkotsu
    seg = make_segmenter(cells, 208, 160, min_area=[8] * 7, merge=[0.75] * 7, noise_filter=True)
    t = seg.profile(np.stack(frames[:2]), passes=3)
    assert len(t) == len(STEPS) + 1
    assert all(x >= 0 for x in t) and t[0] > 0 and t[-1] > 0
    split = split_of(seg, np.stack(frames[-1:]), passes=3)
    assert set(split) == set(STEPS) | {"steps_sum", "total"}
    profiled = _everything(seg)
    fresh = make_segmenter(cells, 208, 160, min_area=[8] * 7, merge=[0.75] * 7, noise_filter=True)
    fresh.process(frames[-1])
    _assert_same(profiled, _everything(fresh))


def test_default_capacity_holds_a_speckled_frame():
    # Runs of three pixels everywhere: 70 a row, 11,200 a frame, more than W*H/4 (8,320, the old
    # default, which dropped the bottom rows: the nearest ground) and under W*H/2 (16,640).
    seg = _core.Segmenter(208, 160, 0, 0, [1, 1, 1, 1])
    m = ((np.arange(208)[None, :] // 3 + np.arange(160)[:, None] // 3) % 4).astype(np.uint8)
    seg.process_class_map(m)
    assert not seg.overflow and seg.runs_dropped == 0
    assert seg.num_runs == 70 * 160
    runs = seg.runs()
    assert max(y for _, _, y, _, _ in runs) == 159
