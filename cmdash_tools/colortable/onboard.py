"""The onboard segmentation's Python face: a bundle's colour table (and correction) loaded into the
core's Segmenter, frames in, class maps and regions out. Nothing per frame is computed here.

Class names: a bundle's colour table carries its own class list (`classes`, e.g. the names of a
Tekkotsu .col) and the canonical names detectors match on (`canonical`, see `canonical_names`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.tables import MANIFEST, Bundle
from ..model.classes import CANONICAL_CLASSES

TABLE_NAME = "colortable"
CORRECTION_TABLES = ("radius", "correction_y", "correction_u", "correction_v")
DEFAULT_RESOLUTION = (32, 64, 64)
# The segmenter's noise filter (docs/colortable.md): Tekkotsu's encoder's values, off unless the
# bundle's `noise_filter` entry (or `cmdash segment --noise-filter`) turns it on.
NOISE_DEFAULTS = {"enabled": False, "max_run": 4, "min_burst": 4, "max_gap": 4}

# Names other colour lists use for the canonical classes. Tekkotsu's ERS-7 lists call the
# low-saturation class (lines, walls, robot bodies) "unsaturated" and the goal's sky blue "blue";
# in the canonical list "blue" is the dark-blue robot uniform, so the Tekkotsu mapping applies
# only to tables imported from Tekkotsu files.
GENERIC_ALIASES = {"unclassified": "none", "background": "none", "sky_blue": "skyblue", "sky-blue": "skyblue",
                   "lightblue": "skyblue", "light_blue": "skyblue", "darkblue": "blue", "dark_blue": "blue",
                   "navy": "blue", "beacon_pink": "pink", "ball": "orange", "field": "green", "lines": "white"}
TEKKOTSU_ALIASES = {**GENERIC_ALIASES, "unsaturated": "white", "blue": "skyblue"}


def canonical_names(classes: list[str], source: str = "generic") -> list[str]:
    """Canonical class names for a class list (same length); unknown names are kept as they are.

    `source` "tekkotsu" applies Tekkotsu's naming (unsaturated -> white, blue -> skyblue). Class 0
    is always "none". A canonical name is given to at most one class (the first that claims it).
    """
    aliases = TEKKOTSU_ALIASES if source == "tekkotsu" else GENERIC_ALIASES
    out, taken = [], set()
    for k, name in enumerate(classes):
        key = name.strip().lower()
        canon = "none" if k == 0 else aliases.get(key, key)
        if canon in taken or (k > 0 and canon == "none"):
            canon = name
        taken.add(canon)
        out.append(canon)
    return out


@dataclass
class ColorTableInfo:
    """A bundle's colour table: cells (NY, NU, NV) [y][u][v], its raw file bytes and class metadata."""

    cells: np.ndarray
    raw: bytes
    classes: list[str]
    canonical: list[str]
    min_area: list[int]
    merge: list[float]
    colors_rgb: list[tuple[int, int, int]]
    entry: dict = field(default_factory=dict)
    noise: dict = field(default_factory=lambda: dict(NOISE_DEFAULTS))

    @property
    def resolution(self) -> tuple[int, int, int]:
        return tuple(int(d) for d in self.cells.shape)

    def index(self, canonical_name: str) -> int:
        """Class index of a canonical name ("green", "white", ...), or -1."""
        try:
            return self.canonical.index(canonical_name)
        except ValueError:
            return -1


def default_rgb(name: str) -> tuple[int, int, int]:
    from ..model.classes import CLASS_COLORS_RGB

    return tuple(CLASS_COLORS_RGB.get(name, (255, 0, 255)))


