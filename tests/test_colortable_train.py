"""`cmdash train colortable`: histogram training beside the CMVision box baseline, with and without
chromatic correction; the training pieces; bad input."""

import json

import numpy as np
import pytest

from cmdash_tools.chroma.calibrate import build_tables
from cmdash_tools.chroma.model import distort, random_coefficients
from cmdash_tools.colortable.onboard import load_colortable
from cmdash_tools.colortable.train import TrainOptions, accumulate, assign_cells, fit_boxes, split_frames
from cmdash_tools.io.imageset import ImageSetWriter
from cmdash_tools.io.tables import BundleWriter, load_bundle

CAM = {"width": 208, "height": 160, "fx": 191.9, "fy": 192.2, "cx": 103.5, "cy": 79.5}
# True colours per class (Y, U, V); neighbours on purpose: orange/red/pink, skyblue/blue, white/yellow.
TRUE = {1: (90, 110, 105), 2: (200, 128, 128), 3: (130, 80, 190), 4: (180, 60, 150), 5: (150, 170, 95),
        6: (160, 120, 180), 7: (100, 105, 185), 8: (60, 165, 115), 9: (25, 128, 128)}


def labelled_frame(rng, coeffs=None, noise=5.0, unlabelled=0.05):
    blocks = rng.integers(1, 10, (10, 13))
    m = np.repeat(np.repeat(blocks, 16, 0), 16, 1).astype(np.uint8)
    true = np.array([TRUE[c] for c in range(1, 10)], float)[m - 1]
    true += rng.normal(0, noise, true.shape) * np.array([1.5, 1, 1])
    seen = distort(true, coeffs) if coeffs is not None else true
    frame = np.clip(np.floor(seen + 0.5), 0, 255).astype(np.uint8)
    mask = m.copy()
    mask[rng.random(m.shape) < unlabelled] = 0
    return frame, mask


def write_set(path, rng, n, coeffs=None, **kw):
    with ImageSetWriter(path, kind="field", camera=CAM) as w:
        for k in range(n):
            f, m = labelled_frame(rng, coeffs, **kw)
            w.add(f"{k:06d}", f, mask=m)


def oracle_bundle(path, coeffs):
    b = BundleWriter()
    kinds = {"radius": "radius", "correction_y": "correction", "correction_u": "correction",
             "correction_v": "correction"}
    for n, a in build_tables(coeffs, 208, 160).items():
        b.add_table(n, kinds[n], a)
    b.write(path)


