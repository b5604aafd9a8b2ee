"""The accuracy sweep: simulate, fit and square-test many robots; print the worst cases.

    python -m cmdash_tools.odometry.sweep --seeds 50            # seeds 0..49: even normal, odd strong coupling
    python -m cmdash_tools.odometry.sweep --seeds 50 --case strong   # every robot strongly coupled
    python -m cmdash_tools.odometry.sweep --seeds 50 --json     # one JSON object on stdout
    python -m cmdash_tools.odometry.sweep --seeds 50 --repeats 1   # one max-speed run a direction

Targets (issue 14, over robots that include the strong-coupling case): max speeds, scales within 1 %,
strafe_turn within 5 % of the truth; the truth inside the fit's 95 % interval for at least 90 % of the
parameters; the square test's end error shrinks at least 5x with the fitted parameters.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ..synth.warmup import MAX_SPEED_REPEATS, simulate_warmup
from .fit import SCALED_COMMAND_NOTE, fit_warmup
from .pipeline import default_params, nominal_params
from .square import square_test
from .workflow import params_from_fit

TARGETS = {"max_speed": 1.0, "scale": 1.0, "strafe_turn": 5.0, "square_ratio": 5.0, "coverage": 0.90}
CASES = ("mixed", "normal", "strong")


def case_of(seed: int, case: str) -> str:
    """The simulated robot's case: "mixed" makes odd seeds strongly coupled."""
    return ("strong" if seed % 2 else "normal") if case == "mixed" else case


def evaluate_seed(seed: int, square: bool = True, case: str = "normal", repeats: int = MAX_SPEED_REPEATS) -> dict:
    """Relative errors (%) of every fitted quantity for one simulated robot, whether the truth lies in
    its 95 % interval, and its square test. `repeats`: max-speed runs per direction in its warm-up."""
    w, truth = simulate_warmup(seed, case=case, repeats=repeats)
    fit = fit_warmup(w)
    err, inside = {}, {}
    entries = [(f"max_speed.{d}", e, truth.max_speed[d]) for d, e in fit.max_speed.items()]
    entries += [(f"scale.{a}", e, truth.scale[a]) for a, e in fit.scale.items()]
    entries += [("strafe_turn", fit.strafe_turn, truth.strafe_turn)]
    for name, e, tv in entries:
        err[name] = np.nan if not e.ok else 100.0 * (e.value / tv - 1.0)
        ci = e.interval
        inside[name] = None if ci is None else bool(ci[0] <= tv <= ci[1])
    # Against the speed the max-speed runs really walked (slip included; per direction their travel over their
    # summed durations): the fit's own error, apart from the slip that the runs cannot show. A max speed combined
    # with scale x command (speeds.bound_by_scaled_command) is not the runs' alone: left out.
    run_err = {f"max_speed.{d}": (np.nan if not e.ok or d not in truth.realised or SCALED_COMMAND_NOTE in e.note else
                                  100.0 * (e.value / truth.realised[d] - 1.0)) for d, e in fit.max_speed.items()}
    # The same in units of the camera's noise alone (the runs' meas_sigma, combined with the fit's weights): an
    # rms near 1 says the fit's error against the walked speed is the camera's noise, not a bias of the model.
    run_z = {}
    for d, e in fit.max_speed.items():
        used = [a for a in fit.max_runs if a.run.index in e.runs and a.meas_sigma]
        if e.ok and used and d in truth.realised and SCALED_COMMAND_NOTE not in e.note:
            w_ = np.array([1.0 / max(a.sigma, 1e-12) ** 2 if len(used) == 1 else 1.0 / a.span for a in used])
            w_ /= w_.sum()
            sd = float(np.sqrt(np.sum((w_ * np.array([a.meas_sigma for a in used])) ** 2)))
            run_z[f"max_speed.{d}"] = (e.value - truth.realised[d]) / sd
    slip = {f"max_speed.{d}": 100.0 * (v / truth.max_speed[d] - 1.0) for d, v in truth.realised.items()}
    out = {"seed": seed, "case": case, "error_pct": err, "inside_95": inside, "missing": sorted(fit.missing),
           "warnings": list(fit.warnings), "against_run_pct": run_err, "against_run_z": run_z,
           "run_slip_pct": slip}
    if square:
        params, _ = params_from_fit(fit, default_params())
        sq = square_test(truth, params, nominal_params(truth.walk_range), seed=seed)
        out["square"] = {k: {"without_mm": v["without"]["end_error_mm"], "with_mm": v["with"]["end_error_mm"],
                             "ratio": v["ratio"], "noise_free_ratio": v["noise_free_ratio"],
                             "noise_free_without_mm": v["without"]["noise_free_error_mm"],
                             "noise_free_with_mm": v["with"]["noise_free_error_mm"]} for k, v in sq.items()}
    return out


