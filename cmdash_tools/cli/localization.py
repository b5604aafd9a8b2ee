"""Runs and localization: `synth run`, `localize`, `eval localization` (docs/localization.md)."""

from __future__ import annotations

import click

from .common import SEED, camera_seed_option, emit, force_option, json_option, log, progress, run_command, workers_option
from .groups import eval_, main, synth


def _pose(ctx, param, value: str | None):
    """--start's x,y,theta (mm, mm, rad) as three finite numbers, or a usage error naming the option."""
    if value is None:
        return None
    try:
        p = [float(v) for v in value.split(",")]
    except ValueError:
        p = []
    if len(p) != 3:
        raise click.BadParameter("give x,y,theta (mm, mm, rad)")
    from ..errors import DataError
    from ..io import schema as S

    try:  # the pose of every file, checked by the one layer: finite, within 10 km
        S.validate(p, S.POSE, None, "x,y,theta")  # "x,y,theta/0: nan is not a finite number"
    except DataError as e:
        raise click.BadParameter(str(e)) from None
    return p


@synth.command("run")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--seconds", type=click.FloatRange(1.0, 3600.0), default=60.0, show_default=True, help="Length of the run (s).")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed of everything random in the run but the camera.")
@click.option("--kidnaps", type=click.IntRange(0, 100), default=0, show_default=True,
              help="Times the robot is picked up and put down elsewhere (odometry does not see it).")
@click.option("--rate", type=click.Choice(["30", "15", "10", "6", "5"]), default="30", show_default=True,
              help="Frames per second rendered (the robot's walk is simulated at 30 Hz either way).")
@camera_seed_option
@click.option("--supersample", type=click.Choice(["1", "3", "5"]), default="3", show_default=True,
              help="Rays per pixel side (antialiasing).")
@workers_option
@force_option
@json_option
@run_command
def run_cmd(out, seconds, seed, kidnaps, rate, coefficients_seed, supersample, workers, dask, force, as_json):
    """Render a run into OUT: a robot walking and looking around the field, with its odometry and the truth
    (an image set of kind "run"), and the camera's distortion in OUT.distortion.json beside it."""
    from ..synth.field import check_outputs
    from ..synth.run import frame_count, render_run

    check_outputs(out, True, force)
    bar = progress(None, "rendering", length=frame_count(seconds, float(rate)))
    with bar:
        s = render_run(out, seconds, seed, kidnaps, float(rate), coefficients_seed, int(supersample), force,
                       on_frame=lambda k, n: bar.update(1), workers=workers, dask=dask)
    emit(s, as_json, [f"{s['run']}: {s['frames']} frames over {s['seconds']:g} s at {s['rate']:g} frames/s, "
                      f"{s['kidnaps']} kidnaps, {s['blocked_frames']} blocked frames ({s['render_seconds']} s)",
                      f"  distortion: {s['distortion']}"])


@main.command("localize")
@click.option("--tables", required=True, type=click.Path(file_okay=False), help="Bundle with the colour table.")
@click.argument("run", type=click.Path())
@click.option("-o", "out", required=True, type=click.Path(dir_okay=False), help="The pose estimates (cmdash-poses/1).")
@click.option("--start", default=None, callback=_pose, help="Initial field pose x,y,theta (mm, mm, rad); default: anywhere.")
@force_option
@json_option
@run_command
def localize_cmd(tables, run, out, start, force, as_json):
    """Run the onboard vision and localization over RUN; reads only each frame's t, image, camera_pose
    and odometry."""
    from ..io.atomic import check_output
    from ..io.poses import write_poses
    from ..localize.run import localize_file

    check_output(out, force)
    doc, s = localize_file(run, tables, start=start,
                           progress=lambda it: progress(it, "frames", length=len(it)))
    write_poses(out, doc)
    s["poses"] = str(out)
    emit(s, as_json, [f"{s['run']}: {s['frames']} frames localized ({s['frames_with_percepts']} with percepts, "
                      f"{s['resets']} samples reset) -> {out}"])


