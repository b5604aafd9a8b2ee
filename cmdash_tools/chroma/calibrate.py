"""`cmdash calibrate color`: fit the distortion to a uniform set, write the tables and a report.

The bundle gets the radius table ("radius", (H, W) u8), the three correction tables
("correction_y", "correction_u", "correction_v", (R, 256) u8 each, the corrected value itself),
the JSON file "chroma" (chroma.json: the 18 coefficients, the fit's residuals, the input set's
hash) and the report in reports/color/ (index.html and PNGs).

Input rules (each a DataError naming the file, nothing written):
- the set's kind must be "uniform", every frame must name its surface, every surface needs at
  least two frames;
- a frame with more than `max_clipped` (default 1%) of its pixels clipped at 0 or 255 in any
  channel is refused: a clipped value hides its own distortion, so many of them bias the fit.
  Below that, the clipped values are left out of their channel's fit (and of its frame mean).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.atomic import check_output
from .sidecar import synthetic_camera
from ..io.imageset import ImageSet, load_imageset
from ..io.tables import BundleWriter, dataset_hash, encode_table, load_bundle
from . import fit as chroma_fit
from . import model
from .model import CHANNELS
from .onboard import CHROMA_FILE, TABLE_NAMES, correction_from_bytes, correction_from_coefficients
from .sidecar import coefficients_dict, read_distortion, sidecar_path

FORMAT = "cmdash-chroma/1"
MAX_CLIPPED = 0.01
ORACLE_FRACTION = 0.9  # the accuracy target: the fit removes >= 90% of what the true coefficients remove


@dataclass
class UniformFrames:
    """A validated uniform set with its frames in memory (H x W x 3 uint8, Y, U, V)."""

    set: ImageSet
    frames: list[np.ndarray]
    surfaces: list[str]
    clipped: np.ndarray  # (3,) clipped values left out, per channel

    @property
    def width(self) -> int:
        return self.set.width

    @property
    def height(self) -> int:
        return self.set.height


def load_uniform(path: str | Path, max_clipped: float = MAX_CLIPPED, need_pairs: bool = True,
                 size: tuple[int, int] | None = None) -> UniformFrames:
    """Read and check a uniform set (see the module's input rules). `size` (W, H) demands a frame size."""
    s = load_imageset(path)
    s.require_kind("uniform")
    if len(s) == 0:
        raise DataError(s.json_path, "has no frames")
    if size is not None and (s.width, s.height) != tuple(size):
        raise DataError(s.json_path, f"is {s.width}x{s.height}, the training set is {size[0]}x{size[1]}")
    try:
        radii = np.unique(model.radius_table(s.width, s.height)).size
    except ValueError as e:
        raise DataError(s.json_path, str(e)) from None
    if radii < 3:
        # Radial(r) has three coefficients: fewer distinct radii cannot determine it.
        raise DataError(s.json_path, f"{s.width}x{s.height} frames have {radii} distinct pixel radii; the radial "
                                     "model needs at least 3")
    frames_of: dict[str, list[str]] = {}
    for f in s.frames:
        if not isinstance(f.surface, str) or not f.surface:
            raise DataError(s.json_path, f"frame {f.id} has no surface (a uniform set names each frame's surface)")
        frames_of.setdefault(f.surface, []).append(f.id)
    if need_pairs:
        for name, ids in frames_of.items():
            if len(ids) < 2:
                raise DataError(s.json_path, f"surface {name!r} has a single frame ({ids[0]}); the fit needs at least "
                                             "two frames of each surface")
    frames, clipped = [], np.zeros(3, np.int64)
    for i, f in enumerate(s.frames):
        img = s.read_image(i)
        clip = chroma_fit.saturation_mask(img)
        frac = float(clip.any(axis=2).mean())
        if frac > max_clipped:
            raise DataError(s.root / f.image, f"{100 * frac:.1f}% of its pixels are clipped at 0 or 255 (limit "
                                              f"{100 * max_clipped:g}%): a saturated frame biases the fit; re-expose "
                                              "or leave it out")
        clipped += clip.reshape(-1, 3).sum(0)
        frames.append(img)
    return UniformFrames(s, frames, [f.surface for f in s.frames], clipped)


def energy(frames) -> np.ndarray:
    """Distortion energy per channel (3,): sum over frames and pixels of (value - the frame's mean)^2."""
    e = np.zeros(3)
    for f in frames:
        x = f.reshape(-1, 3).astype(np.float64)
        d = x - x.mean(0)
        e += (d * d).sum(0)
    return e


def corrected_frames(corr, frames) -> list[np.ndarray]:
    out = []
    for f in frames:
        o = np.empty_like(f)
        corr.apply(f, o)
        out.append(o)
    return out


def mean_by_radius(frames, radius: np.ndarray) -> np.ndarray:
    """(3, R): mean over frames of (value - the frame's mean) per integer radius, per channel."""
    nr = int(radius.max()) + 1
    idx = radius.ravel().astype(np.intp)
    cnt = np.bincount(idx, minlength=nr) * len(frames)
    acc = np.zeros((3, nr))
    for f in frames:
        x = f.reshape(-1, 3).astype(np.float64)
        d = x - x.mean(0)
        for c in range(3):
            acc[c] += np.bincount(idx, weights=d[:, c], minlength=nr)
    # Radii no pixel has (radius 0 of an even-sized image) are NaN.
    return np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan)


