"""`cmdash track`: the onboard world model (through the binding) over a scenario, step by step.

Python only converts each step's JSON into the core's inputs and the core's outputs into
`cmdash-world/1`; every per-frame decision is the core's (firmware_core/src/world_model.cc).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import _core
from ..errors import DataError
from ..io.scenario import ROLES, Scenario

_NO_ROWS8 = np.zeros((0, 8))
_NO_ROWS9 = np.zeros((0, 9))
_NO_ROWS4 = np.zeros((0, 4))


def kick_rows(sc: Scenario, tables: str | Path | None) -> tuple[list[str], np.ndarray, dict]:
    """The kicks the world model uses, in row order: the bundle's kick table where it names a kick,
    else the scenario's own `kicks`. Returns names, (N, 6) rows and where each came from."""
    names = list(sc.kicks)
    rows, origin = {}, {}
    if tables is not None:
        from ..io.tables import load_bundle

        b = load_bundle(tables)
        if not b.has("kicks"):
            # --tables is given for its kick table: without one the scenario's kicks would be used
            # silently, and the user would believe the fitted table was.
            raise DataError(Path(tables) / "manifest.json", "bundle has no kick table (fit one with "
                                                            "`cmdash fit kicks TRIALS -o TABLES`, or leave out --tables)")
        if b.has("kicks"):
            status, msg, loaded = _core.kick_load_table(np.frombuffer(b.raw("kicks"), np.uint8))
            if status != 0:
                raise DataError(b.path("kicks"), f"kick table refused by the core: {msg}")
            tnames = b.info("kicks").get("kicks")
            if not isinstance(tnames, list) or len(tnames) != len(loaded):
                raise DataError(Path(tables) / "manifest.json", "kick table entry must list its kicks' names, one per row")
            for n, r in zip(tnames, loaded):
                rows[n], origin[n] = r, "table"
                if n not in names:
                    names.append(n)
    for n, k in sc.kicks.items():
        if n not in rows:
            c = k["cov"]
            rows[n], origin[n] = [k["mean"][0], k["mean"][1], c[0][0], c[0][1], c[1][1], 1.0], "scenario"
    if len(names) > _core.MAX_KICKS:
        raise DataError(tables, f"{len(names)} kicks, the core holds at most {_core.MAX_KICKS}")
    return names, np.array([rows[n] for n in names], float).reshape(-1, 6), origin


def _robots(det: dict, team: str) -> np.ndarray:
    rs = det.get("robots") or []
    if not rs:
        return _NO_ROWS8
    return np.array([[*r["bbox"], r["distance"], float(r["team"] != team), *r["robot"]] for r in rs], float)


def _mates(step: dict) -> tuple[np.ndarray, np.ndarray]:
    rows, opp = [], []
    for m in step.get("teammates") or []:
        b = m["ball"]
        role = ROLES.index(m["role"])
        if b is None:
            rows.append([m["player"], role, 0, 0, 0, 0, 0, 0, 0])
        else:
            c = b["cov"]
            rows.append([m["player"], role, 1, b["field"][0], b["field"][1], c[0][0], c[0][1], c[1][1], b["age"]])
        for o in m.get("opponents", []):
            opp.append([o["field"][0], o["field"][1], o["age"], m["player"]])
    return (np.array(rows, float) if rows else _NO_ROWS9), (np.array(opp, float) if opp else _NO_ROWS4)


def _hyp_json(h: dict) -> dict:
    d = {"id": h["id"], "source": h["source"], "state": h["state"], "cov": h["cov"], "noise": h["noise"]}
    if h["source"] == "teammate":
        d["player"] = h["player"]
    if h.get("last_known"):
        d["last_known"] = True   # Table 4's branch 10: deleted by Table 1, what the robot last knew
    return d


def track(sc: Scenario, tables: str | Path | None = None, params: dict | None = None) -> dict:
    """Run the core's world model over `sc`. Returns {"steps": [cmdash-world/1 steps], "kicks": names,
    "kick_origin": {...}}; each step also carries the Table 4 branch and the baseline's estimate."""
    names, rows, origin = kick_rows(sc, tables)
    wm = _core.WorldModel(kicks=rows if len(rows) else None, role=sc.robot.get("role", "attacker"), params=params or {})
    cam = sc.camera
    intr = np.array([cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"]], float)
    team = sc.robot.get("team", "red")
    out = []
    for s in sc.steps:
        det = s["detections"]
        ball = det.get("ball")
        mates, mopp = _mates(s)
        rep = (s.get("game") or {}).get("ball_replaced_at")
        pc = s.get("pose_cov")
        wm.step(s["t"], np.ascontiguousarray(s["pose"], float), None if pc is None else np.ascontiguousarray(pc, float),
                intr, np.ascontiguousarray(s["camera_pose"], float), None if ball is None else np.ascontiguousarray(ball["robot"], float),
                _robots(det, team), bool(s.get("possession", False)), names.index(s["kick"]) if s.get("kick") else -1,
                None if rep is None else np.ascontiguousarray(rep, float), mates, mopp)
        sel = wm.selection()
        h = sel.get("hypothesis")
        chosen = None
        if h is not None:
            chosen = {"field": h["state"][:2], "cov": [r[:2] for r in h["cov"][:2]], "source": h["source"],
                      "hypothesis": h["id"]}
        base = wm.baseline()
        out.append({
            "t": s["t"], "ball": chosen, "branch": sel["branch"],
            "hypotheses": [_hyp_json(x) for x in wm.hypotheses()],
            "opponents": [{"field": [o[0], o[1]], "age": o[2], "from": "self" if o[3] == 0 else "teammate",
                           **({} if o[3] == 0 else {"player": o[3]})} for o in wm.opponents()],
            "baseline": None if base is None else {"field": base[0][:2], "cov": [r[:2] for r in base[1][:2]]},
        })
    return {"steps": out, "kicks": names, "kick_origin": origin}
