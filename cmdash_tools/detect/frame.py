"""All the onboard detectors on one frame, and on a whole set: `cmdash detect`'s library side.

Where class maps come from (`FrameSource`):
- `tables`: the onboard path. The bundle's colour correction (when it has one) and colour table,
  applied by the core's Segmenter to each frame (Y, U, V), give the class map the detectors read.
- `masks`: the set's own masks (its labels) as the class map. This isolates the detectors from colour
  errors: what line vision does with perfect segmentation.

`detect_frame` returns one frame's detections in the schema of docs/formats.md ("Truth and
detections"): lines, corners and the centre circle from the line stage (detect/lines.py), robots and the
ball from the robot stage (detect/robots.py) when it is available, goals and beacons from the landmark
stage (detect/landmarks.py). Image coordinates in pixels, robot
frame in mm, headings in rad.
"""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..io.imageset import ImageSet, load_imageset
from ..model.camera import Camera
from .lines import check_classes, detect_lines

DETECTIONS_FORMAT = "cmdash-detections/1"


class FrameSource:
    """Class maps (and, for the baselines, corrected frames) for each frame of an image set.

    Exactly one of `tables` (a bundle with a colour table, and optionally correction tables) and
    `masks=True` (the set's own masks) chooses where class maps come from. `classes` are the names the
    detectors match on (the bundle's canonical names, or the set's class list).
    """

    def __init__(self, imageset: ImageSet, tables: str | Path | None = None, masks: bool = False):
        if (tables is None) == (not masks):
            raise ValueError("give exactly one of tables and masks")
        self.set = imageset
        self.tables = None if tables is None else Path(tables)
        self.masks = bool(masks)
        self._seg = None
        self._corr = None
        if self.masks:
            if not imageset.has_masks():
                raise DataError(imageset.json_path, "--masks needs a mask for every frame, and this set lacks some")
            self.classes = list(imageset.classes)
            self.corrected = False
        else:
            from ..chroma.onboard import has_correction, load_correction
            from ..colortable.segment import segmenter_for
            from ..io.tables import load_bundle

            bundle = load_bundle(self.tables)
            self._seg, info, self.corrected = segmenter_for(self.tables, imageset.width, imageset.height,
                                                            frames_source=imageset.json_path)
            self.classes = list(info.canonical)
            if has_correction(bundle) and self.corrected:
                self._corr = load_correction(bundle)
        check_classes(self.classes, self.tables / "manifest.json" if self.tables else imageset.json_path)

    @property
    def kind(self) -> str:
        return "masks" if self.masks else "tables"

    def classmap(self, i: int) -> np.ndarray:
        """Frame i's class map (H x W uint8, indices into `classes`)."""
        if self.masks:
            return self.set.read_mask(i)
        self._seg.process(self.set.read_image(i))
        return np.array(self._seg.class_map(), np.uint8)

    def frame(self, i: int) -> np.ndarray:
        """Frame i (Y, U, V), corrected by the bundle's tables when it has them: the segmentation's input,
        whose Y the line stage reads for thin lines, and the baselines' input."""
        img = self.set.read_image(i)
        if self._corr is not None:
            from ..chroma.onboard import correct_frame

            img = correct_frame(self._corr, img)
        return img


def robots_available() -> bool:
    """Whether the robot and ball stage (issue 6) is present in this build."""
    try:
        from . import robots  # noqa: F401
    except ImportError:
        return False
    return hasattr(robots, "detect_robots_ball")


def detect_robots(classmap: np.ndarray, camera: Camera, classes) -> dict:
    """The robot stage's {"robots": [...], "ball": ...}, or {} when it is not in this build."""
    if not robots_available():
        return {}
    from .robots import detect_robots_ball

    return detect_robots_ball(classmap, camera, classes)


def robot_boxes(dets: dict) -> list:
    """The bounding boxes of the detected robots (the line stage's occluders)."""
    return [r["bbox"] for r in dets.get("robots", [])]


