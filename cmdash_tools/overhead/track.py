"""Robots and the ball on the field, frame by frame, from the overhead camera.

Each robot wears a uniform-coloured patch on its back (the team colour) with a small heading marker
of another colour ahead of its centre; the ball is orange. Blobs are found by hue bands in the raw
image, each blob's pixels are carried through the lens and the alignment onto the plane at the
height where that colour sits (the robot's back, the ball's centre), so the parallax of a camera
3-4 m up is removed, and the robot's heading points from its centre to its marker.

`TRACKS.json`, `cmdash-tracks/1`:

    {"format": "cmdash-tracks/1",
     "frames": [{"image": "000001.png", "t": 0.0, "run": 0,
                 "robots": [{"id": "red_1", "team": "red", "x": mm, "y": mm, "theta": rad | null,
                             "area_mm2": ..., "partial": false}],
                 "ball": [x, y] | null}],
     "tracks": {"red_1": {"team": "red", "frames": 120, "with_heading": 118, "partial": 2,
                          "usual_area_mm2": 51000.0}},
     "params": {...}}

`partial` marks a patch seen smaller than its track's usual area (partly hidden, so its centre is
biased); such detections are left out of a warm-up truth. Robot ids are the tracker's own (team and a number), kept from frame to frame by nearest-neighbour
association within each team.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from ..errors import DataError
from .align import Alignment
from .images import Frame, check_size, read_bgr

FORMAT = "cmdash-tracks/1"

# Hue bands on OpenCV's 0-180 scale (degrees / 2), named as the colours are: red around 0 deg,
# orange 14-38, yellow 38-80, sky blue 180-214, dark blue 216-270, pink 280-338.
HUE_BANDS = {
    "red": [(0, 6), (169, 180)],
    "orange": [(7, 18)],
    "yellow": [(19, 40)],
    "skyblue": [(90, 107)],
    "blue": [(108, 135)],
    "pink": [(140, 168)],
}


@dataclass
class TrackerParams:
    """What the tracker assumes about the scene (mm, mm^2)."""

    teams: tuple[str, ...] = ("red", "blue")
    marker_color: str = "yellow"
    robot_height: float = 200.0           # height of the uniform patch on the robot's back
    ball_diameter: float = 85.0
    robot_area: tuple[float, float] = (6000.0, 150000.0)    # accepted uniform-patch areas
    ball_area: tuple[float, float] = (1500.0, 14000.0)
    marker_area: tuple[float, float] = (400.0, 15000.0)
    marker_reach: float = 300.0           # furthest a heading marker may sit from the robot's centre
    saturation_min: int = 90
    value_min: int = 45
    gate: float = 500.0                   # association gate (mm) between consecutive frames
    max_robots_per_team: int = 8
    partial_ratio: float = 0.9            # a patch smaller than this share of its track's usual area is
                                          # partly hidden (a beacon, the image edge) and its centre biased

    def to_json(self) -> dict:
        return asdict(self)


def color_mask(hsv: np.ndarray, color: str, s_min: int, v_min: int) -> np.ndarray:
    bands = HUE_BANDS.get(color)
    if bands is None:
        raise ValueError(f"unknown colour {color!r}; known: {', '.join(HUE_BANDS)}")
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    m = np.zeros(h.shape, bool)
    for lo, hi in bands:
        m |= (h >= lo) & (h <= hi)
    return (m & (s >= s_min) & (v >= v_min)).astype(np.uint8)


@dataclass
class Blob:
    pixels: np.ndarray       # (N, 2) raw pixel centres (u, v), holes filled when asked
    center: np.ndarray       # field mm at the blob's height
    area_mm2: float
    solidity: float = 1.0    # pixels of the colour / pixels inside its outline
    field_points: np.ndarray | None = None   # (N, 2) the pixels mapped onto the blob's plane, mm


def _blobs(mask: np.ndarray, align: Alignment, height: float, area: tuple[float, float],
           fill_holes: bool = False, limit: int = 64) -> list[Blob]:
    """Connected blobs of a mask whose area on the plane z = height is within `area`."""
    n, lab, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    out = []
    if n <= 1:
        return out
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA])[:limit] + 1
    for k in order:
        if stats[k, cv2.CC_STAT_AREA] < 3:
            break
        x, y, w, h = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                                cv2.CC_STAT_HEIGHT))
        sub = (lab[y:y + h, x:x + w] == k).astype(np.uint8)
        cnts, _ = cv2.findContours(sub, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        filled = np.zeros_like(sub)
        cv2.drawContours(filled, cnts, -1, 1, thickness=cv2.FILLED)
        solidity = float(sub.sum()) / max(float(filled.sum()), 1.0)
        if fill_holes:
            # a marker lying on the patch leaves a hole in it: the patch's outline is what locates it
            sub = filled
        vv, uu = np.nonzero(sub)
        pix = np.column_stack([uu + x, vv + y]).astype(float)
        # mm^2 per pixel near the blob: the mapped area of one pixel at its centroid
        c = pix.mean(axis=0)
        q = align.image_to_field(np.array([c, c + [1, 0], c + [0, 1]]), height)
        a1, a2 = q[1] - q[0], q[2] - q[0]
        px_area = abs(a1[0] * a2[1] - a1[1] * a2[0])
        a = float(len(pix) * px_area)
        if not area[0] <= a <= area[1]:
            continue
        pts = align.image_to_field(pix, height)
        out.append(Blob(pix, pts.mean(axis=0), a, solidity, pts))
    return out


def _heading(pts: np.ndarray, marker: float, min_elongation: float = 1.3,
             max_disagreement: float = math.radians(30)) -> float:
    """The robot's heading: the long axis of its patch (all its pixels, so precise) turned the way
    the marker points; the marker's own direction when the patch is not elongated or its axis
    disagrees with the marker (a patch not laid along the body)."""
    c = np.cov((pts - pts.mean(axis=0)).T)
    w, V = np.linalg.eigh(c)
    if w[0] <= 0 or math.sqrt(w[1] / w[0]) < min_elongation:
        return marker
    axis = math.atan2(V[1, 1], V[0, 1])
    best = min((axis, axis + math.pi), key=lambda a: abs((a - marker + math.pi) % (2 * math.pi) - math.pi))
    if abs((best - marker + math.pi) % (2 * math.pi) - math.pi) > max_disagreement:
        return marker
    return (best + math.pi) % (2 * math.pi) - math.pi


def _roundness(pix: np.ndarray) -> float:
    """Minor over major axis of a blob's pixel spread (1 for a disc, 0 for a line)."""
    if len(pix) < 3:
        return 0.0
    c = np.cov((pix - pix.mean(axis=0)).T) + np.eye(2) / 12.0  # a pixel's own extent
    w = np.linalg.eigvalsh(c)
    return float(np.sqrt(max(w[0], 0.0) / max(w[1], 1e-12)))


