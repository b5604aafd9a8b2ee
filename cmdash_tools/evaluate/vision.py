"""Scoring the onboard detectors against a set's truth, and the driver behind `cmdash eval vision`.

The rules (docs/vision.md, "Scoring"):

- Lines. A detected line matches a true one when their directions differ by under 5 degrees, both
  detected endpoints lie within 4 px of the true line (perpendicular distance to the line through
  the true segment), and their extents along the true line overlap by at least half the shorter one.
  Matching is one-to-one, best (smallest mean endpoint distance) first. Truth lines count when they
  are at least 8 px long in the image and come within 3 m of the robot (the nearest point of the
  segment on the ground); a detection that matches a truth line outside that range, or is itself
  shorter than 8 px or farther than 3 m, is neither a hit nor a false positive.
  Endpoint error: the mean perpendicular distance (px) of a match's two detected endpoints to the true
  line; orientation error: the angle between them (deg); robot-frame error: the same perpendicular
  distance on the ground (mm). The along-line end error is reported beside it.
- Corners match within 6 px in the image, one-to-one, nearest first, whatever their type; they count
  within the same 3 m. Type accuracy is over matches. Robot-frame error is the ground distance
  between matched corners (mm), and that over the true corner's range for true corners within 1.5 m.
- The centre circle is found in a frame when a detection lies within 8 px of the true centre's pixel.
  Found rate over frames whose truth has the circle within 1.5 m; false rate over frames whose truth
  has no circle.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .perframe import per_frame

LINE_ANGLE_DEG = 5.0
LINE_ENDPOINT_PX = 4.0
LINE_OVERLAP = 0.5
LINE_MIN_PX = 8.0
LINE_MAX_RANGE_MM = 3000.0
CORNER_PX = 6.0
CORNER_MAX_RANGE_MM = 3000.0
CORNER_ROBOT_RANGE_MM = 1500.0
CIRCLE_PX = 8.0
CIRCLE_RANGE_MM = 1500.0


# ---------------------------------------------------------------- geometry
def _seg(item, key="image") -> np.ndarray:
    return np.asarray(item[key], float).reshape(2, 2)


def _seg_len(s: np.ndarray) -> float:
    return float(np.hypot(*(s[1] - s[0])))


def _perp(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Distances of points (N, 2) to the infinite line through seg."""
    d = seg[1] - seg[0]
    L = max(float(np.hypot(*d)), 1e-12)
    n = np.array([-d[1], d[0]]) / L
    return np.abs((np.atleast_2d(points) - seg[0]) @ n)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two undirected segments, degrees in [0, 90]."""
    da, db = a[1] - a[0], b[1] - b[0]
    c = abs(float(da @ db)) / max(float(np.hypot(*da) * np.hypot(*db)), 1e-12)
    return math.degrees(math.acos(min(1.0, c)))


def _overlap(det: np.ndarray, tru: np.ndarray) -> float:
    """Length of the overlap of det and tru along tru's direction (px)."""
    d = tru[1] - tru[0]
    L = max(float(np.hypot(*d)), 1e-12)
    t = d / L
    a = sorted([0.0, L])
    b = sorted(float((p - tru[0]) @ t) for p in det)
    return max(0.0, min(a[1], b[1]) - max(a[0], b[0]))


def _range_of_segment(robot_seg: np.ndarray) -> float:
    """Distance (mm) from the robot-frame origin to the nearest point of a ground segment."""
    a, b = robot_seg
    d = b - a
    L2 = float(d @ d)
    t = 0.0 if L2 < 1e-12 else float(np.clip(-(a @ d) / L2, 0.0, 1.0))
    return float(np.hypot(*(a + t * d)))


def line_match(det: dict, tru: dict) -> dict | None:
    """The figures of a detected/true line pair when they match by the rules, else None."""
    ds, ts = _seg(det), _seg(tru)
    ang = _angle_deg(ds, ts)
    if ang >= LINE_ANGLE_DEG:
        return None
    perp = _perp(ds, ts)
    if perp.max() > LINE_ENDPOINT_PX:
        return None
    ov = _overlap(ds, ts)
    if ov < LINE_OVERLAP * min(_seg_len(ds), _seg_len(ts)):
        return None
    return {"angle_deg": ang, "endpoint_px": float(perp.mean())}


def _line_counts(item: dict) -> bool:
    """Whether a line (true or detected) is in the scored range: >= 8 px long and within 3 m."""
    if _seg_len(_seg(item)) < LINE_MIN_PX:
        return False
    if "robot" not in item:
        return False
    return _range_of_segment(_seg(item, "robot")) <= LINE_MAX_RANGE_MM