def detect_frame(classmap: np.ndarray, camera: Camera, classes, line_params: dict | None = None,
                 robots: bool = True, frame: np.ndarray | None = None) -> dict:
    """Every onboard detector on one class map: robots and the ball first (when the robot stage is
    available and `robots`), then lines, corners and the centre circle, with the robots' boxes as the
    line stage's occluders. `camera` carries the frame's pose; `frame` (optional, the corrected Y, U, V
    frame the map came from) lets the line stage find lines too thin for the map."""
    from .landmarks import detect_landmarks

    rb = detect_robots(classmap, camera, classes) if robots else {}
    out = detect_lines(classmap, camera, classes, params=line_params, occluders=robot_boxes(rb), frame=frame)
    out.update(rb)
    out.update(detect_landmarks(classmap, camera, classes))
    return out


def _check_posed(imageset: ImageSet) -> None:
    imageset.require_kind("field")
    missing = [f.id for f in imageset.frames if f.camera_pose is None]
    if missing:
        raise DataError(imageset.json_path, f"frame {missing[0]} has no camera_pose (line vision needs the camera's "
                                            f"pose for the horizon and the robot frame)")


def _detect_init(set_path, tables, masks, line_params):
    """A worker's state for `detect` (cmdash_tools.parallel): the set's index, its own FrameSource."""
    imageset = load_imageset(set_path, validate=False)   # the caller validated it
    return imageset, FrameSource(imageset, tables=tables, masks=masks), line_params


def _detect_work(state, i: int) -> tuple[dict, float]:
    """Frame i's detections and the seconds the detectors took (class map and decoding not counted)."""
    imageset, src, line_params = state
    cm = src.classmap(i)
    cam = imageset.camera(i)
    yuv = src.frame(i)
    t0 = time.perf_counter()
    det = detect_frame(cm, cam, src.classes, line_params, frame=yuv)
    return det, time.perf_counter() - t0


def detect_set(set_path: str | Path, tables: str | Path | None = None, masks: bool = False,
               line_params: dict | None = None, progress=None, workers: int | None = 1,
               dask: str | None = None) -> tuple[dict, dict]:
    """Run the detectors over a set. Returns (the cmdash-detections/1 document, a summary).

    `progress(iterable)` may return a context manager yielding the iterable (click's progress bar).
    `workers` / `dask`: how the frames are spread (cmdash_tools.parallel); the document does not depend on it.
    """
    from ..parallel import map_frames

    imageset = load_imageset(set_path)
    imageset.require_frames()
    _check_posed(imageset)
    src = FrameSource(imageset, tables=tables, masks=masks)
    frames, seconds = [], 0.0
    counts = {"lines": 0, "corners": 0, "center_circle": 0, "robots": 0, "ball": 0, "goal_posts": 0, "beacons": 0}
    results = map_frames(len(imageset), _detect_init, (str(set_path), None if tables is None else str(tables),
                                                       masks, line_params), _detect_work, workers, dask)
    bar = progress(results) if progress else contextlib.nullcontext(results)
    with results, bar as frames_iter:
        for i, (det, dt) in frames_iter:
            seconds += dt
            frames.append({"id": imageset.frames[i].id, "detections": det})
            counts["lines"] += len(det["lines"])
            counts["corners"] += len(det["corners"])
            counts["center_circle"] += det["center_circle"] is not None
            counts["robots"] += len(det.get("robots", []))
            counts["ball"] += det.get("ball") is not None
            counts["goal_posts"] += sum(len(g["posts"]) for g in det.get("goals", []))
            counts["beacons"] += len(det.get("beacons", []))
    doc = {"format": DETECTIONS_FORMAT, "set": str(imageset.root), "source": src.kind,
           "tables": None if src.tables is None else str(src.tables), "frames": frames}
    summary = {"set": str(imageset.root), "frames": len(frames), "source": src.kind, "counts": counts,
               "robots_stage": robots_available(),
               "detector_ms_per_frame": round(1000 * seconds / max(len(frames), 1), 3)}
    return doc, summary