@eval_.command("localization")
@click.option("--tables", required=True, type=click.Path(file_okay=False), help="Bundle with the colour table.")
@click.argument("run", type=click.Path())
@click.option("-o", "out", required=True, type=click.Path(file_okay=False), help="Report folder.")
@click.option("--percepts", type=click.Choice(["vision", "truth"]), default="vision", show_default=True,
              help="Percepts from the onboard vision, or from the run's truth (a perfect vision: the filter alone).")
@click.option("--false-lines", type=click.FloatRange(0.0, 20.0), default=0.0, show_default=True,
              help="Add false lines to the percepts: this many per frame on average (Poisson).")
@click.option("--blind", type=click.FloatRange(0.0, 0.9), default=0.0, show_default=True,
              help="Drop every percept in 1 s stretches covering this share of the frames.")
@click.option("--perturb-seed", type=int, default=0, show_default=True, help="Seed of --false-lines and --blind.")
@force_option
@json_option
@run_command
def eval_localization_cmd(tables, run, out, percepts, false_lines, blind, perturb_seed, force, as_json):
    """Localize RUN and score it against its truth: error over time, trajectory, recovery after each kidnap,
    beside dead reckoning, the filter with resetting off and the filter started anywhere."""
    from ..io.atomic import atomic_dir, check_output
    from ..io.runs import load_run
    from ..localize.evaluate import evaluate_run, summary
    from ..localize.report import build_report
    from ..localize.run import run_percepts, truth_percepts

    check_output(out, force)
    r = load_run(run)
    if percepts == "truth":
        perc = truth_percepts(r)
    else:
        perc = run_percepts(r, tables, lambda it: progress(it, "frames", length=len(it)))
    perturbed = None
    if false_lines > 0 or blind > 0:
        from ..localize.perturb import perturb

        perc, perturbed = perturb(perc, r.t, false_lines, blind, perturb_seed)
    log("localizing (4 filters) ...")
    ev = evaluate_run(r, perc)
    s = summary(r, ev, percepts)
    if perturbed:
        s["perturbation"] = perturbed
    rep = build_report(r, ev, s)
    with atomic_dir(out, force) as tmp:
        rep.write(tmp)
    s["report"] = str(out)
    f, m = s["figures"], s["filters"]
    def fmt(v, spec=".0f"):
        return "-" if v is None else format(v, spec)
    emit(s, as_json, [
        f"{s['run']}: {s['frames']} frames, {s['kidnaps']} kidnaps, percepts from {percepts}",
        f"  settled: median {fmt(f['settled_median_mm'])} mm {fmt(f['settled_median_deg'], '.1f')} deg, "
        f"p90 {fmt(f['settled_p90_mm'])} mm {fmt(f['settled_p90_deg'], '.1f')} deg",
        f"  kidnaps recovered within 3 s: {fmt(f['kidnap_recovered_share'], '.2f')} "
        f"(resetting off: {fmt(m['no_resetting']['recovered_within_3s'], '.2f')}); "
        f"started anywhere, converged after {fmt(f['anywhere_converged_s'], '.1f')} s",
        f"  dead reckoning settled median {fmt(m['dead_reckoning']['settled']['median_mm'])} mm; "
        f"resetting off {fmt(m['no_resetting']['settled']['median_mm'])} mm",
        f"  blocked (+3 s): largest error {fmt(m['mcl']['blocked_max_mm'])} mm {fmt(m['mcl']['blocked_max_deg'], '.1f')} deg; "
        f"{m['mcl']['no_percept_frames']} frames without percepts (longest {m['mcl']['no_percept_longest_s']:.1f} s), "
        f"largest settled error in them (+1 s) {fmt(m['mcl']['no_percept_max_mm'])} mm"
        + (f"; perturbed: {perturbed['false_lines_added']} false lines, {perturbed['blind_frames']} blind frames"
           if perturbed else ""),
        f"  report: {out}/index.html"])
