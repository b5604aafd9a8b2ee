"""End to end: `cmdash synth uniform`, `calibrate color` (with a held-out set), `correct`, and bad input."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from cmdash_tools.chroma import model as M
from cmdash_tools.chroma.onboard import TABLE_NAMES, correction_from_coefficients
from cmdash_tools.chroma.sidecar import read_distortion
from cmdash_tools.io.imageset import ImageSetWriter, load_imageset
from cmdash_tools.io.tables import BundleWriter, load_bundle

from .conftest import run_cli

CAMERA = 7  # --coefficients-seed: one synthetic camera for training and held-out sets


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("chroma")
    for name, frames, seed in (("train", 12, 1), ("held", 6, 2)):
        res = run_cli(["synth", "uniform", d / name, "--frames", frames, "--seed", seed,
                       "--coefficients-seed", CAMERA, "--json"])
        assert res.exit_code == 0, res.output
    res = run_cli(["calibrate", "color", d / "train", "-o", d / "tables", "--holdout", d / "held", "--json"])
    assert res.exit_code == 0, res.output
    return d, json.loads(res.stdout)


def test_synth_uniform_set_and_sidecar(work):
    d, _ = work
    s = load_imageset(d / "train")
    assert s.kind == "uniform" and len(s) == 12
    assert {f.surface for f in s.frames} == {"yellow_goal", "skyblue_goal", "white_wall"}
    for i in range(len(s)):
        assert s.read_image(i).shape == (160, 208, 3)
    # The truth lives beside the set, not in it; the held-out set has the same camera.
    assert not any(p.name.endswith("distortion.json") for p in (d / "train").rglob("*"))
    truth = read_distortion(d / "train.distortion.json")
    np.testing.assert_array_equal(truth, read_distortion(d / "held.distortion.json"))
    assert M.intensity(truth[0, 3:], 128.0) == pytest.approx(1.0)
    # Another seed with the same camera gives other frames.
    assert not np.array_equal(s.read_image(0), load_imageset(d / "held").read_image(0))
    res = run_cli(["synth", "uniform", d / "train", "--frames", 3])
    assert res.exit_code == 1 and "already exists" in res.stderr


def test_holdout_removes_90_percent_of_the_oracle(work):
    """The accuracy criterion of issue 3, figures from the command's --json."""
    _, s = work
    h = s["holdout"]["channels"]
    for ch in M.CHANNELS:
        f = h[ch]
        print(f"{ch}: energy before {f['energy_before']:.0f}, removed by the fit {f['removed']:.0f}, "
              f"by the oracle {f['removed_oracle']:.0f} ({f['fraction_of_oracle']:.3f})")
        assert f["removed_oracle"] > 0
        assert f["removed"] >= 0.9 * f["removed_oracle"]
        assert f["target_met"]
    assert s["holdout"]["truth"].endswith("held.distortion.json")


def test_bundle_contents_and_boot_tables(work):
    d, s = work
    b = load_bundle(d / "tables")
    assert set(TABLE_NAMES) <= set(b.tables)
    assert s["tables"] == list(TABLE_NAMES)
    doc = b.extra("chroma")
    coeffs = np.array(doc["array"])
    assert coeffs.shape == (3, 6)
    for c, ch in enumerate(M.CHANNELS):
        assert doc["coefficients"][ch]["radial"] == coeffs[c, :3].tolist()
        assert s["channels"][ch]["sse_after"] < s["channels"][ch]["sse_before"]
        assert doc["residuals"][ch]["rms_after"] < doc["residuals"][ch]["rms_before"]
    radius = b.read("radius")
    assert radius.shape == (160, 208) and radius.dtype == np.uint8
    np.testing.assert_array_equal(radius, M.radius_table(208, 160))
    # The robot's boot-time tables from the 18 stored coefficients equal the written ones.
    corr = correction_from_coefficients(coeffs, 208, 160)
    np.testing.assert_array_equal(corr.radius_table(), radius)
    for c, name in enumerate(TABLE_NAMES[1:]):
        t = b.read(name)
        assert t.shape == (M.n_radii(208, 160), 256)
        np.testing.assert_array_equal(corr.table(c), t)
        np.testing.assert_array_equal(M.correction_table(coeffs[c], t.shape[0]), t)
    assert doc["input"]["hash"] and doc["input"]["frames"] == 12
    rep = d / "tables" / "reports" / "color"
    assert (rep / "index.html").is_file()
    for png in ("radial_Y.png", "radial_U.png", "radial_V.png", "residual_sample.png", "model.png"):
        assert png in (rep / "index.html").read_text() and cv2.imread(str(rep / png)) is not None


