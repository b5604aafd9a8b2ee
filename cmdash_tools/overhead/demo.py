"""A small overhead scene with a robot's estimates drawn on it, for `cmdash demo`'s report."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def overlay_demo(out_png: str | Path | None = None, seed: int = 0, width: int = 480, height: int = 360) -> dict:
    """Render one overhead frame (known lens), align it from its own field lines, track it, and draw
    two robots' noisy estimates over the undistorted view.

    Returns {"rgb": H x W x 3 uint8 RGB overlay, "align_median_mm", "robot_error_mm", "ball_error_mm",
    "png": path or None}; writes the PNG when `out_png` is given. About two seconds.
    """
    from ..evaluate.report import save_png
    from ..synth.overhead import OverheadRenderer, _estimates, random_overhead_camera, simulate
    from .align import align_auto
    from .intrinsics import Intrinsics
    from .overlay import load_estimates_doc, overlay_frame
    from .track import TrackerParams, detect_frame

    rng = np.random.default_rng(seed)
    cam = random_overhead_camera(rng, "standard", width, height)
    intr = Intrinsics(cam.lens, cam.lens.undistorted_matrix(1.0))
    state = simulate(rng, 1, 10.0, 4)[0]
    raw = np.ascontiguousarray(OverheadRenderer(cam, ss=2, seed=seed).render(state)[..., ::-1])
    al = align_auto(intr, raw)
    robots, ball = detect_frame(raw, al, TrackerParams())
    est = load_estimates_doc(_estimates(rng, [state], ["demo.png"]))
    bgr = overlay_frame(raw, al, est[0]["robots"])
    rgb = np.ascontiguousarray(bgr[..., ::-1])
    errs = []
    for tr in state.robots:
        d = [np.hypot(r.x - tr.x, r.y - tr.y) for r in robots if r.team == tr.team]
        if d:
            errs.append(float(min(d)))
    res = {"rgb": rgb, "align_median_mm": float(np.median(al.residuals_mm)),
           "robot_error_mm": float(np.median(errs)) if errs else None,
           "ball_error_mm": None if ball is None else float(np.hypot(ball[0] - state.ball[0], ball[1] - state.ball[1])),
           "png": None}
    if out_png is not None:
        save_png(out_png, rgb)
        res["png"] = str(out_png)
    return res
