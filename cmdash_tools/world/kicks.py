"""The kick table: `cmdash fit kicks` (fit from recorded trials) and `cmdash synth kicks` (simulated
trials with a known table). Per kick: the ball's displacement from where it lay at the kick's start to
where it came to rest, in the robot frame at the kick's start (mm), its covariance, the trial count.
The table's row layout is firmware_core/include/cmdash/kick_table.h's."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from ..core import _core
from ..errors import DataError
from ..evaluate.report import Report, new_figure
from ..io.atomic import check_output
from ..io.kicks import read_trials
from ..io.tables import BundleWriter, dataset_hash, encode_table, load_bundle
from .sim import CHIN_X, rot

MIN_TRIALS = 3
FIT_FORMAT = "cmdash-kick-fit/1"


def displacements(trials: list[dict]) -> dict[str, np.ndarray]:
    """Per kick name, (n, 2) displacements in the robot frame at each kick's start (mm)."""
    out: dict[str, list] = {}
    for t in trials:
        d = rot(t["pose"][2]).T @ (np.array(t["ball_after"]) - np.array(t["ball_before"]))
        out.setdefault(t["kick"], []).append(d)
    return {k: np.array(v) for k, v in out.items()}


def fit(trials: list[dict], source: str | Path) -> dict:
    """Mean and covariance per kick; DataError when a kick has fewer than MIN_TRIALS trials."""
    kicks = {}
    for name, d in displacements(trials).items():
        if len(d) < MIN_TRIALS:
            raise DataError(source, f"kick {name!r}: {len(d)} trial(s), at least {MIN_TRIALS} are needed for a spread")
        mean = d.mean(0)
        cov = np.cov(d.T, ddof=1)
        w = np.linalg.eigvalsh(cov)
        kicks[name] = {"mean": mean, "cov": cov, "trials": len(d), "sigma": np.sqrt(np.diag(cov)),
                       "sigma_major": float(math.sqrt(max(w[-1], 0))), "sigma_minor": float(math.sqrt(max(w[0], 0))),
                       "distance": float(np.hypot(*mean)), "direction": float(math.atan2(mean[1], mean[0]))}
    return kicks


def table_rows(kicks: dict) -> tuple[list[str], np.ndarray]:
    names = list(kicks)
    rows = np.array([[k["mean"][0], k["mean"][1], k["cov"][0, 0], k["cov"][0, 1], k["cov"][1, 1], k["trials"]]
                     for k in (kicks[n] for n in names)], np.float32)
    return names, rows


def _report(kicks: dict, disp: dict, source: str) -> Report:
    rep = Report("Kick table")
    rep.text(f"Fitted from {source}: the ball's displacement in the robot frame at each kick's start.")
    rep.table(["kick", "trials", "mean x (mm)", "mean y (mm)", "sigma x (mm)", "sigma y (mm)", "distance (mm)",
               "direction (deg)"],
              [[n, k["trials"], float(k["mean"][0]), float(k["mean"][1]), float(k["sigma"][0]), float(k["sigma"][1]),
                k["distance"], math.degrees(k["direction"])] for n, k in kicks.items()], "Spread per kick")
    fig = new_figure(6, 5)
    ax = fig.add_subplot(1, 1, 1)
    from matplotlib.patches import Ellipse

    for i, (n, d) in enumerate(disp.items()):
        col = f"C{i}"
        ax.plot(d[:, 1], d[:, 0], ".", color=col, ms=3, label=n)
        k = kicks[n]
        w, v = np.linalg.eigh(k["cov"][::-1, ::-1])
        for s in (1, 2):
            ax.add_patch(Ellipse(k["mean"][::-1], 2 * s * math.sqrt(w[1]), 2 * s * math.sqrt(w[0]),
                                 angle=math.degrees(math.atan2(v[1, 1], v[0, 1])), fill=False, ec=col))
    ax.plot([0], [0], "k^")
    ax.invert_xaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("robot y (mm, left)")
    ax.set_ylabel("robot x (mm, forward)")
    ax.legend(fontsize=7)
    rep.figure(fig, "kicks.png", "Displacements per kick with their 1- and 2-sigma ellipses")
    return rep