def test_correct_writes_the_core_output_with_the_same_names(work, tmp_path):
    d, _ = work
    # A set with its own file names and masks, to see them kept.
    src = tmp_path / "src"
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (160, 208, 3), dtype=np.uint8) for _ in range(3)]
    with ImageSetWriter(src, kind="field", camera={"width": 208, "height": 160, "fx": 191.9, "fy": 192.2,
                                                     "cx": 103.5, "cy": 79.5}) as w:
        for i, f in enumerate(frames):
            w.add(f"f{i}", f, mask=np.full((160, 208), i, np.uint8), image_file=f"img/shot_{i}.png",
                  mask_file=f"lab/shot_{i}.png", robot_pose=[1.0, 2.0, 0.5])
    res = run_cli(["correct", "--tables", d / "tables", src, "-o", tmp_path / "out", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["frames"] == 3
    out = load_imageset(tmp_path / "out")
    ref = load_imageset(src)
    assert out.kind == "field"
    corr = correction_from_coefficients(np.array(load_bundle(d / "tables").extra("chroma")["array"]), 208, 160)
    for i in range(3):
        assert out.frames[i].id == ref.frames[i].id and out.frames[i].image == ref.frames[i].image
        assert out.frames[i].mask == ref.frames[i].mask and out.frames[i].robot_pose == [1.0, 2.0, 0.5]
        expect = np.empty_like(frames[i])
        corr.apply(frames[i], expect)
        np.testing.assert_array_equal(out.read_image(i), expect)
        np.testing.assert_array_equal(out.read_mask(i), ref.read_mask(i))


def test_tables_base_is_carried_and_in_place(work, tmp_path):
    d, _ = work
    base = tmp_path / "base"
    w = BundleWriter()
    w.add_table("colortable", "colortable", np.zeros((16, 64, 64), np.uint8))
    w.write(base)
    res = run_cli(["calibrate", "color", d / "train", "--tables", base, "-o", tmp_path / "both", "--json"])
    assert res.exit_code == 0, res.output
    assert {"colortable", *TABLE_NAMES} <= set(load_bundle(tmp_path / "both").tables)
    # -o naming the --tables bundle adds in place.
    res = run_cli(["calibrate", "color", d / "train", "--tables", base, "-o", base, "--json"])
    assert res.exit_code == 0, res.output
    assert {"colortable", *TABLE_NAMES} <= set(load_bundle(base).tables)


# --- bad input: exit 1, one line naming the file, nothing written ---------------------------------

def _refused(args, names, out):
    res = run_cli(args)
    assert res.exit_code == 1, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert str(names) in lines[0], lines[0]
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}.*"))  # no temporary left behind
    return lines[0]


def _copy_set(work, tmp_path, name="train"):
    d, _ = work
    dst = tmp_path / name
    shutil.copytree(d / name, dst)
    return dst


def test_field_set_refused(work, tmp_path):
    s = _copy_set(work, tmp_path)
    meta = json.loads((s / "set.json").read_text())
    meta["kind"] = "field"
    (s / "set.json").write_text(json.dumps(meta))
    msg = _refused(["calibrate", "color", s, "-o", tmp_path / "t"], s / "set.json", tmp_path / "t")
    assert "uniform" in msg


def test_wrong_size_frame_refused(work, tmp_path):
    s = _copy_set(work, tmp_path)
    cv2.imwrite(str(s / "frames" / "000005.png"), np.full((80, 104, 3), 128, np.uint8))
    msg = _refused(["calibrate", "color", s, "-o", tmp_path / "t"], s / "frames" / "000005.png", tmp_path / "t")
    assert "104x80" in msg


def test_single_frame_surface_refused(tmp_path):
    s = tmp_path / "four"
    assert run_cli(["synth", "uniform", s, "--frames", 4, "--seed", 3]).exit_code == 0
    msg = _refused(["calibrate", "color", s, "-o", tmp_path / "t"], s / "set.json", tmp_path / "t")
    assert "single frame" in msg and "skyblue_goal" in msg


def test_missing_surface_refused(work, tmp_path):
    s = _copy_set(work, tmp_path)
    meta = json.loads((s / "set.json").read_text())
    del meta["frames"][2]["surface"]
    (s / "set.json").write_text(json.dumps(meta))
    msg = _refused(["calibrate", "color", s, "-o", tmp_path / "t"], s / "set.json", tmp_path / "t")
    assert "surface" in msg


def test_saturated_frame_refused(work, tmp_path):
    s = _copy_set(work, tmp_path)
    p = s / "frames" / "000003.png"
    img = cv2.imread(str(p))
    img[:40] = 255  # a quarter of the frame blown out
    cv2.imwrite(str(p), img)
    msg = _refused(["calibrate", "color", s, "-o", tmp_path / "t"], p, tmp_path / "t")
    assert "clipped" in msg


def test_a_few_clipped_pixels_are_left_out(work, tmp_path):
    s = _copy_set(work, tmp_path)
    p = s / "frames" / "000003.png"
    img = cv2.imread(str(p))
    img[0, :20] = 255  # 20 pixels: below the 1% limit
    cv2.imwrite(str(p), img)
    res = run_cli(["calibrate", "color", s, "-o", tmp_path / "t", "--json"])
    assert res.exit_code == 0, res.output
    doc = load_bundle(tmp_path / "t").extra("chroma")
    assert doc["residuals"]["Y"]["clipped_excluded"] >= 20


@pytest.mark.parametrize("damage", ["truncate", "corrupt", "missing"])
@pytest.mark.parametrize("table", ["radius", "correction_u"])
def test_bad_table_refused_by_correct(work, tmp_path, damage, table):
    d, _ = work
    tables = tmp_path / "tables"
    shutil.copytree(d / "tables", tables)
    f = tables / f"{table}.cmt"
    data = bytearray(f.read_bytes())
    if damage == "truncate":
        f.write_bytes(bytes(data[: len(data) // 2]))
    elif damage == "corrupt":
        data[100] ^= 0x10
        f.write_bytes(bytes(data))
    else:
        f.unlink()
    msg = _refused(["correct", "--tables", tables, d / "held", "-o", tmp_path / "out"], f, tmp_path / "out")
    assert {"truncate": "length", "corrupt": "checksum", "missing": "missing"}[damage] in msg


def test_correct_refuses_tables_of_another_size(work, tmp_path):
    d, _ = work
    small = tmp_path / "small"
    with ImageSetWriter(small, kind="uniform", camera={"width": 40, "height": 30, "fx": 40, "fy": 40,
                                                       "cx": 19.5, "cy": 14.5}) as w:
        w.add("a", np.zeros((30, 40, 3), np.uint8), surface="white_wall")
    _refused(["correct", "--tables", d / "tables", small, "-o", tmp_path / "out"], small / "set.json",
             tmp_path / "out")


def test_holdout_of_another_size_refused(work, tmp_path):
    d, _ = work
    small = tmp_path / "small"
    with ImageSetWriter(small, kind="uniform", camera={"width": 40, "height": 30, "fx": 40, "fy": 40,
                                                       "cx": 19.5, "cy": 14.5}) as w:
        w.add("a", np.full((30, 40, 3), 100, np.uint8), surface="white_wall")
    msg = _refused(["calibrate", "color", d / "train", "-o", tmp_path / "t", "--holdout", small], small / "set.json",
                   tmp_path / "t")
    assert "40x30" in msg
