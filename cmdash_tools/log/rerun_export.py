"""`cmdash log --to rerun`: a log's layers as a Rerun recording (.rrd), for users of Rerun's viewer.

Entities (timelines `frame`, the frame index, and `t`, the run's time):
    camera/image, camera/segmented      the frame as seen and as segmented (PNG), with the percepts under
                                        each (…/percepts/lines, …/corners, …/robots, …/ball) and the
                                        truth's under …/truth/* (image px)
    field/lines                         the field (static), field frame mm
    field/truth, field/estimate,        the robot's poses (point + heading arrow); the estimate's samples
    field/odometry, field/samples
    field/percepts, field/camera_view   robot-frame layers placed at the estimate, else the truth, else
                                        odometry anchored at the first frame's truth (as `cmdash view` does)
    field/ball_hypotheses, field/opponents   the world model's layers, when in the log
    debug                               the debug text (TextLog)
"""

from __future__ import annotations

import base64
import math

from ..errors import DataError


def require_rerun():
    try:
        import rerun  # noqa: F401
    except ImportError:
        raise DataError(None, "--to rerun needs rerun-sdk: pip install 'cmdash-tools[rerun]' "
                              "(or pip install rerun-sdk)") from None
    return rerun


def _set_time(rec, k: int, t: float) -> None:
    if hasattr(rec, "set_time"):  # rerun >= 0.23
        rec.set_time("frame", sequence=k)
        rec.set_time("t", duration=t)
    else:
        rec.set_time_sequence("frame", k)
        rec.set_time_seconds("t", t)