def fit_kicks(trials_path: str | Path, out: str | Path, tables: str | Path | None = None, force: bool = False) -> dict:
    """Fit the kick table from TRIALS and write a complete bundle (OUT, with --tables' tables)."""
    base = load_bundle(tables) if tables else None
    if not (base is not None and Path(out).resolve() == Path(tables).resolve()):
        check_output(out, force)
    trials = read_trials(trials_path)
    kicks = fit(trials, trials_path)
    names, rows = table_rows(kicks)
    if len(names) > _core.MAX_KICKS:
        raise DataError(trials_path, f"{len(names)} kicks, the core's table holds at most {_core.MAX_KICKS}")
    # The core must accept what we deploy.
    status, msg, _ = _core.kick_load_table(np.frombuffer(encode_table("kick", rows), np.uint8))
    if status != 0:
        raise DataError(trials_path, f"the fitted kick table is refused by the core: {msg}")
    prov = {"input": str(trials_path), "input_sha256": dataset_hash(trials_path), "trials": len(trials),
            "layout": ["dx", "dy", "cov_xx", "cov_xy", "cov_yy", "trials"]}
    summary = {"kicks": {n: {"trials": k["trials"], "mean": k["mean"].tolist(), "cov": k["cov"].tolist(),
                             "sigma": k["sigma"].tolist(), "distance": k["distance"], "direction": k["direction"]}
                         for n, k in kicks.items()}}
    writer = BundleWriter(base)
    writer.add_table("kicks", "kick", rows, provenance=prov, kicks=names)
    writer.add_json("kicks", {"format": FIT_FORMAT, **summary, "provenance": prov})
    with tempfile.TemporaryDirectory(prefix=".cmdash-kicks-report.") as tmp:
        _report(kicks, displacements(trials), str(trials_path)).write(tmp)
        writer.add_dir("reports/kicks", Path(tmp))
        writer.write(out, force or base is not None and Path(out).resolve() == Path(tables).resolve())
    summary.update(tables=["kicks"], bundle=str(out), report=str(Path(out) / "reports" / "kicks" / "index.html"))
    return summary


TRUE_KICKS = {"forward": ([1800.0, 0.0], [300.0, 200.0, 0.1]), "left": ([600.0, 900.0], [150.0, 250.0, -0.3]),
              "head": ([1200.0, -300.0], [250.0, 120.0, 0.4])}


def simulate_trials(seed: int, per_kick: int = 200, measure_sigma: float = 10.0) -> tuple[list[dict], dict]:
    """Simulated trials of three kicks with a hidden table drawn around TRUE_KICKS (returned as truth).
    The overhead camera measures each ball position with `measure_sigma` (mm)."""
    rng = np.random.default_rng(seed)
    trials, truth = [], {}
    for name, (mean, (sx, sy, ang)) in TRUE_KICKS.items():
        m = np.array(mean) * rng.uniform(0.9, 1.1)
        R = rot(ang)
        C = R @ np.diag([sx * sx, sy * sy]) * rng.uniform(0.8, 1.2) @ R.T
        truth[name] = {"mean": m.tolist(), "cov": C.tolist()}
        for _ in range(per_kick):
            pose = np.array([rng.uniform(-2000, 2000), rng.uniform(-1200, 1200), rng.uniform(-math.pi, math.pi)])
            before = pose[:2] + rot(pose[2]) @ np.array([CHIN_X, 0.0])
            after = before + rot(pose[2]) @ rng.multivariate_normal(m, C)
            trials.append({"kick": name, "pose": pose.tolist(),
                           "ball_before": (before + rng.normal(0, measure_sigma, 2)).tolist(),
                           "ball_after": (after + rng.normal(0, measure_sigma, 2)).tolist()})
    order = rng.permutation(len(trials))
    return [trials[i] for i in order], truth


def synth_kicks(out: str | Path, seed: int, per_kick: int, force: bool) -> dict:
    out = Path(out)
    check_output(out, force)
    truth_path = out.with_name(out.stem + ".truth.json")
    check_output(truth_path, force)
    trials, truth = simulate_trials(seed, per_kick)
    import json

    from ..io.atomic import write_files
    from ..io.kicks import FORMAT

    # Both files or neither.
    write_files({out: (json.dumps({"format": FORMAT, "seed": seed, "trials": trials}, indent=1) + "\n").encode(),
                 truth_path: (json.dumps({"format": "cmdash-kick-truth/1", "seed": seed, "kicks": truth}, indent=1)
                              + "\n").encode()})
    return {"trials": str(out), "truth": str(truth_path), "count": len(trials), "kicks": list(truth)}
