"""`cmdash synth warmup` and `cmdash fit odometry` (docs/odometry.md)."""

from __future__ import annotations

import click

from .common import SEED, emit, force_option, json_option, log, run_command, writes_tables
from .groups import fit, synth


@synth.command("warmup")
@click.argument("out", type=click.Path(dir_okay=False))
@click.option("--seed", type=SEED, default=0, show_default=True, help="Draws the robot's hidden errors and the noise.")
@click.option("--case", type=click.Choice(["normal", "strong"]), default="normal", show_default=True,
              help="strong: a strafe turn of 0.2-0.6 rad/s at full strafe, 0.3 s ramps, 3 mm sway, 5 mm camera noise.")
@click.option("--repeats", type=click.IntRange(1, 20), default=3, show_default=True,
              help="Max-speed runs per direction (3 pins the max speeds' run-to-run jitter well under 1 %).")
@force_option
@json_option
@run_command
def synth_warmup_cmd(out, seed, case, repeats, force, as_json):
    """Simulate the warm-up runs of an ERS-7 with hidden odometry errors.

    Writes OUT (cmdash-warmup/1) and the hidden truth beside it (OUT.truth.json, which the fit never reads).
    """
    from ..odometry.workflow import simulate

    s = simulate(out, seed, force, case=case, repeats=repeats)
    emit(s, as_json, f"wrote {s['runs']} warm-up runs ({s['samples']} truth samples) to {s['warmup']}, "
                     f"hidden truth to {s['truth']}")


@fit.command("odometry")
@click.argument("warmup", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False), help="Output table bundle.")
@click.option("--tables", "tables", type=click.Path(file_okay=False),
              help="Input bundle: copied into the output; its odometry table fills what the warm-up cannot give.")
@click.option("--truth", "truth", type=click.Path(dir_okay=False),
              help="A simulated warm-up's hidden truth (OUT.truth.json): adds the fit's errors and the square test.")
@click.option("--strict", is_flag=True, help="A partial fit (something missing) is an error.")
@click.option("--tick", "tick", type=click.FloatRange(1e-4, 1.0), default=None,
              help="Period of the onboard pipeline (s; default 1/30).")
@force_option
@json_option
@writes_tables
@run_command
def fit_odometry_cmd(warmup, out, tables, truth, strict, tick, force, as_json):
    """Measure max speeds and fit correction factors from WARMUP; write the odometry table and a report."""
    from ..odometry.workflow import fit_odometry

    s = fit_odometry(warmup, out, tables=tables, truth_path=truth, force=force, strict=strict, tick_dt=tick, log=log)
    ms, sc, ci = s["max_speed"], s["scale"], s["interval"]

    def f(v, c, fmt):
        # The value with its 95 % interval beside it.
        if v is None:
            return "missing"
        return f"{v:{fmt}}" + ("" if c is None else f" [{c[0]:{fmt}}, {c[1]:{fmt}}]")

    lines = [f"wrote {out} (odometry table + report {s['report']})"
             + (" -- PARTIAL fit" if s["partial"] else "")]
    lines.append("  max speed (mm/s, rad/s; 95 % intervals): " + ", ".join(
        f"{d} {f(ms[d], ci['max_speed'][d], '.4g')}" for d in ms))
    lines.append("  scale: " + ", ".join(f"{a} {f(sc[a], ci['scale'][a], '.4f')}" for a in sc)
                 + f"; strafe_turn {f(s['strafe_turn'], ci['strafe_turn'], '.3e')} rad/s per mm/s")
    for k, why in s["missing"].items():
        lines.append(f"  missing {k}: {why} (table: {s['filled_from'].get(k, '')})")
    for msg in s["warnings"]:
        log(f"warning: {msg}")
    for sq, r in s.get("square_test", {}).items():
        lines.append(f"  square test ({sq}): end error {r['without']['end_error_mm']:.0f} mm without, "
                     f"{r['with']['end_error_mm']:.1f} mm with the fit (x{r['ratio']:.1f})")
    emit(s, as_json, lines)
