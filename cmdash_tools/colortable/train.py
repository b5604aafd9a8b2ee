"""Training the YUV-to-class colour table from labelled frames, and the CMVision box baseline.

The table: per-class histograms of labelled pixels over the table's cells, smoothed with a
Gaussian (sigma in 8-bit value units, the same on every channel, so it spans fewer cells on a
coarse channel), so that cells near seen colours inherit their class; each cell then takes the
class of highest posterior (smoothed likelihood times the class's labelled frequency to the power
`prior`: the frequencies of a few training frames say little about the next frame's, so they are
tempered) when that posterior reaches `confidence` and the cell has support (smoothed mass at
least `support` x the peak an isolated sample leaves), else class 0 ("none").

The baseline: one axis-aligned box per class (CMVision's [Thresholds]), each channel's bounds at
a quantile q of the class's values, q picked per class by coordinate descent to maximise the
training pixels classified right, boxes applied smallest first (CMVision takes the first match).

Masks: class index per pixel, 0 = not labelled; unlabelled pixels are never counted.
Figures are computed on held-out frames through the onboard core (binding), never in NumPy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..io.imageset import ImageSet
from .onboard import DEFAULT_RESOLUTION, make_segmenter

BOX_QUANTILES = (0.0, 0.001, 0.003, 0.01, 0.02, 0.05, 0.1)


@dataclass
class TrainOptions:
    resolution: tuple[int, int, int] = DEFAULT_RESOLUTION  # cells on Y, U, V
    smooth: float = 3.0        # Gaussian sigma, 8-bit value units
    support: float = 0.1       # fraction of an isolated sample's smoothed peak a cell needs to be classified
    confidence: float = 0.5    # minimum posterior of the winning class
    holdout: float = 0.25      # fraction of frames held out for the figures (every k-th frame)
    min_area: int = 4          # default per-class minimum region area (pixels) stored with the table
    prior: float = 0.5         # class frequencies enter the posterior to this power (1: as labelled, 0: uniform)

    def check(self) -> None:
        for n in self.resolution:
            if n < 1 or n > 256 or n & (n - 1):
                raise ValueError(f"resolution {self.resolution}: each channel must be a power of two in 1..256")
        if not 0 <= self.holdout < 1:
            raise ValueError("holdout must be in [0, 1)")
        if not 0 < self.confidence <= 1:
            raise ValueError("confidence must be in (0, 1]")
        if not 0 <= self.prior <= 1:
            raise ValueError("prior must be in [0, 1]")
        if self.smooth < 0 or self.support < 0:
            raise ValueError("smooth and support must be >= 0")


def parse_resolution(text: str) -> tuple[int, int, int]:
    """'32x64x64' -> (32, 64, 64)."""
    try:
        parts = tuple(int(p) for p in text.lower().split("x"))
    except ValueError:
        parts = ()
    if len(parts) != 3:
        raise ValueError(f"resolution {text!r}: expected NYxNUxNV, e.g. 32x64x64")
    if any(n < 1 or n > 256 or n & (n - 1) for n in parts):
        raise ValueError(f"resolution {text!r}: each channel must be a power of two in 1..256")
    return parts


def split_frames(n: int, holdout: float) -> tuple[list[int], list[int]]:
    """Deterministic split: every k-th frame (k = round(1 / holdout)) is held out."""
    if holdout <= 0:
        return list(range(n)), []
    k = max(2, int(round(1.0 / holdout)))
    test = [i for i in range(n) if i % k == k - 1]
    if not test and n >= 2:
        test = [n - 1]
    train = [i for i in range(n) if i not in test]
    return train, test


def cell_index(frame: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """Flat cell index (H x W) of each pixel for a (NY, NU, NV) table."""
    ny, nu, nv = shape
    ly, lu, lv = (int(np.log2(n)) for n in shape)
    f = frame.astype(np.int64)
    return ((f[..., 0] >> (8 - ly)) << (lu + lv)) | ((f[..., 1] >> (8 - lu)) << lv) | (f[..., 2] >> (8 - lv))


def accumulate(pairs, shape: tuple[int, int, int], ncls: int) -> np.ndarray:
    """Per-class pixel counts over the cells: (ncls, NY*NU*NV) float64 from (frame, mask) pairs."""
    n = shape[0] * shape[1] * shape[2]
    counts = np.zeros(ncls * n, np.float64)
    for frame, mask in pairs:
        sel = mask > 0
        if not sel.any():
            continue
        idx = mask[sel].astype(np.int64) * n + cell_index(frame, shape)[sel]
        counts += np.bincount(idx, minlength=ncls * n)
    return counts.reshape(ncls, n)


def _sigmas(shape, smooth: float) -> tuple[float, ...]:
    return tuple(smooth / (256.0 / d) for d in shape)


def smooth_counts(counts: np.ndarray, shape: tuple[int, int, int], smooth: float) -> np.ndarray:
    """Each class's histogram filtered with the Gaussian (zero outside the cube)."""
    from scipy.ndimage import gaussian_filter

    if smooth <= 0:
        return counts.copy()
    sig = _sigmas(shape, smooth)
    out = np.empty_like(counts)
    for c in range(counts.shape[0]):
        if counts[c].any():
            out[c] = gaussian_filter(counts[c].reshape(shape), sig, mode="constant", truncate=3.0).ravel()
        else:
            out[c] = 0.0
    return out