@dataclass
class Detection:
    team: str
    x: float
    y: float
    theta: float | None
    area_mm2: float
    id: str = ""


def detect_frame(bgr: np.ndarray, align: Alignment, params: TrackerParams) -> tuple[list[Detection], list | None]:
    """Robots (team, field position at their backs' height, heading where the marker is seen) and
    the ball (field position of its centre) in one raw overhead frame."""
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    s_min, v_min = params.saturation_min, params.value_min
    markers = _blobs(color_mask(hsv, params.marker_color, s_min, v_min), align, params.robot_height,
                     params.marker_area)
    robots: list[Detection] = []
    on_robot = np.zeros(hsv.shape[:2], bool)
    for team in params.teams:
        for b in _blobs(color_mask(hsv, team, s_min, v_min), align, params.robot_height, params.robot_area,
                        fill_holes=True)[:params.max_robots_per_team]:
            px = b.pixels.astype(int)
            on_robot[px[:, 1], px[:, 0]] = True
            marker = None
            best = params.marker_reach
            for m in markers:
                d = float(np.linalg.norm(m.center - b.center))
                if 1.0 < d < best:
                    best = d
                    marker = math.atan2(m.center[1] - b.center[1], m.center[0] - b.center[0])
            theta = None if marker is None else _heading(b.field_points, marker)
            robots.append(Detection(team, float(b.center[0]), float(b.center[1]), theta, b.area_mm2))
    r = params.ball_diameter / 2
    balls = _blobs(color_mask(hsv, "orange", s_min, v_min), align, r, params.ball_area)
    # the ball is a solid round blob off the robots' backs: where a marker meets a red patch their
    # blend is orange too (a ring), and so is a red patch's antialiased rim against the carpet (a line)
    near_robot = cv2.dilate(on_robot.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    balls = [b for b in balls if b.solidity > 0.6 and _roundness(b.pixels) > 0.4
             and near_robot[b.pixels[:, 1].astype(int), b.pixels[:, 0].astype(int)].mean() < 0.5]
    ball = None
    if balls:
        want = math.pi * r * r
        b = min(balls, key=lambda bb: abs(math.log(bb.area_mm2 / want)))
        ball = [float(b.center[0]), float(b.center[1])]
    return robots, ball


class Associator:
    """Keeps robot ids from frame to frame: greedy nearest neighbour within each team."""

    def __init__(self, gate: float):
        self.gate = gate
        self.last: dict[str, tuple[str, np.ndarray]] = {}
        self.count: dict[str, int] = {}

    def assign(self, dets: list[Detection], reset: bool = False) -> None:
        if reset:
            self.last = {}
        new_last = {}
        for team in sorted({d.team for d in dets}):
            mine = [d for d in dets if d.team == team]
            prev = [(i, p) for i, (t, p) in self.last.items() if t == team]
            pairs = sorted(((float(np.hypot(d.x - p[0], d.y - p[1])), di, pid)
                            for di, d in enumerate(mine) for pid, p in prev), key=lambda x: x[0])
            used_d, used_p = set(), set()
            for dist, di, pid in pairs:
                if dist > self.gate or di in used_d or pid in used_p:
                    continue
                mine[di].id = pid
                used_d.add(di)
                used_p.add(pid)
            for di, d in enumerate(mine):
                if di not in used_d:
                    self.count[team] = self.count.get(team, 0) + 1
                    d.id = f"{team}_{self.count[team]}"
                new_last[d.id] = (team, np.array([d.x, d.y]))
        # tracks unseen in this frame are remembered for the next
        for i, v in self.last.items():
            new_last.setdefault(i, v)
        self.last = new_last


def track_frames(frames: list[Frame], align: Alignment, params: TrackerParams | None = None,
                 progress=None) -> dict:
    """Run the tracker over a sequence; returns the `cmdash-tracks/1` document."""
    params = params or TrackerParams()
    if params.marker_color not in HUE_BANDS or any(t not in HUE_BANDS for t in params.teams):
        raise DataError(None, f"colours must be among {', '.join(HUE_BANDS)}")
    size = align.lens.size
    assoc = Associator(params.gate)
    out = []
    stats: dict[str, dict] = {}
    last_run = object()
    it = progress(frames) if progress else frames
    for f in it:
        img = read_bgr(f.image)
        check_size(f.image, img, size, "the alignment's image size")
        robots, ball = detect_frame(img, align, params)
        assoc.assign(robots, reset=f.run != last_run)
        last_run = f.run
        rec = {"image": f.image.name, "t": f.t}
        if f.run is not None:
            rec["run"] = f.run
        rec["robots"] = [{"id": d.id, "team": d.team, "x": d.x, "y": d.y, "theta": d.theta,
                          "area_mm2": d.area_mm2} for d in robots]
        rec["ball"] = ball
        out.append(rec)
        for d in robots:
            s = stats.setdefault(d.id, {"team": d.team, "frames": 0, "with_heading": 0, "partial": 0})
            s["frames"] += 1
            s["with_heading"] += d.theta is not None
    # the patch's area on its plane does not change with where the robot stands: a smaller one is
    # partly hidden, and its centre is off by up to half of what is hidden
    areas: dict[str, list] = {}
    for rec in out:
        for r in rec["robots"]:
            areas.setdefault(r["id"], []).append(r["area_mm2"])
    usual = {i: float(np.median(a)) for i, a in areas.items()}
    for rec in out:
        for r in rec["robots"]:
            r["partial"] = bool(r["area_mm2"] < params.partial_ratio * usual[r["id"]])
            stats[r["id"]]["partial"] += r["partial"]
    for i, s in stats.items():
        s["usual_area_mm2"] = usual[i]
    return {"format": FORMAT, "frames": out, "tracks": stats, "params": params.to_json()}


def robot_truth(tracks: dict, robot: str | None = None, run: int | None = None, source=None) -> tuple[str, np.ndarray]:
    """One robot's trajectory [[t, x, y, theta], ...] (frames where its heading was seen and its
    patch was whole), as a
    cmdash-warmup/1 run's truth. `robot` is a track id or a team colour (ids start afresh in every
    warm-up run); it defaults to the track seen in most frames (with `run`, to its team). With
    `run`, only that run's frames."""
    frames = [f for f in tracks["frames"] if run is None or f.get("run") == run]
    counts: dict[str, int] = {}
    for f in frames:
        for r in f["robots"]:
            counts[r["id"]] = counts.get(r["id"], 0) + 1
    if robot is None:
        if not counts:
            raise DataError(source, "no robot was tracked" + ("" if run is None else f" in run {run}"))
        if run is not None:
            # within one run the single robot may have been re-numbered; take its team's detections
            team = max(counts, key=counts.get).rsplit("_", 1)[0]
            rows = [[f["t"], r["x"], r["y"], r["theta"]] for f in frames for r in f["robots"]
                    if r["team"] == team and r["theta"] is not None and not r.get("partial")]
            return team, _one_per_time(rows)
        robot = max(counts, key=counts.get)
    teams = {r["team"] for f in frames for r in f["robots"]}
    if robot not in counts and robot not in teams:
        raise DataError(source, f"no robot {robot!r} in the tracks" + ("" if run is None else f" of run {run}")
                        + f" (tracked: {', '.join(sorted(counts)) or 'none'})")
    # a team's name stands for its robot: ids start afresh in every warm-up run
    rows = [[f["t"], r["x"], r["y"], r["theta"]] for f in frames for r in f["robots"]
            if robot in (r["id"], r["team"]) and r["theta"] is not None and not r.get("partial")]
    return robot, _one_per_time(rows)


def _one_per_time(rows) -> np.ndarray:
    if not rows:
        return np.zeros((0, 4))
    a = np.asarray(rows, float)
    a = a[np.argsort(a[:, 0], kind="stable")]
    keep = np.concatenate([[True], np.diff(a[:, 0]) > 0])
    return a[keep]


def score_tracks(tracks: dict, frames: list[Frame]) -> dict:
    """Errors against the frames' truth (synthetic sequences): robot position and heading, ball."""
    rob, head, ball = [], [], []
    missed_r = missed_b = 0
    for rec, f in zip(tracks["frames"], frames):
        truth = f.truth or {}
        dets = rec["robots"]
        for tr in truth.get("robots", []):
            cands = [d for d in dets if d["team"] == tr["team"]]
            if not cands:
                missed_r += 1
                continue
            d = min(cands, key=lambda d: math.hypot(d["x"] - tr["x"], d["y"] - tr["y"]))
            e = math.hypot(d["x"] - tr["x"], d["y"] - tr["y"])
            if e > 150:
                missed_r += 1
                continue
            rob.append(e)
            if d["theta"] is not None:
                head.append(abs((d["theta"] - tr["theta"] + math.pi) % (2 * math.pi) - math.pi))
        tb = truth.get("ball")
        if tb is not None:
            if rec["ball"] is None or math.hypot(rec["ball"][0] - tb[0], rec["ball"][1] - tb[1]) > 150:
                missed_b += 1
            else:
                ball.append(math.hypot(rec["ball"][0] - tb[0], rec["ball"][1] - tb[1]))

    def summ(v):
        return {"median": float(np.median(v)) if v else None, "p95": float(np.percentile(v, 95)) if v else None,
                "max": float(np.max(v)) if v else None, "n": len(v)}

    return {"robot_mm": summ(rob), "heading_rad": summ(head), "ball_mm": summ(ball),
            "robots_missed": missed_r, "balls_missed": missed_b}
