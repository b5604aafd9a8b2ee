"""Deployable tables: the binary container (docs/formats.md, "Tables") and the bundle manifest.

One binary table: a 32-byte little-endian header (magic "CMDT", version 2, kind, three dims, dtype,
reserved, payload length, CRC-32 of the header's first 28 bytes and the payload) followed by the
payload. The dims are the payload array's C-order shape padded with 1s. A bundle is a folder of tables with one `manifest.json`
(`cmdash-tables/1`) holding each table's file, kind, shape, checksum and provenance.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import shutil
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import DataError
from . import schema as S
from .atomic import atomic_dir, read_input, read_json, write_bytes, write_json

MAGIC = b"CMDT"
VERSION = 2
HEADER = struct.Struct("<4sHH3IHHII")
assert HEADER.size == 32
CRC_OFFSET = 28  # the CRC covers header bytes [0, 28), then the payload
# Said when a version 1 table (CRC of the payload only) is met: how to get a version 2 one.
REBUILD = ("version 1 table: its header is not checksummed, rebuild it with the command that wrote it "
           "(calibrate color, train colortable, fit odometry or tables import; its manifest entry's "
           "provenance names the input)")
KINDS = {"radius": 1, "correction": 2, "colortable": 3, "odometry": 4, "kick": 5}
KIND_NAMES = {v: k for k, v in KINDS.items()}
DTYPES = {1: np.dtype("<u1"), 2: np.dtype("<u2"), 3: np.dtype("<i2"), 4: np.dtype("<f4")}
DTYPE_CODES = {np.dtype("u1"): 1, np.dtype("u2"): 2, np.dtype("i2"): 3, np.dtype("f4"): 4}
KIND_DTYPE = {"radius": 1, "correction": 1, "colortable": 1, "odometry": 4, "kick": 4}
# The array rank of the kinds whose shape is fixed: radius (H, W), correction (R, 256), colour table (NY, NU, NV).
KIND_NDIM = {"radius": 2, "correction": 2, "colortable": 3}
MANIFEST = "manifest.json"
BUNDLE_FORMAT = "cmdash-tables/1"


@dataclass
class TableHeader:
    version: int
    kind: str
    dims: tuple[int, int, int]
    dtype: np.dtype
    payload_length: int
    crc32: int


def encode_table(kind: str, array: np.ndarray) -> bytes:
    """The bytes of one table of `kind` holding `array` (up to 3-D)."""
    if kind not in KINDS:
        raise ValueError(f"unknown table kind {kind!r}")
    a = np.ascontiguousarray(array, dtype=DTYPES[KIND_DTYPE[kind]])
    if a.ndim > 3 or a.size == 0:
        raise ValueError("a table holds a non-empty array of at most 3 dimensions")
    dims = tuple(a.shape) + (1,) * (3 - a.ndim)
    payload = a.tobytes()
    head = HEADER.pack(MAGIC, VERSION, KINDS[kind], *dims, KIND_DTYPE[kind], 0, len(payload), 0)
    return head[:CRC_OFFSET] + struct.pack("<I", table_crc32(head, payload)) + payload


def table_crc32(header: bytes, payload: bytes) -> int:
    """The checksum a table's header holds: CRC-32 (zlib's) of header bytes [0, 28), then the payload."""
    return zlib.crc32(payload, zlib.crc32(header[:CRC_OFFSET]))


def decode_table(data: bytes, source: str | Path, expected_kind: str | None = None) -> tuple[TableHeader, np.ndarray]:
    """Check a table's bytes as the core's loader does; DataError naming `source` on any fault."""
    if len(data) < HEADER.size:
        raise DataError(source, f"too short for a table header ({len(data)} bytes)")
    magic, version, kind, d0, d1, d2, dtype, reserved, length, crc = HEADER.unpack_from(data)
    if magic != MAGIC:
        if data.startswith(b"TMAP") or data.lstrip().startswith(b"[Colors]"):
            raise DataError(source, "a Tekkotsu threshold map or CMVision colors.txt, not a cmdash table: "
                                    "convert it with `cmdash tables import FILE -o TABLES`")
        raise DataError(source, "bad magic (not a cmdash table)")
    if version == 1:
        raise DataError(source, REBUILD)
    if version != VERSION:
        raise DataError(source, f"unsupported table version {version} (this tool reads version {VERSION})")
    if kind not in KIND_NAMES:
        raise DataError(source, f"unknown table kind {kind}")
    kname = KIND_NAMES[kind]
    if expected_kind is not None and kname != expected_kind:
        raise DataError(source, f"is a {kname} table, expected {expected_kind}")
    if dtype != KIND_DTYPE[kname] or reserved != 0:
        raise DataError(source, f"bad element type {dtype} for a {kname} table")
    if len(data) - HEADER.size != length:
        raise DataError(source, f"length {len(data) - HEADER.size} does not match the header's {length} (truncated?)")
    dims = (d0, d1, d2)
    if min(dims) == 0 or d0 * d1 * d2 * DTYPES[dtype].itemsize != length:
        raise DataError(source, f"dimensions {dims} do not match the payload length {length}")
    payload = data[HEADER.size:]
    if table_crc32(data, payload) != crc:
        raise DataError(source, "checksum mismatch (corrupted header or payload)")
    arr = np.frombuffer(payload, dtype=DTYPES[dtype]).reshape(dims)
    if kname in KIND_NDIM:
        # A kind of fixed rank keeps it, even where a dimension is 1 (a 32x64x1 colour table).
        arr = arr.reshape(dims[:KIND_NDIM[kname]])
    else:
        while arr.ndim > 1 and arr.shape[-1] == 1:
            arr = arr[..., 0]
    return TableHeader(version, kname, dims, DTYPES[dtype], length, crc), arr


def read_table(path: str | Path, expected_kind: str | None = None) -> tuple[TableHeader, np.ndarray]:
    path = Path(path)
    return decode_table(read_input(path, "a table file", "no such table file"), path, expected_kind)


def write_table(path: str | Path, kind: str, array: np.ndarray) -> bytes:
    data = encode_table(kind, array)
    write_bytes(path, data)
    return data


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def dataset_hash(path: str | Path) -> str:
    """A short hash of an input data set: its set.json (or the file itself)."""
    p = Path(path)
    target = p / "set.json" if p.is_dir() else p
    try:
        return _sha256(target.read_bytes())[:16]
    except OSError:
        return "unknown"


class Bundle:
    """A folder of tables with one manifest. Tables are checked when read."""

    def __init__(self, root: Path, manifest: dict):
        self.root = root
        self.manifest = manifest

    @property
    def tables(self) -> dict:
        return self.manifest["tables"]

    def has(self, name: str) -> bool:
        return name in self.tables

    def path(self, name: str) -> Path:
        if name not in self.tables:
            raise DataError(self.root / MANIFEST, f"bundle has no {name!r} table")
        return self.root / self.tables[name]["file"]

    def raw(self, name: str) -> bytes:
        p = self.path(name)
        try:
            return p.read_bytes()
        except FileNotFoundError:
            raise DataError(p, "table listed in the manifest is missing") from None

    def read(self, name: str) -> np.ndarray:
        entry = self.tables.get(name)
        if entry is None:
            raise DataError(self.root / MANIFEST, f"bundle has no {name!r} table")
        return decode_table(self.raw(name), self.path(name), entry["kind"])[1]

    def info(self, name: str) -> dict:
        return self.tables[name]

    def extra(self, name: str):
        """A JSON document stored beside the tables (for example the fitted coefficients)."""
        f = self.manifest.get("files", {}).get(name)
        if f is None:
            raise DataError(self.root / MANIFEST, f"bundle has no {name!r} file")
        return read_json(self.root / f)


def load_bundle(path: str | Path) -> Bundle:
    root = Path(path)
    if not root.is_dir():
        raise DataError(root, "no such table bundle (expected a folder with manifest.json)")
    mp = root / MANIFEST
    m = read_json(mp, BUNDLE_FORMAT)
    if not isinstance(m.get("tables"), dict):
        raise DataError(mp, "manifest has no tables object")
    S.validate(m, manifest_schema(), mp)
    for name, entry in m["tables"].items():
        if not isinstance(entry, dict):
            raise DataError(mp, f"table {name!r}: entry must be an object with file and kind")
        if not _inside_bundle(entry.get("file")):
            raise DataError(mp, f"table {name!r}: file must be a relative file name inside the bundle, "
                                f"got {entry.get('file')!r}")
        if entry.get("kind") not in KINDS:
            raise DataError(mp, f"table {name!r}: unknown kind {entry.get('kind')!r}, expected one of "
                                f"{', '.join(KINDS)}")
    files = m.get("files", {})
    if not isinstance(files, dict):
        raise DataError(mp, "files must be an object of name: file")
    for name, f in files.items():
        if not _inside_bundle(f):
            raise DataError(mp, f"file {name!r}: must be a relative file name inside the bundle, got {f!r}")
    return Bundle(root, m)


def manifest_schema() -> dict:
    """manifest.json's types (the validation layer, io/schema.py): each table entry's file and kind; the
    colour table's metadata is checked where it is used (colortable/onboard.py)."""
    entry = S.obj({"file": S.NAME, "kind": {"enum": list(KINDS)}},
                  {"shape": S.array_of(S.number(1, 1 << 32, integer=True), 1)})
    return S.obj({"format": {"const": BUNDLE_FORMAT}, "tables": {"type": "object", "additionalProperties": entry}},
                 {"files": {"type": "object", "additionalProperties": S.NAME}})


