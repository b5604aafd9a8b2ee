"""The odometry report: speed fits, each run's trajectory before and after correction, the square test."""

from __future__ import annotations

import numpy as np

from ..evaluate.report import Report, new_figure
from .fit import OdometryFit, TravelRun

_COLOURS = {"commanded": "#888888", "measured": "#d62728", "corrected": "#1f77b4"}


def _se2_log(x0, y0, th0, x, y, th):
    """Body twists (N, 3) taking the start pose to each pose (start frame, mm and rad)."""
    c, s = np.cos(th0), np.sin(th0)
    ex, ey = x - x0, y - y0
    rx, ry = c * ex + s * ey, -s * ex + c * ey
    phi = th - th0
    small = np.abs(phi) < 1e-6
    ph = np.where(small, 1.0, phi)
    a = np.where(small, 1.0, np.sin(ph) / ph)
    b = np.where(small, 0.0, (1.0 - np.cos(ph)) / ph)
    det = a * a + b * b
    ux = (a * rx + b * ry) / det
    uy = (-b * rx + a * ry) / det
    return np.stack([ux, uy, phi], axis=1)


def _se2_exp(xi):
    """Poses (start frame) reached by the body twists xi (N, 3)."""
    ux, uy, phi = xi[:, 0], xi[:, 1], xi[:, 2]
    small = np.abs(phi) < 1e-6
    ph = np.where(small, 1.0, phi)
    a = np.where(small, 1.0, np.sin(ph) / ph)
    b = np.where(small, 0.0, (1.0 - np.cos(ph)) / ph)
    return np.stack([a * ux - b * uy, b * ux + a * uy, phi], axis=1)


def corrected_path(tr: TravelRun, scale: dict, strafe_turn: float) -> tuple[np.ndarray, np.ndarray]:
    """The measured path in the run's start frame, and the path the robot would have walked had the
    command gone through the fitted conversion (the measured twist mapped through the inverse model)."""
    k = tr.track
    xi = _se2_log(tr.start.x, tr.start.y, tr.start.theta, k.x, k.y, k.theta)
    sx, sy, sa = scale["x"], scale["y"], scale["theta"]
    cy = xi[:, 1] / sy
    corr = np.stack([xi[:, 0] / sx, cy, (xi[:, 2] - strafe_turn * cy) / sa], axis=1)
    return _se2_exp(xi), _se2_exp(corr)


def _end_error(pose, target) -> float:
    return float(np.hypot(pose[0] - target[0], pose[1] - target[1]))