def _along_end_error(ds: np.ndarray, ts: np.ndarray) -> float:
    """Mean distance along the true line between each detected end and the true end nearest it."""
    d = ts[1] - ts[0]
    L = max(float(np.hypot(*d)), 1e-12)
    t = d / L
    s = sorted(float((p - ts[0]) @ t) for p in ds)
    return 0.5 * (abs(s[0]) + abs(s[1] - L))


@dataclass
class _Acc:
    tp: int = 0
    fp: int = 0
    fn: int = 0


def _once_per_frame(match):
    """`match(T, D)` computed once per pair of lists: the report scores the same frames many times over
    (all frames, each range band, each bin of each variation factor), and matching is most of that work.
    Keyed by the lists' identity; the cache holds the lists themselves, so an id is never reused while
    its entry lives, and the result is only read by the scorers."""
    cache: dict = {}

    @functools.wraps(match)
    def wrapper(T: list, D: list):
        hit = cache.get((id(T), id(D)))
        if hit is not None and hit[0] is T and hit[1] is D:
            return hit[2]
        if len(cache) >= 100_000:
            cache.clear()
        result = match(T, D)
        cache[(id(T), id(D))] = (T, D, result)
        return result

    wrapper.cache_clear = cache.clear
    return wrapper


@_once_per_frame
def match_lines(T: list, D: list) -> tuple[dict, set]:
    """One frame's true lines T and detected lines D matched one to one, best first:
    ({true index: (detected index, line_match figures)}, detected indices used)."""
    cand = []
    for i, dl in enumerate(D):
        if not _line_counts(dl):
            continue  # neither a hit nor a false positive, so it takes no true line from one
        for j, tl in enumerate(T):
            m = line_match(dl, tl)
            if m is not None:
                cand.append((m["endpoint_px"] + 0.05 * m["angle_deg"], i, j, m))
    cand.sort(key=lambda c: c[0])
    used_d, used_t, matches = set(), set(), {}
    for _, i, j, m in cand:
        if i in used_d or j in used_t:
            continue
        used_d.add(i)
        used_t.add(j)
        matches[j] = (i, m)
    return matches, used_d


@per_frame
def lines_frame(truth: dict, det: dict) -> dict | None:
    """One frame's line scoring (perframe.py): its hits, misses and false positives and the error values
    of its matches, in truth order; None when the truth has no "lines" (not labelled for them)."""
    T = truth.get("lines")
    if T is None:
        return None
    D = det.get("lines", [])
    matches, used_d = match_lines(T, D)
    r = {"tp": 0, "fp": 0, "fn": 0, "ends": [], "angles": [], "along": [], "robot_err": [], "robot_rel": []}
    for j, tl in enumerate(T):
        if not _line_counts(tl):
            continue
        if j in matches:
            i, m = matches[j]
            r["tp"] += 1
            r["ends"].append(m["endpoint_px"])
            r["angles"].append(m["angle_deg"])
            ds, ts = _seg(D[i]), _seg(tl)
            r["along"].append(_along_end_error(ds, ts))
            if "robot" in D[i] and "robot" in tl:
                e = float(_perp(_seg(D[i], "robot"), _seg(tl, "robot")).mean())
                r["robot_err"].append(e)
                r["robot_rel"].append(e / max(_range_of_segment(_seg(tl, "robot")), 1.0))
        else:
            r["fn"] += 1
    for i, dl in enumerate(D):
        if i not in used_d and _line_counts(dl):
            r["fp"] += 1
    return r


def score_lines(pairs: list[tuple[dict, dict]]) -> dict:
    """Line figures over frames: pairs of (truth, detections) dicts, each with a "lines" list."""
    acc = _Acc()
    ends, along, angles, robot_err, robot_rel = [], [], [], [], []
    frames = []
    for truth, det in pairs:
        r = lines_frame(truth, det)
        if r is None:
            continue
        ends += r["ends"]
        angles += r["angles"]
        along += r["along"]
        robot_err += r["robot_err"]
        robot_rel += r["robot_rel"]
        acc.tp += r["tp"]
        acc.fp += r["fp"]
        acc.fn += r["fn"]
        frames.append({"tp": r["tp"], "fp": r["fp"], "fn": r["fn"]})
    return {
        "true": acc.tp + acc.fn, "detected": acc.tp + acc.fp, "matched": acc.tp,
        "precision": _ratio(acc.tp, acc.tp + acc.fp), "recall": _ratio(acc.tp, acc.tp + acc.fn),
        "endpoint_error_px": _mean(ends), "endpoint_error_px_p90": _pct(ends, 90),
        "orientation_error_deg": _mean(angles), "orientation_error_deg_p90": _pct(angles, 90),
        "end_along_error_px_median": _pct(along, 50),
        "robot_error_mm": _mean(robot_err), "robot_error_rel": _mean(robot_rel),
        "per_frame": frames,
    }


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def corner_counts(c: dict) -> bool:
    """Whether a corner (true or detected) is in the scored range (within 3 m)."""
    return "robot" in c and float(np.hypot(*c["robot"])) <= CORNER_MAX_RANGE_MM


