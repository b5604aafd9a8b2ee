"""Colour-table interchange: Tekkotsu `.tm` threshold maps with their `.col` colour lists, and
CMVision `colors.txt` threshold boxes (docs/colortable.md has the byte-level description).

Tekkotsu `.tm` (exact, both ways): three text lines then the cells, one byte each,
    TMAP\\n
    YUV'8\\n            cells in [y][u][v] order   (YUV8\\n: [y][v][u], read and written too)
    16 64 64\\n         NY NU NV (as listed in the file: for YUV8 the last two are NV NU)
    <NY*NU*NV bytes>
a pixel (y, u, v) reads cell [y >> 4][u >> 2][v >> 2] for the ERS-7's 16 x 64 x 64 maps.

Tekkotsu `.col`: one line per class, `index (r g b) "name" min_area merge_threshold`; `#` starts
a comment line. min_area is the smallest region kept, merge_threshold CMVision's density merge
threshold (>= 1 disables merging).

CMVision `colors.txt` (lossy, boxes): a `[Colors]` section of `(r,g,b) merge expected_num name`
lines and a `[Thresholds]` section of `(ymin:ymax,umin:umax,vmin:vmax)` lines, one per colour, in
the same order; inclusive 8-bit bounds. A pixel takes the first colour (in file order) whose box
holds it, else none. CMVision colour i is our class i + 1 (class 0 is "none"), unless the first
colour is itself called none/unclassified/background, in which case colour i is class i.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io import schema as S
from ..io.atomic import read_input, read_input_text

TM_MAGIC = "TMAP"
TM_TYPES = ("YUV'8", "YUV8")  # [y][u][v] and [y][v][u] cell orders
# Tekkotsu reads exactly NY*NU*NV cells and ignores what follows; real maps (7red.tm) carry a stray
# trailing byte. A few such bytes are accepted (and kept), more mean the file is not what it says.
MAX_TM_TRAILER = 8
NONE_NAMES = ("none", "unclassified", "background")


# --------------------------------------------------------------------------------------------
# Tekkotsu .tm


@dataclass
class ThresholdMap:
    """A Tekkotsu threshold map: cells (NY, NU, NV) uint8 in [y][u][v] order, and its header text."""

    cells: np.ndarray
    tm_type: str = "YUV'8"
    header: str = ""  # the file's three header lines, kept so export reproduces it byte for byte
    trailer: bytes = b""  # bytes after the cells (Tekkotsu's reader ignores them), kept for the same reason


# A class's minimum region area (pixels: at most a 1000 x 1000 image) and merge density (0..1), the
# ranges any .col or colors.txt value must fall in (the validation layer, io/schema.py).
COL_VALUES = S.obj(optional={"min_area": S.number(1, 1_000_000, integer=True), "merge": S.number(0, 1)})


def _power_of_two(n: int) -> bool:
    return 1 <= n <= 256 and (n & (n - 1)) == 0


def decode_tm(data: bytes, source: str | Path) -> ThresholdMap:
    """Parse the bytes of a `.tm` file; DataError naming `source` on a bad header or length."""
    pos, lines = 0, []
    for _ in range(3):
        nl = data.find(b"\n", pos, pos + 256)
        if nl < 0:
            what = ["the TMAP magic", "the type line (YUV'8 or YUV8)", "the size line (NY NU NV)"][len(lines)]
            raise DataError(source, f"not a Tekkotsu threshold map: header ends before {what}")
        lines.append(data[pos:nl])
        pos = nl + 1
    try:
        text = [ln.decode("ascii") for ln in lines]
    except UnicodeDecodeError:
        raise DataError(source, "not a Tekkotsu threshold map: header is not ASCII text") from None
    if text[0][:4] != TM_MAGIC:
        raise DataError(source, f"not a Tekkotsu threshold map: first line is {text[0][:16]!r}, expected 'TMAP'")
    if text[1] not in TM_TYPES:
        raise DataError(source, f"unsupported threshold map type {text[1][:16]!r} (expected YUV'8 or YUV8, 8-bit cells)")
    parts = text[2].split()
    if len(parts) != 3 or not all(p.isdigit() for p in parts):
        raise DataError(source, f"bad size line {text[2][:32]!r}, expected three integers 'NY NU NV'")
    dims = tuple(int(p) for p in parts)
    if not all(_power_of_two(d) for d in dims):
        raise DataError(source, f"sizes {dims} must each be a power of two in 1..256")
    n = dims[0] * dims[1] * dims[2]
    payload = data[pos:]
    if len(payload) < n or len(payload) > n + MAX_TM_TRAILER:
        raise DataError(source, f"payload is {len(payload)} bytes, the header's {dims[0]} {dims[1]} {dims[2]} "
                                f"needs {n} (truncated or padded file)")
    trailer = payload[n:]
    raw = np.frombuffer(payload[:n], np.uint8).reshape(dims)
    cells = raw.copy() if text[1] == "YUV'8" else np.ascontiguousarray(raw.transpose(0, 2, 1))
    header = "".join(t + "\n" for t in text)
    return ThresholdMap(cells=cells, tm_type=text[1], header=header, trailer=bytes(trailer))


def read_tm(path: str | Path) -> ThresholdMap:
    path = Path(path)
    return decode_tm(read_input(path, "a .tm file"), path)


def encode_tm(cells: np.ndarray, tm_type: str = "YUV'8", header: str | None = None, trailer: bytes = b"") -> bytes:
    """The bytes of a `.tm` file for `cells` ([y][u][v]); `header` (if it matches) is reused verbatim,
    `trailer` appended after the cells."""
    cells = np.ascontiguousarray(cells, np.uint8)
    if cells.ndim != 3 or not all(_power_of_two(d) for d in cells.shape):
        raise ValueError(f"a threshold map needs 3 power-of-two dimensions, got {cells.shape}")
    if tm_type not in TM_TYPES:
        raise ValueError(f"tm_type must be one of {TM_TYPES}")
    ny, nu, nv = cells.shape
    listed = (ny, nu, nv) if tm_type == "YUV'8" else (ny, nv, nu)
    default = f"{TM_MAGIC}\n{tm_type}\n{listed[0]} {listed[1]} {listed[2]}\n"
    if header:
        try:
            same = decode_tm(header.encode("ascii") + bytes(ny * nu * nv), "header")
            if same.tm_type != tm_type or same.cells.shape != cells.shape:
                header = None
        except (DataError, UnicodeEncodeError):
            header = None
    payload = cells if tm_type == "YUV'8" else np.ascontiguousarray(cells.transpose(0, 2, 1))
    return (header or default).encode("ascii") + payload.tobytes() + bytes(trailer)


# --------------------------------------------------------------------------------------------
# Tekkotsu .col


@dataclass
class ColorClass:
    """One class of a colour list: index, display colour (RGB), name, minimum area, merge threshold."""

    index: int
    rgb: tuple[int, int, int]
    name: str
    min_area: int = 1
    merge: float = 1.0

    def to_json(self) -> dict:
        return {"index": self.index, "rgb": list(self.rgb), "name": self.name, "min_area": self.min_area,
                "merge": self.merge}


_COL_HEAD = re.compile(r"^\s*(-?\d+)\s*\(\s*(\d+)\s+(\d+)\s+(\d+)\s*\)\s*$")


def parse_col(text: str, source: str | Path) -> list[ColorClass]:
    """Parse a Tekkotsu `.col` colour list; the classes come back in index order, 0..n-1."""
    out: dict[int, ColorClass] = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        q1 = s.find('"')
        q2 = s.find('"', q1 + 1) if q1 >= 0 else -1
        if q1 < 0 or q2 < 0:
            raise DataError(source, f"line {lineno}: expected 'index (r g b) \"name\" min_area merge', got {s[:60]!r}")
        m = _COL_HEAD.match(s[:q1])
        if not m:
            raise DataError(source, f"line {lineno}: expected 'index (r g b)' before the name, got {s[:q1][:40]!r}")
        idx, r, g, b = (int(x) for x in m.groups())
        name = s[q1 + 1:q2]
        rest = s[q2 + 1:].split()
        try:
            min_area = int(rest[0]) if rest else 1
            merge = float(rest[1]) if len(rest) > 1 else 1.0
        except ValueError:
            raise DataError(source, f"line {lineno}: min_area and merge threshold must be numbers, got {rest!r}") from None
        if len(rest) > 2:
            raise DataError(source, f"line {lineno}: unexpected text after the merge threshold: {' '.join(rest[2:])!r}")
        S.validate({"min_area": min_area, "merge": merge}, COL_VALUES, source, f"line {lineno}")
        if not 0 <= idx <= 255:
            raise DataError(source, f"line {lineno}: class index {idx} outside 0..255")
        if max(r, g, b) > 255:
            raise DataError(source, f"line {lineno}: colour ({r} {g} {b}) outside 0..255")
        if not name:
            raise DataError(source, f"line {lineno}: empty class name")
        if min_area < 1:
            raise DataError(source, f"line {lineno}: min_area must be >= 1 (Tekkotsu ignores the class otherwise)")
        if idx in out:
            raise DataError(source, f"line {lineno}: class index {idx} given twice")
        if name in {c.name for c in out.values()}:
            raise DataError(source, f"line {lineno}: class name {name!r} given twice")
        out[idx] = ColorClass(idx, (r, g, b), name, min_area, merge)
    if not out:
        raise DataError(source, "no colour classes in the file")
    n = max(out) + 1
    missing = [i for i in range(n) if i not in out]
    if missing:
        raise DataError(source, f"class indices must run 0..{n - 1} without gaps; missing {missing[:8]}")
    return [out[i] for i in range(n)]


def read_col(path: str | Path) -> tuple[list[ColorClass], str]:
    """The classes of a `.col` file and its text (kept for a byte-identical export)."""
    path = Path(path)
    text = read_input_text(path, "a .col file")
    return parse_col(text, path), text


def format_col(classes: list[ColorClass]) -> str:
    """A `.col` text in Tekkotsu's layout: `i (r g b) "name" min_area merge`."""
    return "".join(f'{c.index} ({c.rgb[0]} {c.rgb[1]} {c.rgb[2]}) "{c.name}" {c.min_area} {c.merge:.2f}\n'
                   for c in classes)