def _impulse_peak(shape, smooth: float) -> float:
    from scipy.ndimage import gaussian_filter

    if smooth <= 0:
        return 1.0
    probe = tuple(min(d, 33) | 1 for d in shape)
    delta = np.zeros(probe)
    delta[tuple(p // 2 for p in probe)] = 1.0
    sig = _sigmas(shape, smooth)
    return float(gaussian_filter(delta, sig, mode="constant", truncate=3.0).max())


def assign_cells(counts: np.ndarray, shape: tuple[int, int, int], opts: TrainOptions) -> tuple[np.ndarray, dict]:
    """The table (NY, NU, NV) uint8 from per-class counts; also how many cells were seen / filled."""
    sm = smooth_counts(counts, shape, opts.smooth)
    sm[0] = 0.0  # class 0 is "not labelled": it never wins a cell
    if opts.prior != 1.0:
        # Likelihood (histogram / class total) times the class frequency to the power `prior`; the
        # mass floor below is taken on the rescaled histograms' sum at the same scale as before.
        n = counts.sum(axis=1)
        scale = np.where(n > 0, np.power(np.maximum(n, 1.0), opts.prior - 1.0), 0.0)
        scale *= n.sum() ** (1.0 - opts.prior) if n.sum() > 0 else 1.0
        sm *= scale[:, None]
    total = sm.sum(axis=0)
    best = sm.argmax(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        post = np.where(total > 0, sm.max(axis=0) / total, 0.0)
    min_mass = opts.support * _impulse_peak(shape, opts.smooth)
    ok = (total >= min_mass) & (total > 0) & (post >= opts.confidence)
    cells = np.where(ok, best, 0).astype(np.uint8).reshape(shape)
    seen = int(np.count_nonzero(counts[1:].sum(axis=0)))
    return cells, {"cells": int(total.size), "seen_cells": seen, "classified_cells": int(np.count_nonzero(cells))}


# ------------------------------------------------------------------------------------------
# The CMVision box baseline


def _box_bounds(margin: np.ndarray, q: float) -> tuple[int, int]:
    cdf = np.cumsum(margin) / margin.sum()
    lo = int(np.searchsorted(cdf, q, side="right"))
    hi = int(np.searchsorted(cdf, 1.0 - q - 1e-12, side="left"))
    hi = min(max(hi, lo), len(margin) - 1)
    return lo, hi


def boxes_table(boxes: dict[int, tuple], shape) -> np.ndarray:
    """Cells from cell-unit boxes {class: (y0, y1, u0, u1, v0, v1)}, smallest box first."""
    cells = np.zeros(shape, np.uint8)
    free = np.ones(shape, bool)
    for c, b in sorted(boxes.items(), key=lambda kv: (_volume(kv[1]), kv[0])):
        sl = (slice(b[0], b[1] + 1), slice(b[2], b[3] + 1), slice(b[4], b[5] + 1))
        take = free[sl]
        cells[sl][take] = c
        free[sl] = False
    return cells


def _volume(b) -> int:
    return (b[1] - b[0] + 1) * (b[3] - b[2] + 1) * (b[5] - b[4] + 1)


def fit_boxes(counts: np.ndarray, shape: tuple[int, int, int], sweeps: int = 2,
              quantiles=BOX_QUANTILES) -> tuple[dict[int, tuple], np.ndarray]:
    """The best axis-aligned box per class (cell units) for the counts; returns boxes and the table.

    `counts` (ncls, cells): the pixels of each class per cell; row 0 may hold pixels that must stay
    unclassified (used when turning a table into boxes), it never gets a box.
    """
    ncls = counts.shape[0]
    C = counts.reshape((ncls,) + tuple(shape))
    total = counts.sum()
    present = [c for c in range(1, ncls) if counts[c].sum() > 0]
    margins = {c: (C[c].sum((1, 2)), C[c].sum((0, 2)), C[c].sum((0, 1))) for c in present}

    def box(c, q):
        (y0, y1), (u0, u1), (v0, v1) = (_box_bounds(m, q) for m in margins[c])
        return (y0, y1, u0, u1, v0, v1)

    def score(boxes):
        t = boxes_table(boxes, shape).ravel()
        return float(np.take_along_axis(counts, t[None, :].astype(np.int64), 0).sum()) / max(total, 1.0)

    choice = {c: 0.01 for c in present}
    boxes = {c: box(c, choice[c]) for c in present}
    best = score(boxes)
    for _ in range(sweeps):
        improved = False
        for c in present:
            for q in quantiles:
                if q == choice[c]:
                    continue
                trial = dict(boxes)
                trial[c] = box(c, q)
                s = score(trial)
                if s > best + 1e-12:
                    best, boxes, choice[c], improved = s, trial, q, True
        if not improved:
            break
    return boxes, boxes_table(boxes, shape)


def boxes_in_values(boxes: dict[int, tuple], shape) -> dict[int, tuple]:
    """Cell-unit boxes as inclusive 8-bit value bounds (ylo, yhi, ulo, uhi, vlo, vhi)."""
    w = [256 // d for d in shape]
    return {c: (b[0] * w[0], (b[1] + 1) * w[0] - 1, b[2] * w[1], (b[3] + 1) * w[1] - 1, b[4] * w[2],
                (b[5] + 1) * w[2] - 1) for c, b in boxes.items()}


def priority_order(boxes: dict[int, tuple]) -> list[int]:
    """The classes in the order their boxes are applied (smallest first)."""
    return [c for c, _ in sorted(boxes.items(), key=lambda kv: (_volume(kv[1]), kv[0]))]


# ------------------------------------------------------------------------------------------
# Evaluation through the core


def confusion(seg, pairs_raw, ncls: int) -> np.ndarray:
    """Confusion matrix (truth rows, predicted columns, ncls x ncls) over labelled pixels of
    (raw frame, mask) pairs, classified by the core's Segmenter `seg`."""
    conf = np.zeros(ncls * ncls, np.int64)
    for frame, mask in pairs_raw:
        seg.process(frame)
        pred = seg.class_map()
        sel = mask > 0
        conf += np.bincount(mask[sel].astype(np.int64) * ncls + np.minimum(pred[sel], ncls - 1),
                            minlength=ncls * ncls)
    return conf.reshape(ncls, ncls)


def metrics(conf: np.ndarray, classes: list[str]) -> dict:
    """Accuracy over labelled pixels and per-class precision / recall / support."""
    total = int(conf.sum())
    out = {"accuracy": float(np.trace(conf)) / total if total else 0.0, "labelled_pixels": total,
           "unclassified": float(conf[:, 0].sum()) / total if total else 0.0, "per_class": {}}
    for c in range(1, len(classes)):
        tp = int(conf[c, c])
        support = int(conf[c].sum())
        predicted = int(conf[:, c].sum())
        if support == 0 and predicted == 0:
            continue
        out["per_class"][classes[c]] = {
            "precision": tp / predicted if predicted else 0.0,
            "recall": tp / support if support else 0.0,
            "support": support,
        }
    return out


class LabelledFrames:
    """The frames and masks of a labelled set, read once; optionally corrected by the core."""

    def __init__(self, imageset: ImageSet, indices: list[int]):
        self.set = imageset
        self.indices = indices
        self.raw = [(imageset.read_image(i), imageset.read_mask(i)) for i in indices]

    def corrected(self, correction) -> list[tuple[np.ndarray, np.ndarray]]:
        """(frame corrected by the core's ColorCorrection, mask) pairs; raw pairs when None."""
        if correction is None:
            return self.raw
        out = []
        for f, m in self.raw:
            g = np.empty_like(f)
            correction.apply(f, g)
            out.append((g, m))
        return out


def check_labelled(imageset: ImageSet) -> None:
    """DataError unless the set has a mask on every frame and at least one labelled class."""
    if len(imageset) == 0:
        raise DataError(imageset.json_path, "has no frames")
    missing = [f.id for f in imageset.frames if f.mask is None]
    if missing:
        raise DataError(imageset.json_path, f"is not labelled: {len(missing)} frame(s) have no mask "
                                            f"(first {missing[0]!r}); training needs masks/")
    if len(imageset.classes) < 2:
        raise DataError(imageset.json_path, "class list needs at least 'none' and one class")
    if len(imageset.classes) > 256:
        raise DataError(imageset.json_path, "more than 256 classes do not fit a byte per cell")


@dataclass
class TrainResult:
    cells: np.ndarray
    box_cells: np.ndarray
    boxes: dict            # class -> value-unit box
    stats: dict
    figures: dict          # "table", "boxes" (and "table_uncorrected", "boxes_uncorrected") -> metrics
    confusions: dict       # same keys -> confusion matrices
    train_ids: list
    test_ids: list
    eval_set: ImageSet | None = None      # the set the figures come from (None: held-out frames of the training set)
    eval_correction: tuple | None = None  # the correction used on it


def _load_correction(correction_bytes):
    from .._core import ColorCorrection

    if correction_bytes is None:
        return None
    corr = ColorCorrection()
    try:
        corr.load(*(np.frombuffer(b, np.uint8) for b in correction_bytes))
    except ValueError as e:
        raise DataError(None, f"correction tables refused: {e}") from None
    return corr


def train(imageset: ImageSet, opts: TrainOptions, correction_bytes=None, progress=None,
          eval_set: ImageSet | None = None, eval_correction_bytes=None) -> TrainResult:
    """Train the table (and the box baseline) on a labelled set; figures on held-out frames.

    With `correction_bytes` (the bundle's radius and Y, U, V tables) the frames are corrected by the
    core before training, the figures use the fused correction + table path, and the same training
    without correction is reported beside it. With `eval_set` the figures come from that set
    (its own camera's correction: `eval_correction_bytes`, default the training one) and every
    frame of `imageset` trains.
    """
    opts.check()
    check_labelled(imageset)
    classes = imageset.classes
    ncls = len(classes)
    if eval_set is not None:
        check_labelled(eval_set)
        if eval_set.classes != classes:
            raise DataError(eval_set.json_path, f"class list {eval_set.classes} differs from the training set's "
                                                f"{classes}")
        if (eval_set.width, eval_set.height) != (imageset.width, imageset.height):
            raise DataError(eval_set.json_path, "image size differs from the training set's")
        train_idx, test_idx = list(range(len(imageset))), list(range(len(eval_set)))
        te = LabelledFrames(eval_set, test_idx)
        test_ids = [eval_set.frames[i].id for i in test_idx]
    else:
        train_idx, test_idx = split_frames(len(imageset), opts.holdout)
        if opts.holdout > 0 and not test_idx:
            raise DataError(imageset.json_path, "needs at least 2 labelled frames to hold some out "
                                                "(or use --holdout 0)")
        te = LabelledFrames(imageset, test_idx)
        test_ids = [imageset.frames[i].id for i in test_idx]
    tr = LabelledFrames(imageset, train_idx)
    labelled = sum(int(np.count_nonzero(m)) for _, m in tr.raw)
    if labelled == 0:
        raise DataError(imageset.json_path, "the training frames' masks label no pixel (all 0)")

    corr = _load_correction(correction_bytes)
    if eval_correction_bytes is None:
        eval_correction_bytes = correction_bytes
    variants = [("", None, None)]
    if corr is not None:
        variants = [("", corr, eval_correction_bytes), ("_uncorrected", None, None)]

    result = None
    figures, confusions, stats = {}, {}, {}
    for suffix, train_corr, eval_cb in variants:
        counts = accumulate(tr.corrected(train_corr), opts.resolution, ncls)
        cells, st = assign_cells(counts, opts.resolution, opts)
        boxes, box_cells = fit_boxes(counts, opts.resolution)
        stats["table" + suffix] = st
        if test_idx:
            for name, t in (("table", cells), ("boxes", box_cells)):
                seg = make_segmenter(t, imageset.width, imageset.height, correction=eval_cb)
                conf = confusion(seg, te.raw, ncls)
                confusions[name + suffix] = conf
                figures[name + suffix] = metrics(conf, classes)
        if suffix == "":
            result = (cells, box_cells, boxes_in_values(boxes, opts.resolution))
        if progress:
            progress(suffix)
    cells, box_cells, vboxes = result
    return TrainResult(cells=cells, box_cells=box_cells, boxes=vboxes, stats=stats, figures=figures,
                       confusions=confusions, train_ids=[imageset.frames[i].id for i in train_idx],
                       test_ids=test_ids, eval_set=eval_set, eval_correction=eval_correction_bytes)


# ------------------------------------------------------------------------------------------
# Report


def confusion_figure(confusions: dict, classes: list[str], keys: list[str]):
    """One PNG figure: row-normalised confusion matrices side by side."""
    from ..evaluate.report import new_figure

    fig = new_figure(5.2 * len(keys), 4.6)
    for k, key in enumerate(keys):
        conf = confusions[key].astype(np.float64)
        rows = [c for c in range(1, len(classes)) if conf[c].sum() > 0]
        cols = [0] + rows
        m = conf[np.ix_(rows, cols)]
        m = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        ax = fig.add_subplot(1, len(keys), k + 1)
        ax.imshow(m, vmin=0, vmax=1, cmap="viridis")
        ax.set_xticks(range(len(cols)), [classes[c] for c in cols], rotation=60, fontsize=7)
        ax.set_yticks(range(len(rows)), [classes[c] for c in rows], fontsize=7)
        for i in range(len(rows)):
            for j in range(len(cols)):
                if m[i, j] >= 0.005:
                    ax.text(j, i, f"{100 * m[i, j]:.0f}", ha="center", va="center", fontsize=6,
                            color="w" if m[i, j] < 0.6 else "k")
        ax.set_xlabel("predicted (none = unclassified)")
        ax.set_ylabel("labelled")
        ax.set_title(key.replace("_", " "))
    fig.tight_layout()
    return fig


def write_report(res: TrainResult, imageset: ImageSet, opts: TrainOptions, out_dir, correction_bytes=None,
                 max_frames: int = 4):
    """HTML + PNG report: figures table, confusion matrices, held-out frames beside their segmentation."""
    from ..evaluate.report import Report, class_map_to_rgb, contact_sheet, yuv_to_rgb

    classes = imageset.classes
    rep = Report("Colour table training")
    where = f"from {res.eval_set.root}" if res.eval_set is not None else "held out"
    rep.text(f"Set {imageset.root}: {len(res.train_ids)} training frame(s), {len(res.test_ids)} {where}. "
             f"Table {opts.resolution[0]}x{opts.resolution[1]}x{opts.resolution[2]} "
             f"({int(np.prod(opts.resolution))} B), smoothing sigma {opts.smooth} levels, support {opts.support}, "
             f"confidence {opts.confidence}. Figures are over the labelled pixels of the held-out frames, "
             f"classified by the onboard core{' after chromatic correction' if correction_bytes else ''}.")
    if res.figures:
        keys = [k for k in ("table", "boxes", "table_uncorrected", "boxes_uncorrected") if k in res.figures]
        rep.table(["classifier", "accuracy", "unclassified"],
                  [[k.replace("_", " "), res.figures[k]["accuracy"], res.figures[k]["unclassified"]] for k in keys],
                  "Labelled pixels given their class (held-out frames)")
        rows = []
        for name in res.figures["table"]["per_class"]:
            t = res.figures["table"]["per_class"][name]
            b = res.figures["boxes"]["per_class"].get(name, {"precision": 0.0, "recall": 0.0})
            rows.append([name, t["support"], t["precision"], t["recall"], b["precision"], b["recall"]])
        rep.table(["class", "pixels", "table precision", "table recall", "boxes precision", "boxes recall"], rows,
                  "Per class: the trained table beside the best CMVision threshold boxes")
        rep.figure(confusion_figure(res.confusions, classes, [k for k in ("table", "boxes") if k in res.confusions]),
                   "confusion.png", "Confusion matrices (rows: labelled class, % of its pixels)")
        if "table_uncorrected" in res.confusions:
            rep.figure(confusion_figure(res.confusions, classes, ["table_uncorrected", "boxes_uncorrected"]),
                       "confusion_uncorrected.png", "The same training without chromatic correction")
        ids = res.test_ids[:max_frames]
        shown = res.eval_set if res.eval_set is not None else imageset
        cb = res.eval_correction if res.eval_set is not None else correction_bytes
        seg_t = make_segmenter(res.cells, imageset.width, imageset.height, correction=cb)
        seg_b = make_segmenter(res.box_cells, imageset.width, imageset.height, correction=cb)
        tiles = []
        for fid in ids:
            i = next(k for k, f in enumerate(shown.frames) if f.id == fid)
            frame, mask = shown.read_image(i), shown.read_mask(i)
            seg_t.process(frame)
            seg_b.process(frame)
            tiles += [yuv_to_rgb(frame), class_map_to_rgb(mask, classes), class_map_to_rgb(seg_t.class_map(), classes),
                      class_map_to_rgb(seg_b.class_map(), classes)]
        if tiles:
            rep.image(contact_sheet(tiles, cols=4, scale=2, labels=["frame", "labels", "trained table", "CMVision boxes"],
                                    legend=list(classes)), "heldout_frames.png",
                      "Held-out frames: image, labels, trained table, CMVision boxes")
    else:
        rep.text("No frames were held out (--holdout 0): no figures.")
    rep.numbers = {"figures": res.figures, "stats": res.stats, "train_ids": res.train_ids, "test_ids": res.test_ids,
                   "confusion": {k: v.tolist() for k, v in res.confusions.items()}, "classes": classes}
    return rep.write(out_dir)
