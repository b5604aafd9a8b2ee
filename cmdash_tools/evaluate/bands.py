"""Vision figures per range band, per robot body colour and per variation factor (issue 13).

`cmdash eval vision` prints every figure for the range bands 0-1.5 m and 1.5-3 m (lines, corners:
`score_lines_bands`), for robots within 1.2 m per body colour (`score_robots_by_body`), the false
robots nothing explains (shadows, background, people past the border: `false_robots`), recall
against distance (`recall_by_distance`, plotted in the report), and the same figures split by one
variation factor of the renderer (`by_factor`, docs/vision.md "Figures per variation factor").

All take `pairs`: one (truth, detections) pair of dicts per frame ("Truth and detections" schema
of docs/formats.md); distances are ground distances in the robot frame, mm.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from .perframe import per_frame
from .robots import IOU_THRESHOLD, NEAR_MM, _distance, box_iou, match_boxes, robots_frame_for, score_robots, sum_robots

RANGE_BANDS = ((0.0, 1500.0), (1500.0, 3000.0))
BODY_COLOURS = ("white", "black", "dark_grey", "silver")


def band_name(lo: float, hi: float) -> str:
    return f"{lo / 1000:g}-{hi / 1000:g}m"


def _ratio(a: int, b: int) -> float | None:
    return a / b if b else None


def by_body_frame_for(truth, det, near_mm: float = NEAR_MM, iou_threshold: float = IOU_THRESHOLD) -> dict | None:
    """One frame's part of score_robots_by_body: {body: (robots_frame_for record of that colour's robots
    and the detections kept for them, unmatched detections within near_mm overlapping one of them)};
    None when the truth has no "robots"."""
    if truth is None or truth.get("robots") is None:
        return None
    out = {}
    tr = list(truth["robots"])
    dr = list((det or {}).get("robots") or [])
    # Detections matched to robots of other colours are left out of a colour's figures.
    m = match_boxes([t["bbox"] for t in tr], [d["bbox"] for d in dr], iou_threshold)
    used = {j for _, j, _ in m}
    for body in BODY_COLOURS:
        mine = [t for t in tr if t.get("body", "white") == body]
        other = {j for i, j, _ in m if tr[i].get("body", "white") != body}
        keep = []
        extra_fp = 0
        for j, d in enumerate(dr):
            if j in other:
                continue
            if j not in used:
                # A false detection belongs to this colour only when it overlaps one of its robots.
                if not any(box_iou(d["bbox"], t["bbox"]) > 0.1 for t in mine):
                    continue
                if _distance(d) <= near_mm:
                    extra_fp += 1
            keep.append(d)
        out[body] = (robots_frame_for({"robots": mine}, {"robots": keep}, iou_threshold, near_mm), extra_fp)
    return out


@per_frame
def by_body_frame(truth, det) -> dict | None:
    return by_body_frame_for(truth, det)


def score_robots_by_body(pairs, near_mm: float = NEAR_MM, iou_threshold: float = IOU_THRESHOLD) -> dict:
    """Robot figures within `near_mm` (and beyond) for each body colour of the truth (`body`; a
    truth without it counts as white). Recall, team accuracy and distance error are over that
    colour's robots; precision counts that colour's matches against them plus the unmatched
    detections that overlap one of its robots (IoU > 0.1: a box badly fitted or split). Returns
    {body: {"within": score_robots band, "beyond": ..., "untruncated_within": ...,
    "overlapping_false_within": n}}."""
    if (near_mm, iou_threshold) == (NEAR_MM, IOU_THRESHOLD):
        frames = [by_body_frame(truth, det) for truth, det in pairs]
    else:
        frames = [by_body_frame_for(truth, det, near_mm, iou_threshold) for truth, det in pairs]
    frames = [f for f in frames if f is not None]
    out = {}
    for body in BODY_COLOURS:
        fig = sum_robots([f[body][0] for f in frames], iou_threshold, near_mm)
        # untruncated_within: the robots whose silhouette the image border does not cut, so that
        # their ground contact is in view and their truth distance is that of their feet.
        out[body] = {"within": fig["within"], "beyond": fig["beyond"],
                     "untruncated_within": fig["untruncated_within"],
                     "overlapping_false_within": sum(f[body][1] for f in frames)}
    return out


@per_frame
def false_robots_frame(truth, det, iou: float = 0.1) -> int | None:
    """A frame's detected robots overlapping no true robot (IoU <= iou); None when not labelled."""
    if truth is None or truth.get("robots") is None:
        return None
    tb = [t["bbox"] for t in truth["robots"]]
    return sum(1 for d in (det or {}).get("robots") or [] if not any(box_iou(d["bbox"], b) > iou for b in tb))