def run_figure(tr: TravelRun, scale: dict, strafe_turn: float):
    """One translate/rotate run: commanded vs measured vs corrected; returns (figure, numbers)."""
    meas, corr = corrected_path(tr, scale, strafe_turn)
    target = _se2_exp(np.asarray(tr.run.target, float)[None, :])[0]
    r = tr.run
    fig = new_figure(5.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    if r.kind == "translate":
        cmd = _se2_exp(np.linspace(0, 1, 50)[:, None] * np.asarray(r.target, float)[None, :])
        ax.plot(cmd[:, 1], cmd[:, 0], "--", color=_COLOURS["commanded"], label="commanded (odometry)")
        ax.plot(meas[:, 1], meas[:, 0], ".", ms=2, color=_COLOURS["measured"], label="measured (before)")
        ax.plot(corr[:, 1], corr[:, 0], ".", ms=2, color=_COLOURS["corrected"], label="corrected (after)")
        ax.set_xlabel("y in start frame (mm, left)")
        ax.set_ylabel("x in start frame (mm, forward)")
        ax.invert_xaxis()
        ax.set_aspect("equal", adjustable="datalim")
        before, after = _end_error(meas[-1], target), _end_error(corr[-1], target)
        unit = "mm"
    else:
        t = tr.track.t
        ax.plot(t, np.clip(t, 0, r.duration) * r.command[2], "--", color=_COLOURS["commanded"],
                label="commanded (odometry)")
        ax.plot(t, meas[:, 2], ".", ms=2, color=_COLOURS["measured"], label="measured (before)")
        ax.plot(t, corr[:, 2], ".", ms=2, color=_COLOURS["corrected"], label="corrected (after)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("heading change (rad)")
        before, after = abs(meas[-1, 2] - target[2]), abs(corr[-1, 2] - target[2])
        unit = "rad"
    ax.legend(fontsize=7)
    ax.set_title(f"run {r.index} ({r.kind}): end error {before:.3g} -> {after:.3g} {unit}", fontsize=9)
    return fig, {"run": r.index, "kind": r.kind, "before": before, "after": after, "unit": unit}


def speed_figure(fit: OdometryFit):
    # Every max-speed run, six to a row (a warm-up repeats each direction, docs/odometry.md "The warm-up plan").
    cols = 6 if len(fit.max_runs) > 6 else 3
    rows = max(1, int(np.ceil(len(fit.max_runs) / cols)))
    fig = new_figure(2.2 * cols, 2.2 * rows + 0.5)
    for k, a in enumerate(fit.max_runs):
        ax = fig.add_subplot(rows, cols, k + 1)
        unit = "rad" if a.run.direction.startswith("turn") else "mm"
        ax.plot(a.t, a.s, ".", ms=2, color="#444444", label="progress")
        if a.speed is not None:
            ta, tb = a.steady
            m = (a.t >= ta) & (a.t <= tb)
            ax.plot(a.t[m], a.s[m], ".", ms=2, color=_COLOURS["corrected"], label="steady part")
            tt = np.array([a.t[0], a.t[-1]])
            ax.plot(tt, a.steady_speed * tt + a.intercept, "-", lw=0.8, color=_COLOURS["measured"],
                    label="steady line")
            how = "rest to rest" if a.whole_run else "steady line"
            # Two lines: six panels a row leave no room for one. The camera's part of the run's error: the
            # max speed's own error also carries the wander between runs (fit summary, "Max speeds").
            cam = f"camera +-{a.meas_sigma:.2g}, " if a.meas_sigma is not None else ""
            ax.set_title(f"run {a.run.index} {a.run.direction}: {a.speed:.4g} {unit}/s\n({cam}{how})", fontsize=7)
        else:
            ax.set_title(f"run {a.run.index} {a.run.direction}: excluded", fontsize=8)
        ax.set_xlabel("t (s)", fontsize=7)
        ax.set_ylabel(f"progress ({unit})", fontsize=7)
        ax.tick_params(labelsize=6)
        if k == 0:
            ax.legend(fontsize=6)
    fig.tight_layout()
    return fig


def square_figure(result: dict):
    fig = new_figure(11.0, 7.0)
    for k, (shape, r) in enumerate(result.items()):
        ax = fig.add_subplot(1, 2, k + 1)
        for j, d in enumerate(r["with"]["paths"]):
            o = r["with"]["paths"][d]["odometry_path"]
            w0 = r["without"]["paths"][d]["true_path"]
            w1 = r["with"]["paths"][d]["true_path"]
            e0 = r["without"]["directions"][d]["centroid_error_mm"]
            e1 = r["with"]["directions"][d]["centroid_error_mm"]
            ls = "-" if j == 0 else ":"
            ax.plot(o[:, 0], o[:, 1], "--", color=_COLOURS["commanded"], lw=0.8,
                    label="odometry" if j == 0 else None)
            ax.plot(w0[:, 0], w0[:, 1], ls, color=_COLOURS["measured"], label=f"{d} true, without: {e0:.0f} mm")
            ax.plot(w1[:, 0], w1[:, 1], ls, color=_COLOURS["corrected"], label=f"{d} true, with: {e1:.1f} mm")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{shape} square: UMBmark error {r['without']['end_error_mm']:.0f} -> "
                     f"{r['with']['end_error_mm']:.1f} mm (x{r['ratio']:.1f})", fontsize=9)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        # Below the axes, at the size of the axis labels, so that it covers no path and can be read.
        ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)
    fig.tight_layout()
    return fig