@_once_per_frame
def match_corners(T: list, D: list) -> tuple[dict, set]:
    """One frame's true and detected corners matched one to one by image distance (<= CORNER_PX),
    nearest first: ({true index: detected index}, detected indices used)."""
    cand = []
    for i, dc in enumerate(D):
        for j, tc in enumerate(T):
            dist = float(np.hypot(*(np.asarray(dc["image"], float) - np.asarray(tc["image"], float))))
            if dist <= CORNER_PX:
                cand.append((dist, i, j))
    cand.sort()
    used_d, used_t = set(), {}
    for dist, i, j in cand:
        if i in used_d or j in used_t:
            continue
        used_d.add(i)
        used_t[j] = i
    return used_t, used_d


@per_frame
def corners_frame(truth: dict, det: dict) -> dict | None:
    """One frame's corner scoring (perframe.py): counts, the (true type, detected type) of each match in
    truth order, and the error values; None when the truth has no "corners"."""
    T = truth.get("corners")
    if T is None:
        return None
    D = det.get("corners", [])
    used_t, used_d = match_corners(T, D)
    r = {"tp": 0, "fp": 0, "fn": 0, "type_ok": 0, "types": [], "rel": [], "rel_all": [], "heading": [],
         "abs_mm": []}
    for j, tc in enumerate(T):
        if not corner_counts(tc):
            continue
        if j not in used_t:
            r["fn"] += 1
            continue
        dc = D[used_t[j]]
        r["tp"] += 1
        r["types"].append((tc["type"], dc["type"]))
        if dc["type"] == tc["type"]:
            r["type_ok"] += 1
            if "heading" in dc and "heading" in tc:
                h = _wrap(float(dc["heading"]) - float(tc["heading"]))
                if tc["type"] == "X":  # an X's heading is a direction modulo pi
                    h = (h + math.pi / 2) % math.pi - math.pi / 2
                r["heading"].append(abs(math.degrees(h)))
        if "robot" in dc:
            rng = float(np.hypot(*tc["robot"]))
            e = float(np.hypot(*(np.asarray(dc["robot"], float) - np.asarray(tc["robot"], float))))
            r["rel_all"].append(e / max(rng, 1.0))
            r["abs_mm"].append(e)
            if rng <= CORNER_ROBOT_RANGE_MM:
                r["rel"].append(e / max(rng, 1.0))
    for i, dc in enumerate(D):
        if i not in used_d and corner_counts(dc):
            r["fp"] += 1
    return r


def score_corners(pairs: list[tuple[dict, dict]]) -> dict:
    """Corner figures over frames: pairs of (truth, detections) dicts, each with a "corners" list."""
    tp = fp = fn = 0
    type_ok = 0
    rel, rel_all, heading, abs_mm = [], [], [], []
    confusion: dict[str, dict[str, int]] = {}
    for truth, det in pairs:
        r = corners_frame(truth, det)
        if r is None:
            continue
        tp += r["tp"]
        fp += r["fp"]
        fn += r["fn"]
        type_ok += r["type_ok"]
        for true_type, det_type in r["types"]:
            row = confusion.setdefault(true_type, {})
            row[det_type] = row.get(det_type, 0) + 1
        rel += r["rel"]
        rel_all += r["rel_all"]
        heading += r["heading"]
        abs_mm += r["abs_mm"]
    return {
        "true": tp + fn, "detected": tp + fp, "matched": tp,
        "precision": _ratio(tp, tp + fp), "recall": _ratio(tp, tp + fn),
        "type_accuracy": _ratio(type_ok, tp), "type_confusion": confusion,
        "robot_error_rel_within_1500": _mean(rel), "robot_error_rel_within_1500_p90": _pct(rel, 90),
        "robot_error_rel_within_1500_n": len(rel), "robot_error_rel_all": _mean(rel_all),
        "robot_error_mm": _mean(abs_mm),
        "heading_error_deg": _mean(heading),
    }


