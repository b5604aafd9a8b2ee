"""`cmdash demo [OUT]`: the whole workflow on the bundled sample data, end to end, with one report."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import click

from ..errors import DataError
from ..evaluate.report import Report
from ..paths import CALIB_DATA
from .common import emit, json_option, log, run_command
from .groups import main

SAMPLES = CALIB_DATA / "samples"


def _cmd(args: list[str]) -> dict:
    """Run one cmdash command in-process with --json and return its summary."""
    from click.testing import CliRunner

    r = CliRunner().invoke(main, [str(a) for a in args] + ["--json"], catch_exceptions=False)
    if r.exit_code != 0:
        raise DataError(None, f"demo step `cmdash {' '.join(map(str, args))}` failed: {r.stderr.strip() or r.stdout.strip()}")
    return json.loads(r.stdout)


@main.command("demo")
@click.argument("out", type=click.Path(), default="cmdash-demo", required=False)
@click.option("--force", is_flag=True, help="Replace an existing OUT.")
@json_option
@run_command
def demo_cmd(out, force, as_json):
    """Run the whole workflow on the bundled sample data and write OUT/index.html.

    Steps: inspect the sample sets, fit the colour correction (simplex), correct the field set, train a
    colour table, segment, detect and score lines, corners, circle, robots and ball, simulate and fit a
    warm-up (with the square test), and draw an overhead-camera overlay.
    """
    out = Path(out)
    if out.exists():
        if not force:
            raise DataError(out, "already exists (use --force to overwrite)")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    rep = Report("cmdash demo: the workflow on the bundled sample data")
    summary: dict = {"out": str(out), "steps": {}}
    t0 = time.perf_counter()
    for name, step in STEPS:
        log(f"demo: {name} ...")
        t = time.perf_counter()
        summary["steps"][name] = step(out, rep)
        summary["steps"][name]["seconds"] = round(time.perf_counter() - t, 2)
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    page = rep.write(out)
    summary["report"] = str(page)
    lines = [f"demo finished in {summary['seconds']:.1f} s; report: {page}"]
    missed = []
    for name, s in summary["steps"].items():
        lines.append(f"  {name:22s} {s.get('headline', '')}")
        for f in s.get("figures", []):
            lines.append("      " + _figure_line(f))
            if f["met"] is False:
                missed.append(f["figure"])
    summary["not_met"] = missed
    lines.append(f"  targets: {'all met' if not missed else f'{len(missed)} NOT MET: ' + ', '.join(missed)}")
    emit(summary, as_json, lines)


def _figure(name: str, value, target: float | None = None, kind: str = "min", met: bool | None = None) -> dict:
    """One figure of the demo beside its target (`kind` min: value >= target; max: value <= target)."""
    if met is None and target is not None and value is not None:
        met = bool(value >= target) if kind == "min" else bool(value <= target)
    return {"figure": name, "value": value, "target": target, "kind": kind, "met": met}


def _figure_line(f: dict) -> str:
    v = "n/a" if f["value"] is None else f"{f['value']:.4g}"
    if f["target"] is None:
        return f"{f['figure']}: {v}"
    op = ">=" if f["kind"] == "min" else "<="
    verdict = {True: "met", False: "NOT MET", None: "n/a: nothing to score"}[f["met"]]
    return f"{f['figure']}: {v} (target {op} {f['target']:g}: {verdict})"


def step_tables(out: Path, rep: Report) -> dict:
    """Write a table and read it back with `tables inspect` (the foundation's round trip)."""
    import numpy as np

    from ..chroma.model import radius_table
    from ..io.tables import BundleWriter

    b = BundleWriter()
    b.add_table("radius", "radius", radius_table(208, 160), provenance={"input": "ERS-7 camera geometry"})
    b.write(out / "geometry_tables")
    info = _cmd(["tables", "inspect", out / "geometry_tables"])
    t = info["tables"]["radius"]
    rep.heading("Tables")
    rep.table(["table", "kind", "dims", "bytes", "crc32"], [["radius", t["kind"], str(t["dims"]), t["bytes"], t["crc32"]]],
              "A radius table written by the toolkit and checked back by `cmdash tables inspect`")
    return {"headline": f"radius table {t['dims']} written and verified ({t['bytes']} B)",
            "max_radius": int(np.max(radius_table(208, 160)))}


def _link(rep: Report, href: str, text: str) -> None:
    import html

    rep.parts.append(f'<p><a href="{html.escape(href)}">{html.escape(text)}</a></p>')


def step_color(out: Path, rep: Report) -> dict:
    """Fit the chromatic distortion on the uniform sample set, score it on the held-out one."""
    s = _cmd(["calibrate", "color", SAMPLES / "uniform", "-o", out / "tables", "--holdout", SAMPLES / "uniform_heldout"])
    rows, fr = [], {}
    for c, ch in s["holdout"]["channels"].items():
        rows.append([c, ch["energy_before"], ch["removed"], ch["removed_oracle"], ch["fraction_of_oracle"]])
        fr[c] = round(ch["fraction_of_oracle"], 3)
    rep.heading("Colour correction (downhill simplex)")
    rep.table(["channel", "distortion energy", "removed by the fit", "removed by the true model", "fit / true"], rows,
              "Held-out uniform frames of the same camera")
    for c in "YUV":
        rep.image(_png(out / "tables" / "reports" / "color" / f"radial_{c}.png"), f"color_radial_{c}.png",
                  f"Channel {c}: mean deviation against radius, before and after")
    _link(rep, "tables/reports/color/index.html", "the full colour-calibration report")
    return {"headline": "fit / true-model energy removed on held-out frames: "
                        + ", ".join(f"{c} {v:.2f}" for c, v in fr.items()), "fraction_of_oracle": fr,
            "figures": [_figure(f"share of the true model's removed energy, {c}", ch["fraction_of_oracle"], 0.90,
                                met=ch.get("target_met")) for c, ch in s["holdout"]["channels"].items()]}


def step_correct(out: Path, rep: Report) -> dict:
    """Correct the field sample set with the onboard core, through the binding."""
    from ..evaluate.report import contact_sheet, yuv_to_rgb
    from ..io.imageset import load_imageset

    s = _cmd(["correct", "--tables", out / "tables", SAMPLES / "field", "-o", out / "field_corrected"])
    raw, cor = load_imageset(SAMPLES / "field"), load_imageset(out / "field_corrected")
    pics = []
    for i in range(min(4, len(raw))):
        pics += [yuv_to_rgb(raw.read_image(i)), yuv_to_rgb(cor.read_image(i))]
    rep.heading("Corrected field frames")
    rep.image(contact_sheet(pics, cols=4, labels=["as seen", "corrected by the core"] * 2), "corrected.png", "Sample field frames: as seen, and corrected by the core", scale=1)
    return {"headline": f"{len(cor)} field frames corrected by the core", "frames": len(cor)}


def step_colortable(out: Path, rep: Report) -> dict:
    """Train the colour table on the corrected field frames (a quarter held out), then segment."""
    from ..colortable.segment import side_by_side

    s = _cmd(["train", "colortable", SAMPLES / "field", "--tables", out / "tables", "-o", out / "tables"])
    f = s["figures"]
    rep.heading("Colour table and segmentation")
    rep.table(["classifier", "accuracy on held-out labelled pixels"],
              [["trained table, corrected frames", f["table"]["accuracy"]],
               ["best CMVision boxes, corrected frames", f["boxes"]["accuracy"]],
               ["trained table, uncorrected frames", f["table_uncorrected"]["accuracy"]],
               ["best CMVision boxes, uncorrected frames", f["boxes_uncorrected"]["accuracy"]]],
              f"{s['train_frames']} training frames, {s['heldout_frames']} held out")
    per_class = {c: v for c, v in f["table"]["per_class"].items() if v["support"] > 0}
    figures = [_figure("held-out labelled pixels classified right", f["table"]["accuracy"], 0.97)]
    figures += [_figure(f"recall of {c} ({v['support']} held-out pixels)", v["recall"], 0.90)
                for c, v in per_class.items()]
    rep.table(["class", "held-out pixels", "precision", "recall", "target", ""],
              [[c, v["support"], v["precision"], v["recall"], ">= 0.90", "met" if v["recall"] >= 0.90 else "NOT MET"]
               for c, v in per_class.items()],
              "Per class, the trained table on corrected frames: every class the held-out frames contain")
    seg = _cmd(["segment", "--tables", out / "tables", SAMPLES / "field", "-o", out / "segmented"])
    rep.image(side_by_side(out / "tables", SAMPLES / "field", max_frames=4), "segmentation.png",
              "Frames beside the core's segmentation (corrected, then classified)")
    for fr in json.loads((out / "segmented" / "regions.json").read_text())["frames"][:2]:
        rep.image(_png(out / "segmented" / fr["preview"]), f"segment_preview_{fr['id']}.png",
                  f"`cmdash segment`'s colour preview of mask {fr['id']} (segmented/{fr['preview']}), with its key")
    _link(rep, "tables/reports/colortable/index.html", "the full colour-table report (confusion matrices)")
    return {"headline": f"held-out pixel accuracy {f['table']['accuracy']:.3f} (boxes {f['boxes']['accuracy']:.3f}); "
                        f"{seg['regions']} regions in {seg['frames']} frames",
            "accuracy": f["table"]["accuracy"], "accuracy_boxes": f["boxes"]["accuracy"],
            "accuracy_uncorrected": f["table_uncorrected"]["accuracy"],
            "recall": {c: v["recall"] for c, v in per_class.items()}, "figures": figures}


def step_vision(out: Path, rep: Report) -> dict:
    """Detect lines, corners, circle, robots and ball on held-out frames and score them against the truth."""
    s = _cmd(["eval", "vision", "--tables", out / "tables", SAMPLES / "field_heldout", "-o", out / "vision",
              "--baseline", "lsd", "--baseline", "contours", "--samples", "4"])
    rep.heading("Vision: lines, corners, centre circle, robots, ball (held-out frames)")
    rows = [[name, t["value"], ("<= " if t["kind"] == "max" else ">= ") + f"{t['target']:g}", "met" if t["met"] else "NOT MET"]
            for name, t in s.get("targets", {}).items()]
    rep.table(["figure", "value", "target", ""], rows,
              f"The core's detectors on {s['frames']} held-out sample frames (a small set: figures are noisy)")
    for p in sorted((out / "vision").glob("overlay_*.png"))[:4]:
        rep.image(_png(p), f"vision_{p.name}", "Detections against truth")
    _link(rep, "vision/index.html", "the full vision report, with the baselines")
    lines, robots = s["lines"], s["robots"]["within"]
    return {"headline": f"lines P {lines['precision']:.3f} R {lines['recall']:.3f}; robots within 1.2 m "
                        f"P {robots['precision']:.2f} R {robots['recall']:.2f}; ball {s['ball']['target']['found_rate']:.2f}",
            "targets": {k: t["value"] for k, t in s.get("targets", {}).items()},
            "figures": [_figure(k, t["value"], t["target"], t["kind"], t["met"]) for k, t in s.get("targets", {}).items()]}


def step_localization(out: Path, rep: Report) -> dict:
    """Render a short run of the sample sets' camera (7), localize it with the core and score it (kept
    short: 10 s at 5 frames/s; docs/localization.md has the held-out figures)."""
    _cmd(["synth", "run", out / "run", "--seconds", "10", "--seed", "5", "--kidnaps", "1", "--rate", "5",
          "--supersample", "1", "--coefficients-seed", "7"])
    s = _cmd(["eval", "localization", "--tables", out / "tables", out / "run", "-o", out / "localization"])
    rep.heading("Localization: a short rendered run with a kidnap")
    m = s["filters"]
    rep.table(["filter", "median mm (all frames)", "median deg", "kidnap recovered after s"],
              [[k, v["all"]["median_mm"], v["all"]["median_deg"],
                v["kidnaps"][0]["recovery_s"] if v["kidnaps"] else None] for k, v in m.items()],
              "Monte Carlo localization with sensor resetting against its baselines (10 s: no settled figures)")
    rep.image(_png(out / "localization" / "trajectory.png"), "localization_trajectory.png", "Truth, estimate, odometry")
    _link(rep, "localization/index.html", "the full localization report")
    return {"headline": f"median error {m['mcl']['all']['median_mm']:.0f} mm (dead reckoning "
                        f"{m['dead_reckoning']['all']['median_mm']:.0f} mm)",
            "targets": {}}


def step_odometry(out: Path, rep: Report) -> dict:
    """Simulate a warm-up of a robot with hidden errors, fit it, and drive the square test."""
    _cmd(["synth", "warmup", out / "warmup.json", "--seed", "1"])
    s = _cmd(["fit", "odometry", out / "warmup.json", "--tables", out / "tables", "-o", out / "tables",
              "--truth", out / "warmup.truth.json"])
    rep.heading("Odometry calibration from a simulated warm-up")
    ms = s["max_speed"]
    rep.table(["quantity", "fitted"], [[f"max speed {k}", v] for k, v in ms.items()]
              + [[f"scale {k}", v] for k, v in s["scale"].items()] + [["strafe_turn (rad/s per mm/s)", s["strafe_turn"]]],
              "Max speeds in mm/s and rad/s")
    sq = s["square_test"]
    rep.table(["square", "end error without (mm)", "with the fit (mm)", "ratio"],
              [[k, sq[k]["without"]["end_error_mm"], sq[k]["with"]["end_error_mm"], sq[k]["ratio"]] for k in sq],
              "UMBmark-style 1 m squares through the onboard motion pipeline")
    rep.image(_png(out / "tables" / "reports" / "odometry" / "square.png"), "odometry_square.png",
              "The square test without and with the fitted parameters")
    _link(rep, "tables/reports/odometry/index.html", "the full odometry report")
    return {"headline": "square-test end error shrinks " + ", ".join(f"{k} x{sq[k]['ratio']:.0f}" for k in sq),
            "square_ratio": {k: sq[k]["ratio"] for k in sq},
            "figures": [_figure(f"square test ({k}) end error, without / with the fit", sq[k]["ratio"], 5.0) for k in sq]}


def step_overhead(out: Path, rep: Report) -> dict:
    """Render an overhead view, align it to the field automatically, overlay a robot's own estimates."""
    from ..overhead.demo import overlay_demo

    r = overlay_demo(out / "overhead_overlay.png", seed=0)
    rep.heading("Overhead camera ground truth")
    rep.image(r["rgb"], "overhead_overlay_report.png",
              "A robot's pose estimate (2-sigma ellipse), its camera's field of view and its ball estimate, "
              "drawn on the undistorted overhead view (field alignment found automatically)")
    rep.table(["figure", "mm"], [["alignment, median field-point error", r["align_median_mm"]],
                                 ["tracked robot position error", r["robot_error_mm"]],
                                 ["tracked ball position error", r["ball_error_mm"]]])
    return {"headline": f"auto alignment {r['align_median_mm']:.1f} mm median; overlay drawn",
            "align_median_mm": r["align_median_mm"],
            "figures": [_figure("alignment, median field-point error (mm)", r["align_median_mm"])]}


def step_log(out: Path, rep: Report) -> dict:
    """Log every onboard stage over the localization step's rendered run to MCAP, and say how to view it."""
    s = _cmd(["log", "--tables", out / "tables", out / "run", "-o", out / "run.mcap"])
    rep.heading("Log and viewer")
    rep.text(f"{s['frames']} frames logged with every stage ({', '.join(sorted(s['topics']))}) to run.mcap; "
             f"view it with: cmdash view {out / 'run.mcap'}")
    return {"headline": f"{s['frames']} frames logged to {out / 'run.mcap'}; view it: cmdash view {out / 'run.mcap'}",
            "log": str(out / "run.mcap"), "frames": s["frames"]}


def _png(path: Path):
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise DataError(path, "demo figure missing")
    return img[:, :, ::-1]


def step_worldmodel(out: Path, rep: Report) -> dict:
    """The report's Figure 6 story through the onboard world model, scored, with its report linked."""
    _cmd(["synth", "scenario", out / "figure6.json", "--kind", "figure6", "--seed", "0"])
    s = _cmd(["eval", "worldmodel", out / "figure6.json", "-o", out / "worldmodel"])
    rep.heading("World model: the Figure 6 scenario")
    rep.image(_png(out / "worldmodel" / "hypotheses.png"), "worldmodel_hypotheses.png",
              "Ball hypotheses over time, coloured by source (kick, kick failed, teammate)")
    _link(rep, "worldmodel/index.html", "the full world-model report")
    srcs = " -> ".join(x or "none" for _, x in s["chosen_sources"])
    return {"headline": f"chosen: {srcs}; median error {s['ball']['median'] or float('nan'):.0f} mm", "chosen_sources": srcs}


STEPS = [("tables", step_tables), ("color calibration", step_color), ("correction", step_correct),
         ("colour table", step_colortable), ("vision", step_vision), ("localization", step_localization),
         ("odometry", step_odometry),
         ("overhead", step_overhead),
         ("world model", step_worldmodel),
         ("log", step_log)]
