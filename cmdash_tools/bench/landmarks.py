"""`cmdash bench` suite "landmarks": the goal and beacon stage on segmented 208x160 field frames, one
thread (the class maps are bench/pipeline.py's `field_frames`: rendered frames segmented by the core).
The binding's call includes building the regions from the class map, as the ball's does."""

from __future__ import annotations

from . import Case, suite
from .pipeline import field_frames


@suite("landmarks")
def landmarks_suite() -> list[Case]:
    from ..detect.landmarks import detector
    from ..detect.robots import core_camera

    ff = field_frames()
    cam = ff.camera
    det = detector(cam.width, cam.height, ff.classes)
    cams = [core_camera(cam.with_pose(T)) for T in ff.poses]
    maps = ff.class_maps
    found = sum(det.count(m, c) for m, c in zip(maps, cams))

    def ours() -> int:
        for m, c in zip(maps, cams):
            det.count(m, c)
        return len(maps)

    return [Case(name="goals and beacons from a class map (regions + landmark stage)", run=ours,
                 notes={"memory_bytes": det.memory_bytes(),
                        "detail": f"{len(maps)} frames, {found / len(maps):.2f} landmarks per frame"})]