def score_circle(pairs: list[tuple[dict, dict]]) -> dict:
    """Centre-circle figures over frames: pairs of (truth, detections) with "center_circle" entries."""
    vis = found = absent = false = misplaced = 0
    pos_err, robot_err, heading_err = [], [], []
    for truth, det in pairs:
        if "center_circle" not in truth:
            continue
        tc, dc = truth["center_circle"], det.get("center_circle")
        if tc is None:
            absent += 1
            false += dc is not None
            continue
        near = "robot" in tc and float(np.hypot(*tc["robot"])) <= CIRCLE_RANGE_MM
        hit = False
        if dc is not None:
            e = float(np.hypot(*(np.asarray(dc["image"], float) - np.asarray(tc["image"], float))))
            hit = e <= CIRCLE_PX
            if not hit:
                misplaced += 1
            elif near:
                pos_err.append(e)
                if "robot" in dc:
                    robot_err.append(float(np.hypot(*(np.asarray(dc["robot"], float) -
                                                      np.asarray(tc["robot"], float)))))
                if "heading" in dc and "heading" in tc:
                    h = (float(dc["heading"]) - float(tc["heading"]) + math.pi / 2) % math.pi - math.pi / 2
                    heading_err.append(abs(math.degrees(h)))
        if near:
            vis += 1
            found += hit
    return {
        "frames_visible_within_1500": vis, "found": found, "found_rate": _ratio(found, vis),
        "frames_without": absent, "false_detections": false, "false_rate": _ratio(false, absent),
        "misplaced": misplaced, "image_error_px": _mean(pos_err), "robot_error_mm": _mean(robot_err),
        "heading_error_deg": _mean(heading_err),
    }


def _ratio(a: int, b: int) -> float | None:
    return None if b == 0 else a / b


def _mean(x) -> float | None:
    return None if not x else float(np.mean(x))


def _pct(x, q) -> float | None:
    return None if not x else float(np.percentile(x, q))


# ---------------------------------------------------------------- the `cmdash eval vision` driver
# The targets (docs/vision.md): figure -> (target, "min" or "max").
TARGETS = {
    ("lines", "precision"): (0.95, "min"), ("lines", "recall"): (0.90, "min"),
    ("lines", "endpoint_error_px"): (1.5, "max"), ("lines", "orientation_error_deg"): (2.0, "max"),
    ("corners", "precision"): (0.90, "min"), ("corners", "recall"): (0.80, "min"),
    ("corners", "type_accuracy"): (0.90, "min"), ("corners", "robot_error_rel_within_1500"): (0.05, "max"),
    ("center_circle", "found_rate"): (0.80, "min"), ("center_circle", "false_rate"): (0.02, "max"),
}
WIDTH_BANDS = ((0.0, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 3.0), (3.0, 5.0), (5.0, float("inf")))
BASELINES = ("lsd", "contours")


def lines_by_width(pairs: list[tuple[dict, dict]]) -> list[dict]:
    """Recall of the scored truth lines by their widest image width (truth's `width_px`, when given)."""
    rows = {b: [0, 0] for b in WIDTH_BANDS}
    for truth, det in pairs:
        for w, hit in widths_frame(truth, det):
            for b in WIDTH_BANDS:
                if b[0] <= w < b[1]:
                    rows[b][0] += 1
                    rows[b][1] += hit
    return [{"width_px": f"{lo:g}-{hi:g}" if hi != float("inf") else f">={lo:g}", "true": n,
             "recall": _ratio(k, n)} for (lo, hi), (n, k) in rows.items()]


@per_frame
def widths_frame(truth: dict, det: dict) -> list:
    """(widest image width px, matched by any detection) of each scored truth line that gives `width_px`."""
    out = []
    for tl in truth.get("lines") or []:
        if not _line_counts(tl) or "width_px" not in tl:
            continue
        w = max(float(x) for x in tl["width_px"])
        out.append((w, any(line_match(dl, tl) is not None for dl in det.get("lines", []))))
    return out


def targets_report(figures: dict) -> dict:
    out = {}
    for (part, key), (target, kind) in TARGETS.items():
        v = figures.get(part, {}).get(key)
        met = None if v is None else (v >= target if kind == "min" else v <= target)
        out[f"{part}.{key}"] = {"value": v, "target": target, "kind": kind, "met": met}
    return out


