"""The core's colour correction through the binding: boot-time tables and lookups against Python's."""

from __future__ import annotations

import numpy as np
import pytest

from cmdash_tools import _core
from cmdash_tools.chroma import model as M
from cmdash_tools.chroma.onboard import TABLE_NAMES, correct_frame, correction_from_bytes, correction_from_coefficients
from cmdash_tools.errors import DataError
from cmdash_tools.io.tables import encode_table


def _table_bytes(coeffs, w, h):
    nr = M.n_radii(w, h)
    out = {"radius": encode_table("radius", M.radius_table(w, h))}
    for c, name in enumerate(TABLE_NAMES[1:]):
        out[name] = encode_table("correction", M.correction_table(coeffs[c], nr))
    return out


def _extreme_coefficients(rng):
    """Coefficients that drive many entries into the clamps and onto rounding half-points."""
    c = M.random_coefficients(rng) * rng.uniform(1, 8)
    c[:, 0] += rng.choice([-0.5, 0.5, 20.0, -20.0], 3)
    return c


@pytest.mark.parametrize("size", [(208, 160), (31, 17), (2, 2), (1, 5)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_boot_tables_equal_python_tables_entry_for_entry(size, seed):
    w, h = size
    rng = np.random.default_rng(seed)
    for coeffs in (M.random_coefficients(rng, w, h), _extreme_coefficients(rng)):
        corr = correction_from_coefficients(coeffs, w, h)
        assert (corr.width, corr.height, corr.nradius) == (w, h, M.n_radii(w, h))
        np.testing.assert_array_equal(corr.radius_table(), M.radius_table(w, h))
        for c in range(3):
            np.testing.assert_array_equal(corr.table(c), M.correction_table(coeffs[c], M.n_radii(w, h)))


def test_rounding_half_up_and_clamp_match():
    # Radial constant 0.5 and Intensity 1: every corrected value lies on a half-point.
    coeffs = np.tile([0.5, 0, 0, 1, 0, 0], (3, 1)).astype(float)
    coeffs[1] = [-300, 0, 0, 1, 0, 0]   # clamps high
    coeffs[2] = [300, 0, 0, 1, 0, 0]    # clamps low
    corr = correction_from_coefficients(coeffs, 8, 6)
    p = np.arange(256)
    np.testing.assert_array_equal(corr.table(0)[0], np.clip(np.floor(p - 0.5 + 0.5), 0, 255))
    assert (corr.table(1) == 255).all() and (corr.table(2) == 0).all()


def test_core_correction_equals_numpy_lookup(rng):
    w, h = 208, 160
    coeffs = M.random_coefficients(rng)
    corr = correction_from_bytes(_table_bytes(coeffs, w, h))
    radius = M.radius_table(w, h)
    luts = [M.correction_table(coeffs[c], M.n_radii(w, h)) for c in range(3)]
    for _ in range(5):
        frame = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        ref = np.stack([luts[c][radius, frame[..., c]] for c in range(3)], -1)
        out = np.full_like(frame, 7)
        corr.apply(frame, out)
        np.testing.assert_array_equal(out, ref)
        inplace = frame.copy()
        correct_frame(corr, inplace, out=inplace)
        np.testing.assert_array_equal(inplace, ref)


def test_loaded_and_built_corrections_agree(rng):
    coeffs = M.random_coefficients(rng)
    a = correction_from_bytes(_table_bytes(coeffs, 208, 160))
    b = correction_from_coefficients(coeffs, 208, 160)
    np.testing.assert_array_equal(a.radius_table(), b.radius_table())
    for c in range(3):
        np.testing.assert_array_equal(a.table(c), b.table(c))


@pytest.mark.parametrize("which", range(4))
def test_refused_table_names_the_table_and_keeps_nothing(which):
    good = _table_bytes(M.random_coefficients(np.random.default_rng(1)), 40, 30)
    name = TABLE_NAMES[which]
    for bad, status in ((good[name][:-3], "truncated"), (good[name][:40] + bytes([good[name][40] ^ 1]) + good[name][41:],
                                                        "checksum")):
        corr = _core.ColorCorrection()
        corr.build_from_coefficients(np.zeros(18) + [0, 0, 0, 1, 0, 0] * 3, 40, 30)
        bufs = [np.frombuffer(good[n] if n != name else bad, np.uint8) for n in TABLE_NAMES]
        with pytest.raises(ValueError, match=status):
            corr.load(*bufs)
        assert corr.failed_table == which and not corr.loaded
        with pytest.raises(DataError) as e:
            correction_from_bytes({n: good[n] if n != name else bad for n in TABLE_NAMES},
                                  {n: f"/b/{n}.cmt" for n in TABLE_NAMES})
        assert e.value.path == f"/b/{name}.cmt" and status in e.value.problem


def test_correction_tables_must_cover_every_radius():
    coeffs = M.random_coefficients(np.random.default_rng(2))
    t = _table_bytes(coeffs, 40, 30)
    short = encode_table("correction", M.correction_table(coeffs[1], M.n_radii(40, 30) - 1))
    with pytest.raises(DataError, match="dimensions") as e:
        correction_from_bytes({**t, "correction_u": short}, {n: f"/b/{n}.cmt" for n in TABLE_NAMES})
    assert e.value.path == "/b/correction_u.cmt"  # it disagrees with correction_y
    # All three one row short: the radius table names a row none of them has, and says so.
    shorts = {n: encode_table("correction", M.correction_table(coeffs[c], M.n_radii(40, 30) - 1))
              for c, n in enumerate(TABLE_NAMES[1:])}
    with pytest.raises(DataError, match=r"radii reach \d+ but the correction tables have \d+ rows") as e:
        correction_from_bytes({**t, **shorts}, {n: f"/b/{n}.cmt" for n in TABLE_NAMES})
    assert e.value.path == "/b/radius.cmt"
    # A correction table where the radius table should be.
    with pytest.raises(DataError, match="kind"):
        correction_from_bytes({**t, "radius": t["correction_y"]})


def test_apply_refuses_wrong_frames(rng):
    corr = correction_from_coefficients(M.random_coefficients(rng), 40, 30)
    good = np.zeros((30, 40, 3), np.uint8)
    with pytest.raises(ValueError, match="40x30"):
        corr.apply(np.zeros((31, 40, 3), np.uint8), np.zeros((31, 40, 3), np.uint8))
    with pytest.raises(ValueError):
        corr.apply(good, np.zeros((30, 41, 3), np.uint8))
    with pytest.raises(TypeError):
        corr.apply(good.astype(np.float32), good)
    with pytest.raises(TypeError):
        corr.apply(good, good[:, ::2])  # not C-contiguous: no hidden copy into a temporary
    with pytest.raises(ValueError, match="no correction"):
        _core.ColorCorrection().apply(good, good.copy())
    with pytest.raises(DataError):
        correction_from_coefficients(np.full((3, 6), np.nan), 40, 30)