def false_robots(pairs, iou: float = 0.1) -> dict:
    """Detected robots that overlap no true robot (IoU <= `iou` with every one): shadows, the
    background, people past the border. {"frames", "false", "per_50_frames"}."""
    frames = nfalse = 0
    for truth, det in pairs:
        n = false_robots_frame(truth, det) if iou == 0.1 else false_robots_frame.__wrapped__(truth, det, iou)
        if n is None:
            continue
        frames += 1
        nfalse += n
    return {"frames": frames, "false": nfalse, "per_50_frames": 50.0 * nfalse / frames if frames else None}


def recall_by_distance(pairs, kind: str, step_mm: float = 250.0, max_mm: float = 3000.0,
                       score_frame=None) -> dict:
    """Recall of `kind` (robots: box IoU >= 0.5) in distance bins of `step_mm`: {"edges_mm",
    "truth", "found"}. For lines and corners `score_frame(truth, det)` returns
    [(distance_mm, found bool), ...] per truth item."""
    edges = np.arange(0.0, max_mm + step_mm, step_mm).tolist()
    n = [0] * (len(edges) - 1)
    f = [0] * (len(edges) - 1)
    for truth, det in pairs:
        if truth is None:
            continue
        if kind == "robots":
            items = robot_items(truth, det)
        else:
            items = score_frame(truth, det)
        for d, ok in items:
            # np.searchsorted(edges, d, side="right") - 1 without a NumPy call per item (NaN: past the end)
            k = bisect.bisect_right(edges, d) - 1
            if 0 <= k < len(n):
                n[k] += 1
                f[k] += int(ok)
    return {"edges_mm": edges, "truth": n, "found": f}


@per_frame
def robot_items(truth: dict, det: dict) -> list:
    """(distance mm, found) per true robot of a frame (for recall_by_distance)."""
    tr = truth.get("robots") or []
    dr = (det or {}).get("robots") or []
    got = {i for i, _, _ in match_boxes([t["bbox"] for t in tr], [d["bbox"] for d in dr])}
    return [(_distance(t), i in got) for i, t in enumerate(tr)]


def by_factor(pairs, frames_factors: list[dict], factor: str, edges, scorer) -> dict:
    """`scorer(pairs)` over the frames whose variation `factor` (set.json's synth.factors) falls in
    each bin [edges[k], edges[k + 1]): {"factor", "bins": [{"range", "frames", "figures"}]}."""
    bins = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = [p for p, fa in zip(pairs, frames_factors)
               if fa is not None and factor in fa and lo <= float(fa[factor]) < hi]
        bins.append({"range": [lo, hi], "frames": len(sel), "figures": scorer(sel) if sel else None})
    return {"factor": factor, "bins": bins}


def within(d: float, band: tuple[float, float]) -> bool:
    return band[0] <= d < band[1] if math.isfinite(d) else False


def _line_range(item: dict) -> float:
    from .vision import _range_of_segment, _seg

    return _range_of_segment(_seg(item, "robot")) if "robot" in item else float("nan")


def _corner_range(item: dict) -> float:
    return float(np.hypot(*item["robot"])) if "robot" in item else float("nan")


def bands_frame_for(truth: dict, det: dict, bands=RANGE_BANDS) -> dict:
    """One frame's part of score_lines_bands: {band name: {"lines": [true, matched, detected],
    "corners": [true, matched, detected, type right]}}."""
    from .vision import _line_counts, corner_counts, match_corners, match_lines

    acc = {band_name(*b): {"lines": [0, 0, 0], "corners": [0, 0, 0, 0]} for b in bands}

    def name_of(d):
        for b in bands:
            if within(d, b):
                return band_name(*b)
        return None

    det = det or {}
    T = truth.get("lines")
    if T is not None:
        D = det.get("lines", [])
        matches, used = match_lines(T, D)
        for j, tl in enumerate(T):
            k = name_of(_line_range(tl)) if _line_counts(tl) else None
            if k:
                acc[k]["lines"][0] += 1
                if j in matches:
                    acc[k]["lines"][1] += 1
                    acc[k]["lines"][2] += 1
        for i, dl in enumerate(D):
            if i not in used and _line_counts(dl):
                k = name_of(_line_range(dl))
                if k:
                    acc[k]["lines"][2] += 1
    T = truth.get("corners")
    if T is not None:
        D = det.get("corners", [])
        used_t, used_d = match_corners(T, D)
        for j, tc in enumerate(T):
            k = name_of(_corner_range(tc)) if corner_counts(tc) else None
            if k:
                acc[k]["corners"][0] += 1
                if j in used_t:
                    acc[k]["corners"][1] += 1
                    acc[k]["corners"][2] += 1
                    acc[k]["corners"][3] += int(D[used_t[j]]["type"] == tc["type"])
        for i, dc in enumerate(D):
            if i not in used_d and corner_counts(dc):
                k = name_of(_corner_range(dc))
                if k:
                    acc[k]["corners"][2] += 1
    return acc