def _color(c):
    return tuple(int(x) for x in c)


def overlay(frame_yuv: np.ndarray, truth: dict, det: dict, baseline: dict | None = None, scale: int = 3,
            baseline_name: str = "baseline") -> np.ndarray:
    """RGB drawing of a frame with the truth (green), our detections (red) and a baseline's (blue), and
    a key strip below the frame."""
    import cv2

    from .report import yuv_to_rgb

    img = np.repeat(np.repeat(yuv_to_rgb(frame_yuv), scale, 0), scale, 1)
    img = np.ascontiguousarray((img.astype(np.float32) * 0.7).astype(np.uint8))

    def P(p):
        return (int(round((p[0] + 0.5) * scale - 0.5)), int(round((p[1] + 0.5) * scale - 0.5)))

    def draw(d, col, thick, mark):
        for ln in d.get("lines", []):
            cv2.line(img, P(ln["image"][0]), P(ln["image"][1]), col, thick, cv2.LINE_AA)
        for c in d.get("corners", []):
            cv2.circle(img, P(c["image"]), 3 * scale if mark else 2 * scale, col, 1, cv2.LINE_AA)
            cv2.putText(img, c["type"], (P(c["image"])[0] + 2 * scale, P(c["image"])[1] - 2 * scale),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.35, col, 1, cv2.LINE_AA)
        cc = d.get("center_circle")
        if cc:
            cv2.drawMarker(img, P(cc["image"]), col, cv2.MARKER_CROSS if mark else cv2.MARKER_TILTED_CROSS,
                           6 * scale, 1)
        for r in d.get("robots", []):
            b = r["bbox"]
            cv2.rectangle(img, P((b[0] - 0.5, b[1] - 0.5)), P((b[2] + 0.5, b[3] + 0.5)), col, 1)
        if d.get("ball"):
            cv2.circle(img, P(d["ball"]["image"]), max(2, int(d["ball"]["radius_px"] * scale)), col, 1)
        for g in d.get("goals") or []:
            for p in g.get("posts") or []:
                cv2.drawMarker(img, P(p["image"]), col, cv2.MARKER_TRIANGLE_UP, 5 * scale, 1)
        for b in d.get("beacons") or []:
            cv2.drawMarker(img, P(b["image"]), col, cv2.MARKER_DIAMOND, 5 * scale, 1)
            cv2.putText(img, "".join(c[0] for c in b.get("bands", [])), (P(b["image"])[0] + 3 * scale, P(b["image"])[1]),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.35, col, 1, cv2.LINE_AA)

    keys = [("truth", TRUTH_RGB)] + ([(baseline_name, BASELINE_RGB)] if baseline is not None else []) + [("ours", OURS_RGB)]
    draw(truth, _color(TRUTH_RGB), 1, True)
    if baseline is not None:
        draw(baseline, _color(BASELINE_RGB), 1, False)
    draw(det, _color(OURS_RGB), 1, False)
    return np.concatenate([img, _overlay_key(keys, img.shape[1])], axis=0)


# The overlay's colours (RGB), keyed in the strip under every overlay.
TRUTH_RGB, OURS_RGB, BASELINE_RGB = (60, 230, 60), (255, 30, 30), (70, 140, 255)


def _overlay_key(keys: list[tuple[str, tuple]], width: int) -> np.ndarray:
    """The key of an overlay: who draws in which colour, and what each mark means."""
    import cv2

    from .report import LABEL_PX, _put_text

    strip = np.full((2 * LABEL_PX + 4, width, 3), 30, np.uint8)
    x = 6
    for name, rgb in keys:
        cv2.line(strip, (x, 14), (x + 22, 14), _color(rgb), 2, cv2.LINE_AA)
        _put_text(strip, name, x + 28, 19)
        x += 40 + cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)[0][0]
    _put_text(strip, "line: field line   L/T/X: corner   +: centre circle   box: robot   ring: ball",
              6, LABEL_PX + 19, (200, 200, 200))
    return strip


def _pick_samples(imageset, n: int) -> list[int]:
    """Frames to draw: the richest in truth first (lines, corners, a circle), spread over the set."""
    def richness(i):
        t = imageset.frames[i].truth or {}
        try:
            return (len(t.get("lines") or []) + 2 * len(t.get("corners") or []) + 3 * (t.get("center_circle") is not None)
                    + 3 * len(t.get("beacons") or []) + 3 * sum(len(g.get("posts") or []) for g in t.get("goals") or []))
        except (AttributeError, TypeError):
            return 0     # a truth that breaks the schema: its frame's check (check_frame) names the key

    order = sorted(range(len(imageset)), key=lambda i: (-richness(i), i))
    return sorted(order[:n])


