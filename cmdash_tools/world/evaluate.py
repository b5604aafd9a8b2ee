"""`cmdash eval worldmodel`: score the chosen ball estimate (and the single-filter baseline the core
runs on the same readings) against a scenario's truth; PNG plots, HTML and report.json.

Scored steps are those whose `truth.ball` is not null. A step with no estimate counts as an infinite
error (it is never within 300 mm, and it raises the percentiles), so a model cannot score by abstaining.
"""

from __future__ import annotations

import math

import numpy as np

from ..evaluate.report import Report, new_figure
from ..io.scenario import Scenario
from .sim import FIELD_X, FIELD_Y

SOURCE_COLORS = {"vision": "tab:orange", "possession": "tab:brown", "kick": "tab:blue", "kick_failed": "tab:purple",
                 "game_manager": "tab:green", "teammate": "tab:red"}
WITHIN_MM = 300.0


def errors(sc: Scenario, world_steps: list, which: str = "ball") -> tuple[np.ndarray, np.ndarray]:
    """Times and errors (mm) of `which` ("ball" or "baseline") over the scored steps."""
    ts, es = [], []
    for s, w in zip(sc.steps, world_steps):
        tb = (s.get("truth") or {}).get("ball")
        if tb is None:
            continue
        est = w.get(which)
        ts.append(s["t"])
        es.append(math.inf if est is None else float(np.hypot(*(np.asarray(est["field"]) - tb))))
    return np.array(ts), np.array(es)


def summary(e: np.ndarray) -> dict:
    """Median, 90th percentile (mm; inf where over half / a tenth had no estimate), share within 300 mm."""
    if len(e) == 0:
        return {"steps": 0, "median": None, "p90": None, "within_300": None, "no_estimate": None}
    def pct(q):
        v = float(np.percentile(e, q, method="higher"))
        return v if math.isfinite(v) else None
    return {"steps": int(len(e)), "median": pct(50), "p90": pct(90), "within_300": float(np.mean(e <= WITHIN_MM)),
            "no_estimate": float(np.mean(~np.isfinite(e)))}


def source_changes(world_steps: list) -> list:
    """The chosen source's sequence with the time each began: [[t, source], ...] (None = no ball)."""
    out, last = [], object()
    for w in world_steps:
        src = None if w["ball"] is None else w["ball"]["source"]
        if src != last:
            out.append([w["t"], src])
            last = src
    return out


def score(sc: Scenario, world_steps: list) -> dict:
    t, e = errors(sc, world_steps, "ball")
    _, b = errors(sc, world_steps, "baseline")
    ours, base = summary(e), summary(b)
    better = None
    if ours["steps"]:
        def lt(a, c):
            return (a if a is not None else math.inf) < (c if c is not None else math.inf)
        better = {"median": lt(ours["median"], base["median"]), "p90": lt(ours["p90"], base["p90"]),
                  "within_300": ours["within_300"] > base["within_300"]}
    return {"kind": sc.extra.get("kind"), "seed": sc.extra.get("seed"), "ball": ours, "baseline": base,
            "better_than_baseline": better, "chosen_sources": source_changes(world_steps),
            "max_hypotheses": max((sum(h["source"] != "teammate" and not h.get("last_known") for h in w["hypotheses"]) for w in world_steps), default=0)}


# ---- figures ----

def _field(ax) -> None:
    ax.add_patch(_rect(-FIELD_X, -FIELD_Y, 2 * FIELD_X, 2 * FIELD_Y))
    ax.plot([0, 0], [-FIELD_Y, FIELD_Y], color="0.6", lw=0.8)
    ax.add_patch(_circle(0, 0, 180))
    for sx in (-1, 1):
        ax.add_patch(_rect(sx * FIELD_X - (650 if sx > 0 else 0), -650, 650, 1300))
    ax.set_xlim(-FIELD_X - 300, FIELD_X + 300)
    ax.set_ylim(-FIELD_Y - 300, FIELD_Y + 300)
    ax.set_aspect("equal")
    ax.set_facecolor("#e8f3e8")
    ax.tick_params(labelsize=6)


def _rect(x, y, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, fill=False, ec="0.6", lw=0.8)


def _circle(x, y, r):
    from matplotlib.patches import Circle

    return Circle((x, y), r, fill=False, ec="0.6", lw=0.8)


def _ellipse(ax, mean, cov, color, lw=1.0, ls="-"):
    from matplotlib.patches import Ellipse

    c = np.asarray(cov, float)
    w, v = np.linalg.eigh(0.5 * (c + c.T))
    w = np.sqrt(np.maximum(w, 0))
    ang = math.degrees(math.atan2(v[1, 1], v[0, 1]))
    ax.add_patch(Ellipse(mean, 2 * w[1], 2 * w[0], angle=ang, fill=False, ec=color, lw=lw, ls=ls))


