"""The world model against the one-filter baseline over many seeds: the table of docs/worldmodel.md.

    python -m cmdash_tools.world.sweep --seeds 300-307 [--kinds figure6,mixed] [--json]

Each (kind, seed) is what `cmdash synth scenario S.json --kind KIND --seed SEED && cmdash eval
worldmodel S.json -o R --json` prints (the same synthesis, tracking and scoring, in memory and without
the figures). Per kind it prints each seed's median / p90 (mm) and share within 300 mm for the world
model and the baseline, the spread (min-max) of each, and on how many seeds the world model is strictly
better; a share that ties at 1.000 (both within 300 mm at every scored step) cannot be larger and is
counted apart ("tie at 1.000").
"""

from __future__ import annotations

import json
import math
import sys

import click

from .evaluate import score
from .synth import KINDS, synth_scenario
from .track import track


def parse_seeds(text: str) -> list[int]:
    """'300-307' or '0,1,5' or '0-2,9' -> the seeds."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def run(kind: str, seed: int) -> dict:
    sc = synth_scenario(kind, seed)
    return score(sc, track(sc)["steps"])


def _f(v) -> str:
    return "inf" if v is None else f"{v:.0f}"


def tally(rows: list[dict]) -> dict:
    """Per kind: seeds strictly better on each figure; share ties at 1.000 counted apart."""
    med = sum(r["better_than_baseline"]["median"] for r in rows)
    p90 = sum(r["better_than_baseline"]["p90"] for r in rows)
    share = sum(r["better_than_baseline"]["within_300"] for r in rows)
    ties = sum(r["ball"]["within_300"] == 1.0 and r["baseline"]["within_300"] == 1.0 for r in rows)
    return {"seeds": len(rows), "median": med, "p90": p90, "within_300": share, "within_300_tie_at_1": ties}


def spread(rows: list[dict], who: str, key: str) -> list:
    v = [math.inf if r[who][key] is None else r[who][key] for r in rows]
    return [min(v), max(v)]


@click.command()
@click.option("--seeds", default="300-307", show_default=True)
@click.option("--kinds", default=",".join(KINDS), show_default=True)
@click.option("--json", "as_json", is_flag=True)
def main(seeds: str, kinds: str, as_json: bool) -> None:
    out = {}
    for kind in kinds.split(","):
        rows = [run(kind, s) for s in parse_seeds(seeds)]
        t = tally(rows)
        out[kind] = {"tally": t, "rows": [{"seed": r["seed"], "ball": r["ball"], "baseline": r["baseline"]} for r in rows],
                     "spread": {w: {k: spread(rows, w, k) for k in ("median", "p90", "within_300")}
                                for w in ("ball", "baseline")}}
        if not as_json:
            cells = " · ".join(f"{r['seed']}: {_f(r['ball']['median'])}/{_f(r['ball']['p90'])}, {r['ball']['within_300']:.3f}"
                               f" vs {_f(r['baseline']['median'])}/{_f(r['baseline']['p90'])}, {r['baseline']['within_300']:.3f}"
                               for r in rows)
            print(f"{kind}: {cells}")
            sp = out[kind]["spread"]
            print(f"  spread: median {_f(sp['ball']['median'][0])}-{_f(sp['ball']['median'][1])} vs "
                  f"{_f(sp['baseline']['median'][0])}-{_f(sp['baseline']['median'][1])}; p90 "
                  f"{_f(sp['ball']['p90'][0])}-{_f(sp['ball']['p90'][1])} vs {_f(sp['baseline']['p90'][0])}-"
                  f"{_f(sp['baseline']['p90'][1])}; share {sp['ball']['within_300'][0]:.3f}-{sp['ball']['within_300'][1]:.3f}"
                  f" vs {sp['baseline']['within_300'][0]:.3f}-{sp['baseline']['within_300'][1]:.3f}")
            print(f"  better on: median {t['median']}/{t['seeds']}, p90 {t['p90']}/{t['seeds']}, share "
                  f"{t['within_300']}/{t['seeds']} (tie at 1.000: {t['within_300_tie_at_1']})")
            sys.stdout.flush()
    if as_json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
