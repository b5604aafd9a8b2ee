"""Scoring robot and ball detections against truth (docs/formats.md schema; docs/robots.md).

Both scorers take `pairs`: one (truth, detections) pair of dicts per frame, each in the
"Truth and detections" schema. A frame whose truth lacks the key ("not labelled") is skipped.

Robots: in each frame, truth and detected boxes are matched greedily by intersection over union
(highest first, each used once) when IoU >= `iou_threshold`. Figures are given for truth robots
within `near_mm` (the truth's ground distance), beyond it, and all together. A matched detection
belongs to its truth robot's band; an unmatched one (a false positive) to the band of its own
distance. Team accuracy and distance errors are over the matches of a band; the distance error is
|detected - true| / true, where both distances are the ground points under the boxes' bottom centres.

Ball: a frame's ball is *found* when a detected ball's centre lies within max(radius, 2) + 2 px of
the true centre. The target set is the frames whose true ball is unoccluded, not cut by the image
border and within `ball_near_mm` of the robot; figures are also given for every frame with a ball.
"""

from __future__ import annotations

import math

import numpy as np

from .perframe import per_frame

IOU_THRESHOLD = 0.5
NEAR_MM = 1200.0
ROBOT_BANDS = ("within", "beyond", "all", "untruncated_within")


def box_iou(a, b) -> float:
    """IoU of two inclusive pixel boxes [u0, v0, u1, v1]."""
    iw = min(a[2], b[2]) - max(a[0], b[0]) + 1
    ih = min(a[3], b[3]) - max(a[1], b[1]) + 1
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = float(iw * ih)
    area_a = float((a[2] - a[0] + 1) * (a[3] - a[1] + 1))
    area_b = float((b[2] - b[0] + 1) * (b[3] - b[1] + 1))
    return inter / (area_a + area_b - inter)


def match_boxes(truth_boxes, det_boxes, iou_threshold: float = 0.5) -> list[tuple[int, int, float]]:
    """Greedy one-to-one matching by IoU: (truth index, detection index, IoU), highest IoU first."""
    cand = []
    for i, t in enumerate(truth_boxes):
        for j, d in enumerate(det_boxes):
            q = box_iou(t, d)
            if q >= iou_threshold:
                cand.append((q, i, j))
    cand.sort(key=lambda c: (-c[0], c[1], c[2]))
    used_t, used_d, out = set(), set(), []
    for q, i, j in cand:
        if i in used_t or j in used_d:
            continue
        used_t.add(i)
        used_d.add(j)
        out.append((i, j, q))
    return out


def _distance(item) -> float:
    d = item.get("distance")
    if d is None and item.get("robot") is not None:
        d = math.hypot(*item["robot"][:2])
    return float(d) if d is not None else float("nan")


def _median(xs) -> float | None:
    xs = [x for x in xs if x is not None and np.isfinite(x)]
    return float(np.median(xs)) if xs else None


def _ratio(a: int, b: int) -> float | None:
    return a / b if b else None


def _band_figures(acc: dict) -> dict:
    tp, n_truth, fp = acc["tp"], acc["truth"], acc["fp"]
    return {
        "truth": n_truth, "detections": tp + fp, "matched": tp, "false_positives": fp,
        "recall": _ratio(tp, n_truth), "precision": _ratio(tp, tp + fp),
        "team_accuracy": _ratio(acc["team_ok"], tp),
        "distance_error_median_rel": _median(acc["rel"]),
        "distance_error_median_mm": _median(acc["abs"]),
        "distance_error_p90_rel": float(np.percentile(acc["rel"], 90)) if acc["rel"] else None,
        "iou_median": _median(acc["iou"]),
    }


