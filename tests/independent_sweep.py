"""Issue 14's figures on the other simulator's warm-ups (tests/independent_warmup.make_strafe_warmup).

    python -m tests.independent_sweep --start 200 --seeds 30      # worst errors and 95 % coverage
    python -m tests.independent_sweep --start 200 --seeds 30 --json
    python -m tests.independent_sweep --start 200 --seeds 30 --repeats 3   # three max-speed runs a direction

The simulator shares nothing with cmdash_tools.synth.warmup; this loop only feeds its documents to the fit
(parse_warmup + fit_warmup, what `cmdash fit odometry` runs) and compares with its hidden truth. Seeds 0..3
and 100..109 were its development sets (docs/odometry.md).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from cmdash_tools.io.warmup import parse_warmup
from cmdash_tools.odometry.fit import fit_warmup

from .independent_warmup import DIRS, make_strafe_warmup


def evaluate(seed: int, repeats: int = 1) -> dict:
    """Relative errors (%) of one robot's fit, whether each truth lies in its 95 % interval, and what the fit
    excluded or warned about. `repeats`: max-speed runs per direction."""
    doc, robot = make_strafe_warmup(seed, repeats)
    fit = fit_warmup(parse_warmup(doc))
    entries = [(f"max_speed.{d}", fit.max_speed[d], robot["max_speed"][d]) for d in DIRS]
    entries += [(f"scale.{a}", fit.scale[a], robot["scale"][a]) for a in ("x", "y", "theta")]
    entries += [("strafe_turn", fit.strafe_turn, robot["strafe_turn"])]
    err, inside = {}, {}
    for name, e, tv in entries:
        err[name] = float("nan") if not e.ok else 100.0 * (e.value / tv - 1.0)
        ci = e.interval
        inside[name] = ci is not None and bool(ci[0] <= tv <= ci[1])
    return {"seed": seed, "error_pct": err, "inside_95": inside, "excluded": len(fit.excluded),
            "warnings": len(fit.warnings), "missing": sorted(fit.missing)}


def summarise(rows: list) -> dict:
    worst = {}
    for g in ("max_speed", "scale", "strafe_turn"):
        vals = [(abs(v), r["seed"], k) for r in rows for k, v in r["error_pct"].items() if k.split(".")[0] == g]
        v, s, k = max(vals, key=lambda x: (not np.isfinite(x[0]), x[0]))
        worst[g] = {"error_pct": v, "seed": s, "quantity": k}
    flags = [v for r in rows for v in r["inside_95"].values()]
    return {"robots": len(rows), "worst": worst, "coverage_95": float(np.mean(flags)), "parameters": len(flags),
            "excluded_runs": sum(r["excluded"] for r in rows), "warnings": sum(r["warnings"] for r in rows),
            "missing": sum(len(r["missing"]) for r in rows)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.independent_sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--start", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=1, help="max-speed runs per direction (the warm-up plan: 3)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    rows = [evaluate(s, max(1, a.repeats)) for s in range(a.start, a.start + a.seeds)]
    res = summarise(rows)
    if a.json:
        print(json.dumps({**res, "rows": rows}, default=float))
        return 0
    print(f"{res['robots']} robots of the other simulator (seeds {a.start}..{a.start + a.seeds - 1}; {max(1, a.repeats)} "
          "max-speed runs a direction); worst cases:")
    for g, w in res["worst"].items():
        print(f"  {g:12s} {w['error_pct']:.2f} % ({w['quantity']}, seed {w['seed']})")
    print(f"  truth inside the 95 % interval for {100 * res['coverage_95']:.1f} % of {res['parameters']} parameters; "
          f"{res['excluded_runs']} runs excluded, {res['warnings']} warnings, {res['missing']} missing")
    return 0


if __name__ == "__main__":
    sys.exit(main())
