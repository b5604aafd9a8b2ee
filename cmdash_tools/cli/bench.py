"""`cmdash bench`: the core's throughput beside the baselines, in one process."""

from __future__ import annotations

import click

from .. import bench as harness
from .common import emit, json_option, log
from .groups import main


def _fmt(rate: float, unit: str) -> str:
    return f"{rate:,.0f} {unit}" if rate >= 100 else f"{rate:.3g} {unit}"


@main.command("bench")
@click.option("--only", multiple=True, type=click.Choice(harness.SUITE_MODULES),
              help=f"Run only these suites (repeatable): {', '.join(harness.SUITE_MODULES)}.")
@click.option("--repeats", type=click.IntRange(1, 1000), default=5, show_default=True, help="Repeats per case; medians are reported.")
@click.option("--min-time", type=click.FloatRange(0, 60, min_open=True), default=0.2, show_default=True, help="Seconds per repeat.")
@json_option
def bench_cmd(only, repeats, min_time, as_json):
    """Measure each stage of the onboard core beside the baseline a user would write.

    Single-threaded; prints medians over the repeats, ratios, and whether each target is met.
    """
    harness.load_suites()
    names = [n for n in harness.SUITES if not only or n in only]
    results = {}
    lines = []
    for name in names:
        log(f"bench {name} ...")
        cases = harness.SUITES[name]()
        results[name] = [harness.measure(c, repeats, min_time) for c in cases]
        lines.append(f"[{name}]")
        for r in results[name]:
            s = f"  {r['name']:44s} {_fmt(r['ours'], r['unit']):>22s}"
            if "baseline" in r:
                s += f"   vs {r['baseline_name']} {_fmt(r['baseline'], r['unit'])}   x{r['ratio']:.1f}"
            if "targets_met" in r:
                tgt = []
                if "target_rate" in r:
                    tgt.append(f">= {_fmt(r['target_rate'], r['unit'])}")
                if "target_ratio" in r:
                    tgt.append(f">= x{r['target_ratio']:g}")
                s += f"   target {' and '.join(tgt)}: {'met' if r['targets_met'] else 'NOT MET'}"
            lines.append(s)
            for k in ("memory_bytes", "detail"):
                if k in r:
                    lines.append(f"      {k}: {r[k]}")
    emit({"suites": results}, as_json, lines)
