"""`cmdash bench` suite "robots": robot detection on segmented 208x160 field frames, the core beside
the OpenCV contour baseline (detect/baseline_contours.py), one thread; and the ball.

The class maps are what the onboard segmenter makes of rendered frames (bench/pipeline.py's
`field_frames`: corrected with their camera's tables, a colour table trained on them).
"""

from __future__ import annotations

from . import Case, opencv_single_thread, suite
from .pipeline import field_frames

TARGET_RATE = 20_000.0


@suite("robots")
def robots_suite() -> list[Case]:
    from ..detect.baseline_contours import detect_robots_contours
    from ..detect.robots import core_camera, detectors

    ff = field_frames()
    s_cam = ff.camera
    w, h = s_cam.width, s_cam.height
    rdet, bdet, _, _ = detectors(w, h, ff.classes)
    cams = [core_camera(s_cam.with_pose(T)) for T in ff.poses]
    model_cams = [s_cam.with_pose(T) for T in ff.poses]
    maps = ff.class_maps
    found = sum(rdet.count(m, c) for m, c in zip(maps, cams))

    def ours() -> int:
        for m, c in zip(maps, cams):
            rdet.count(m, c)
        return len(maps)

    def contours() -> int:
        for m, c in zip(maps, model_cams):
            detect_robots_contours(m, c, ff.classes)
        return len(maps)

    def ball() -> int:
        for m, c in zip(maps, cams):
            bdet.detect(m, c)
        return len(maps)

    return [
        Case(name="robot detection on a segmented frame", run=ours, baseline=opencv_single_thread(contours),
             baseline_name="OpenCV contours of the obstacle mask", target_rate=TARGET_RATE,
             notes={"memory_bytes": rdet.memory_bytes,
                    "detail": f"{len(maps)} frames, {found / len(maps):.1f} robots per frame"}),
        Case(name="ball from a class map (orange regions + choice)", run=ball,
             notes={"detail": "includes building the orange regions from the class map"}),
    ]