@per_frame
def bands_frame(truth: dict, det: dict) -> dict:
    return bands_frame_for(truth, det)


def score_lines_bands(pairs, bands=RANGE_BANDS) -> dict:
    """Lines and corners per range band. A true item belongs to the band of its range (a line's:
    its nearest ground point); a detection to its match's band, an unmatched one to the band of its
    own range. {band name: {"lines": {true, matched, detected, recall, precision}, "corners":
    {..., type_accuracy}}}."""
    acc = {band_name(*b): {"lines": [0, 0, 0], "corners": [0, 0, 0, 0]} for b in bands}
    for truth, det in pairs:
        f = bands_frame(truth, det) if tuple(bands) == RANGE_BANDS else bands_frame_for(truth, det, bands)
        for k, a in f.items():
            for kind in ("lines", "corners"):
                acc[k][kind] = [x + y for x, y in zip(acc[k][kind], a[kind])]
    out = {}
    for k, a in acc.items():
        ln, co = a["lines"], a["corners"]
        out[k] = {"lines": {"true": ln[0], "matched": ln[1], "detected": ln[2], "recall": _ratio(ln[1], ln[0]),
                            "precision": _ratio(ln[1], ln[2])},
                  "corners": {"true": co[0], "matched": co[1], "detected": co[2], "recall": _ratio(co[1], co[0]),
                              "precision": _ratio(co[1], co[2]), "type_accuracy": _ratio(co[3], co[1])}}
    return out


@per_frame
def line_items(truth: dict, det: dict) -> list:
    """(range mm, found) per scored true line of a frame (for recall_by_distance)."""
    from .vision import _line_counts, match_lines

    T = truth.get("lines") or []
    matches, _ = match_lines(T, (det or {}).get("lines", []))
    return [(_line_range(t), j in matches) for j, t in enumerate(T) if _line_counts(t)]


@per_frame
def corner_items(truth: dict, det: dict) -> list:
    from .vision import corner_counts, match_corners

    T = truth.get("corners") or []
    used_t, _ = match_corners(T, (det or {}).get("corners", []))
    return [(_corner_range(t), j in used_t) for j, t in enumerate(T) if corner_counts(t)]


def band_figures(pairs, have_robots: bool = True) -> dict:
    """Everything `cmdash eval vision` adds for issue 13: lines/corners per range band, robots per
    body colour, false robots, recall against distance."""
    out = {"range_bands": score_lines_bands(pairs),
           "recall_by_distance": {"lines": recall_by_distance(pairs, "lines", score_frame=line_items),
                                  "corners": recall_by_distance(pairs, "corners", score_frame=corner_items)}}
    if have_robots:
        out["robots_by_body"] = score_robots_by_body(pairs)
        out["false_robots"] = false_robots(pairs)
        out["recall_by_distance"]["robots"] = recall_by_distance(pairs, "robots")
    return out