def test_train_reports_table_beside_boxes(cli, tmp_path, rng):
    write_set(tmp_path / "set", rng, 6)
    r = cli(["train", "colortable", tmp_path / "set", "-o", tmp_path / "b", "--holdout", "0.34", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["train_frames"] == 4 and s["heldout_frames"] == 2 and s["table"]["shape"] == [32, 64, 64]
    t, b = s["figures"]["table"], s["figures"]["boxes"]
    assert t["accuracy"] > 0.97
    assert t["accuracy"] > b["accuracy"]  # overlapping neighbours: boxes cannot separate them
    assert set(t["per_class"]) == {"green", "white", "orange", "yellow", "skyblue", "pink", "red", "blue", "black"}
    for v in t["per_class"].values():
        assert 0 <= v["precision"] <= 1 and 0 <= v["recall"] <= 1
    rep = tmp_path / "b" / "reports" / "colortable"
    for f in ("index.html", "confusion.png", "heldout_frames.png", "report.json", "boxes_colors.txt"):
        assert (rep / f).is_file(), f
    info = load_colortable(load_bundle(tmp_path / "b"))
    assert info.classes[1] == "green" and info.canonical == info.classes and info.cells.shape == (32, 64, 64)
    assert info.entry["resolution"] == [32, 64, 64]
    # The fitted boxes are a usable CMVision file.
    r = cli(["tables", "import", rep / "boxes_colors.txt", "-o", tmp_path / "boxes"])
    assert r.exit_code == 0, r.output


def test_correction_is_used_and_its_value_reported(cli, tmp_path):
    rng = np.random.default_rng(7)
    coeffs = random_coefficients(rng)
    coeffs[:, :3] *= 2.5  # a strong vignette, so that the correction matters
    write_set(tmp_path / "set", rng, 6, coeffs)
    oracle_bundle(tmp_path / "corr", coeffs)
    import shutil

    shutil.copytree(tmp_path / "corr", tmp_path / "b")  # -o may name the --tables bundle: added in place
    r = cli(["train", "colortable", tmp_path / "set", "--tables", tmp_path / "b", "-o", tmp_path / "b",
             "--holdout", "0.34", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["corrected"] is True
    f = s["figures"]
    assert f["table"]["accuracy"] > f["table_uncorrected"]["accuracy"]
    assert f["table"]["accuracy"] > 0.97
    b = load_bundle(tmp_path / "b")
    assert b.has("radius") and b.has("colortable")  # the output bundle is complete


def test_eval_on_another_set(cli, tmp_path, rng):
    write_set(tmp_path / "a", rng, 3)
    write_set(tmp_path / "e", rng, 2)
    r = cli(["train", "colortable", tmp_path / "a", "-o", tmp_path / "b", "--eval", tmp_path / "e", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["train_frames"] == 3 and s["heldout_frames"] == 2 and s["figures"]["table"]["accuracy"] > 0.95


def test_smoothing_fills_near_cells_and_floors_the_rest():
    shape = (16, 64, 64)
    frame = np.array([[[128, 128, 128], [128, 129, 128]]], np.uint8)
    mask = np.array([[2, 2]], np.uint8)
    counts = accumulate([(frame, mask)], shape, 3)
    cells, st = assign_cells(counts, shape, TrainOptions(resolution=shape, smooth=4.0))
    assert st["seen_cells"] == 1
    assert cells[8, 32, 32] == 2 and cells[8, 33, 32] == 2 and cells[8, 34, 33] == 2  # unseen neighbours
    assert cells[8, 40, 32] == 0 and cells[0, 0, 0] == 0  # far away: none
    # Two classes on one cell: the confidence floor decides.
    mask2 = np.array([[1, 2]], np.uint8)
    frame2 = np.array([[[128, 128, 128], [128, 128, 128]]], np.uint8)
    counts2 = accumulate([(frame2, mask2)], shape, 3)
    assert assign_cells(counts2, shape, TrainOptions(resolution=shape, confidence=0.6))[0][8, 32, 32] == 0


def test_boxes_fit_separable_clusters_exactly(rng):
    shape = (8, 16, 16)
    counts = np.zeros((3, 8 * 16 * 16))
    c = counts.reshape(3, 8, 16, 16)
    c[1, 1:3, 2:5, 2:5] = rng.integers(1, 9, (2, 3, 3))
    c[2, 5:8, 10:12, 8:15] = rng.integers(1, 9, (3, 2, 7))
    boxes, table = fit_boxes(counts, shape)
    assert boxes[1] == (1, 2, 2, 4, 2, 4) and boxes[2] == (5, 7, 10, 11, 8, 14)
    assert (table[1:3, 2:5, 2:5] == 1).all() and (table[5:8, 10:12, 8:15] == 2).all()


def test_split_is_deterministic():
    assert split_frames(8, 0.25) == ([0, 1, 2, 4, 5, 6], [3, 7])
    assert split_frames(3, 0.0) == ([0, 1, 2], [])


def _error(r, name):
    assert r.exit_code == 1, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("training")]
    assert len(lines) == 1 and name in lines[0], r.stderr


def test_unlabelled_set_is_an_error(cli, tmp_path, rng):
    with ImageSetWriter(tmp_path / "set", kind="field", camera=CAM) as w:
        w.add("000001", labelled_frame(rng)[0])
    r = cli(["train", "colortable", tmp_path / "set", "-o", tmp_path / "b"])
    _error(r, "set.json")
    assert "not labelled" in r.stderr and not (tmp_path / "b").exists()


def test_mask_with_class_outside_the_list_is_an_error(cli, tmp_path, rng):
    with ImageSetWriter(tmp_path / "set", kind="field", camera=CAM, classes=["none", "green", "white"]) as w:
        for k in range(2):
            f, m = labelled_frame(rng)
            w.add(f"{k:06d}", f, mask=m)  # labels up to 9, the set lists 3 classes
    r = cli(["train", "colortable", tmp_path / "set", "-o", tmp_path / "b"])
    _error(r, "masks")
    assert "outside the set's 3 classes" in r.stderr and not (tmp_path / "b").exists()


def test_all_unlabelled_masks_are_an_error(cli, tmp_path, rng):
    with ImageSetWriter(tmp_path / "set", kind="field", camera=CAM) as w:
        for k in range(2):
            f, m = labelled_frame(rng)
            w.add(f"{k:06d}", f, mask=np.zeros_like(m))
    r = cli(["train", "colortable", tmp_path / "set", "-o", tmp_path / "b"])
    _error(r, "set.json")
    assert "label no pixel" in r.stderr


def test_bad_resolution_is_a_usage_error(cli, tmp_path, rng):
    write_set(tmp_path / "set", rng, 2)
    r = cli(["train", "colortable", tmp_path / "set", "-o", tmp_path / "b", "--resolution", "48x64x64"])
    assert r.exit_code == 2


def test_rendered_field_frames(cli, tmp_path):
    """The renderer's frames: held-out accuracy through the core, trained on one seed, scored on another."""
    r = cli(["synth", "field", tmp_path / "a", "--frames", "4", "--seed", "21", "--supersample", "1"])
    assert r.exit_code == 0, r.output
    r = cli(["synth", "field", tmp_path / "e", "--frames", "2", "--seed", "22", "--supersample", "1"])
    assert r.exit_code == 0, r.output
    r = cli(["train", "colortable", tmp_path / "a", "-o", tmp_path / "b", "--eval", tmp_path / "e", "--json"])
    assert r.exit_code == 0, r.output
    f = json.loads(r.stdout)["figures"]
    assert f["table"]["accuracy"] > 0.9
    r = cli(["segment", "--tables", tmp_path / "b", tmp_path / "e", "-o", tmp_path / "seg", "--no-merge",
             "--min-area", "1", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["frames"] == 2
    # Exactness on rendered frames: the masks are the table's lookup, the regions scikit-image's.
    from skimage.measure import label, regionprops

    from cmdash_tools.colortable.onboard import numpy_lookup
    from cmdash_tools.io.imageset import load_imageset, read_png

    cells = load_colortable(load_bundle(tmp_path / "b")).cells
    doc = json.loads((tmp_path / "seg" / "regions.json").read_text())
    e = load_imageset(tmp_path / "e")
    for i, fr in enumerate(doc["frames"]):
        mask = read_png(tmp_path / "seg" / "masks" / f"{fr['id']}.png", 1)
        assert np.array_equal(mask, numpy_lookup(cells, e.read_image(i)))
        want = sorted((doc["classes"][c], int(p.area), [p.bbox[1], p.bbox[0], p.bbox[3] - 1, p.bbox[2] - 1])
                      for c in range(1, len(doc["classes"])) for p in regionprops(label(mask == c, connectivity=1)))
        got = sorted((g["class"], g["area"], g["bbox"]) for g in fr["regions"])
        assert got == want