def evaluate_holdout(data: UniformFrames, corr, truth: np.ndarray | None) -> dict:
    """Per channel: distortion energy before, after the fitted tables, after the oracle's (true) tables."""
    e0 = energy(data.frames)
    ef = energy(corrected_frames(corr, data.frames))
    eo = None
    if truth is not None:
        eo = energy(corrected_frames(correction_from_coefficients(truth, data.width, data.height), data.frames))
    out = {}
    for c, ch in enumerate(CHANNELS):
        d = {"energy_before": float(e0[c]), "energy_after": float(ef[c]), "removed": float(e0[c] - ef[c])}
        if eo is not None:
            rem_o = float(e0[c] - eo[c])
            d.update({"energy_oracle": float(eo[c]), "removed_oracle": rem_o,
                      "fraction_of_oracle": d["removed"] / rem_o if rem_o > 0 else None,
                      "target_met": bool(d["removed"] >= ORACLE_FRACTION * rem_o)})
        out[ch] = d
    return out


def _json_profile(p: np.ndarray) -> list:
    """A per-radius profile for JSON: NaN (no pixel at that radius) becomes null."""
    return [None if not np.isfinite(x) else round(float(x), 4) for x in p]


def build_tables(coeffs: np.ndarray, width: int, height: int) -> dict[str, np.ndarray]:
    """The four arrays of the bundle, keyed by onboard.TABLE_NAMES."""
    nr = model.n_radii(width, height)
    t = {"radius": model.radius_table(width, height)}
    for c, name in enumerate(TABLE_NAMES[1:]):
        t[name] = model.correction_table(coeffs[c], nr)
    return t