def _strip(d: dict) -> dict:
    return {k: v for k, v in d.items() if k != "per_frame"}


def _eval_init(set_path, tables, masks, line_params, baselines, draw_ids):
    """A worker's state for `eval vision` (cmdash_tools.parallel): the set's index, its own FrameSource."""
    from ..detect.frame import FrameSource
    from ..io.imageset import load_imageset

    # The caller checked the header; each frame's entry is checked where it is detected (_eval_work).
    imageset = load_imageset(set_path, validate=False)
    return imageset, FrameSource(imageset, tables=tables, masks=masks), line_params, baselines, draw_ids


def _eval_work(state, i: int) -> tuple:
    """Frame i: (detections, line stage s, LSD baseline's detections or None, its s, the contours baseline's
    robots or None, the overlay drawing or None, landmark stage s, the scoring records of the frame's
    detections, of its LSD baseline's and of its contours baseline's (perframe.py; None without them))."""
    import time

    from ..detect.frame import detect_lines, detect_robots, robot_boxes
    from ..detect.landmarks import detect_landmarks

    from .perframe import frame_records

    imageset, src, line_params, baselines, draw_ids = state
    imageset.check_frame(i)     # the caller checked set.json's header only: the frame's entry is checked here
    truth = imageset.frames[i].truth or {}
    cm = src.classmap(i)
    cam = imageset.camera(i)
    rb = detect_robots(cm, cam, src.classes)
    boxes = robot_boxes(rb)
    yuv = src.frame(i)
    t0 = time.perf_counter()
    det = detect_lines(cm, cam, src.classes, params=line_params, occluders=boxes, frame=yuv)
    dt = time.perf_counter() - t0
    det.update(rb)
    t0 = time.perf_counter()
    det.update(detect_landmarks(cm, cam, src.classes))
    dt_landmarks = time.perf_counter() - t0
    base = robot_base = None
    dt_base = 0.0
    if "lsd" in baselines:
        from ..detect.baseline_lsd import detect_lines_lsd

        t0 = time.perf_counter()
        base = detect_lines_lsd(yuv, cm, cam, src.classes, params=line_params, occluders=boxes)
        dt_base = time.perf_counter() - t0
    if "contours" in baselines:
        from ..detect.baseline_contours import detect_robots_contours

        robot_base = detect_robots_contours(cm, cam, src.classes)
    drawing = overlay(yuv, truth, det, base) if i in draw_ids else None
    records = tuple(None if d is None else frame_records(truth, d) for d in (det, base, robot_base))
    return det, dt, base, dt_base, robot_base, drawing, dt_landmarks, records


