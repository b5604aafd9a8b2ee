"""Chromatic distortion: `synth uniform`, `calibrate color`, `correct`."""

from __future__ import annotations

import click

from .common import emit, force_option, json_option, log, progress, run_command
from .common import workers_option
from .groups import calibrate, main, synth


@synth.command("uniform")
@click.argument("out", type=click.Path())
@click.option("--frames", type=click.IntRange(min=1), default=30, show_default=True, help="Frames to render.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the frames (surfaces, exposure, noise).")
@click.option("--coefficients-seed", type=int, default=None,
              help="Seed of the camera's distortion (default: --seed). Same value = same camera.")
@force_option
@json_option
@run_command
def synth_uniform_cmd(out, frames, seed, coefficients_seed, force, as_json):
    """Render a `kind: uniform` set of flat surfaces with a known chromatic distortion.

    Surfaces yellow_goal, skyblue_goal, white_wall in turn, each frame at its own exposure. The true
    coefficients go to OUT.distortion.json beside OUT (cmdash-distortion/1). A held-out set from the
    same camera: the same --coefficients-seed, another --seed.
    """
    from ..synth.uniform import write_uniform_set

    s = write_uniform_set(out, frames, seed, coefficients_seed, force=force)
    emit(s, as_json, f"wrote {s['frames']} uniform frames to {s['set']} "
                     f"({', '.join(f'{k} x{v}' for k, v in s['surfaces'].items())}); true distortion in {s['distortion']}")


@calibrate.command("color")
@click.argument("uniform_set", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output table bundle.")
@click.option("--tables", type=click.Path(), default=None, help="Bundle whose tables the output also carries.")
@click.option("--holdout", type=click.Path(), default=None,
              help="A held-out uniform set of the same camera: report the energy the tables remove there, and "
                   "(with its true coefficients) what the oracle removes.")
@click.option("--truth", type=click.Path(), default=None,
              help="The held-out set's true distortion (cmdash-distortion/1; default HOLDOUT.distortion.json if present).")
@click.option("--max-clipped", type=click.FloatRange(0, 1), default=0.01, show_default=True,
              help="Refuse a frame with more than this fraction of pixels clipped at 0 or 255; fewer are left out.")
@force_option
@json_option
@run_command
def calibrate_color_cmd(uniform_set, out, tables, holdout, truth, max_clipped, force, as_json):
    """Fit the chromatic-distortion polynomials by downhill simplex; write the radius and correction
    tables, chroma.json (coefficients, residuals) and a report (reports/color/index.html)."""
    from ..chroma.calibrate import calibrate_color

    s = calibrate_color(uniform_set, out, tables=tables, holdout=holdout, truth=truth, force=force,
                        max_clipped=max_clipped, log=log)
    lines = [f"fitted {s['input']['frames']} frames in {s['seconds']:.2f} s; wrote {', '.join(s['tables'])} and "
             f"chroma.json to {s['bundle']}"]
    for ch, c in s["channels"].items():
        lines.append(f"  {ch}: rms {c['rms_before']:.2f} -> {c['rms_after']:.2f} levels, radial {c['coefficients']['radial']}, "
                     f"intensity {c['coefficients']['intensity']}")
    if "holdout" in s:
        lines.append(f"  held out ({s['holdout']['set']}):")
        for ch, h in s["holdout"]["channels"].items():
            line = f"    {ch}: energy {h['energy_before']:.4g} -> {h['energy_after']:.4g} (removed {h['removed']:.4g})"
            if "removed_oracle" in h:
                fr = h["fraction_of_oracle"]
                line += (f"; oracle removes {h['removed_oracle']:.4g}; fit/oracle "
                         f"{'n/a' if fr is None else f'{fr:.3f}'} ({'met' if h['target_met'] else 'NOT MET'})")
            lines.append(line)
    lines.append(f"  report: {s['report']}")
    emit(s, as_json, lines)


@main.command("correct")
@click.option("--tables", required=True, type=click.Path(), help="Bundle with the radius and correction tables.")
@click.argument("set_path", metavar="SET", type=click.Path())
@click.option("-o", "--out", "out", required=True, type=click.Path(), help="Output image set.")
@workers_option
@force_option
@json_option
@run_command
def correct_cmd(tables, set_path, out, workers, dask, force, as_json):
    """Apply the colour correction with the onboard core; OUT is an image set of the corrected frames,
    same ids and file names."""
    from ..chroma.onboard import correct_set

    s = correct_set(tables, set_path, out, force=force, progress=progress, workers=workers, dask=dask)
    emit(s, as_json, f"corrected {s['frames']} frames of {s['source']} into {s['set']}")