# --------------------------------------------------------------------------------------------
# CMVision colors.txt


@dataclass
class CMVisionColors:
    """The two sections of a colors.txt: per colour (rgb, merge, expected_num, name) and its box."""

    colors: list[tuple[tuple[int, int, int], float, int, str]] = field(default_factory=list)
    boxes: list[tuple[int, int, int, int, int, int]] = field(default_factory=list)  # ylo, yhi, ulo, uhi, vlo, vhi

    @property
    def first_is_none(self) -> bool:
        return bool(self.colors) and self.colors[0][3].lower() in NONE_NAMES

    @property
    def class_offset(self) -> int:
        """Our class index of CMVision colour 0."""
        return 0 if self.first_is_none else 1

    def class_names(self) -> list[str]:
        names = [c[3] for c in self.colors]
        return names if self.first_is_none else ["none"] + names


_CM_COLOR = re.compile(r"^\(\s*(\d+)\s*,\s*(\d+)\s*,\s*(\d+)\s*\)\s+([-+0-9.eE]+)\s+(-?\d+)\s+(\S.*?)\s*$")
_CM_BOX = re.compile(r"^\(\s*(\d+)\s*:\s*(\d+)\s*,\s*(\d+)\s*:\s*(\d+)\s*,\s*(\d+)\s*:\s*(\d+)\s*\)\s*$")
MAX_CMVISION_COLORS = 32  # CMVision's per-channel class bitmask is 32 bits