def evaluate_vision(set_path, out_dir, tables=None, masks: bool = False, baselines: tuple = (), samples: int = 6,
                    force: bool = False, line_params: dict | None = None, progress=None,
                    detections=None, workers: int | None = 1, dask: str | None = None) -> dict:
    """Detect on every frame of a labelled field set and score against its truth.

    Writes REPORT_DIR atomically: index.html (figures, targets, overlays), report.json (the figures),
    detections.json (cmdash-detections/1) and overlay PNGs. Returns the figures (see docs/vision.md).
    `baselines`: any of "lsd" (lines and corners by OpenCV's LSD + the same pairing) and "contours"
    (robots by OpenCV contours), scored by the same rules and timed in the same run.
    `detections`: a cmdash-detections/1 file (any detector's) to score instead of running the core.
    `workers` / `dask`: how the frames are spread (cmdash_tools.parallel); the figures and files do not depend
    on it, but for the timings under "speed".
    """
    import contextlib
    import time

    from ..detect.frame import (DETECTIONS_FORMAT, FrameSource, _check_posed, detect_lines, detect_robots,
                                robot_boxes, robots_available)
    from . import perframe
    from .landmarks import landmark_targets, score_beacons, score_posts
    from ..errors import DataError
    from ..io.atomic import atomic_dir, write_json
    from ..io.imageset import load_imageset
    from .report import Report, contact_sheet

    for b in baselines:
        if b not in BASELINES:
            raise ValueError(f"unknown baseline {b!r}")
    from ..parallel import map_frames

    # The worker processes start (and import) while this process reads set.json; the frames and init's
    # args follow once it is read (FrameResults.given). Leaving the block stops them, whatever happened.
    pool = map_frames(None, _eval_init, None, _eval_work, workers, dask).start() if detections is None else None
    with pool if pool is not None else contextlib.nullcontext():
        # Each frame's entry (its schema, pose and truth items) is checked where the frame is detected
        # (_eval_work), so reading a large set here is the JSON parse and its header.
        imageset = load_imageset(set_path, validate="frames-later")
        _check_posed(imageset)
        if not any(f.truth is not None for f in imageset.frames):
            raise DataError(imageset.json_path, "no frame has truth to score against")
        given = None
        if detections is not None:
            from ..io.detections import read_detections

            given = read_detections(detections)
            missing = [f.id for f in imageset.frames if f.id not in given]
            if missing:
                raise DataError(detections, f"has no detections for frame {missing[0]} of {imageset.json_path}")
            if baselines:
                raise ValueError("baselines need --tables or --masks")
        src = None if given is not None else FrameSource(imageset, tables=tables, masks=masks)
        have_robots = robots_available()
        pairs, base_pairs, robot_base_pairs, doc_frames = [], [], [], []
        t_ours = t_base = t_landmarks = 0.0
        draw_ids = set(_pick_samples(imageset, samples))
        drawings = []
        if given is not None:
            it = range(len(imageset))
            bar = progress(it) if progress else contextlib.nullcontext(it)
            with bar as frames_iter:
                for i in frames_iter:
                    imageset.check_frame(i)
                    fr = imageset.frames[i]
                    truth = fr.truth or {}
                    det = given[fr.id]
                    pairs.append((truth, det))
                    doc_frames.append({"id": fr.id, "detections": det})
                    if i in draw_ids:
                        drawings.append((fr.id, overlay(imageset.read_image(i), truth, det, None)))
        else:
            results = pool.given(len(imageset), (str(set_path), None if tables is None else str(tables), masks,
                                                 line_params, tuple(baselines), frozenset(draw_ids)))
            bar = progress(results) if progress else contextlib.nullcontext(results)
            with results, bar as frames_iter:
                for i, (det, dt, base, dt_base, robot_base, drawing, dt_landmarks, records) in frames_iter:
                    fr = imageset.frames[i]
                    truth = fr.truth or {}
                    # The frame was scored where it was detected: the figures below only add up its records.
                    for d, rec in zip((det, base, robot_base), records):
                        if rec is not None:
                            perframe.seed(truth, d, rec)
                    t_ours += dt
                    t_landmarks += dt_landmarks
                    pairs.append((truth, det))
                    doc_frames.append({"id": fr.id, "detections": det})
                    if base is not None:
                        t_base += dt_base
                        base_pairs.append((truth, base))
                    if robot_base is not None:
                        robot_base_pairs.append((truth, robot_base))
                    if drawing is not None:
                        drawings.append((fr.id, drawing))

    n = max(len(pairs), 1)
    figures = {"set": str(imageset.root), "frames": len(pairs),
               "source": "detections" if given is not None else src.kind,
               "tables": None if src is None or src.tables is None else str(src.tables),
               "detections": None if detections is None else str(detections), "baselines": list(baselines),
               "lines": _strip(score_lines(pairs)), "corners": score_corners(pairs),
               "center_circle": score_circle(pairs), "lines_by_width": lines_by_width(pairs),
               "goal_posts": score_posts(pairs), "beacons": score_beacons(pairs),
               "speed": {} if given is not None else {"line_stage_ms_per_frame": 1000 * t_ours / n,
                                                      "landmark_stage_ms_per_frame": 1000 * t_landmarks / n}}
    if have_robots:
        from .robots import score_ball, score_robots

        figures["robots"] = score_robots(pairs)
        figures["ball"] = score_ball(pairs)
    from .bands import band_figures, factor_figures

    figures.update(band_figures(pairs, have_robots))
    by_id = {fr.id: fr for fr in imageset.frames}  # the factors in the order of `pairs`
    factors = [(by_id[d["id"]].extra.get("synth") or {}).get("factors") for d in doc_frames]
    if any(factors):
        figures["by_factor"] = factor_figures(pairs, factors, have_robots)
    figures["targets"] = targets_report(figures)
    figures["targets"].update(landmark_targets(figures))
    if have_robots:
        from .robots import robot_targets

        figures["targets"].update(robot_targets(figures))
    if "lsd" in baselines:
        bl = _strip(score_lines(base_pairs))
        bc = score_corners(base_pairs)
        figures["baseline_lsd"] = {"lines": bl, "corners": bc, "lines_by_width": lines_by_width(base_pairs),
                                   "ms_per_frame": 1000 * t_base / n}
        figures["speed"]["baseline_lsd_ms_per_frame"] = 1000 * t_base / n
        figures["speed"]["speedup_vs_lsd"] = t_base / max(t_ours, 1e-12)
        figures["comparison_lsd"] = _comparison(figures, bl, bc)
    if "contours" in baselines and have_robots:
        from .robots import score_robots

        from .robots import compare_with_baseline

        figures["baseline_contours"] = {"robots": score_robots(robot_base_pairs)}
        figures["comparison_contours"] = compare_with_baseline(figures["robots"], figures["baseline_contours"]["robots"])

    with atomic_dir(out_dir, force) as tmp:
        rep = Report(f"Vision: {imageset.root.name}")
        _write_report(rep, figures, drawings)
        rep.numbers = figures
        rep.write(tmp)
        write_json(tmp / "detections.json", {"format": DETECTIONS_FORMAT, "set": str(imageset.root),
                                             "source": figures["source"], "frames": doc_frames})
        if drawings:
            from .report import save_png

            save_png(tmp / "overlays.png", contact_sheet([d for _, d in drawings], cols=3))
    figures["report"] = str(Path(out_dir) / "index.html")
    match_lines.cache_clear()   # the scoring is done: hold no frame's items past the command
    match_corners.cache_clear()
    perframe.clear()
    return figures


