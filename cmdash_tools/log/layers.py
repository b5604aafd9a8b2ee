"""The log's layers: one function per layer, from one frame's work to its messages (topic -> dict).

A layer is (topics it writes with their schemas, a `make(ctx)` that returns the per-frame function
or None). `make` returns None when the stage is not in this build or the run lacks the data (a
field set has no odometry, a run without truth has no truth channels): that layer's channels are
then absent, and the viewer draws only what is present. A new stage lands as one more `Layer` in
`LAYERS` (see docs/logs.md, "Adding a layer"). Layers run in order; later ones may read what earlier
ones left on the frame's `Work` (the class map, the percepts). A layer marked `per_frame` reads
only its own frame (pixels, camera, the run's entry): `cmdash log --workers N` runs those on worker
processes; the others (odometry's delta, the localization and world model, which carry state from
frame to frame, and the debug text) run in the logging process, in frame order.

Nothing here computes a per-frame algorithm: segmentation and detection run in the onboard core
through `detect/frame.py`; this module only packs their results and the run's own data.
"""

from __future__ import annotations

import functools

import numpy as np

from . import schemas as S
from .estimates import make_localization, make_world
from .images import image_message, palette_png_message
from .work import Layer, Work
from .work import timed as _timed

FOOTPRINT_RANGE_MM = 4000.0  # the camera's footprint is drawn out to this distance (rays near the horizon go far)


# --- layers on main: the frame, the images, segmentation, percepts, camera, odometry, truth, debug text

def make_frame(ctx):
    def fn(ctx, w):
        return {"/frame": {"index": w.k, "id": ctx.set.frames[w.k].id, "t": w.t, "run": str(ctx.set.root)}}
    return fn


def make_image(ctx):
    from ..evaluate.report import yuv_to_bgr

    def fn(ctx, w):
        bgr = _timed(w, "encode", yuv_to_bgr, w.yuv)
        return {"/camera/image": _timed(w, "encode", image_message, bgr, w.t, "camera", ctx.image_format)}
    return fn


def make_segmentation(ctx):
    from ..model.classes import CLASS_COLORS_RGB

    colors = np.array([CLASS_COLORS_RGB.get(c, (255, 0, 255)) for c in ctx.src.classes]
                      + [(255, 0, 255)] * (256 - len(ctx.src.classes)), np.uint8)

    def fn(ctx, w):
        w.classmap = _timed(w, "segment", ctx.src.classmap_of, w.yuv)
        w.corrected = _timed(w, "segment", ctx.src.corrected_of, w.yuv)
        seg = ctx.src.segmenter
        # The regions the detectors see: each class's list (area >= its minimum, merged), as regions_of counts them.
        n_regions = sum(len(seg.class_list(c)) for c in range(1, len(ctx.src.classes))) if seg is not None else 0
        info = {"runs": int(seg.num_runs) if seg is not None else 0, "regions": n_regions,
                "overflow": bool(seg.overflow) if seg is not None else False,
                "classes": list(ctx.src.classes), "colors": colors[:len(ctx.src.classes)].tolist()}
        w.notes["segment"] = f"{info['runs']} runs, {n_regions} regions" + (" (overflow)" if info["overflow"] else "")
        img = _timed(w, "encode", palette_png_message, w.classmap, colors, w.t, "camera")
        return {"/camera/segmented": img, "/vision/segmentation": info}
    return fn