def parse_cmvision(text: str, source: str | Path) -> CMVisionColors:
    """Parse a CMVision colors.txt; DataError naming the line on anything malformed."""
    out = CMVisionColors()
    section = None
    seen = set()
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if s.startswith("["):
            name = s.lower()
            if name == "[colors]":
                section = "colors"
            elif name == "[thresholds]":
                section = "thresholds"
            else:
                raise DataError(source, f"line {lineno}: unknown section {s[:30]!r} (expected [Colors] or [Thresholds])")
            if section in seen:
                raise DataError(source, f"line {lineno}: section {s} given twice")
            seen.add(section)
            continue
        if section is None:
            raise DataError(source, f"line {lineno}: text before the [Colors] section: {s[:40]!r}")
        if section == "colors":
            m = _CM_COLOR.match(s)
            if not m:
                raise DataError(source, f"line {lineno}: expected '(r,g,b) merge expected_num name' in [Colors], "
                                        f"got {s[:60]!r}")
            r, g, b = (int(m.group(k)) for k in (1, 2, 3))
            try:
                merge = float(m.group(4))
            except ValueError:
                raise DataError(source, f"line {lineno}: merge density {m.group(4)!r} is not a number") from None
            name = m.group(6)
            if len(name) >= 2 and name[0] == name[-1] == '"':
                name = name[1:-1]
            if not name or any(ch.isspace() for ch in name):
                raise DataError(source, f"line {lineno}: colour name {m.group(6)!r} must be one word")
            if max(r, g, b) > 255:
                raise DataError(source, f"line {lineno}: colour ({r},{g},{b}) outside 0..255")
            S.validate({"merge": merge}, COL_VALUES, source, f"line {lineno}")
            out.colors.append(((r, g, b), merge, int(m.group(5)), name))
        else:
            m = _CM_BOX.match(s)
            if not m:
                raise DataError(source, f"line {lineno}: expected '(ymin:ymax,umin:umax,vmin:vmax)' in [Thresholds], "
                                        f"got {s[:60]!r}")
            box = tuple(int(x) for x in m.groups())
            if max(box) > 255:
                raise DataError(source, f"line {lineno}: threshold {box} outside 0..255")
            if box[0] > box[1] or box[2] > box[3] or box[4] > box[5]:
                raise DataError(source, f"line {lineno}: threshold {box} is reversed (each range is min:max)")
            out.boxes.append(box)
    if "colors" not in seen or "thresholds" not in seen:
        raise DataError(source, "needs both a [Colors] and a [Thresholds] section")
    if not out.colors:
        raise DataError(source, "[Colors] lists no colour")
    if len(out.colors) != len(out.boxes):
        raise DataError(source, f"[Colors] lists {len(out.colors)} colours but [Thresholds] {len(out.boxes)} boxes")
    if len(out.colors) > MAX_CMVISION_COLORS:
        raise DataError(source, f"{len(out.colors)} colours; CMVision allows at most {MAX_CMVISION_COLORS}")
    names = [c[3] for c in out.colors]
    if len(set(names)) != len(names):
        raise DataError(source, "colour names must be distinct")
    return out