def build_report(fit: OdometryFit, params: dict, filled: dict, source: str, truth_cmp: dict | None = None,
                 square: dict | None = None) -> Report:
    rep = Report("Odometry calibration")
    rep.text(f"Warm-up: {source}. Max speeds from the steady part of each max-speed run (ramps excluded, "
             "Huber line, Newey-West / block standard errors); scale = true travel / travel the odometry "
             "claims (the run's target); strafe_turn from the heading drift of the sideways runs.")
    s = fit.summary()
    rows = []
    ci = s["interval"]

    def span(c):
        return "" if c is None else f"[{c[0]:.6g}, {c[1]:.6g}]"

    for d, v in s["max_speed"].items():
        rows.append([f"max_speed.{d}", v, s["uncertainty"]["max_speed"][d], span(ci["max_speed"][d]),
                     "rad/s" if d.startswith("turn") else "mm/s"])
    for a, v in s["scale"].items():
        rows.append([f"scale.{a}", v, s["uncertainty"]["scale"][a], span(ci["scale"][a]), ""])
    rows.append(["strafe_turn", s["strafe_turn"], s["uncertainty"]["strafe_turn"], span(ci["strafe_turn"]),
                 "rad/s per mm/s"])
    for a, v in s["accel"].items():
        rows.append([f"accel.{a}", v, "", "", "rad/s^2" if a == "theta" else "mm/s^2"])
    rows = [[r[0], "missing" if r[1] is None else r[1], "" if r[2] is None else r[2], r[3], r[4]] for r in rows]
    rep.table(["quantity", "value", "std. error", "95 % interval", "unit"], rows, "Fitted odometry")
    if fit.missing:
        rep.heading("Missing")
        rep.table(["quantity", "why", "table value from"],
                  [[k, v, filled.get(k, "")] for k, v in fit.missing.items()], "What the warm-up could not give")
    if fit.excluded:
        rep.table(["run", "kind", "reason"], [[e["run"], e.get("direction") or e["kind"], e["reason"]]
                                              for e in fit.excluded], "Excluded runs")
    for wmsg in fit.warnings:
        rep.text("warning: " + wmsg)
    rep.table(["index", "parameter", "value"], [[i, n, v] for i, (n, v) in enumerate(params.items())],
              "The odometry table (f32, this order)")
    rep.heading("Maximum speeds")
    rep.figure(speed_figure(fit), "max_speeds.png", "Progress against time; the steady part (blue) and its line")
    rep.heading("Translate and rotate runs: commanded, measured (before), corrected (after)")
    sc = {a: (e.value if e.ok else 1.0) for a, e in fit.scale.items()}
    k = fit.strafe_turn.value if fit.strafe_turn.ok else 0.0
    runs = []
    for tr in fit.travel_runs:
        if tr.problem:
            continue
        fig, nums = run_figure(tr, sc, k)
        runs.append(nums)
        rep.figure(fig, f"run_{tr.run.index:02d}.png", f"run {tr.run.index} ({tr.run.kind})")
    rep.table(["run", "kind", "end error before", "after", "unit"],
              [[r["run"], r["kind"], r["before"], r["after"], r["unit"]] for r in runs],
              "End error against the commanded travel, before and after correction")
    rep.numbers["fit"] = s
    rep.numbers["runs"] = runs
    if truth_cmp is not None:
        rep.heading("Against the simulated robot's hidden truth")
        rows = [[k2, v["truth"], v["fitted"], v["error_pct"]] for k2, v in truth_cmp.items()]
        rep.table(["quantity", "truth", "fitted", "error %"], rows, "Fit against truth")
        rep.numbers["truth_error"] = truth_cmp
    if square is not None:
        from .square import summary as square_summary

        rep.heading("UMBmark-style square test")
        rep.figure(square_figure(square), "square.png", "1 m squares driven by odometry through the onboard pipeline")
        rows = []
        for shape, r in square.items():
            for d in r["with"]["directions"]:
                a, b = r["without"]["directions"][d], r["with"]["directions"][d]
                rows.append([shape, d, a["centroid_error_mm"], b["centroid_error_mm"], a["mean_end_error_mm"],
                             b["mean_end_error_mm"], a["max_corner_error_mm"], b["max_corner_error_mm"]])
            rows.append([shape, "UMBmark (max)", r["without"]["end_error_mm"], r["with"]["end_error_mm"],
                         f"x{r['ratio']:.1f}", "", "", ""])
        rep.text("End error: distance of the centroid of the end-position errors (true minus odometry) over "
                 f"{next(iter(square.values()))['with']['repeats']} repeats with independent slip noise; "
                 "a square's UMBmark figure is the larger of its two directions.")
        rep.table(["square", "direction", "centroid error without (mm)", "with (mm)", "mean error without",
                   "with", "max corner error without", "with"], rows,
                  "End-position error without and with the fitted parameters")
        rep.numbers["square_test"] = square_summary(square)
    return rep


def truth_comparison(fit: OdometryFit, truth) -> dict:
    """Fitted against hidden truth: {quantity: {truth, fitted, error_pct}} (relative error, %)."""
    out = {}
    tm = truth.max_speed
    for d, e in fit.max_speed.items():
        out[f"max_speed.{d}"] = (tm[d], e.value)
    for a, e in fit.scale.items():
        out[f"scale.{a}"] = (truth.scale[a], e.value)
    out["strafe_turn"] = (truth.strafe_turn, fit.strafe_turn.value)
    for a, e in fit.accel.items():
        out[f"accel.{a}"] = (truth.accel[a], e.value)
    return {k: {"truth": t, "fitted": f, "error_pct": None if f is None else 100.0 * (f - t) / abs(t)}
            for k, (t, f) in out.items()}


__all__ = ["build_report", "truth_comparison", "corrected_path"]