def to_field(pose, p):
    """A robot-frame point [x, y] (mm) in the field frame through pose [x, y, theta]."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return [pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]]


def compose(a, d):
    p = to_field(a, d)
    return [p[0], p[1], a[2] + d[2]]


def relative(a, b):
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return [c * dx + s * dy, -s * dx + c * dy, math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))]


def placement(m: dict, anchor: dict | None):
    """(what, pose) the robot-frame layers are drawn at: estimate, else truth, else anchored odometry."""
    if "/localization/estimate" in m:
        return "estimate", m["/localization/estimate"]["pose"]
    if m.get("/truth/pose", {}).get("pose"):
        return "truth", m["/truth/pose"]["pose"]
    od = odometry_pose(m, anchor)
    return ("odometry", od) if od else (None, None)


def odometry_pose(m: dict, anchor: dict | None):
    if "/odometry" not in m or anchor is None:
        return None
    return compose(anchor["pose"], relative(anchor["odometry"], m["/odometry"]["odometry"]))


def _percepts_on_image(rr, rec, path: str, p: dict, color) -> None:
    rec.log(f"{path}/lines", rr.LineStrips2D([ln["image"] for ln in p.get("lines", [])], colors=color))
    rec.log(f"{path}/corners", rr.Points2D([c["image"] for c in p.get("corners", [])], radii=2.0, colors=color,
                                          labels=[c["type"] for c in p.get("corners", [])]))
    boxes = [r["bbox"] for r in p.get("robots", [])]
    rec.log(f"{path}/robots", rr.Boxes2D(array=boxes, array_format=rr.Box2DFormat.XYXY, colors=color)
            if boxes else rr.Clear(recursive=False))
    ball = p.get("ball")
    rec.log(f"{path}/ball", rr.Points2D([ball["image"]], radii=max(2.0, ball.get("radius_px", 2.0)), colors=color)
            if ball else rr.Clear(recursive=False))


def _pose(rr, rec, path: str, pose, color) -> None:
    rec.log(path, rr.Arrows2D(origins=[pose[:2]], vectors=[[200 * math.cos(pose[2]), 200 * math.sin(pose[2])]],
                              colors=color, radii=15.0))


def _field(rr, rec, field: dict) -> None:
    strips = [[ln["start"], ln["end"]] for ln in field["lines"]]
    for a in field["arcs"]:
        n = 48
        strips.append([[a["center"][0] + a["radius"] * math.cos(a["start_angle"] + (a["end_angle"] - a["start_angle"]) * i / n),
                        a["center"][1] + a["radius"] * math.sin(a["start_angle"] + (a["end_angle"] - a["start_angle"]) * i / n)]
                       for i in range(n + 1)])
    rec.log("field/lines", rr.LineStrips2D(strips, colors=[255, 255, 255], radii=12.5), static=True)


def export_rerun(log_path, out_path) -> dict:
    """Write the log at `log_path` as a Rerun recording at `out_path`; returns {"frames": n}."""
    rr = require_rerun()
    from ..io.mcaplog import LogReader
    from ..view.server import _field as field_geometry

    rec = rr.RecordingStream("cmdash_log")
    rec.save(str(out_path))
    _field(rr, rec, field_geometry())
    anchor = None
    with LogReader(log_path) as r:
        for k in range(len(r)):
            m = r.frame(k)
            _set_time(rec, k, r.times[k] / 1e9)
            if anchor is None and "/odometry" in m:
                tp = m.get("/truth/pose", {}).get("pose")
                anchor = {"odometry": m["/odometry"]["odometry"], "pose": tp or [0.0, 0.0, 0.0]}
            _frame(rr, rec, m, anchor)
    rec.flush()
    rec.disconnect()  # closes the file sink: the .rrd is complete when this returns
    return {"frames": len(r)}


def _frame(rr, rec, m: dict, anchor) -> None:
    for topic, path in (("/camera/image", "camera/image"), ("/camera/segmented", "camera/segmented")):
        if topic in m:
            rec.log(path, rr.EncodedImage(contents=base64.b64decode(m[topic]["data"]), media_type=f"image/{m[topic]['format']}"))
            if "/vision/percepts" in m:
                _percepts_on_image(rr, rec, f"{path}/percepts", m["/vision/percepts"], [255, 0, 255])
            if "/truth/percepts" in m:
                _percepts_on_image(rr, rec, f"{path}/truth", m["/truth/percepts"], [0, 255, 0])
    if m.get("/truth/pose", {}).get("pose"):
        _pose(rr, rec, "field/truth", m["/truth/pose"]["pose"], [0, 255, 0])
    od = odometry_pose(m, anchor)
    if od:
        _pose(rr, rec, "field/odometry", od, [192, 192, 192])
    if "/localization/estimate" in m:
        _pose(rr, rec, "field/estimate", m["/localization/estimate"]["pose"], [255, 96, 255])
    if "/localization/samples" in m:
        rec.log("field/samples", rr.Points2D([s[:2] for s in m["/localization/samples"]["samples"]], radii=10.0))
    _, pose = placement(m, anchor)
    if pose is not None and "/vision/percepts" in m:
        p = m["/vision/percepts"]
        rec.log("field/percepts/lines", rr.LineStrips2D(
            [[to_field(pose, q) for q in ln["robot"]] for ln in p.get("lines", []) if "robot" in ln], colors=[255, 0, 255]))
        ball = p.get("ball")
        rec.log("field/percepts/ball", rr.Points2D([to_field(pose, ball["robot"])], radii=42.5, colors=[255, 255, 0])
                if ball and "robot" in ball else rr.Clear(recursive=False))
    if pose is not None and "/camera/info" in m:
        fp = [to_field(pose, q) for q in m["/camera/info"]["footprint"]]
        rec.log("field/camera_view", rr.LineStrips2D([fp + fp[:1]], colors=[255, 255, 160]))
    if "/world" in m:
        w = m["/world"]
        rec.log("field/ball_hypotheses", rr.Points2D([h["state"][:2] for h in w.get("hypotheses", [])],
                                                     labels=[h.get("source", "") for h in w.get("hypotheses", [])],
                                                     radii=42.5))
        rec.log("field/opponents", rr.Points2D([o["field"] for o in w.get("opponents", [])], radii=90.0,
                                               colors=[64, 96, 255]))
    if "/debug/text" in m:
        rec.log("debug", rr.TextLog("\n".join(m["/debug/text"]["lines"])))
