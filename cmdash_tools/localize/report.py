"""The eval localization report: error over time, the trajectory on the field, recovery after kidnaps."""

from __future__ import annotations

import numpy as np

from ..evaluate.report import Report, new_figure
from ..model.field import load_field

STYLE = {"mcl": ("tab:blue", "MCL with resetting"), "no_resetting": ("tab:orange", "resetting off"),
         "anywhere": ("tab:green", "started anywhere"), "dead_reckoning": ("tab:gray", "dead reckoning")}


def draw_field(ax, fld=None) -> None:
    """The field's lines, circle, goals and beacons (field frame, mm)."""
    fld = fld or load_field()
    hx, hy = fld.carpet_half_extent
    ax.add_patch(__import__("matplotlib").patches.Rectangle((-hx, -hy), 2 * hx, 2 * hy, color="#2e7d32", alpha=0.25))
    for s in fld.lines:
        ax.plot([s.start[0], s.end[0]], [s.start[1], s.end[1]], color="k", lw=1)
    a = np.linspace(0, 2 * np.pi, 90)
    ax.plot(fld.center_circle_radius * np.cos(a), fld.center_circle_radius * np.sin(a), color="k", lw=1)
    for g in fld.goals:
        x = g["mouth_center"][0]
        ax.plot([x, x + np.sign(x) * fld.goal_depth], [0, 0], lw=6, color="gold" if g["color"] == "yellow" else "deepskyblue",
                solid_capstyle="butt")
    for b in fld.beacons:
        ax.plot(*b["position"], marker="o", ms=8, color="deeppink", mec="k")
    ax.set_aspect("equal")
    ax.set_xlim(-hx - 100, hx + 100)
    ax.set_ylim(-hy - 300, hy + 300)


def build_report(run, ev: dict, summary: dict) -> Report:
    rep = Report(f"Localization: {run.set.root.name}")
    t = run.t - run.t[0]
    kid = [i for i, e in enumerate(ev["events"]) if "kidnapped" in e]
    blocked = np.array(["blocked" in e for e in ev["events"]])
    f = summary["figures"]
    rep.text(f"{len(run)} frames over {summary['duration_s']:.1f} s, {len(kid)} kidnaps, percepts from "
             f"{summary['percepts']}. Settled = from 5 s after the start and 5 s after each kidnap.")
    rows = []
    for name, sc in ev["scores"].items():
        s = sc["settled"]
        rows.append([STYLE[name][1], s["median_mm"], s["p90_mm"], s["median_deg"], s["p90_deg"],
                     sc["recovered_within_3s"], sc["converged_s"], sc["blocked_max_mm"], sc["blocked_max_deg"],
                     sc["no_percept_max_mm"], sc["resets"]])
    rep.table(["filter", "median mm", "p90 mm", "median deg", "p90 deg", "kidnaps recovered <= 3 s",
               "converged s", "blocked max mm", "blocked max deg", "no percepts max mm", "resets"], rows,
              "Settled error (targets: 80 mm, 3 deg; p90 200 mm, 8 deg)")
    if summary.get("perturbation"):
        pt = summary["perturbation"]
        rep.text(f"Percepts perturbed: {pt['false_lines_added']} false lines added ({pt['false_lines_per_frame']:g} per "
                 f"frame), {pt['blind_frames']} frames blinded (1 s stretches, share {pt['blind_share']:g}).")
    rep.table(["figure", "value", "target", "met"],
              [[k, f[k], summary["targets"][k], summary["targets_met"][k]] for k in f], "Issue 16 targets")
    fig = new_figure(10, 5.5)
    ax1, ax2 = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for name, sc in ev["scores"].items():
        c, label = STYLE[name]
        ax1.plot(t, sc["error_mm"], color=c, lw=1, label=label)
        ax2.plot(t, sc["error_deg"], color=c, lw=1)
    for ax in (ax1, ax2):
        for k in kid:
            ax.axvline(t[k], color="r", ls="--", lw=0.8)
        if blocked.any():
            ax.fill_between(t, 0, 1, where=blocked, color="k", alpha=0.12, transform=ax.get_xaxis_transform())
        blind = ev["estimates"]["mcl"]["terms"] == 0
        if blind.any():
            ax.fill_between(t, 0, 0.04, where=blind, color="tab:purple", alpha=0.6, transform=ax.get_xaxis_transform())
    ax1.set_yscale("log")
    ax1.set_ylim(5, 1e4)
    ax1.axhline(300, color="k", lw=0.5)
    ax1.set_ylabel("position error (mm)")
    ax2.set_ylim(0, 180)
    ax2.axhline(20, color="k", lw=0.5)
    ax2.set_ylabel("heading error (deg)")
    ax2.set_xlabel("time (s); red: kidnaps, grey: blocked, purple strip: frames without percepts")
    ax1.legend(fontsize=8, loc="upper right")
    rep.figure(fig, "error.png", "Position and heading error over time")
    fig = new_figure(10, 7)
    ax = fig.add_subplot(1, 1, 1)
    draw_field(ax)
    tr = ev["truth"]
    est = ev["estimates"]
    segs = np.split(np.arange(len(t)), kid) if kid else [np.arange(len(t))]
    for n, idx in enumerate(segs):
        if len(idx) == 0:
            continue
        ax.plot(tr[idx, 0], tr[idx, 1], color="k", lw=1.5, label="truth" if n == 0 else None)
        ax.plot(est["mcl"]["pose"][idx, 0], est["mcl"]["pose"][idx, 1], color="tab:blue", lw=0.8,
                label="estimate" if n == 0 else None)
    dr = est["dead_reckoning"]["pose"]
    ax.plot(dr[:, 0], dr[:, 1], color="tab:gray", lw=0.8, ls="--", label="odometry (dead reckoning)")
    for k in kid:
        ax.plot(*tr[k, :2], marker="x", color="r", ms=9)
    ax.legend(fontsize=8, loc="lower right")
    rep.figure(fig, "trajectory.png", "Trajectory on the field: truth, estimate, odometry from the first true pose; x: kidnaps")
    rk = ev["scores"]["mcl"]["kidnaps"]
    if rk:
        rep.table(["kidnap at s", "frame", "recovered after s (MCL)", "resetting off"],
                  [[r["t"] - run.t[0], r["frame"], r["recovery_s"], q["recovery_s"]]
                   for r, q in zip(rk, ev["scores"]["no_resetting"]["kidnaps"])], "Recovery after each kidnap")
    rep.numbers = summary
    return rep