def _comparison(figures: dict, bl: dict, bc: dict) -> dict:
    """Ours and the LSD baseline side by side: {figure: [ours, baseline]}."""
    keys = [("lines", "precision"), ("lines", "recall"), ("lines", "endpoint_error_px"),
            ("lines", "orientation_error_deg"), ("corners", "precision"), ("corners", "recall"),
            ("corners", "type_accuracy")]
    base = {"lines": bl, "corners": bc}
    return {f"{p}.{k}": [figures[p].get(k), base[p].get(k)] for p, k in keys}


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _write_report(rep, figures: dict, drawings: list) -> None:
    rep.text(f"{figures['frames']} frames of {figures['set']}; class maps from "
             f"{'the set’s own masks' if figures['source'] == 'masks' else 'the bundle ' + str(figures['tables'])}. "
             "Scoring rules: docs/vision.md.")
    rep.heading("Targets")
    rows = [[k, _fmt(t["value"]), ("≥ " if t["kind"] == "min" else "≤ ") + f"{t['target']:g}",
             {True: "met", False: "NOT MET", None: "n/a"}[t["met"]]] for k, t in figures["targets"].items()]
    rep.table(["figure", "value", "target", ""], rows)
    rep.heading("Lines, corners, centre circle")
    for part in ("lines", "corners", "center_circle"):
        d = figures[part]
        rows = [[k, _fmt(v)] for k, v in d.items() if not isinstance(v, (dict, list))]
        rep.table(["figure", "ours"], rows, part)
    rep.table(["widest image width", "true lines", "recall"],
              [[r["width_px"], r["true"], _fmt(r["recall"])] for r in figures["lines_by_width"]],
              "Line recall by the truth line's image width")
    if "comparison_lsd" in figures:
        rep.heading("Against the baseline: OpenCV LSD on Y + the same pairing")
        rows = [[k, _fmt(a), _fmt(b)] for k, (a, b) in figures["comparison_lsd"].items()]
        sp = figures["speed"]
        rows.append(["line stage ms/frame", _fmt(sp["line_stage_ms_per_frame"]), _fmt(sp["baseline_lsd_ms_per_frame"])])
        rep.table(["figure", "ours", "LSD baseline"], rows)
    for part in ("goal_posts", "beacons"):
        rep.table(["figure", "value"], [[k, _fmt(v)] for k, v in figures[part].items()], part.replace("_", " "))
    for part in ("robots", "ball"):
        if part in figures:
            d = figures[part]
            rows = []
            for k, v in d.items():
                if isinstance(v, dict):
                    rows += [[f"{k}.{k2}", _fmt(v2)] for k2, v2 in v.items() if not isinstance(v2, (dict, list))]
                elif not isinstance(v, list):
                    rows.append([k, _fmt(v)])
            rep.table(["figure", "value"], rows, part)
    from .bands import write_band_report

    write_band_report(rep, figures)
    if drawings:
        rep.heading("Overlays: truth green, ours red" + (", LSD baseline blue" if "comparison_lsd" in figures else ""))
        for fid, img in drawings:
            rep.image(img, f"overlay_{fid}.png", f"frame {fid}")
