"""`cmdash synth scenario`, `cmdash track`, `cmdash eval worldmodel`, `cmdash synth kicks` and
`cmdash fit kicks` (docs/worldmodel.md)."""

from __future__ import annotations

import click

from .common import SEED, emit, force_option, json_option, log, run_command
from .groups import eval_, fit, main, synth

_KINDS = ("figure6", "occluded_roll", "mislocalized_teammate", "game_manager", "mixed")


def _fmt(v, unit=" mm"):
    return "none" if v is None else f"{v:.0f}{unit}"


@synth.command("scenario")
@click.argument("out", type=click.Path(dir_okay=False))
@click.option("--kind", type=click.Choice(_KINDS), required=True, help="Which story the scenario tells.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Draws the positions, the noise and the events.")
@click.option("--seconds", type=click.FloatRange(0.1, 3600), default=None, help="Override the kind's duration (s).")
@force_option
@json_option
@run_command
def synth_scenario_cmd(out, kind, seed, seconds, force, as_json):
    """Write a world-model scenario with its truth (cmdash-scenario/1)."""
    from ..io.atomic import check_output
    from ..io.scenario import write_scenario
    from ..world.synth import synth_scenario

    check_output(out, force)
    sc = synth_scenario(kind, seed, seconds)
    write_scenario(out, sc)
    seen = sum(s["detections"]["ball"] is not None for s in sc.steps)
    s = {"scenario": out, "kind": kind, "seed": seed, "steps": len(sc.steps), "seconds": sc.steps[-1]["t"],
         "ball_seen_steps": seen, "kicks": sum(1 for x in sc.steps if x.get("kick")),
         "game_manager": sum(1 for x in sc.steps if x.get("game"))}
    emit(s, as_json, f"wrote {out}: {kind} (seed {seed}), {s['steps']} steps, ball seen in {seen}")


@main.command("track")
@click.argument("scenario", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False), help="cmdash-world/1 output.")
@click.option("--tables", type=click.Path(file_okay=False), help="A bundle whose kick table stands in for the scenario's kicks.")
@force_option
@json_option
@run_command
def track_cmd(scenario, out, tables, force, as_json):
    """Run the onboard world model over SCENARIO; write its estimates (cmdash-world/1)."""
    from ..io.atomic import check_output
    from ..io.scenario import read_scenario, write_world
    from ..world.track import track

    check_output(out, force)
    sc = read_scenario(scenario)
    r = track(sc, tables)
    write_world(out, scenario, r["steps"], {"kicks": r["kicks"]})
    chosen = sum(s["ball"] is not None for s in r["steps"])
    s = {"world": out, "steps": len(r["steps"]), "with_ball": chosen, "kicks": r["kicks"], "kick_origin": r["kick_origin"],
         "max_hypotheses": max(len(x["hypotheses"]) for x in r["steps"])}
    emit(s, as_json, f"wrote {out}: {len(r['steps'])} steps, a chosen ball in {chosen}")


@eval_.command("worldmodel")
@click.argument("scenario", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False), help="Report folder.")
@click.option("--tables", type=click.Path(file_okay=False), help="A bundle whose kick table stands in for the scenario's kicks.")
@force_option
@json_option
@run_command
def eval_worldmodel_cmd(scenario, out, tables, force, as_json):
    """Track SCENARIO and score the chosen ball (and the one-filter baseline) against its truth."""
    from ..io.atomic import atomic_dir
    from ..io.scenario import read_scenario, write_world
    from ..world.evaluate import build_report, score
    from ..world.track import track

    from ..io.atomic import check_output

    check_output(out, force)
    sc = read_scenario(scenario)
    r = track(sc, tables)
    res = score(sc, r["steps"])
    with atomic_dir(out, force) as tmp:
        build_report(sc, r["steps"], res, scenario).write(tmp)
        write_world(tmp / "world.json", scenario, r["steps"], {"kicks": r["kicks"]})
    res["report"] = f"{out}/index.html"
    b, base = res["ball"], res["baseline"]
    lines = [f"wrote {out}/index.html ({res['kind']}, {b['steps']} scored steps)",
             f"  chosen ball: median {_fmt(b['median'])}, p90 {_fmt(b['p90'])}, within 300 mm {b['within_300']:.1%}"
             if b["steps"] else "  no scored steps",
             f"  one filter:  median {_fmt(base['median'])}, p90 {_fmt(base['p90'])}, within 300 mm {base['within_300']:.1%}"
             if base["steps"] else "",
             "  chosen sources: " + " -> ".join(s or "none" for _, s in res["chosen_sources"][:12])]
    emit(res, as_json, [x for x in lines if x])


@synth.command("kicks")
@click.argument("out", type=click.Path(dir_okay=False))
@click.option("--seed", type=SEED, default=0, show_default=True, help="Draws the simulated kicks' outcomes.")
@click.option("--trials", "per_kick", type=click.IntRange(3, 10000), default=200, show_default=True, help="Trials per kick.")
@force_option
@json_option
@run_command
def synth_kicks_cmd(out, seed, per_kick, force, as_json):
    """Simulate recorded kick trials (cmdash-kick-trials/1) of a hidden kick table (OUT.truth.json)."""
    from ..world.kicks import synth_kicks

    s = synth_kicks(out, seed, per_kick, force)
    emit(s, as_json, f"wrote {s['count']} trials of {', '.join(s['kicks'])} to {out}, hidden table to {s['truth']}")


@fit.command("kicks")
@click.argument("trials", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False), help="Output table bundle.")
@click.option("--tables", type=click.Path(file_okay=False), help="Input bundle, copied into the output.")
@force_option
@json_option
@run_command
def fit_kicks_cmd(trials, out, tables, force, as_json):
    """Fit the kick table (the ball's displacement per kick, with its spread) from TRIALS."""
    from ..world.kicks import fit_kicks

    s = fit_kicks(trials, out, tables, force)
    lines = [f"wrote {out} (kick table + report {s['report']})"]
    for n, k in s["kicks"].items():
        lines.append(f"  {n}: {k['trials']} trials, mean ({k['mean'][0]:.0f}, {k['mean'][1]:.0f}) mm, "
                     f"sigma ({k['sigma'][0]:.0f}, {k['sigma'][1]:.0f}) mm")
    log(f"fitted {len(s['kicks'])} kicks")
    emit(s, as_json, lines)