def plot_recall(rbd: dict):
    """An RGB image (matplotlib-free, OpenCV) of recall against distance per kind."""
    import cv2

    W, H, m = 640, 360, 50
    img = np.full((H, W, 3), 255, np.uint8)
    cols = {"lines": (200, 40, 40), "corners": (40, 140, 40), "robots": (40, 40, 200)}
    x0, x1, y0, y1 = m, W - 20, H - m, 20
    cv2.rectangle(img, (x0, y1), (x1, y0), (0, 0, 0), 1)
    emax = max(max(v["edges_mm"]) for v in rbd.values())
    for k in range(0, int(emax) + 1, 500):
        x = int(x0 + (x1 - x0) * k / emax)
        cv2.line(img, (x, y0), (x, y0 + 4), (0, 0, 0), 1)
        cv2.putText(img, f"{k / 1000:g}", (x - 8, y0 + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    for r in (0.0, 0.5, 0.85, 0.9, 1.0):
        y = int(y0 - (y0 - y1) * r)
        cv2.line(img, (x0 - 4, y), (x0, y), (0, 0, 0), 1)
        cv2.putText(img, f"{r:g}", (6, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    cv2.putText(img, "distance (m)", (W // 2 - 40, H - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1)
    for li, (kind, v) in enumerate(rbd.items()):
        e = v["edges_mm"]
        pts = []
        for k, (n, f) in enumerate(zip(v["truth"], v["found"])):
            if n >= 3:
                xm = 0.5 * (e[k] + e[k + 1])
                pts.append((int(x0 + (x1 - x0) * xm / emax), int(y0 - (y0 - y1) * f / n)))
        c = cols.get(kind, (0, 0, 0))
        for a, b in zip(pts[:-1], pts[1:]):
            cv2.line(img, a, b, c, 2)
        for p in pts:
            cv2.circle(img, p, 3, c, -1)
        cv2.putText(img, kind, (x1 - 90, y1 + 18 + 16 * li), cv2.FONT_HERSHEY_SIMPLEX, 0.45, c, 1)
    return img


# The factors docs/vision.md tabulates, each with its bins (the renderer's ranges, docs/synth.md).
FACTOR_BINS = {
    "gain": (0.6, 0.8, 0.95, 1.16),
    "shadow_depth": (0.3, 0.55, 0.81),
    "shadow_hard": (0, 0.5, 1.5),
    "paint_wear": (0.0, 0.25, 0.51),
    "line_width": (20.0, 23.5, 26.5, 30.01),
    "noise_y": (0.0, 3.0, 6.0, 8.0),
    "motion_px": (0.0, 0.01, 1.5, 3.01),
    "people": (0, 1, 3, 6),
}


def _summary(pairs, have_robots: bool) -> dict:
    b = score_lines_bands(pairs)
    near, far = b[band_name(*RANGE_BANDS[0])], b[band_name(*RANGE_BANDS[1])]
    out = {"lines_recall_near": near["lines"]["recall"], "lines_recall_far": far["lines"]["recall"],
           "lines_precision": _ratio(near["lines"]["matched"] + far["lines"]["matched"],
                                     near["lines"]["detected"] + far["lines"]["detected"]),
           "corners_recall_near": near["corners"]["recall"], "corners_recall_far": far["corners"]["recall"]}
    if have_robots:
        r = score_robots(pairs)["within"]
        out.update({"robots_recall_within": r["recall"], "robots_precision_within": r["precision"],
                    "false_robots_per_50": false_robots(pairs)["per_50_frames"]})
    return out


def factor_figures(pairs, factors: list, have_robots: bool = True) -> dict:
    """The summary figures (_summary's) split by each variation factor of FACTOR_BINS: by_factor with
    _summary as the scorer, from one row of counts per frame (_summary_counts, from the frame's records)
    summed over each bin's frames. The counts are integers, so the figures are those of by_factor."""
    width = len(_COUNT_COLUMNS) if have_robots else _LINE_COLUMNS
    counts = np.array([_summary_counts(t, d, have_robots) for t, d in pairs], dtype=np.int64).reshape(-1, width)
    out = {}
    for name, edges in FACTOR_BINS.items():
        v = np.array([float(fa[name]) if fa is not None and name in fa else math.nan for fa in factors], float)
        bins = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (lo <= v) & (v < hi)          # a frame without the factor (NaN) is in no bin
            n = int(sel.sum())
            total = [int(x) for x in counts[sel].sum(axis=0)]
            bins.append({"range": [lo, hi], "frames": n, "figures": _summary_of(total, have_robots) if n else None})
        out[name] = {"factor": name, "bins": bins}
    return out


# One frame's row of counts for _summary (factor_figures): the lines and corners of each range band,
# then the robots within NEAR_MM and the false robots.
_COUNT_COLUMNS = ("near_lines_true", "near_lines_matched", "near_lines_detected", "far_lines_true",
                  "far_lines_matched", "far_lines_detected", "near_corners_true", "near_corners_matched",
                  "far_corners_true", "far_corners_matched",
                  "robots_truth_within", "robots_tp_within", "robots_fp_within", "robots_labelled", "false_robots")
_LINE_COLUMNS = 10


def _summary_counts(truth, det, have_robots: bool) -> tuple:
    b = bands_frame(truth, det)
    near, far = b[band_name(*RANGE_BANDS[0])], b[band_name(*RANGE_BANDS[1])]
    row = (*near["lines"], *far["lines"], *near["corners"][:2], *far["corners"][:2])
    if not have_robots:
        return row
    from .robots import robots_frame

    r = robots_frame(truth, det)
    w = r["within"] if r is not None else {"truth": 0, "tp": 0, "fp": 0}
    nf = false_robots_frame(truth, det)
    return row + (w["truth"], w["tp"], w["fp"], int(nf is not None), nf or 0)


def _summary_of(c: list, have_robots: bool) -> dict:
    """_summary's figures from the sum of the frames' _summary_counts rows."""
    out = {"lines_recall_near": _ratio(c[1], c[0]), "lines_recall_far": _ratio(c[4], c[3]),
           "lines_precision": _ratio(c[1] + c[4], c[2] + c[5]),
           "corners_recall_near": _ratio(c[7], c[6]), "corners_recall_far": _ratio(c[9], c[8])}
    if have_robots:
        out.update({"robots_recall_within": _ratio(c[11], c[10]), "robots_precision_within": _ratio(c[11], c[11] + c[12]),
                    "false_robots_per_50": 50.0 * c[14] / c[13] if c[13] else None})
    return out


def _f(v) -> str:
    return "n/a" if v is None else (f"{v:.3f}" if isinstance(v, float) else str(v))


def print_lines(figures: dict) -> list[str]:
    """The human summary's lines for the figures band_figures added."""
    out = []
    for name, b in (figures.get("range_bands") or {}).items():
        ln, co = b["lines"], b["corners"]
        out.append(f"  {name}: lines recall {_f(ln['recall'])} precision {_f(ln['precision'])} ({ln['true']} true); "
                   f"corners recall {_f(co['recall'])} precision {_f(co['precision'])} type {_f(co['type_accuracy'])} "
                   f"({co['true']} true)")
    for body, b in (figures.get("robots_by_body") or {}).items():
        w = b["within"]
        out.append(f"  robots {body} within 1.2 m: recall {_f(w['recall'])} precision {_f(w['precision'])} "
                   f"team {_f(w['team_accuracy'])} distance error {_f(w['distance_error_median_rel'])} "
                   f"({w['truth']} true); beyond: recall {_f(b['beyond']['recall'])} ({b['beyond']['truth']} true)")
    fr = figures.get("false_robots")
    if fr:
        out.append(f"  false robots overlapping no robot: {fr['false']} in {fr['frames']} frames "
                   f"({_f(fr['per_50_frames'])} per 50 frames)")
    return out


def write_band_report(rep, figures: dict) -> None:
    """The report's sections for the figures band_figures added: tables and the recall plot."""
    if "range_bands" in figures:
        rep.heading("Per range band")
        rows = []
        for name, b in figures["range_bands"].items():
            for kind in ("lines", "corners"):
                d = b[kind]
                rows.append([name, kind, d["true"], _f(d["recall"]), _f(d["precision"]), _f(d.get("type_accuracy"))])
        rep.table(["band", "kind", "true", "recall", "precision", "type"], rows)
    if "robots_by_body" in figures:
        rows = [[body, b["within"]["truth"], _f(b["within"]["recall"]), _f(b["within"]["precision"]),
                 _f(b["within"]["team_accuracy"]), _f(b["within"]["distance_error_median_rel"]),
                 b["beyond"]["truth"], _f(b["beyond"]["recall"])] for body, b in figures["robots_by_body"].items()]
        rep.table(["body", "true within 1.2 m", "recall", "precision", "team", "distance error", "true beyond",
                   "recall beyond"], rows, "Robots per body colour")
    if "recall_by_distance" in figures:
        rep.image(plot_recall(figures["recall_by_distance"]), "recall_by_distance.png", "Recall against distance")
    if "by_factor" in figures:
        rows = []
        for name, fct in figures["by_factor"].items():
            for b in fct["bins"]:
                f = b["figures"] or {}
                rows.append([name, f"{b['range'][0]:g}-{b['range'][1]:g}", b["frames"]]
                            + [_f(f.get(k)) for k in ("lines_recall_near", "lines_recall_far", "lines_precision",
                                                      "corners_recall_near", "corners_recall_far",
                                                      "robots_recall_within", "robots_precision_within")])
        rep.table(["factor", "range", "frames", "lines <1.5", "lines 1.5-3", "lines prec.", "corners <1.5",
                   "corners 1.5-3", "robots rec.", "robots prec."], rows, "Figures per variation factor")