def robots_frame_for(truth, det, iou_threshold: float = IOU_THRESHOLD, near_mm: float = NEAR_MM) -> dict | None:
    """One frame's robot scoring: per band of score_robots, its counts and error values in truth order;
    None when the truth has no "robots" (not labelled for them)."""
    if truth is None or truth.get("robots") is None:
        return None
    bands = {k: {"tp": 0, "truth": 0, "fp": 0, "team_ok": 0, "rel": [], "abs": [], "iou": []} for k in ROBOT_BANDS}
    tr = list(truth["robots"])
    dr = list((det or {}).get("robots") or [])
    matches = match_boxes([t["bbox"] for t in tr], [d["bbox"] for d in dr], iou_threshold)
    matched_t = {i: (j, q) for i, j, q in matches}
    matched_d = {j for _, j, _ in matches}
    for i, t in enumerate(tr):
        dt = _distance(t)
        names = ["all", "within" if dt <= near_mm else "beyond"]
        if dt <= near_mm and not t.get("truncated", False):
            names.append("untruncated_within")
        for name in names:
            b = bands[name]
            b["truth"] += 1
            if i in matched_t:
                j, q = matched_t[i]
                d = dr[j]
                b["tp"] += 1
                b["team_ok"] += int(d.get("team") == t.get("team"))
                dd = _distance(d)
                if np.isfinite(dd) and np.isfinite(dt) and dt > 0:
                    b["rel"].append(abs(dd - dt) / dt)
                    b["abs"].append(abs(dd - dt))
                b["iou"].append(q)
    for j, d in enumerate(dr):
        if j in matched_d:
            continue
        dd = _distance(d)
        bands["all"]["fp"] += 1
        near = not np.isfinite(dd) or dd <= near_mm
        bands["within" if near else "beyond"]["fp"] += 1
        if near:
            bands["untruncated_within"]["fp"] += 1
    return bands


@per_frame
def robots_frame(truth, det) -> dict | None:
    """robots_frame_for at the default IoU threshold and band (perframe.py: computed in the workers)."""
    return robots_frame_for(truth, det)


def sum_robots(records, iou_threshold: float = IOU_THRESHOLD, near_mm: float = NEAR_MM) -> dict:
    """score_robots's figures from the frames' records (robots_frame_for), in frame order."""
    bands = {k: {"tp": 0, "truth": 0, "fp": 0, "team_ok": 0, "rel": [], "abs": [], "iou": []} for k in ROBOT_BANDS}
    frames = 0
    for r in records:
        if r is None:
            continue
        frames += 1
        for k, b in bands.items():
            for key, v in r[k].items():
                b[key] += v
    out = {"frames": frames, "iou_threshold": iou_threshold, "near_mm": near_mm}
    for k, acc in bands.items():
        out[k] = _band_figures(acc)
    return out


def score_robots(pairs, iou_threshold: float = IOU_THRESHOLD, near_mm: float = NEAR_MM) -> dict:
    """Recall, precision, team accuracy and distance error of robot detections, per distance band.

    pairs: [(truth, detections), ...] per frame (dicts with a "robots" list). Returns
    {"frames", "iou_threshold", "near_mm", "within": {...}, "beyond": {...}, "all": {...},
    "untruncated_within": {...}} where each band gives truth, detections, matched, false_positives,
    recall, precision, team_accuracy, distance_error_median_rel (fraction of the true distance),
    distance_error_median_mm, distance_error_p90_rel and iou_median (None where undefined).
    """
    if (iou_threshold, near_mm) == (IOU_THRESHOLD, NEAR_MM):
        records = [robots_frame(truth, det) for truth, det in pairs]
    else:
        records = [robots_frame_for(truth, det, iou_threshold, near_mm) for truth, det in pairs]
    return sum_robots(records, iou_threshold, near_mm)