def _snapshot_times(world_steps: list, n: int = 6) -> list[int]:
    """Step indices to draw: each change of the chosen source, filled up with evenly spaced steps."""
    idx = [0]
    for i in range(1, len(world_steps)):
        a, b = world_steps[i - 1]["ball"], world_steps[i]["ball"]
        if (a and a["source"]) != (b and b["source"]):
            idx.append(i)
    idx = sorted(set(idx + [len(world_steps) - 1]))
    if len(idx) < n:
        idx = sorted(set(idx) | set(np.linspace(0, len(world_steps) - 1, n - len(idx) + 2).astype(int).tolist()))
    if len(idx) > n:
        idx = [idx[int(round(k))] for k in np.linspace(0, len(idx) - 1, n)]
    return idx


def hypotheses_figure(sc: Scenario, world_steps: list):
    """Top-down field views at the key steps (as the report's Figure 6): every hypothesis with its
    1-sigma ellipse coloured by source, the chosen one thick, the truth ball, the robot and its view."""
    idx = _snapshot_times(world_steps)
    cols = 3
    rows = (len(idx) + cols - 1) // cols
    fig = new_figure(4.0 * cols, 2.9 * rows)
    for k, i in enumerate(idx):
        ax = fig.add_subplot(rows, cols, k + 1)
        _field(ax)
        s, w = sc.steps[i], world_steps[i]
        chosen = w["ball"]["hypothesis"] if w["ball"] else None
        for h in w["hypotheses"]:
            col = SOURCE_COLORS.get(h["source"], "k")
            lw = 2.2 if h["id"] == chosen else 0.8
            _ellipse(ax, h["state"][:2], [r[:2] for r in h["cov"][:2]], col, lw=lw)
            ax.plot(*h["state"][:2], "o", ms=3, color=col)
        # The chosen estimate's track so far.
        tr = np.array([x["ball"]["field"] for x in world_steps[: i + 1] if x["ball"]] or np.zeros((0, 2)))
        if len(tr):
            ax.plot(tr[:, 0], tr[:, 1], "-", color="0.3", lw=0.5)
        tb = (s.get("truth") or {}).get("ball")
        if tb is not None:
            ax.plot(*tb, "x", color="k", ms=6, mew=1.5)
        p = s["pose"]
        ax.plot(p[0], p[1], marker=(3, 0, math.degrees(p[2]) - 90), ms=8, color="k")
        T = np.asarray(s["camera_pose"])
        pan = p[2] + math.atan2(T[1, 2], T[0, 2])
        ax.plot([p[0], p[0] + 700 * math.cos(pan)], [p[1], p[1] + 700 * math.sin(pan)], "k--", lw=0.6)
        ax.set_title(f"t = {s['t']:.2f} s: {w['ball']['source'] if w['ball'] else 'no ball'}", fontsize=8)
    from matplotlib.lines import Line2D

    fig.legend([Line2D([], [], color=c, lw=2) for c in SOURCE_COLORS.values()] + [Line2D([], [], color="k", marker="x", ls="")],
               list(SOURCE_COLORS) + ["truth"], loc="lower center", ncol=7, fontsize=7)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def error_figure(sc: Scenario, world_steps: list):
    t, e = errors(sc, world_steps, "ball")
    _, b = errors(sc, world_steps, "baseline")
    fig = new_figure(8.0, 3.5)
    ax = fig.add_subplot(1, 1, 1)
    cap = 3000.0
    ax.plot(t, np.minimum(b, cap), color="0.5", lw=1, label="one Kalman filter (baseline)")
    src = {s["t"]: (w["ball"]["source"] if w["ball"] else None) for s, w in zip(sc.steps, world_steps)}
    for name, col in SOURCE_COLORS.items():
        m = np.array([src[x] == name for x in t], bool)
        if m.any():
            ax.plot(t[m], np.minimum(e[m], cap), ".", ms=2.5, color=col, label=f"chosen: {name}")
    ax.axhline(WITHIN_MM, color="k", lw=0.5, ls=":")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ball error (mm, capped at 3 m)")
    ax.legend(fontsize=7, markerscale=3)
    return fig


def build_report(sc: Scenario, world_steps: list, result: dict, scenario_path: str) -> Report:
    rep = Report(f"World model: {result['kind'] or scenario_path}")
    rep.text(f"Scenario {scenario_path} (kind {result['kind']}, seed {result['seed']}); "
             f"{result['ball']['steps']} scored steps.")
    rows = []
    for name in ("ball", "baseline"):
        r = result[name]
        rows.append(["multi-hypothesis (Table 4 choice)" if name == "ball" else "one Kalman filter",
                     r["median"] if r["median"] is not None else "none", r["p90"] if r["p90"] is not None else "none",
                     r["within_300"], r["no_estimate"]])
    rep.table(["estimate", "median (mm)", "p90 (mm)", "share within 300 mm", "share without estimate"], rows,
              "Ball error against the truth")
    rep.table(["from t (s)", "chosen source"], [[f"{t:.2f}", s or "none"] for t, s in result["chosen_sources"]],
              "The chosen source over time")
    rep.figure(error_figure(sc, world_steps), "error.png", "Ball error over time, by the chosen hypothesis' source")
    rep.figure(hypotheses_figure(sc, world_steps), "hypotheses.png",
               "Hypotheses on the field over time (1-sigma, coloured by source; thick: chosen; x: the ball)")
    rep.numbers = result
    return rep