def _inside_bundle(name) -> bool:
    """A bundle is self-contained: each file it lists is a relative path that stays inside it."""
    return isinstance(name, str) and bool(name) and not Path(name).is_absolute() and ".." not in Path(name).parts


class BundleWriter:
    """Builds a complete bundle: the tables of `base` (if any) plus new ones, written atomically.

    `-o` may name the same folder as `--tables`: the new bundle is assembled in a temporary folder
    and swapped in whole.
    """

    def __init__(self, base: Bundle | None = None):
        self.tables: dict[str, tuple[bytes, dict]] = {}
        self.files: dict[str, tuple[str, object]] = {}
        self.dirs: dict[str, Path] = {}
        self.base_manifest = base.manifest if base else None
        # Tables carried over from `base` unchanged, checked before they are written: the output must
        # be a bundle the robot can load, so a corrupt input table stops the run (naming its file)
        # unless this run replaces it.
        self._carried: dict[str, Path] = {}
        if base is not None:
            for name, entry in base.tables.items():
                self.tables[name] = (base.raw(name), dict(entry))
                self._carried[name] = base.path(name)
            for name, fname in base.manifest.get("files", {}).items():
                self.files[name] = (fname, read_json(base.root / fname))
            if (base.root / "reports").is_dir():
                self.dirs["reports"] = base.root / "reports"

    def add_table(self, name: str, kind: str, array: np.ndarray, provenance: dict | None = None,
                  file: str | None = None, **meta) -> None:
        data = encode_table(kind, array)
        a = np.asarray(array)
        entry = {"file": file or f"{name}.cmt", "kind": kind, "shape": list(a.shape), "bytes": len(data),
                 "crc32": table_crc32(data, data[HEADER.size:]), "sha256": _sha256(data),
                 "provenance": {"tool": f"cmdash-tools {__version__}",
                                "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                                **(provenance or {})}}
        entry.update(meta)
        self.tables[name] = (data, entry)
        self._carried.pop(name, None)

    def add_json(self, name: str, obj, file: str | None = None) -> None:
        self.files[name] = (file or f"{name}.json", obj)

    def add_dir(self, name: str, src: Path) -> None:
        """A folder (a report) copied into the bundle under the relative path `name`."""
        self.dirs[name] = Path(src)

    def write(self, out: str | Path, force: bool = False) -> Path:
        out = Path(out)
        for name, src in self._carried.items():
            decode_table(self.tables[name][0], src, self.tables[name][1]["kind"])
        same = self.base_manifest is not None and out.exists()
        with atomic_dir(out, force or same) as tmp:
            for name, (data, entry) in self.tables.items():
                (tmp / entry["file"]).write_bytes(data)
            for name, (fname, obj) in self.files.items():
                write_json(tmp / fname, obj)
            for name, src in self.dirs.items():
                shutil.copytree(src, tmp / name, dirs_exist_ok=True)
            manifest = {"format": BUNDLE_FORMAT, "tool": f"cmdash-tools {__version__}",
                        "updated": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                        "tables": {n: e for n, (_, e) in self.tables.items()},
                        "files": {n: f for n, (f, _) in self.files.items()}}
            write_json(tmp / MANIFEST, manifest)
        return out


def inspect_path(path: str | Path) -> dict:
    """Header and provenance of one table file, or a whole bundle's manifest with each table checked."""
    p = Path(path)
    if p.is_dir():
        b = load_bundle(p)
        out = {"bundle": str(p), "format": b.manifest["format"], "tables": {}, "files": b.manifest.get("files", {})}
        for name, entry in b.tables.items():
            h, _ = decode_table(b.raw(name), b.path(name), entry["kind"])
            out["tables"][name] = {"file": entry["file"], "kind": h.kind, "dims": list(h.dims),
                                   "dtype": str(h.dtype), "bytes": h.payload_length + HEADER.size,
                                   "crc32": f"{h.crc32:08x}", "provenance": entry.get("provenance", {})}
        return out
    h, _ = read_table(p)
    out = {"file": str(p), "kind": h.kind, "version": h.version, "dims": list(h.dims), "dtype": str(h.dtype),
           "bytes": h.payload_length + HEADER.size, "crc32": f"{h.crc32:08x}"}
    man = p.parent / MANIFEST
    if man.is_file():
        # The table was checked on its own; a broken manifest beside it only costs the provenance.
        try:
            m = load_bundle(p.parent).manifest
            for name, entry in m["tables"].items():
                if entry["file"] == p.name:
                    out["name"] = name
                    out["provenance"] = entry.get("provenance", {})
        except DataError as e:
            out["manifest_error"] = str(e)
    return out
