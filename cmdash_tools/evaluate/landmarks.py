"""Scoring goal posts and beacons against truth (docs/formats.md schema; rules in docs/vision.md,
"Goals and beacons").

`pairs`: one (truth, detections) pair of dicts per frame. A frame whose truth lacks `goals` (or
`beacons`) is not labelled for them and is skipped.

- A detected post matches a true post of the same goal colour within MATCH_PX (6 px) in the image;
  a detected beacon matches a true beacon within 6 px whose bands (top first) are the same (its
  identity right). Matching is one-to-one, nearest first.
- Scored truth: within MAX_RANGE_MM (3 m, the ground distance of `robot`) and at least half in view
  (`visible_fraction` >= 0.5; truth without the key counts as in view). A detection matching a true
  item outside that set is neither a hit nor a false positive; an unmatched detection is a false
  positive when its own ground distance is within 3 m.
- Distance error: |hypot(detected robot) - hypot(true robot)| / hypot(true robot) over the matches;
  also the ground-point error in mm. `identity_errors`: beacons within 6 px of a scored true beacon
  whose bands differ (each is a false positive and leaves the true one missed).
"""

from __future__ import annotations

import math

import numpy as np

MATCH_PX = 6.0
MAX_RANGE_MM = 3000.0
MIN_VISIBLE = 0.5


def _dist(item) -> float:
    return float(math.hypot(*item["robot"][:2])) if item.get("robot") is not None else float("nan")


def _scored(item) -> bool:
    return _dist(item) <= MAX_RANGE_MM and float(item.get("visible_fraction", 1.0)) >= MIN_VISIBLE


def _match(truth: list, det: list, same) -> dict:
    """One-to-one matches {truth index: detection index} within MATCH_PX, nearest first."""
    cand = []
    for i, t in enumerate(truth):
        for j, d in enumerate(det):
            if not same(t, d):
                continue
            e = math.hypot(d["image"][0] - t["image"][0], d["image"][1] - t["image"][1])
            if e <= MATCH_PX:
                cand.append((e, i, j))
    cand.sort()
    used_t, used_d = {}, set()
    for _, i, j in cand:
        if i in used_t or j in used_d:
            continue
        used_t[i] = j
        used_d.add(j)
    return used_t


def _score(pairs, key: str, items, same) -> dict:
    tp = fp = fn = ident = 0
    rel, mm, px = [], [], []
    frames = 0
    for truth, det in pairs:
        if truth is None or truth.get(key) is None:
            continue
        frames += 1
        T, D = items(truth), items(det or {})
        m = _match(T, D, same)
        matched_d = set(m.values())
        for i, t in enumerate(T):
            if not _scored(t):
                continue
            if i in m:
                d = D[m[i]]
                tp += 1
                dt, dd = _dist(t), _dist(d)
                rel.append(abs(dd - dt) / max(dt, 1.0))
                mm.append(math.hypot(d["robot"][0] - t["robot"][0], d["robot"][1] - t["robot"][1]))
                px.append(math.hypot(d["image"][0] - t["image"][0], d["image"][1] - t["image"][1]))
            else:
                fn += 1
        for j, d in enumerate(D):
            if j in matched_d or _dist(d) > MAX_RANGE_MM:
                continue
            fp += 1
            if key == "beacons" and any(_scored(t) and math.hypot(d["image"][0] - t["image"][0],
                                                                 d["image"][1] - t["image"][1]) <= MATCH_PX
                                        for t in T):
                ident += 1
    out = {"frames": frames, "true": tp + fn, "detected": tp + fp, "matched": tp, "false_positives": fp,
           "precision": tp / (tp + fp) if tp + fp else None, "recall": tp / (tp + fn) if tp + fn else None,
           "distance_error_median_rel": float(np.median(rel)) if rel else None,
           "distance_error_p90_rel": float(np.percentile(rel, 90)) if rel else None,
           "ground_error_median_mm": float(np.median(mm)) if mm else None,
           "image_error_median_px": float(np.median(px)) if px else None}
    if key == "beacons":
        out["identity_errors"] = ident
    return out


def _posts(d: dict) -> list:
    return [dict(p, color=g.get("color")) for g in d.get("goals") or [] for p in g.get("posts") or []]


def score_posts(pairs) -> dict:
    """Goal-post figures: true, detected, matched, false_positives, precision, recall,
    distance_error_median_rel (share of the true distance), distance_error_p90_rel,
    ground_error_median_mm, image_error_median_px."""
    return _score(pairs, "goals", _posts, lambda t, d: t.get("color") == d.get("color"))


def _face_rule(truth):
    """The truth under the post rule before issue 16's sixth session: a post is in view only where its
    front face's centre line is (`face_visible_fraction`; docs/synth.md), not where only the face's
    edge shows (from behind the goal line). Truth without the key is left as it is."""
    if truth is None or truth.get("goals") is None:
        return truth
    goals = [dict(g, posts=[dict(p, visible_fraction=p["face_visible_fraction"]) if "face_visible_fraction" in p else p
                            for p in g.get("posts") or [] if p.get("face_visible_fraction", 1.0) > 0])
             for g in truth["goals"]]
    return dict(truth, goals=goals)


def score_posts_face_rule(pairs) -> dict:
    """score_posts against the truth under the old in-view rule (the face's centre line alone), to
    compare with the front-end rule the truth now follows."""
    return score_posts([(_face_rule(t), d) for t, d in pairs])


def score_beacons(pairs) -> dict:
    """Beacon figures: those of score_posts and identity_errors."""
    return _score(pairs, "beacons", lambda d: list(d.get("beacons") or []),
                  lambda t, d: list(t.get("bands", [])) == list(d.get("bands", [])))


# The targets (issue 16): (figures key, figure) -> (target, "min" | "max").
TARGETS = {
    ("goal_posts", "precision"): (0.95, "min"), ("goal_posts", "recall"): (0.90, "min"),
    ("goal_posts", "distance_error_median_rel"): (0.08, "max"),
    ("beacons", "precision"): (0.95, "min"), ("beacons", "recall"): (0.90, "min"),
    ("beacons", "distance_error_median_rel"): (0.08, "max"),
}


def landmark_targets(figures: dict) -> dict:
    out = {}
    for (part, key), (target, kind) in TARGETS.items():
        v = (figures.get(part) or {}).get(key)
        met = None if v is None else (v >= target if kind == "min" else v <= target)
        out[f"{part}.{key}"] = {"value": v, "target": target, "kind": kind, "met": met}
    return out