def score_ball(pairs, ball_near_mm: float = 2000.0) -> dict:
    """Ball detection: found rate, centre and radius errors, false positives.

    pairs: [(truth, detections), ...] per frame (dicts with a "ball" entry, None when absent).
    Returns {"frames", "target": {...}, "all": {...}, "false_positive_frames", "frames_without_ball"},
    where "target" covers unoccluded, uncut balls within ball_near_mm and each group gives
    frames, found, found_rate, centre_error_median_px, centre_error_p95_px, centre_within_2px (share
    of the found), radius_error_median_px, ground_error_median_mm.
    """
    groups = {k: {"n": 0, "found": 0, "err": [], "rad": [], "ground": []} for k in ("target", "all")}
    fp = 0
    no_ball = 0
    frames = 0
    for truth, det in pairs:
        if truth is None or "ball" not in truth:
            continue
        frames += 1
        tb = truth.get("ball")
        db = (det or {}).get("ball")
        if tb is None:
            no_ball += 1
            fp += int(db is not None)
            continue
        names = ["all"]
        dist = math.hypot(*tb["robot"][:2]) if tb.get("robot") is not None else float("inf")
        if not tb.get("occluded", False) and not tb.get("truncated", False) and dist <= ball_near_mm:
            names.append("target")
        err = None
        if db is not None:
            err = math.hypot(db["image"][0] - tb["image"][0], db["image"][1] - tb["image"][1])
            gate = max(float(tb.get("radius_px", 0.0)), 2.0) + 2.0
            if err > gate:
                err = None
        for name in names:
            g = groups[name]
            g["n"] += 1
            if err is not None:
                g["found"] += 1
                g["err"].append(err)
                if "radius_px" in tb and "radius_px" in db:
                    g["rad"].append(abs(db["radius_px"] - tb["radius_px"]))
                if tb.get("robot") is not None and db.get("robot") is not None:
                    g["ground"].append(math.hypot(db["robot"][0] - tb["robot"][0], db["robot"][1] - tb["robot"][1]))
    out = {"frames": frames, "ball_near_mm": ball_near_mm, "frames_without_ball": no_ball,
           "false_positive_frames": fp}
    for k, g in groups.items():
        e = g["err"]
        out[k] = {"frames": g["n"], "found": g["found"], "found_rate": _ratio(g["found"], g["n"]),
                  "centre_error_median_px": _median(e),
                  "centre_error_p95_px": float(np.percentile(e, 95)) if e else None,
                  "centre_within_2px": _ratio(sum(1 for x in e if x <= 2.0), len(e)),
                  "radius_error_median_px": _median(g["rad"]), "ground_error_median_mm": _median(g["ground"])}
    return out


# The targets (docs/robots.md): (figures key, band, figure) -> (target, "min" | "max").
TARGETS = {
    ("robots", "within", "recall"): (0.90, "min"),
    ("robots", "within", "precision"): (0.90, "min"),
    ("robots", "within", "team_accuracy"): (0.95, "min"),
    ("robots", "within", "distance_error_median_rel"): (0.08, "max"),
    ("ball", "target", "found_rate"): (0.95, "min"),
    ("ball", "target", "centre_error_median_px"): (2.0, "max"),
}


def robot_targets(figures: dict) -> dict:
    """The targets of robots and ball against `figures` ({"robots": score_robots(..), "ball":
    score_ball(..)}): {"robots.within.recall": {"value", "target", "kind", "met"}, ...}."""
    out = {}
    for (part, band, key), (target, kind) in TARGETS.items():
        v = (figures.get(part) or {}).get(band, {}).get(key)
        met = None if v is None else (v >= target if kind == "min" else v <= target)
        out[f"{part}.{band}.{key}"] = {"value": v, "target": target, "kind": kind, "met": met}
    return out


def compare_with_baseline(ours: dict, baseline: dict, band: str = "within") -> dict:
    """Ours and the baseline side by side on one band of score_robots: {figure: [ours, baseline]},
    and `better_recall_at_precision`: ours finds more robots while being at least as precise."""
    keys = ("recall", "precision", "team_accuracy", "distance_error_median_rel", "iou_median")
    a, b = ours.get(band, {}), baseline.get(band, {})
    out = {k: [a.get(k), b.get(k)] for k in keys}
    ok = None
    if None not in (a.get("recall"), a.get("precision"), b.get("recall"), b.get("precision")):
        ok = a["recall"] > b["recall"] and a["precision"] >= b["precision"]
    out["better_recall_at_precision"] = ok
    return out
