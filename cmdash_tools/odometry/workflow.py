"""The odometry workflow, for the commands and the demo: simulate a warm-up, fit it, write the bundle.

    from cmdash_tools.odometry import workflow
    workflow.simulate("warmup.json", seed=1)                       # + warmup.truth.json
    summary = workflow.fit_odometry("warmup.json", "tables", truth_path="warmup.truth.json")
    summary["square_test"]["forward"]["ratio"]                     # end error without / with
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import DataError
from ..io.atomic import check_output
from ..io.tables import BundleWriter, dataset_hash, load_bundle
from ..io.warmup import load_warmup, read_truth, truth_path_for, write_truth, write_warmup
from ..synth.warmup import MAX_SPEED_REPEATS, RobotTruth, simulate_warmup
from . import square as square_mod
from .fit import OdometryFit, fit_warmup
from .pipeline import ACCEL_NAMES, INDEX, MAX_NAMES, PARAM_NAMES, SCALE_NAMES, as_dict, default_params, \
    load_table_bytes, nominal_params, table_payload
from .report import build_report, truth_comparison

FIT_FORMAT = "cmdash-odometry-fit/1"
REQUIRED = [f"max_speed.{d}" for d in MAX_NAMES] + [f"scale.{a}" for a in SCALE_NAMES] + ["strafe_turn"]


def simulate(out: str | Path, seed: int, force: bool = False, case: str = "normal",
             repeats: int = MAX_SPEED_REPEATS) -> dict:
    """Write a simulated warm-up to `out` and its hidden truth to OUT.truth.json; returns a summary.
    `case`: "normal" or "strong" (strong strafe coupling; synth.warmup.RobotTruth.draw). `repeats`:
    max-speed runs per direction (synth.warmup.warmup_plan)."""
    out = Path(out)
    tpath = truth_path_for(out)
    check_output(out, force)
    check_output(tpath, force)
    w, truth = simulate_warmup(seed, case=case, repeats=repeats)
    write_truth(tpath, truth.to_json(), force=True)
    write_warmup(out, w, force=True)
    return {"warmup": str(out), "truth": str(tpath), "seed": int(seed), "case": case, "runs": len(w.runs),
            "max_speed_repeats": int(repeats),
            "samples": int(sum(len(r.truth) for r in w.runs))}


def params_from_fit(fit: OdometryFit, fallback: np.ndarray, tick_dt: float | None = None) -> tuple[np.ndarray, dict]:
    """The pipeline's parameter vector (table order) from a fit; missing values come from `fallback`.

    Returns the values and {quantity: "fallback"} for every value not fitted.
    """
    p = np.array(fallback, np.float64)
    filled = {}
    entries = [(f"max_speed.{d}", fit.max_speed[d], name) for d, name in MAX_NAMES.items()]
    entries += [(f"scale.{a}", fit.scale[a], name) for a, name in SCALE_NAMES.items()]
    entries += [("strafe_turn", fit.strafe_turn, "strafe_turn")]
    entries += [(f"accel.{a}", fit.accel[a], name) for a, name in ACCEL_NAMES.items()]
    for quantity, e, name in entries:
        if e.ok:
            p[INDEX[name]] = e.value
        else:
            filled[quantity] = "fallback"
    if tick_dt is not None:
        p[INDEX["tick_dt"]] = float(tick_dt)
    return p, filled


def fit_odometry(warmup_path: str | Path, out: str | Path, tables: str | Path | None = None,
                 truth_path: str | Path | None = None, force: bool = False, strict: bool = False,
                 tick_dt: float | None = None, log: Callable[[str], None] | None = None,
                 square_seed: int = 0) -> dict:
    """Fit a warm-up and write the bundle `out`: table "odometry", JSON "odometry", reports/odometry/.

    `tables`: an input bundle, copied into `out`; its odometry table (if any) fills what the warm-up
    cannot give. `truth_path`: a simulated warm-up's hidden truth; adds the fit's errors and the
    square test. `strict`: a partial fit is an error. Returns the `--json` summary.
    """
    log = log or (lambda m: None)
    warmup_path = Path(warmup_path)
    base = load_bundle(tables) if tables is not None else None
    if base is None or Path(out).resolve() != Path(tables).resolve():
        check_output(out, force)
    w = load_warmup(warmup_path)
    truth = RobotTruth.from_json(read_truth(truth_path)) if truth_path is not None else None
    fit = fit_warmup(w)
    missing_required = {k: v for k, v in fit.missing.items() if k in REQUIRED}
    if missing_required and set(missing_required) >= set(REQUIRED):
        # Nothing measured (a robot that never moved): a table of defaults is no calibration.
        k, why = next(iter(missing_required.items()))
        raise DataError(warmup_path, f"nothing to fit: every figure is missing ({k}: {why}); a warm-up whose "
                                     f"robot never moves calibrates nothing")
    if strict and missing_required:
        k, why = next(iter(missing_required.items()))
        raise DataError(warmup_path, f"{k} missing: {why} (and {len(missing_required) - 1} more)"
                        if len(missing_required) > 1 else f"{k} missing: {why}")
    fallback_src = "core defaults"
    fallback = default_params()
    if base is not None and base.has("odometry"):
        fallback = load_table_bytes(base.raw("odometry"), base.path("odometry"))
        fallback_src = f"odometry table of {tables}"
    params, filled = params_from_fit(fit, fallback, tick_dt)
    filled = {k: fallback_src for k in filled}
    try:
        payload = table_payload(params)
    except DataError as e:
        raise DataError(warmup_path, f"the fit gives parameters the core refuses: {e.problem}") from None
    for k, why in fit.missing.items():
        log(f"warning: {k} missing ({why}); the table uses the {filled.get(k, fallback_src)} value")
    summary = fit.summary()
    summary["params"] = as_dict(payload.astype(np.float64))
    summary["filled_from"] = filled
    summary["partial"] = bool(missing_required)
    square = truth_cmp = None
    if truth is not None:
        truth_cmp = truth_comparison(fit, truth)
        log("square test: driving the simulated robot through the onboard pipeline ...")
        nominal = nominal_params(truth.walk_range, tick_dt=float(params[INDEX["tick_dt"]]))
        square = square_mod.square_test(truth, payload.astype(np.float64), nominal, seed=square_seed)
        summary["truth_error"] = truth_cmp
        summary["square_test"] = square_mod.summary(square)
    rep = build_report(fit, as_dict(payload), filled, str(warmup_path), truth_cmp, square)
    prov = {"input": str(warmup_path), "input_sha256": dataset_hash(warmup_path), "walk": w.walk,
            "runs": len(w.runs), "excluded_runs": [e["run"] for e in fit.excluded],
            "missing": sorted(fit.missing), "layout": list(PARAM_NAMES)}
    writer = BundleWriter(base)
    writer.add_table("odometry", "odometry", payload, provenance=prov)
    writer.add_json("odometry", {"format": FIT_FORMAT, "param_order": list(PARAM_NAMES), **summary,
                                 "provenance": prov,
                                 "runs": _run_table(fit)})
    with tempfile.TemporaryDirectory(prefix=".cmdash-odometry-report.") as tmp:
        rep.write(tmp)
        writer.add_dir("reports/odometry", Path(tmp))
        writer.write(out, force)
    summary["tables"] = ["odometry"]
    summary["bundle"] = str(out)
    summary["report"] = str(Path(out) / "reports" / "odometry" / "index.html")
    return summary


def _run_table(fit: OdometryFit) -> list[dict]:
    rows = []
    for a in fit.max_runs:
        # A translate or rotate run at full command is analysed as a max-speed run as well (speeds.full_command_runs).
        extra = {} if a.run.kind == "max_speed" else {"analysed_as": "max_speed"}
        rows.append({"run": a.run.index, "kind": a.run.kind, **extra, "direction": a.run.direction, "speed": a.speed,
                     "sigma": a.sigma, "from": "rest to rest" if a.whole_run else "steady line",
                     "steady_speed": a.steady_speed, "steady_s": list(a.steady) if a.steady else None, "accel": a.accel,
                     "problem": a.problem})
    for t in fit.travel_runs:
        rows.append({"run": t.run.index, "kind": t.run.kind, "target": t.run.target.tolist(),
                     "travel": [None if not np.isfinite(v) else float(v) for v in t.travel],
                     "glitches_removed": t.track.glitches, "problem": t.problem, "notes": t.notes})
    return rows
