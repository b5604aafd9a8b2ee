"""The colour calibration's report: mean deviation against radius, residual images, the fitted curves."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..evaluate.report import Report, contact_sheet, new_figure, yuv_to_rgb
from . import model
from .model import CHANNELS


def _radial_figure(ch: str, before: np.ndarray, after: np.ndarray):
    fig = new_figure(5.5, 3.4)
    ax = fig.add_subplot(111)
    r = np.arange(before.size)
    ax.plot(r, before, label="before correction", color="tab:red")
    ax.plot(r, after, label="after correction", color="tab:green")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("pixel radius (integer, px)")
    ax.set_ylabel(f"mean {ch} - frame mean (levels)")
    ax.set_title(f"Channel {ch}: mean deviation against radius")
    ax.legend(loc="best", fontsize=8)
    return fig


def _residual_figure(before: np.ndarray, after: np.ndarray, frame_id: str):
    """2 x 3 panels: (value - frame mean) of a frame before and after, per channel, shared scale."""
    fig = new_figure(10, 5.2)
    for c, ch in enumerate(CHANNELS):
        b = before[..., c].astype(np.float64)
        a = after[..., c].astype(np.float64)
        b -= b.mean()
        a -= a.mean()
        lim = max(float(np.percentile(np.abs(b), 99.5)), 1.0)
        for row, (img, what) in enumerate(((b, "before"), (a, "after"))):
            ax = fig.add_subplot(2, 3, row * 3 + c + 1)
            im = ax.imshow(img, cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
            ax.set_title(f"{ch} {what} (rms {np.sqrt(np.mean(img * img)):.2f})", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    fig.suptitle(f"Residual (value - frame mean, levels) of frame {frame_id}")
    return fig


def _model_figure(coeffs: np.ndarray, nradius: int):
    fig = new_figure(10, 3.4)
    r = np.arange(nradius, dtype=np.float64)
    p = np.arange(256, dtype=np.float64)
    ax1, ax2 = fig.add_subplot(121), fig.add_subplot(122)
    for c, ch in enumerate(CHANNELS):
        ax1.plot(r, model.radial(coeffs[c, :3], r), label=ch)
        ax2.plot(p, model.intensity(coeffs[c, 3:], p), label=ch)
    ax1.set_xlabel("pixel radius (px)")
    ax1.set_ylabel("Radial(r) (levels)")
    ax1.set_title("Fitted Radial")
    ax2.set_xlabel("observed value")
    ax2.set_ylabel("Intensity(P)")
    ax2.set_title("Fitted Intensity (= 1 at 128)")
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return fig


def write_report(out_dir: Path, data, coeffs, fits, after, prof_before, prof_after, residuals, holdout,
                 truth) -> Path:
    """Write index.html, the PNGs and report.json of the colour calibration into out_dir."""
    rep = Report("Colour calibration: chromatic distortion")
    rep.text(f"Input: {data.set.root} ({len(data.frames)} uniform frames; surfaces "
             + ", ".join(f"{s} x{data.surfaces.count(s)}" for s in dict.fromkeys(data.surfaces)) + "). "
             "Model per channel: P - mu = Radial(r) Intensity(P), second-degree polynomials, Intensity(128) = 1; "
             "mu is the frame's mean, r the integer pixel radius.")
    rep.heading("Coefficients and residuals")
    rows = []
    for c, ch in enumerate(CHANNELS):
        s = fits[c].summary()
        rows.append([ch, *[float(x) for x in coeffs[c]], s["rms_before"], s["rms_after"], s["evaluations"],
                     s["restarts"]])
    rep.table(["channel", "a0", "a1", "a2", "b0", "b1", "b2", "rms before", "rms after", "evaluations", "restarts"],
              rows, "Fitted coefficients; rms of (P - mu) before and of the model's residual after (levels)")
    rows = [[ch, residuals[ch]["energy_before_tables"], residuals[ch]["energy_after_tables"],
             1 - residuals[ch]["energy_after_tables"] / max(residuals[ch]["energy_before_tables"], 1e-12)]
            for ch in CHANNELS]
    rep.table(["channel", "energy before", "energy after tables", "fraction removed"], rows,
              "Distortion energy of the training frames (sum of squared deviation from each frame's mean), "
              "before and after the deployed tables as the onboard core applies them")
    if holdout is not None:
        rep.heading("Held-out frames")
        hdr = ["channel", "energy before", "after (fit)", "removed (fit)"]
        if truth is not None:
            hdr += ["after (oracle)", "removed (oracle)", "fit / oracle", ">= 90%"]
        rows = []
        for ch in CHANNELS:
            h = holdout[ch]
            row = [ch, h["energy_before"], h["energy_after"], h["removed"]]
            if truth is not None:
                fr = h["fraction_of_oracle"]
                row += [h["energy_oracle"], h["removed_oracle"], "n/a" if fr is None else float(fr),
                        "yes" if h["target_met"] else "NO"]
            rows.append(row)
        rep.table(hdr, rows, "Energy removed on a held-out set; the oracle corrects with the true coefficients")
    rep.heading("Mean deviation against radius")
    for c, ch in enumerate(CHANNELS):
        rep.figure(_radial_figure(ch, prof_before[c], prof_after[c]), f"radial_{ch}.png",
                   f"Channel {ch}: mean of (value - frame mean) per radius, before and after")
    rep.heading("Residual image of a sample frame")
    k = 0
    fid = data.set.frames[k].id
    rep.figure(_residual_figure(data.frames[k], after[k], fid), "residual_sample.png",
               f"Frame {fid} ({data.surfaces[k]}): value - frame mean, before (top) and after (bottom)")
    sheet = contact_sheet([yuv_to_rgb(data.frames[k]), yuv_to_rgb(after[k])], cols=2, scale=2,
                          labels=["observed", "corrected"])
    rep.image(sheet, "sample_rgb.png", f"Frame {fid} as RGB: observed (left), corrected (right)")
    rep.heading("Fitted model")
    rep.figure(_model_figure(coeffs, prof_before.shape[1]), "model.png", "Radial and Intensity per channel")
    rep.numbers = {"coefficients": coeffs.tolist(), "residuals": residuals, "holdout": holdout}
    return rep.write(out_dir)