def sweep(seeds, square: bool = True, log=None, case: str = "mixed", repeats: int = MAX_SPEED_REPEATS) -> dict:
    """Worst cases over `seeds`: the largest |error| per group (%), the smallest square ratios, and the
    share of parameters whose truth lies inside the fit's 95 % interval."""
    rows = []
    for s in seeds:
        t0 = time.perf_counter()
        rows.append(evaluate_seed(int(s), square, case_of(int(s), case), repeats))
        if log:
            r = rows[-1]
            worst = max(abs(v) for v in r["error_pct"].values())
            msg = f"seed {s}: worst |error| {worst:.2f} %"
            if square:
                msg += "; square " + ", ".join(f"{k} x{v['ratio']:.1f}" for k, v in r["square"].items())
            log(f"{msg}  ({time.perf_counter() - t0:.1f} s)")
    worst = {}
    for group in ("max_speed", "scale", "strafe_turn"):
        vals = [(abs(v), r["seed"], k) for r in rows for k, v in r["error_pct"].items()
                if k.split(".")[0] == group]
        bad = [x for x in vals if not np.isfinite(x[0])]
        if bad:
            worst[group] = {"error_pct": None, "seed": bad[0][1], "quantity": bad[0][2], "note": "missing"}
            continue
        v, s, k = max(vals)
        worst[group] = {"error_pct": v, "seed": s, "quantity": k, "target_pct": TARGETS[group],
                        "met": v <= TARGETS[group]}
    vals = [(abs(v), r["seed"], k) for r in rows for k, v in r["against_run_pct"].items() if np.isfinite(v)]
    if vals:
        v, s, k = max(vals)
        worst["max_speed_vs_run"] = {"error_pct": v, "seed": s, "quantity": k, "note": "against the speed the run "
                                     "really walked (its slip included); no target"}
    z = [v for r in rows for v in r["against_run_z"].values()]
    if z:
        worst["max_speed_vs_run_z"] = {"rms": float(np.sqrt(np.mean(np.square(z)))), "mean": float(np.mean(z)),
                                       "n": len(z), "note": "against the walked speed, in units of the camera's "
                                       "noise alone: rms ~1 means no model error"}
    vals = [(abs(v), r["seed"], k) for r in rows for k, v in r["run_slip_pct"].items()]
    if vals:
        v, s, k = max(vals)
        worst["max_speed_run_slip"] = {"error_pct": v, "seed": s, "quantity": k, "note": "how far the runs' own speed "
                                       "was from the robot's max speed (slip): the floor of a fit of these runs"}
    flags = [v for r in rows for v in r["inside_95"].values()]
    cov = float(np.mean([bool(v) for v in flags])) if flags else float("nan")
    worst["coverage_95"] = {"share": cov, "parameters": len(flags), "target": TARGETS["coverage"],
                            "met": bool(cov >= TARGETS["coverage"]),
                            "by_group": {g: float(np.mean([bool(v) for r in rows for k, v in r["inside_95"].items()
                                                           if k.split(".")[0] == g]))
                                         for g in ("max_speed", "scale", "strafe_turn")}}
    out = {"seeds": len(rows), "cases": {c: sum(r["case"] == c for r in rows) for c in ("normal", "strong")},
           "worst": worst}
    if square:
        for shape in rows[0]["square"]:
            ratios = [(r["square"][shape]["ratio"], r["seed"]) for r in rows]
            v, s = min(ratios)
            r = next(x for x in rows if x["seed"] == s)["square"][shape]
            out["worst"][f"square_ratio.{shape}"] = {
                "ratio": v, "seed": s, "without_mm": r["without_mm"], "with_mm": r["with_mm"],
                "target": TARGETS["square_ratio"], "met": v >= TARGETS["square_ratio"],
                "median_ratio": float(np.median([x[0] for x in ratios])),
                "worst_noise_free_ratio": float(min(x["square"][shape]["noise_free_ratio"] for x in rows)),
                "max_with_mm": float(max(x["square"][shape]["with_mm"] for x in rows))}
    out["rows"] = rows
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cmdash_tools.odometry.sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=50, help="how many seeds (from --start)")
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--no-square", action="store_true", help="fit accuracy only")
    ap.add_argument("--case", choices=CASES, default="mixed",
                    help="mixed: odd seeds strongly coupled (strafe turn up to 0.6 rad/s at full strafe)")
    ap.add_argument("--repeats", type=int, default=MAX_SPEED_REPEATS,
                    help="max-speed runs per direction in each warm-up (1: the old one-run plan)")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be at least 1")
    res = sweep(range(a.start, a.start + a.seeds), not a.no_square, log=lambda m: print(m, file=sys.stderr),
                case=a.case, repeats=a.repeats)
    if a.json:
        print(json.dumps(res, default=float))
        return 0
    print(f"{res['seeds']} simulated robots (seeds {a.start}..{a.start + a.seeds - 1}; {res['cases']['normal']} "
          f"normal, {res['cases']['strong']} strongly coupled; {a.repeats} max-speed runs a direction); worst cases:")
    for k, v in res["worst"].items():
        if k == "coverage_95":
            print(f"  {k:24s} truth inside the 95 % interval for {100 * v['share']:.1f} % of {v['parameters']} "
                  f"parameters (" + ", ".join(f"{g} {100 * x:.0f} %" for g, x in v["by_group"].items())
                  + f")  target >= {100 * v['target']:.0f} %: {'met' if v['met'] else 'NOT MET'}")
        elif k.startswith("square"):
            print(f"  {k:24s} x{v['ratio']:.1f} (seed {v['seed']}: {v['without_mm']:.0f} -> {v['with_mm']:.1f} mm; "
                  f"median x{v['median_ratio']:.1f}; worst 'with' {v['max_with_mm']:.1f} mm; "
                  f"noise-free worst x{v['worst_noise_free_ratio']:.1f})  "
                  f"target >= x{v['target']:g}: {'met' if v['met'] else 'NOT MET'}")
        elif k == "max_speed_vs_run":
            print(f"  {k:24s} {v['error_pct']:.2f} % ({v['quantity']}, seed {v['seed']}; against the speed the runs "
                  "really walked, slip included)")
        elif k == "max_speed_vs_run_z":
            print(f"  {k:24s} rms {v['rms']:.2f}, mean {v['mean']:+.2f} over {v['n']} max speeds (the error "
                  "against the walked speed over the camera's noise alone; 1 = no model error)")
        elif k == "max_speed_run_slip":
            print(f"  {k:24s} {v['error_pct']:.2f} % ({v['quantity']}, seed {v['seed']}; the runs' own speed against "
                  "the robot's max speed: the floor of a fit of these runs)")
        elif v["error_pct"] is None:
            print(f"  {k:24s} missing in seed {v['seed']} ({v['quantity']})  NOT MET")
        else:
            print(f"  {k:24s} {v['error_pct']:.2f} % ({v['quantity']}, seed {v['seed']})  "
                  f"target <= {v['target_pct']:g} %: {'met' if v['met'] else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
