"""The table container: Python writer and reader, the core's loader, bundles, `tables inspect`."""

import json
import zlib

import numpy as np
import pytest

from cmdash_tools import core
from cmdash_tools.errors import DataError
from cmdash_tools.io import tables as T

KIND_CODE = T.KINDS


def test_round_trip_every_kind(rng):
    for kind, shape in [("radius", (160, 208)), ("correction", (131, 256)), ("colortable", (16, 64, 64)),
                        ("odometry", (16,)), ("kick", (4, 3))]:
        dt = T.DTYPES[T.KIND_DTYPE[kind]]
        a = (rng.random(shape) * 200).astype(dt)
        data = T.encode_table(kind, a)
        h, b = T.decode_table(data, "mem", kind)
        assert h.kind == kind and np.array_equal(a, b)
        assert h.version == 2 and h.crc32 == zlib.crc32(data[32:], zlib.crc32(data[:28]))


def test_core_accepts_what_python_writes(rng):
    a = rng.integers(0, 256, (131, 256), dtype=np.uint8)
    data = np.frombuffer(T.encode_table("correction", a), np.uint8)
    assert core._core.parse_table(data, KIND_CODE["correction"]) == (0, "ok")
    assert core._core.parse_table(data, KIND_CODE["radius"])[0] != 0


def test_python_and_core_refuse_every_corruption(rng):
    """Flip every byte and truncate at every length: both readers refuse, never read past the buffer."""
    a = rng.integers(0, 256, (3, 256), dtype=np.uint8)
    good = T.encode_table("correction", a)
    code = KIND_CODE["correction"]
    for i in range(len(good)):
        bad = bytearray(good)
        bad[i] ^= 0x5A
        assert core._core.parse_table(np.frombuffer(bytes(bad), np.uint8), code)[0] != 0, i
        with pytest.raises(DataError):
            T.decode_table(bytes(bad), "mem", "correction")
    for n in range(len(good)):
        assert core._core.parse_table(np.frombuffer(good[:n], np.uint8), code)[0] != 0, n
        with pytest.raises(DataError):
            T.decode_table(good[:n], "mem", "correction")


def _header_rewrites(good: bytes):
    """Every self-consistent header that keeps the payload length: each kind, each dtype, every
    factorisation of the element count into three dims (the original left out)."""
    magic, version, kind0, *dims0, dtype0, res, length, crc = T.HEADER.unpack_from(good)
    for kind in T.KINDS.values():
        for dtype, dt in T.DTYPES.items():
            n = length // dt.itemsize
            for d0 in (d for d in range(1, n + 1) if n % d == 0):
                for d1 in (d for d in range(1, n // d0 + 1) if (n // d0) % d == 0):
                    dims = (d0, d1, n // d0 // d1)
                    if (kind, dtype, dims) != (kind0, dtype0, tuple(dims0)):
                        yield kind, T.HEADER.pack(magic, version, kind, *dims, dtype, res, length, crc) + good[32:]


def test_python_and_core_refuse_every_header_rewrite_that_keeps_the_length(rng):
    """Permuted dims (32x64x64 -> 64x32x64), other kinds, other dtypes: refused by both readers when read
    as the kind the header claims (version 1 accepted those whose kind and dtype agree)."""
    good = T.encode_table("correction", rng.integers(0, 256, (3, 256), dtype=np.uint8))
    by_crc = 0
    for kind, bad in _header_rewrites(good):
        status, name = core._core.parse_table(np.frombuffer(bad, np.uint8), kind)
        assert status != 0, T.HEADER.unpack_from(bad)
        by_crc += "checksum" in name
        with pytest.raises(DataError):
            T.decode_table(bad, "mem", T.KIND_NAMES[kind])
    assert by_crc > 100


def test_version_one_is_refused_saying_how_to_rebuild(rng):
    a = rng.integers(0, 256, (3, 256), dtype=np.uint8).tobytes()
    v1 = T.HEADER.pack(b"CMDT", 1, 2, 3, 256, 1, 1, 0, len(a), zlib.crc32(a)) + a
    with pytest.raises(DataError, match="version 1 table.*rebuild it"):
        T.decode_table(v1, "mem", "correction")
    assert "rebuild" in core._core.parse_table(np.frombuffer(v1, np.uint8), 2)[1]


def test_a_tekkotsu_map_given_as_a_table_points_to_tables_import():
    with pytest.raises(DataError, match="tables import"):
        T.decode_table(b"TMAP\nYUV'8\n16 64 64\n" + bytes(64), "x.tm")


def test_bundle_write_inspect_and_extend(tmp_path, cli):
    w = T.BundleWriter()
    w.add_table("radius", "radius", np.zeros((160, 208), np.uint8), provenance={"input": "test"})
    w.add_json("notes", {"a": 1})
    out = tmp_path / "tables"
    w.write(out)
    b = T.load_bundle(out)
    assert b.read("radius").shape == (160, 208)
    assert b.extra("notes") == {"a": 1}
    r = cli(["tables", "inspect", out, "--json"])
    assert r.exit_code == 0
    info = json.loads(r.stdout)
    assert info["tables"]["radius"]["dims"] == [160, 208, 1]
    r = cli(["tables", "inspect", out / "radius.cmt"])
    assert r.exit_code == 0 and "radius table" in r.stdout
    # Extending in place keeps the old tables.
    w2 = T.BundleWriter(T.load_bundle(out))
    w2.add_table("odometry", "odometry", np.ones(4, np.float32))
    w2.write(out)
    assert set(T.load_bundle(out).tables) == {"radius", "odometry"}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_inspect_bad_table_is_one_line_error(tmp_path, cli):
    p = tmp_path / "bad.cmt"
    data = bytearray(T.encode_table("radius", np.zeros((4, 4), np.uint8)))
    data[40] ^= 1
    p.write_bytes(bytes(data))
    r = cli(["tables", "inspect", p])
    assert r.exit_code == 1
    assert "bad.cmt" in r.stderr and "checksum" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = cli(["tables", "inspect", tmp_path / "missing"])
    assert r.exit_code == 1 and "missing" in r.stderr


def test_bundle_with_missing_or_corrupt_table(tmp_path):
    w = T.BundleWriter()
    w.add_table("radius", "radius", np.zeros((8, 8), np.uint8))
    out = tmp_path / "b"
    w.write(out)
    (out / "radius.cmt").write_bytes((out / "radius.cmt").read_bytes()[:-3])
    with pytest.raises(DataError, match="radius.cmt"):
        T.load_bundle(out).read("radius")
    (out / "manifest.json").write_text("{not json")
    with pytest.raises(DataError, match="manifest.json"):
        T.load_bundle(out)