def read_cmvision(path: str | Path) -> CMVisionColors:
    path = Path(path)
    text = read_input_text(path, "a colors.txt file")
    return parse_cmvision(text, path)


def format_cmvision(cm: CMVisionColors) -> str:
    """colors.txt text in CMVision's own layout (as its saveOptions writes it)."""
    lines = ["[Colors]"]
    for (r, g, b), merge, expected, name in cm.colors:
        lines.append(f"({r:3d},{g:3d},{b:3d}) {merge:6.4f} {expected:d} {name}")
    lines += ["", "[Thresholds]"]
    for ylo, yhi, ulo, uhi, vlo, vhi in cm.boxes:
        lines.append(f"({ylo:3d}:{yhi:3d},{ulo:3d}:{uhi:3d},{vlo:3d}:{vhi:3d})")
    return "\n".join(lines) + "\n"


def _cell_inside(lo: int, hi: int, n: int) -> np.ndarray:
    """Per cell of a channel with n cells: True where at least half the cell's values lie in [lo, hi]."""
    w = 256 // n
    start = np.arange(n) * w
    covered = np.clip(np.minimum(hi, start + w - 1) - np.maximum(lo, start) + 1, 0, None)
    return 2 * covered >= w


def boxes_to_table(boxes, shape: tuple[int, int, int], class_of_box: list[int]) -> np.ndarray:
    """A (NY, NU, NV) table from boxes in priority order: each cell takes the first box that holds it.

    A cell is inside a box when, on each channel, at least half of the cell's values are.
    """
    ny, nu, nv = shape
    cells = np.zeros(shape, np.uint8)
    free = np.ones(shape, bool)
    for (ylo, yhi, ulo, uhi, vlo, vhi), cls in zip(boxes, class_of_box):
        inside = (_cell_inside(ylo, yhi, ny)[:, None, None] & _cell_inside(ulo, uhi, nu)[None, :, None]
                  & _cell_inside(vlo, vhi, nv)[None, None, :])
        take = inside & free
        cells[take] = cls
        free &= ~take
    return cells


def box_cube_disagreement(boxes, class_of_box: list[int], cells: np.ndarray) -> float:
    """Fraction of the 2^24 YUV values whose exact box classification differs from the table's."""
    ny, nu, nv = cells.shape
    vals = np.arange(256)
    sy, su, sv = 8 - int(np.log2(ny)), 8 - int(np.log2(nu)), 8 - int(np.log2(nv))
    bits = np.zeros((3, 256), np.uint64)
    for k, (ylo, yhi, ulo, uhi, vlo, vhi) in enumerate(boxes):
        for ch, (lo, hi) in enumerate(((ylo, yhi), (ulo, uhi), (vlo, vhi))):
            bits[ch, lo:hi + 1] |= np.uint64(1 << k)
    lut = np.zeros(len(boxes) + 1, np.uint8)  # position of lowest set bit -> class
    lut[1:] = class_of_box
    wrong = 0
    uv_bits = bits[1][:, None] & bits[2][None, :]
    for y in range(256):
        b = uv_bits & bits[0][y]
        lowbit = np.where(b == 0, np.uint64(1), b & (~b + np.uint64(1)))
        low = np.where(b == 0, 0, np.log2(lowbit.astype(np.float64)).astype(np.int64) + 1)
        exact = lut[low]
        table = cells[y >> sy][(vals >> su)[:, None], (vals >> sv)[None, :]]
        wrong += int(np.count_nonzero(exact != table))
    return wrong / float(1 << 24)