def load_colortable(bundle: Bundle) -> ColorTableInfo:
    """The bundle's `colortable` with its class list; DataError when absent or inconsistent."""
    if not bundle.has(TABLE_NAME):
        raise DataError(bundle.root / MANIFEST, "bundle has no colortable (train one with `cmdash train colortable` "
                                                "or import one with `cmdash tables import`)")
    cells = np.ascontiguousarray(bundle.read(TABLE_NAME))
    if cells.ndim != 3:
        raise DataError(bundle.path(TABLE_NAME), f"colour table must be 3-D (NY, NU, NV), got shape {cells.shape}")
    entry = bundle.info(TABLE_NAME)
    n = int(cells.max()) + 1
    where = bundle.root / MANIFEST

    def listed(key, ok, what, length=None):
        """The entry's list `key` (None when absent); DataError when present but malformed."""
        v = entry.get(key)
        if v is None:
            return None
        if not (isinstance(v, list) and all(ok(x) for x in v)) or (length is not None and len(v) != length):
            size = "" if length is None else f" {length}"
            raise DataError(where, f"colortable entry: {key} must be a list of{size} {what}")
        return v

    def number(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x)

    classes = listed("classes", lambda c: isinstance(c, str) and bool(c), "class names")
    if classes is None:
        classes = list(CANONICAL_CLASSES) + [f"class{k}" for k in range(len(CANONICAL_CLASSES), n)]
    if n > len(classes):
        raise DataError(bundle.path(TABLE_NAME), f"table holds class index {n - 1} but its class list has "
                                                 f"{len(classes)} names")
    k = len(classes)
    canonical = listed("canonical", lambda c: isinstance(c, str), "names (one per class)", k) or \
        canonical_names(classes)
    min_area = listed("min_area", lambda a: isinstance(a, int) and not isinstance(a, bool) and a >= 0,
                      "non-negative integers (one per class)", k) or [1] * k
    merge = listed("merge", number, "numbers (one per class)", k) or [1.0] * k
    rgb = listed("colors_rgb", lambda c: isinstance(c, list) and len(c) == 3 and
                 all(isinstance(x, int) and 0 <= x <= 255 for x in c), "[r, g, b] triples (one per class)", k) or \
        [default_rgb(c) for c in canonical]
    return ColorTableInfo(cells=cells, raw=bundle.raw(TABLE_NAME), classes=list(classes), canonical=list(canonical),
                          min_area=[int(a) for a in min_area], merge=[float(m) for m in merge],
                          colors_rgb=[tuple(int(x) for x in c) for c in rgb], entry=dict(entry),
                          noise=noise_params(entry.get("noise_filter"), where))


def noise_params(value, where=None) -> dict:
    """The noise filter's parameters from a colortable entry's `noise_filter` (None: the defaults,
    off): {"enabled": bool, "max_run": px, "min_burst": runs, "max_gap": px}; DataError when malformed."""
    out = dict(NOISE_DEFAULTS)
    if value is None:
        return out
    if not isinstance(value, dict) or set(value) - set(NOISE_DEFAULTS):
        raise DataError(where, f"colortable entry: noise_filter must be an object with keys "
                               f"{', '.join(NOISE_DEFAULTS)}")
    for k, v in value.items():
        if k == "enabled":
            ok = isinstance(v, bool)
        else:
            ok = isinstance(v, int) and not isinstance(v, bool) and v >= (1 if k == "min_burst" else 0)
        if not ok:
            raise DataError(where, f"colortable entry: noise_filter.{k} must be "
                                   f"{'true or false' if k == 'enabled' else 'a non-negative integer'}")
        out[k] = v
    return out


def _correct_again(bundle: Bundle, frames_source) -> bool:
    """False for a set that `cmdash correct` wrote (its set.json says `corrected`): correcting it again
    would move its colours a second time, so it is used as it is, and said so. For another set, warn
    when the tables were fitted on another synthetic camera than the one that rendered the set."""
    if frames_source is None or Path(frames_source).name != "set.json":
        return True
    from ..cli.common import log
    from ..io.atomic import read_json

    meta = read_json(frames_source)
    if isinstance(meta.get("corrected"), dict):
        log(f"note: {Path(frames_source).parent} was already corrected by `cmdash correct` "
            f"(with {meta['corrected'].get('tables')}); its frames are used as they are, not corrected again")
        return False
    warn_other_camera(bundle, meta, Path(frames_source).parent)
    return True


def warn_other_camera(bundle: Bundle, meta: dict, where) -> None:
    """A warning on stderr when the bundle's correction was fitted on another synthetic camera than the
    one that rendered the set whose header is `meta` (both known only for synthetic data)."""
    from ..chroma.sidecar import synthetic_camera
    from ..cli.common import log

    fitted = bundle.info("radius").get("provenance", {}).get("synthetic_camera") if bundle.has("radius") else None
    rendered = synthetic_camera(meta)
    if fitted is not None and rendered is not None and fitted != rendered:
        log(f"warning: the correction tables in {bundle.root} were fitted on synthetic camera {fitted}, but "
            f"{where} was rendered by camera {rendered} (--camera-seed): the correction will not fit its distortion")