@functools.lru_cache(maxsize=4)
def _border(W: int, H: int, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """n pixels along each edge of a W x H image, clockwise from the top-left corner."""
    u = np.concatenate([np.linspace(0, W - 1, n), np.full(n, W - 1), np.linspace(W - 1, 0, n), np.zeros(n)])
    v = np.concatenate([np.zeros(n), np.linspace(0, H - 1, n), np.full(n, H - 1), np.linspace(H - 1, 0, n)])
    return u, v


def footprint(camera) -> list:
    """The ground the camera sees, robot frame mm: the image border's rays where they hit the carpet,
    capped at FOOTPRINT_RANGE_MM (a ray above the horizon is drawn to the cap along its heading)."""
    u, v = _border(camera.width, camera.height)
    g, hit = camera.ground_points(np.column_stack([u, v]))
    t = camera.T_robot_camera[:2, 3]
    rays = camera.rays(u, v)[:, :2]
    far = ~hit | (np.hypot(g[:, 0] - t[0], g[:, 1] - t[1]) > FOOTPRINT_RANGE_MM)
    norm = np.hypot(rays[:, 0], rays[:, 1])
    keep = ~far | (norm > 1e-9)
    capped = t + rays / np.maximum(norm, 1e-9)[:, None] * FOOTPRINT_RANGE_MM
    p = np.where(far[:, None], capped, g)[keep]
    return np.round(p, 1).tolist()


def make_camera(ctx):
    def fn(ctx, w):
        c = w.camera
        return {"/camera/info": {**c.intrinsics_dict(), "T_robot_camera": np.asarray(c.T_robot_camera, float).tolist(),
                                 "footprint": footprint(c)}}
    return fn


def make_percepts(ctx):
    from ..detect.frame import detect_frame

    def fn(ctx, w):
        p = _timed(w, "detect", detect_frame, w.classmap, w.camera, ctx.src.classes, frame=w.corrected)
        w.percepts = p
        w.notes["detect"] = (f"{len(p['lines'])} lines, {len(p['corners'])} corners, "
                             f"circle {'yes' if p['center_circle'] else 'no'}, {len(p.get('robots', []))} robots, "
                             f"ball {'yes' if p.get('ball') else 'no'}")
        return {"/vision/percepts": p}
    return fn


def relative(a, b) -> list:
    """Pose b in pose a's frame: [dx, dy, dtheta] (mm, rad), dtheta wrapped to (-pi, pi]."""
    c, s = np.cos(a[2]), np.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    dth = float(np.arctan2(np.sin(b[2] - a[2]), np.cos(b[2] - a[2])))
    return [float(c * dx + s * dy), float(-s * dx + c * dy), dth]


def make_odometry(ctx):
    if not all("odometry" in f.extra for f in ctx.set.frames):
        return None
    prev = {}

    def fn(ctx, w):
        od = [float(x) for x in ctx.set.frames[w.k].extra["odometry"]]
        delta = relative(prev.get("od", od), od)
        prev["od"] = od
        return {"/odometry": {"odometry": od, "delta": delta}}
    return fn


def make_truth(ctx):
    fr = ctx.set.frames
    if not any(f.robot_pose is not None or f.truth is not None for f in fr):
        return None

    def fn(ctx, w):
        f = fr[w.k]
        out = {"/truth/pose": {"pose": None if f.robot_pose is None else [float(x) for x in f.robot_pose],
                               "events": list(f.extra.get("events", []))}}
        if f.truth is not None:
            out["/truth/percepts"] = f.truth
        return out
    return fn


def make_debug(ctx):
    def fn(ctx, w):
        lines = [f"frame {w.k} ({ctx.set.frames[w.k].id}) t={w.t:.3f} s"]
        for stage in ("segment", "detect", "localize", "world", "encode"):
            if stage in w.ms or stage in w.notes:
                lines.append(f"{stage}: {w.notes.get(stage, '')}"
                             + (f" [{w.ms[stage]:.2f} ms]" if stage in w.ms and ctx.timings else ""))
        return {"/debug/text": {"lines": lines}}
    return fn


LAYERS = [
    Layer("frame", {"/frame": ("cmdash.Frame", S.FRAME)}, make_frame, per_frame=True),
    Layer("image", {"/camera/image": ("foxglove.CompressedImage", S.COMPRESSED_IMAGE)}, make_image, per_frame=True),
    Layer("segmentation", {"/camera/segmented": ("foxglove.CompressedImage", S.COMPRESSED_IMAGE),
                           "/vision/segmentation": ("cmdash.Segmentation", S.SEGMENTATION)}, make_segmentation, per_frame=True),
    Layer("camera", {"/camera/info": ("cmdash.Camera", S.CAMERA)}, make_camera, per_frame=True),
    Layer("percepts", {"/vision/percepts": ("cmdash.Percepts", S.PERCEPTS)}, make_percepts, per_frame=True),
    Layer("odometry", {"/odometry": ("cmdash.Odometry", S.ODOMETRY)}, make_odometry),
    Layer("localization", {"/localization/estimate": ("cmdash.PoseEstimate", S.POSE_ESTIMATE),
                           "/localization/samples": ("cmdash.PoseSamples", S.SAMPLES)}, make_localization),
    Layer("world", {"/world": ("cmdash.World", S.WORLD)}, make_world),
    Layer("truth", {"/truth/pose": ("cmdash.TruthPose", S.TRUTH_POSE),
                    "/truth/percepts": ("cmdash.Percepts", S.PERCEPTS)}, make_truth, per_frame=True),
    Layer("debug", {"/debug/text": ("cmdash.DebugText", S.DEBUG_TEXT)}, make_debug),
]
