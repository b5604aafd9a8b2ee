"""`cmdash detect` and `cmdash eval vision`: the onboard detectors on a set, and their scores."""

from __future__ import annotations

import click

from .common import emit, force_option, json_option, log, progress, run_command
from .common import workers_option
from .groups import eval_, main


def _source_options(fn):
    fn = click.option("--masks", is_flag=True,
                      help="Use the set's own masks as the class map instead of segmenting with --tables "
                           "(line vision alone, without colour errors).")(fn)
    fn = click.option("--tables", "tables", type=click.Path(), default=None,
                      help="Bundle with the colour table (and correction tables) the robot uses.")(fn)
    return fn


def _check_source(tables, masks, detections=None):
    # detections=False: the command has no --detections option.
    if (tables is not None) + bool(masks) + (detections not in (None, False)) != 1:
        raise click.UsageError("give one of --tables TABLES (segment with the onboard core), --masks"
                               + (" or --detections FILE" if detections is not False else ""))


@main.command("detect")
@click.argument("set_path", metavar="SET", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output detections file (JSON).")
@_source_options
@workers_option
@force_option
@json_option
@run_command
def detect_cmd(set_path, out, tables, masks, workers, dask, force, as_json):
    """Run the onboard detectors (lines, corners, centre circle, robots, ball) on every frame of SET.

    Writes cmdash-detections/1: image coordinates (px) and robot-frame ground points (mm) per item.
    """
    _check_source(tables, masks, False)
    from ..detect.frame import detect_set
    from ..io.atomic import check_output
    from ..io.detections import write_detections

    check_output(out, force)
    log(f"detecting in {set_path} ...")
    doc, summary = detect_set(set_path, tables=tables, masks=masks, workers=workers, dask=dask,
                              progress=lambda it: progress(it, "frames", length=len(it)))
    write_detections(out, doc)
    summary["out"] = str(out)
    c = summary["counts"]
    emit(summary, as_json,
         [f"{summary['frames']} frames ({summary['source']}): {c['lines']} lines, {c['corners']} corners, "
          f"{c['center_circle']} centre circles, {c['robots']} robots, {c['ball']} balls",
          f"  detectors {summary['detector_ms_per_frame']:.3f} ms/frame; written {out}"])


def _mm(v) -> str:
    return "n/a" if v is None else f"{v:.1f} mm"


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.2f}"


def _line(label, v, fmt="{:.3f}"):
    return f"  {label:34s} " + ("n/a" if v is None else fmt.format(v))


@eval_.command("vision")
@click.argument("set_path", metavar="SET", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Report folder (HTML, PNG, JSON).")
@_source_options
@click.option("--baseline", "baselines", multiple=True, type=click.Choice(["lsd", "contours"]),
              help="Also score a baseline by the same rules: lsd (OpenCV's line segment detector on Y, the "
                   "same pairing) and/or contours (robots by OpenCV contours). Repeatable.")
@click.option("--samples", default=6, show_default=True, type=click.IntRange(0, 64),
              help="Frames drawn with detections over truth.")
@click.option("--detections", type=click.Path(), default=None,
              help="Score this cmdash-detections/1 file (any detector's) instead of running the core.")
@workers_option
@force_option
@json_option
@run_command
def eval_vision_cmd(set_path, out, tables, masks, baselines, samples, detections, workers, dask, force, as_json):
    """Detect on every frame of SET and score against its truth (rules in docs/vision.md).

    Prints the figures beside the targets (and the baseline's, with their ratio); writes REPORT_DIR with
    index.html, report.json, detections.json and overlays of detections against truth.
    """
    _check_source(tables, masks, detections)
    if detections is not None and baselines:
        raise click.UsageError("--baseline needs --tables or --masks (the baselines read the class map)")
    from ..evaluate.vision import evaluate_vision
    from ..io.atomic import check_output

    check_output(out, force)
    log(f"evaluating vision on {set_path} ...")
    f = evaluate_vision(set_path, out, tables=tables, masks=masks, baselines=tuple(dict.fromkeys(baselines)),
                        samples=samples, force=force, detections=detections, workers=workers, dask=dask,
                        progress=lambda it: progress(it, "frames", length=len(it)))
    lines = [f"{f['frames']} frames ({f['source']}); report {f['report']}"]
    comp = f.get("comparison_lsd", {})
    for key, t in f["targets"].items():
        s = _line(key, t["value"])
        s += f"   target {'>=' if t['kind'] == 'min' else '<='} {t['target']:g}: "
        s += {True: "met", False: "NOT MET", None: "n/a"}[t["met"]]
        if key in comp and comp[key][1] is not None and t["value"] is not None:
            b = comp[key][1]
            s += f"   | LSD {b:.3f}" + (f"  (ours/LSD x{t['value'] / b:.2f})" if b else "")
        lines.append(s)
    lines.append("  line recall by the truth line's widest image width: " +
                 ", ".join(f"{r['width_px']} px {_pct(r['recall'])} (n={r['true']})" for r in f["lines_by_width"]))
    lines.append("  robot-frame errors: lines " + _mm(f["lines"].get("robot_error_mm")) + ", corners " +
                 _mm(f["corners"].get("robot_error_mm")) + ", centre circle " +
                 _mm(f["center_circle"].get("robot_error_mm")))
    sp = f["speed"]
    if "line_stage_ms_per_frame" in sp:
        s = f"  line stage {sp['line_stage_ms_per_frame']:.3f} ms/frame"
        if "baseline_lsd_ms_per_frame" in sp:
            s += f"   | LSD baseline {sp['baseline_lsd_ms_per_frame']:.3f} ms/frame   x{sp['speedup_vs_lsd']:.1f} faster"
        lines.append(s)
    if "robots" in f:
        for band, label in (("within", "within 1.2 m"), ("beyond", "beyond 1.2 m")):
            r = f["robots"].get(band, {})
            lines.append(f"  robots {label}: recall {_pct(r.get('recall'))}, precision {_pct(r.get('precision'))}, "
                         f"team {_pct(r.get('team_accuracy'))}, median distance error "
                         f"{_pct(r.get('distance_error_median_rel'))} of the distance (n={r.get('truth')})")
    if "comparison_contours" in f:
        c = f["comparison_contours"]
        lines.append(f"  contours baseline within 1.2 m: recall {_pct(c['recall'][1])}, precision {_pct(c['precision'][1])}"
                     f"   (ours {_pct(c['recall'][0])}, {_pct(c['precision'][0])}); better recall at equal precision: "
                     f"{c['better_recall_at_precision']}")
    emit(f, as_json, lines)
