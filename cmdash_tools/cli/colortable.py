"""`cmdash train colortable`, `cmdash segment`, `cmdash tables import` and `cmdash tables export`."""

from __future__ import annotations

import tempfile
from pathlib import Path

import click

from ..errors import DataError
from .common import emit, force_option, json_option, log, progress, run_command
from .common import workers_option
from .groups import main, tables, train


def _resolution(ctx, param, value):
    from ..colortable.train import parse_resolution

    if value is None:
        return None
    try:
        return parse_resolution(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None


@train.command("colortable")
@click.argument("labelled_set", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output table bundle.")
@click.option("--tables", "base", type=click.Path(), default=None,
              help="Bundle to build on; its chromatic correction (if any) is applied to the frames first.")
@click.option("--resolution", default="32x64x64", show_default=True, callback=_resolution,
              help="Cells per channel NYxNUxNV (powers of two). 32x64x64 is 128 KiB.")
@click.option("--smooth", default=3.0, show_default=True, help="Histogram smoothing sigma (8-bit levels).")
@click.option("--prior", default=0.5, show_default=True,
              help="Power of the labelled class frequencies in the posterior (1: as labelled, 0: uniform).")
@click.option("--support", default=0.1, show_default=True,
              help="A cell is classified when its smoothed mass is at least this fraction of an isolated sample's peak.")
@click.option("--confidence", default=0.5, show_default=True, help="Minimum posterior of a cell's class, else none.")
@click.option("--holdout", default=0.25, show_default=True,
              help="Fraction of frames held out (every k-th) for the figures; 0 trains on all and reports none.")
@click.option("--min-area", type=click.IntRange(min=0), default=4, show_default=True,
              help="Per-class minimum region area (pixels) stored with the table.")
@click.option("--no-correction", is_flag=True, help="Ignore the correction tables of --tables.")
@click.option("--eval", "eval_path", type=click.Path(), default=None,
              help="Labelled set (another camera or session) to compute the figures on; then every frame of "
                   "LABELLED_SET trains.")
@click.option("--eval-tables", type=click.Path(), default=None,
              help="The --eval set's own camera correction (default: that of --tables).")
@force_option
@json_option
@run_command
def train_colortable_cmd(labelled_set, out, base, resolution, smooth, prior, support, confidence, holdout, min_area,
                         no_correction, eval_path, eval_tables, force, as_json):
    """Train the YUV-to-class colour table from a labelled image set (masks).

    Smoothed per-class histograms, each cell its most likely class above a confidence floor. Reports
    held-out accuracy, per-class precision/recall and confusion matrices beside the best CMVision
    threshold boxes fitted to the same frames (reports/colortable/ in the bundle).
    """
    from ..colortable.onboard import TABLE_NAME, canonical_names, correction_bytes, default_rgb
    from ..colortable.train import TrainOptions, check_labelled, train, write_report
    from ..io.atomic import check_output
    from ..io.imageset import load_imageset
    from ..io.tables import BundleWriter, dataset_hash, load_bundle

    opts = TrainOptions(resolution=resolution, smooth=smooth, support=support, confidence=confidence,
                        holdout=holdout, min_area=min_area, prior=prior)
    try:
        opts.check()
    except ValueError as e:
        raise click.BadParameter(str(e)) from None
    same = base is not None and Path(base).resolve() == Path(out).resolve()
    if not same:
        check_output(out, force)
    imageset = load_imageset(labelled_set)
    check_labelled(imageset)
    bundle = load_bundle(base) if base else None
    size = (imageset.width, imageset.height)
    corr = correction_bytes(bundle, size, imageset.json_path) if bundle is not None and not no_correction else None
    eval_set = load_imageset(eval_path) if eval_path else None
    eval_corr = None
    if eval_tables:
        if eval_set is None:
            raise click.BadParameter("--eval-tables needs --eval")
        eval_corr = correction_bytes(load_bundle(eval_tables), (eval_set.width, eval_set.height),
                                     eval_set.json_path) if not no_correction else None
        if eval_corr is None and corr is not None:
            raise DataError(eval_tables, "has no colour correction (radius, correction_y/u/v)")
    log(f"training a {resolution[0]}x{resolution[1]}x{resolution[2]} colour table on {len(imageset)} frame(s)"
        f"{' (corrected)' if corr else ''} ...")
    res = train(imageset, opts, corr, progress=lambda s: log(f"  trained{s.replace('_', ' ') or ''} variant"),
                eval_set=eval_set, eval_correction_bytes=eval_corr)
    classes = imageset.classes
    canonical = canonical_names(classes)
    w = BundleWriter(bundle)
    w.add_table(TABLE_NAME, "colortable", res.cells,
                provenance={"input": str(imageset.root), "input_hash": dataset_hash(imageset.root),
                            "train_frames": res.train_ids, "heldout_frames": res.test_ids, "corrected": bool(corr),
                            "eval_set": str(eval_set.root) if eval_set is not None else None,
                            "options": {"smooth": smooth, "prior": prior, "support": support,
                                        "confidence": confidence},
                            "figures": {k: {"accuracy": v["accuracy"]} for k, v in res.figures.items()}},
                classes=classes, canonical=canonical, resolution=list(resolution),
                min_area=[opts.min_area] * len(classes), merge=[1.0] * len(classes),
                colors_rgb=[list(default_rgb(c)) for c in canonical],
                source={"format": "cmdash-train"})
    with tempfile.TemporaryDirectory() as td:
        page = write_report(res, imageset, opts, Path(td) / "colortable", corr)
        _write_boxes(res, classes, canonical, Path(td) / "colortable" / "boxes_colors.txt")
        w.add_dir("reports/colortable", Path(td) / "colortable")
        w.write(out, force=force)
    summary = {"tables": str(out), "table": {"name": TABLE_NAME, "shape": list(resolution),
                                              "bytes": int(res.cells.size)},
               "classes": classes, "corrected": bool(corr), "train_frames": len(res.train_ids),
               "heldout_frames": len(res.test_ids), "eval_set": str(eval_set.root) if eval_set else None,
               "stats": res.stats, "figures": res.figures,
               "report": str(Path(out) / "reports" / "colortable" / Path(page).name)}
    lines = [f"trained {resolution[0]}x{resolution[1]}x{resolution[2]} colour table ({res.cells.size} B) -> {out}"]
    for key in ("table", "boxes", "table_uncorrected", "boxes_uncorrected"):
        if key in res.figures:
            f = res.figures[key]
            lines.append(f"  held-out accuracy {key.replace('_', ' '):20s} {100 * f['accuracy']:6.2f}%  "
                         f"(unclassified {100 * f['unclassified']:.2f}%)")
    if "table" in res.figures:
        lines.append("  class        precision  recall  | boxes precision  recall")
        for name, t in res.figures["table"]["per_class"].items():
            b = res.figures["boxes"]["per_class"].get(name, {"precision": 0.0, "recall": 0.0})
            lines.append(f"  {name:12s} {100 * t['precision']:8.2f}% {100 * t['recall']:6.2f}%  | "
                         f"{100 * b['precision']:14.2f}% {100 * b['recall']:6.2f}%")
    else:
        lines.append("  (no frames held out: no figures)")
    lines.append(f"  report: {summary['report']}")
    emit(summary, as_json, lines)


def _write_boxes(res, classes, canonical, path: Path) -> None:
    """The fitted CMVision boxes as a colors.txt beside the report (the baseline, usable as is)."""
    from ..colortable.interchange import CMVisionColors, format_cmvision
    from ..colortable.onboard import default_rgb
    from ..colortable.train import _volume

    cm = CMVisionColors()
    for c, b in sorted(res.boxes.items(), key=lambda kv: (_volume(kv[1]), kv[0])):
        cm.colors.append((default_rgb(canonical[c]), 0.0, 1, "_".join(classes[c].split())))
        cm.boxes.append(b)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(format_cmvision(cm))


@main.command("segment")
@click.option("--tables", "tables_path", required=True, type=click.Path(), help="Bundle with a colortable.")
@click.argument("imageset", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output folder (masks/, regions.json).")
@click.option("--no-correction", is_flag=True, help="Ignore the bundle's chromatic correction.")
@click.option("--min-area", type=click.IntRange(min=0), default=None,
              help="Minimum region area for every class (default: the table's).")
@click.option("--no-merge", is_flag=True, help="Disable density merging of regions.")
@workers_option
@force_option
@json_option
@run_command
def segment_cmd(tables_path, imageset, out, no_correction, min_area, no_merge, workers, dask, force, as_json):
    """Run the onboard colour segmentation over a set: class masks and regions.json."""
    from ..colortable.segment import segment_set

    s = segment_set(tables_path, imageset, out, force=force, use_correction=not no_correction, min_area=min_area,
                    use_merge=not no_merge, progress=lambda it: progress(it, "segmenting"), workers=workers,
                    dask=dask)
    emit(s, as_json, [f"segmented {s['frames']} frame(s){' (corrected)' if s['corrected'] else ''} -> {out}: "
                      f"{s['regions']} regions, {s['overflow_frames']} frame(s) with overflow; "
                      f"onboard memory {s['memory_bytes']['total']} B"])


@tables.command("import")
@click.argument("file", type=click.Path())
@click.option("--colors", type=click.Path(), default=None, help="The .tm's Tekkotsu colour list (.col).")
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output table bundle.")
@click.option("--tables", "base", type=click.Path(), default=None, help="Bundle to add the table to.")
@click.option("--resolution", default="32x64x64", show_default=True, callback=_resolution,
              help="Cells for a CMVision colors.txt (a .tm keeps its own).")
@force_option
@json_option
@run_command
def import_cmd(file, colors, out, base, resolution, force, as_json):
    """Import a Tekkotsu .tm (+ .col, exact) or a CMVision colors.txt (boxes) as the bundle's colortable."""
    from ..colortable.convert import import_file
    from ..colortable.onboard import TABLE_NAME
    from ..io.atomic import check_output
    from ..io.tables import BundleWriter, load_bundle

    same = base is not None and Path(base).resolve() == Path(out).resolve()
    if not same:
        check_output(out, force)
    cells, meta, warnings = import_file(file, colors, resolution)
    for wmsg in warnings:
        log(f"warning: {wmsg}")
    w = BundleWriter(load_bundle(base) if base else None)
    w.add_table(TABLE_NAME, "colortable", cells, provenance={"input": str(file), "colors": str(colors or "")}, **meta)
    w.write(out, force=force)
    s = {"tables": str(out), "format": meta["source"]["format"], "shape": list(cells.shape),
         "classes": meta["classes"], "canonical": meta["canonical"], "warnings": warnings}
    if meta["source"]["format"] == "cmvision":
        s["cube_disagreement"] = meta["source"]["cube_disagreement"]
    emit(s, as_json, [f"imported {meta['source']['format']} table {cells.shape[0]}x{cells.shape[1]}x{cells.shape[2]} "
                      f"with {len(meta['classes'])} classes -> {out}",
                      "  classes: " + ", ".join(f"{a}" + (f" (={b})" if a != b else "")
                                                for a, b in zip(meta["classes"], meta["canonical"]))])


@tables.command("export")
@click.argument("tables_path", type=click.Path())
@click.option("--to", "to", required=True, type=click.Choice(["tm", "cmvision"]), help="Target format.")
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output file (.tm: the .col goes beside it).")
@click.option("--resolution", default=None, callback=_resolution, help="Resample a .tm export (e.g. 16x64x64).")
@force_option
@json_option
@run_command
def export_cmd(tables_path, to, out, resolution, force, as_json):
    """Export the bundle's colortable as a Tekkotsu .tm + .col (exact) or a CMVision colors.txt (lossy)."""
    from ..colortable.convert import export_cmvision, export_tm
    from ..colortable.onboard import load_colortable
    from ..io.atomic import check_output, write_files
    from ..io.tables import load_bundle

    info = load_colortable(load_bundle(tables_path))
    out = Path(out)
    if to == "tm":
        files, s, warnings = export_tm(info, out, resolution)
    else:
        if resolution is not None:
            raise click.BadParameter("--resolution applies to --to tm only")
        files, s, warnings = export_cmvision(info, out)
    for p in files:
        check_output(p, force)
    write_files(files)  # the .tm and its .col together, or neither
    for wmsg in warnings:
        log(f"warning: {wmsg}")
    s["warnings"] = warnings
    emit(s, as_json, [f"exported {to} -> " + ", ".join(str(p) for p in files)
                      + (" (identical to the imported file)" if s.get("identical_to_imported") else "")])


__all__ = ["train_colortable_cmd", "segment_cmd", "import_cmd", "export_cmd", "DataError"]