def correction_bytes(bundle: Bundle, size: tuple[int, int] | None = None,
                     frames_source=None) -> tuple[bytes, bytes, bytes, bytes] | None:
    """The four correction tables' file bytes when the bundle holds them all, else None.

    With `size` (W, H) the tables are first loaded into the core, so that a bad table is named by
    its file, and must be for W x H frames (else a DataError naming `frames_source`, the set).
    """
    have = [bundle.has(n) for n in CORRECTION_TABLES]
    if not any(have) or not _correct_again(bundle, frames_source):
        return None
    if not all(have):
        missing = [n for n, h in zip(CORRECTION_TABLES, have) if not h]
        raise DataError(bundle.root / MANIFEST, f"incomplete colour correction: missing {', '.join(missing)}")
    raw = tuple(bundle.raw(n) for n in CORRECTION_TABLES)
    if size is not None:
        from ..chroma.onboard import correction_from_bytes

        corr = correction_from_bytes(dict(zip(CORRECTION_TABLES, raw)),
                                     {n: bundle.path(n) for n in CORRECTION_TABLES})
        if (corr.width, corr.height) != tuple(size):
            raise DataError(frames_source or bundle.root, f"frames are {size[0]}x{size[1]}, the correction tables "
                                                          f"in {bundle.root} are for {corr.width}x{corr.height}")
    return raw


def _u8(b: bytes) -> np.ndarray:
    return np.frombuffer(b, np.uint8)


def make_segmenter(table: ColorTableInfo | np.ndarray, width: int = 208, height: int = 160,
                   correction: tuple | None = None, min_area: list[int] | None = None,
                   merge: list[float] | None = None, use_merge: bool = True, max_runs: int = 0,
                   max_regions: int = 0, source=None, noise_filter: bool | None = None,
                   noise: dict | None = None, run_scan: str = "vector"):
    """A core Segmenter sized for width x height pixels, holding the table (and the correction).

    `correction`: the four tables' file bytes (`correction_bytes`) or their arrays (radius H x W,
    then Y, U, V tables (nradius, 256)). Merge thresholds >= 1 disable merging (CMVision's rule).
    The noise filter takes its parameters from `noise` (else the table's bundle entry, else the
    defaults); `noise_filter` True/False overrides whether it is on. `run_scan` ("vector", "word",
    "scalar") picks how run boundaries are found (the same runs every way).
    """
    from .._core import Segmenter

    if isinstance(table, ColorTableInfo):
        min_area = table.min_area if min_area is None else min_area
        merge = table.merge if merge is None else merge
        noise = table.noise if noise is None else noise
    nz = {**NOISE_DEFAULTS, **(noise or {})}
    if noise_filter is not None:
        nz["enabled"] = bool(noise_filter)
    dens = [m if (use_merge and 0 < m < 1) else 0.0 for m in (merge or [])]
    seg = Segmenter(width, height, max_runs, max_regions, [int(a) for a in (min_area or [])], dens,
                    run_scan=run_scan, noise_filter=nz["enabled"], noise_max_run=nz["max_run"],
                    noise_min_burst=nz["min_burst"], noise_max_gap=nz["max_gap"])
    if isinstance(table, ColorTableInfo):
        code, name = seg.load_table(_u8(table.raw))
        if code != 0:
            raise DataError(source, f"colour table refused by the core: {name}")
    else:
        try:
            seg.set_table(np.ascontiguousarray(table, np.uint8))
        except ValueError as e:
            raise DataError(source, str(e)) from None
    if correction is not None:
        try:
            if isinstance(correction[0], (bytes, bytearray)):
                seg.load_correction(*(_u8(b) for b in correction))
            else:
                seg.set_correction(*(np.ascontiguousarray(a, np.uint8) for a in correction))
        except ValueError as e:
            raise DataError(source, f"correction tables refused: {e}") from None
    return seg


def regions_of(seg, classes: list[str]) -> list[dict]:
    """The per-class region lists of the last frame (area >= the class's minimum, merged), class by
    class, largest first: `{"class", "area", "bbox": [u0, v0, u1, v1], "centroid": [u, v]}`."""
    r = seg.regions()
    out = []
    for c in range(1, len(classes)):
        for k in seg.class_list(c):
            out.append({"class": classes[c], "area": int(r["area"][k]),
                        "bbox": [int(r["x0"][k]), int(r["y0"][k]), int(r["x1"][k]), int(r["y1"][k])],
                        "centroid": [round(float(r["cx"][k]), 3), round(float(r["cy"][k]), 3)]})
    return out


def numpy_lookup(cells: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Reference lookup (tests and baselines only): each pixel's cell of `cells`."""
    ny, nu, nv = cells.shape
    sy, su, sv = (8 - int(np.log2(n)) for n in (ny, nu, nv))
    return cells[frame[..., 0] >> sy, frame[..., 1] >> su, frame[..., 2] >> sv]


def memory_bytes(seg) -> dict:
    """Bytes the onboard segmentation holds: table, correction tables, segmenter buffers."""
    d = {"table": int(seg.table_bytes), "correction": int(seg.correction_bytes), "buffers": int(seg.segmenter_bytes)}
    d["total"] = sum(d.values())
    return d