def calibrate_color(uniform_set, out, tables=None, holdout=None, truth=None, force: bool = False,
                    max_clipped: float = MAX_CLIPPED, options: chroma_fit.FitOptions | None = None,
                    log=None) -> dict:
    """Fit, write the bundle `out` (with the tables of `tables`, if given) and its report; the summary.

    `holdout`: a uniform set from the same camera to score the tables on; its true coefficients come
    from `truth` (a cmdash-distortion/1 file) or the sidecar beside it, when there is one.
    """
    say = log or (lambda msg: None)
    out = Path(out)
    same = tables is not None and out.exists() and Path(tables).resolve() == out.resolve()
    if not same:
        check_output(out, force)
    base = load_bundle(tables) if tables is not None else None
    data = load_uniform(uniform_set, max_clipped=max_clipped)
    w, h = data.width, data.height
    held, truth_coeffs, truth_path = None, None, None
    if holdout is not None:
        held = load_uniform(holdout, max_clipped=max_clipped, need_pairs=False, size=(w, h))
        truth_path = Path(truth) if truth is not None else sidecar_path(holdout)
        if truth is not None or truth_path.is_file():
            truth_coeffs = read_distortion(truth_path)
        else:
            truth_path = None

    say(f"fitting {len(data.frames)} frames of {data.set.root} ...")
    radius = model.radius_table(w, h)
    objs, _ = chroma_fit.build_objectives(data.frames, radius)
    scaling = chroma_fit.Scaling(float(max(int(radius.max()), 1)))
    fits = [chroma_fit.fit_channel(o, scaling, options) for o in objs]
    coeffs = chroma_fit.coefficients_array(fits)

    arrays = build_tables(coeffs, w, h)
    kinds = {"radius": "radius", "correction_y": "correction", "correction_u": "correction",
             "correction_v": "correction"}
    # Score what is deployed: the encoded tables, loaded by the core.
    corr = correction_from_bytes({n: encode_table(kinds[n], a) for n, a in arrays.items()})
    after = corrected_frames(corr, data.frames)
    e_before, e_after = energy(data.frames), energy(after)
    prof_before, prof_after = mean_by_radius(data.frames, radius), mean_by_radius(after, radius)

    residuals = {}
    for c, ch in enumerate(CHANNELS):
        s = fits[c].summary()
        residuals[ch] = {"sse_before": s["sse_before"], "sse_after": s["sse_after"], "rms_before": s["rms_before"],
                         "rms_after": s["rms_after"], "pixels": s["pixels"], "clipped_excluded": int(data.clipped[c]),
                         "energy_before_tables": float(e_before[c]), "energy_after_tables": float(e_after[c]),
                         "mean_by_radius_before": _json_profile(prof_before[c]),
                         "mean_by_radius_after": _json_profile(prof_after[c])}
    surfaces = {sname: data.surfaces.count(sname) for sname in dict.fromkeys(data.surfaces)}
    held_eval = evaluate_holdout(held, corr, truth_coeffs) if held is not None else None
    doc = {"format": FORMAT,
           "model": "P - mu = Radial(r) * Intensity(P), Radial(r) = a0 + a1 r + a2 r^2, "
                    "Intensity(P) = b0 + b1 P + b2 P^2, Intensity(128) = 1; r = floor(pixel radius + 0.5)",
           "width": w, "height": h, "nradius": int(arrays["correction_y"].shape[0]),
           "coefficients": coefficients_dict(coeffs), "array": coeffs.tolist(),
           "residuals": residuals,
           "fit": {"method": "nlopt LN_NELDERMEAD on the sum of squared distortion (sufficient statistics per "
                             "radius and value), from alternating least squares, restarted until no gain",
                   "channels": {ch: {k: fits[c].summary()[k] for k in ("sse_start", "evaluations", "restarts", "stop",
                                                                        "seconds")}
                                for c, ch in enumerate(CHANNELS)}},
           "input": {"set": str(data.set.root), "hash": dataset_hash(data.set.root), "frames": len(data.frames),
                     "surfaces": surfaces, "max_clipped": max_clipped}}
    if held_eval is not None:
        doc["holdout"] = {"set": str(held.set.root), "hash": dataset_hash(held.set.root), "frames": len(held.frames),
                          "truth": None if truth_path is None else str(truth_path), "channels": held_eval}

    prov = {"input": str(data.set.root), "input_hash": doc["input"]["hash"],
            "residual_rms": {ch: residuals[ch]["rms_after"] for ch in CHANNELS}}
    if synthetic_camera(data.set.meta) is not None:
        # So that a set of another synthetic camera corrected with these tables is warned about.
        prov["synthetic_camera"] = synthetic_camera(data.set.meta)
    writer = BundleWriter(base)
    for name, arr in arrays.items():
        writer.add_table(name, kinds[name], arr, provenance=prov)
    writer.add_json(CHROMA_FILE, doc)
    say("writing the report ...")
    with tempfile.TemporaryDirectory(prefix="cmdash-color-report.") as tmp:
        from .report import write_report

        write_report(Path(tmp), data, coeffs, fits, after, prof_before, prof_after, residuals, held_eval,
                     truth_coeffs)
        writer.add_dir("reports/color", Path(tmp))
        writer.write(out, force=force)

    summary = {"bundle": str(out),
               "channels": {ch: {"coefficients": doc["coefficients"][ch], "sse_before": residuals[ch]["sse_before"],
                                 "sse_after": residuals[ch]["sse_after"], "rms_before": residuals[ch]["rms_before"],
                                 "rms_after": residuals[ch]["rms_after"],
                                 "energy_before": residuals[ch]["energy_before_tables"],
                                 "energy_after": residuals[ch]["energy_after_tables"],
                                 "evaluations": fits[c].evaluations, "restarts": fits[c].restarts}
                            for c, ch in enumerate(CHANNELS)},
               "tables": list(TABLE_NAMES), "files": [CHROMA_FILE], "report": str(out / "reports" / "color" / "index.html"),
               "input": doc["input"], "seconds": float(sum(f.seconds for f in fits))}
    if held_eval is not None:
        summary["holdout"] = doc["holdout"]
    return summary
