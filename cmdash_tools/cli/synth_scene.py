"""`cmdash synth` scene commands; `synth field` renders a labelled field image set (ERS-7 view of the 2005 field)."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.atomic import check_output
from .common import SEED, camera_seed_option, emit, force_option, json_option, log, progress, run_command
from .common import workers_option
from .groups import synth


SHEET_FRAMES = 48


@synth.command("field")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--frames", type=click.IntRange(1, 100000), default=200, show_default=True, help="Frames to render.")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed of everything random in the set but the camera.")
@camera_seed_option
@click.option("--roll-deg", type=click.FloatRange(0.0, 45.0), default=3.0, show_default=True,
              help="Largest camera roll (degrees); each frame draws its roll uniformly within +/- this.")
@click.option("--no-distortion", is_flag=True, help="Render without chromatic distortion (no sidecar is written).")
@click.option("--supersample", type=click.Choice(["1", "3", "5"]), default="3", show_default=True,
              help="Rays per pixel side (antialiasing).")
@click.option("--sheet", type=click.Path(dir_okay=False), default=None,
              help="Also write an RGB contact sheet of the first 48 frames (PNG) and, beside it, one of their masks.")
@click.option("--plain", is_flag=True,
              help="Render without the variation of real fields (docs/synth.md, \"Variation\"): the renderer before issue 13.")
@click.option("--landmark-share", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Share of frames looking at a goal post or a beacon from 0.3-3 m (0 leaves the set as without it).")
@workers_option
@force_option
@json_option
@run_command
def field_cmd(out, frames, seed, coefficients_seed, roll_deg, no_distortion, supersample, sheet, plain, landmark_share,
              workers, dask, force, as_json):
    """Render a labelled `kind: field` image set into OUT, with its truth, masks and (unless
    --no-distortion) the true distortion's coefficients in OUT.distortion.json beside it."""
    from ..synth.field import check_outputs, render_field_set

    check_outputs(out, not no_distortion, force)
    if sheet:
        check_output(sheet, force)
        check_output(_mask_sheet_path(Path(sheet)), force)
    bar = progress(None, "rendering", length=frames)
    keep = []

    def on_frame(k, yuv, mask):
        bar.update(1)
        if sheet and len(keep) < SHEET_FRAMES:
            keep.append((yuv, mask))

    with bar:
        summary = render_field_set(out, frames, seed, coefficients_seed=coefficients_seed, roll_deg=roll_deg, distortion=not no_distortion,
                                   force=force, supersample=int(supersample), on_frame=on_frame,
                                   workers=workers, dask=dask, variation=not plain, landmark_share=landmark_share)
    if sheet:
        summary["sheets"] = _sheets(Path(sheet), keep)
        log(f"contact sheets: {', '.join(summary['sheets'])}")
    c = summary["counts"]
    human = [f"{summary['set']}: {frames} frames at {summary['frames_per_second']} frames/s",
             f"  truth: {c['lines']} line segments, {c['corners']} corners, circle in {c['circle_frames']} frames "
             f"({c['circle_within_1500']} within 1.5 m), {c['robots']} robots ({c['robots_within_1200']} within "
             f"1.2 m), ball in {c['ball_frames']} frames",
             f"  distortion: {summary['distortion'] or 'none'}"]
    emit(summary, as_json, human)


def _mask_sheet_path(path: Path) -> Path:
    return path.with_name(path.stem + "_masks" + path.suffix)


def _sheets(path: Path, keep: list) -> list[str]:
    from ..evaluate.report import class_map_to_rgb, contact_sheet, save_png, yuv_to_rgb
    from ..model.classes import CANONICAL_CLASSES

    save_png(path, contact_sheet([yuv_to_rgb(y) for y, _ in keep], cols=6, scale=2))
    mpath = _mask_sheet_path(path)
    save_png(mpath, contact_sheet([class_map_to_rgb(m, CANONICAL_CLASSES) for _, m in keep], cols=6, scale=1,
                                  legend=list(CANONICAL_CLASSES)))
    return [str(path), str(mpath)]
