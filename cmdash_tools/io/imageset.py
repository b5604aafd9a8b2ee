"""Image sets, `cmdash-imageset/1`: a folder with set.json, frames/ (Y, U, V in the PNG's R, G, B) and masks/.

Frames come back as H x W x 3 uint8 arrays in Y, U, V order; masks as H x W uint8 class indices.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..model.camera import Camera, camera_from_dict, check_intrinsics, check_rigid
from ..model.classes import CANONICAL_CLASSES
from . import schema as S
from .detections import check_items
from .atomic import atomic_dir, read_json, write_json

FORMAT = "cmdash-imageset/1"
KINDS = ("field", "uniform", "run")
# A run (docs/formats.md "Runs") is a field set in time order: it serves wherever a field set does.
SERVES = {"field": ("field", "run")}

# set.json's types and ranges (the validation layer, io/schema.py); a kind's own frame keys (a run's
# t and odometry) go in FRAME_KEYS.
FRAME_KEYS = {"mask": S.nullable(S.NAME), "surface": S.nullable({"type": "string"}),
              "camera_pose": S.nullable(S.MATRIX4), "robot_pose": S.nullable(S.POSE),
              "truth": S.nullable({"type": "object"})}   # validated per frame by check_items (S.ITEMS)


def frame_schema() -> dict:
    """One entry of set.json's frames."""
    return S.obj({"id": S.NAME, "image": S.NAME}, FRAME_KEYS)


def set_schema(frames: bool = True) -> dict:
    """set.json's schema; frames=False: the header only (each frame's entry is checked by check_frame)."""
    return S.obj({"format": {"const": FORMAT}, "kind": {"enum": list(KINDS)}, "camera": S.CAMERA,
                  "frames": S.array_of(frame_schema() if frames else {"type": "object"})},
                 {"classes": S.array_of(S.NAME, 1)})


@dataclass
class FrameRecord:
    """One frame's entry in set.json. `extra` keeps keys this version does not know, for round trips."""

    id: str
    image: str
    mask: str | None = None
    surface: str | None = None
    camera_pose: np.ndarray | None = None  # T_robot_camera, 4x4, mm
    robot_pose: list | None = None
    truth: dict | None = None
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        d = {"id": self.id, "image": self.image}
        if self.mask is not None:
            d["mask"] = self.mask
        if self.surface is not None:
            d["surface"] = self.surface
        if self.camera_pose is not None:
            d["camera_pose"] = np.asarray(self.camera_pose, float).tolist()
        if self.robot_pose is not None:
            d["robot_pose"] = [float(x) for x in self.robot_pose]
        if self.truth is not None:
            d["truth"] = self.truth
        d.update(self.extra)
        return d


def imread_quiet(path: Path, flags: int = cv2.IMREAD_UNCHANGED):
    """cv2.imread without OpenCV's own log line on a broken file (the caller's DataError is the one line)."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        return cv2.imread(str(path), flags)
    finally:
        cv2.utils.logging.setLogLevel(level)


def read_png(path: Path, channels: int) -> np.ndarray:
    """An 8-bit PNG as H x W x 3 (R, G, B order, i.e. Y, U, V) or H x W; DataError on anything else."""
    if not path.is_file():
        raise DataError(path, "missing image file")
    img = imread_quiet(path)
    if img is None:
        raise DataError(path, "not a readable image")
    if img.dtype != np.uint8:
        raise DataError(path, f"is {img.dtype} ({img.dtype.itemsize * 8}-bit), expected 8-bit")
    got = 1 if img.ndim == 2 else img.shape[2]
    if got != channels:
        raise DataError(path, f"has {got} channel(s), expected {channels}")
    if channels == 3:
        img = np.ascontiguousarray(img[:, :, ::-1])
    return img


def write_png(path: Path, img: np.ndarray) -> None:
    """Write an 8-bit frame (H x W x 3, Y/U/V stored as R/G/B) or mask (H x W)."""
    img = np.asarray(img)
    if img.dtype != np.uint8:
        raise ValueError(f"{path}: image must be uint8, got {img.dtype}")
    path.parent.mkdir(parents=True, exist_ok=True)
    out = img[:, :, ::-1] if img.ndim == 3 else img
    if not cv2.imwrite(str(path), np.ascontiguousarray(out)):
        raise OSError(f"{path}: could not write PNG")


class ImageSet:
    """A loaded `cmdash-imageset/1` (set.json validated; frames read on demand and validated then)."""

    def __init__(self, root: Path, meta: dict, frames: list[FrameRecord], raw_frames: list | None = None):
        self.root = root
        self.meta = meta
        self.frames = frames
        # set.json's frame entries as parsed, kept when they are checked one by one (check_frame).
        self._raw = raw_frames
        self._frame_schema = None

    # --- the set's header
    @property
    def kind(self) -> str:
        return self.meta["kind"]

    @property
    def classes(self) -> list[str]:
        return list(self.meta.get("classes", CANONICAL_CLASSES))

    @property
    def camera_dict(self) -> dict:
        return dict(self.meta["camera"])

    @property
    def width(self) -> int:
        return int(self.meta["camera"]["width"])

    @property
    def height(self) -> int:
        return int(self.meta["camera"]["height"])

    @property
    def json_path(self) -> Path:
        return self.root / "set.json"

    def __len__(self) -> int:
        return len(self.frames)

    def camera(self, i: int) -> Camera:
        """The camera of frame i, with its pose when the set gives one (else identity)."""
        return camera_from_dict(self.meta["camera"], self.frames[i].camera_pose, self.json_path)

    def check_frame(self, k: int) -> None:
        """DataError (naming set.json and the key, as load_imageset's) unless frame k's entry is valid:
        the frame schema, a rigid camera_pose, the truth's items. A no-op on a set loaded with
        validate=True (every frame was checked then). A set loaded with validate="frames-later" is
        checked here, frame by frame, by whoever handles the frame (a worker of cmdash_tools.parallel)."""
        if self._raw is None:
            return
        if self._frame_schema is None:
            self._frame_schema = frame_schema()     # one per set: its compiled check is kept with it
        fr, jp = self._raw[k], self.json_path
        S.validate(fr, self._frame_schema, jp, f"frames/{k}")
        if fr.get("camera_pose") is not None:
            check_rigid(np.asarray(fr["camera_pose"], dtype=float), jp, f"frames/{k}/camera_pose")
        if fr.get("truth") is not None:
            check_items(fr["truth"], jp, f"frames/{k}/truth")

    # --- pixels
    def read_image(self, i: int) -> np.ndarray:
        f = self.frames[i]
        img = read_png(self.root / f.image, 3)
        self._check_size(self.root / f.image, img)
        return img

    def has_masks(self) -> bool:
        return bool(self.frames) and all(f.mask is not None for f in self.frames)

    def read_mask(self, i: int) -> np.ndarray:
        f = self.frames[i]
        if f.mask is None:
            raise DataError(self.json_path, f"frame {f.id} has no mask")
        path = self.root / f.mask
        m = read_png(path, 1)
        self._check_size(path, m)
        n = len(self.classes)
        if int(m.max(initial=0)) >= n:
            raise DataError(path, f"class index {int(m.max())} outside the set's {n} classes")
        return m

    def _check_size(self, path: Path, img: np.ndarray) -> None:
        h, w = img.shape[:2]
        if (w, h) != (self.width, self.height):
            raise DataError(path, f"is {w}x{h}, set.json says {self.width}x{self.height}")

    def require_frames(self) -> None:
        """DataError unless the set has at least one frame (a command on an empty set has nothing to do)."""
        if not self.frames:
            raise DataError(self.json_path, "has no frames")

    def require_kind(self, kind: str) -> None:
        if self.kind not in SERVES.get(kind, (kind,)):
            raise DataError(self.json_path, f"is a set of kind {self.kind!r}, this command needs kind {kind!r}")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _inside_set(name: str) -> bool:
    """A frame's file must be a relative path that stays inside the set's folder (a set is self-contained)."""
    if os.sep == "/" and os.altsep is None:
        # Path(name)'s answer on POSIX without building a Path (two per frame of a large set.json)
        return bool(name) and not name.startswith("/") and ".." not in name.split("/")
    p = Path(name)
    return bool(name) and not p.is_absolute() and ".." not in p.parts


def load_imageset(path: str | Path, validate: bool | str = True) -> ImageSet:
    """Read and validate set.json of the set at `path` (the folder, or set.json itself).

    validate="frames-later" checks the header (format, kind, camera, classes, each frame's id and file
    names, duplicate ids) and leaves each frame's entry (its schema, the pose's rigidity, the truth's
    items: ~1 ms a frame) to `ImageSet.check_frame(k)`, which a per-frame command calls in the worker
    that handles frame k (cmdash_tools.parallel): the same error, raised where the frame is read.
    validate=False checks none of it (and check_frame is then the only check of a frame's entry)."""
    root = Path(path)
    if root.name == "set.json":
        root = root.parent
    jp = root / "set.json"
    if not root.exists():
        raise DataError(root, "no such image set folder")
    if not jp.is_file():
        raise DataError(jp, "missing set.json (not a cmdash-imageset/1 folder)")
    meta = read_json(jp, FORMAT)
    if meta.get("kind") not in KINDS:
        raise DataError(jp, f"unknown kind {meta.get('kind')!r}, expected one of {', '.join(KINDS)}")
    later = validate == "frames-later" or validate is False
    if validate:
        S.validate(meta, set_schema(frames=not later), jp)
        check_intrinsics(meta["camera"], jp)
    classes = meta.get("classes", CANONICAL_CLASSES)
    if not (isinstance(classes, list) and classes and all(isinstance(c, str) for c in classes)):
        raise DataError(jp, "classes must be a non-empty list of names")
    if len(set(classes)) != len(classes):
        raise DataError(jp, "classes has duplicate names")
    raw = meta.get("frames")
    if not isinstance(raw, list):
        raise DataError(jp, "missing frames list")
    frames, seen = [], set()
    known = {"id", "image", "mask", "surface", "camera_pose", "robot_pose", "truth"}
    for k, fr in enumerate(raw):
        if not isinstance(fr, dict) or not isinstance(fr.get("id"), str) or not isinstance(fr.get("image"), str):
            raise DataError(jp, f"frame entry {k} needs string 'id' and 'image'")
        if not fr["id"] or any(c in fr["id"] for c in "/\\\0") or fr["id"] in (".", ".."):
            raise DataError(jp, f"frame id {fr['id']!r} cannot name a file (outputs are written as <id>.png)")
        for key in ("image", "mask"):
            name = fr.get(key)
            if key == "mask" and name is None:
                continue
            if not isinstance(name, str) or not _inside_set(name):
                raise DataError(jp, f"frame {fr['id']}: {key} must be a relative file name inside the set "
                                    f"folder, got {name!r}")
        if fr["id"] in seen:
            raise DataError(jp, f"duplicate frame id {fr['id']!r}")
        seen.add(fr["id"])
        pose = fr.get("camera_pose")
        if pose is not None:
            try:
                pose = np.asarray(pose, dtype=float)
            except (TypeError, ValueError):
                pose = None             # not numbers: the schema names the key (check_frame below)
            if pose is None or pose.shape != (4, 4):
                if later:
                    ImageSet(root, meta, [], raw).check_frame(k)
                raise DataError(jp, f"frames/{k}/camera_pose: not a 4x4 matrix")
            if validate and not later:
                check_rigid(pose, jp, f"frames/{k}/camera_pose")
        rp = fr.get("robot_pose")
        if validate and not later and fr.get("truth") is not None:
            check_items(fr["truth"], jp, f"frames/{k}/truth")
        if fr.get("surface") is not None and not isinstance(fr["surface"], str):
            raise DataError(jp, f"frame {fr['id']}: surface must be a name (string)")
        frames.append(FrameRecord(id=fr["id"], image=fr["image"], mask=fr.get("mask"), surface=fr.get("surface"),
                                  camera_pose=pose, robot_pose=rp, truth=fr.get("truth"),
                                  extra={k2: v for k2, v in fr.items() if k2 not in known}))
    return ImageSet(root, {k: v for k, v in meta.items() if k != "frames"}, frames, raw if later else None)


class ImageSetWriter:
    """Writes a set into a temporary folder and renames it into place when the block succeeds.

    with ImageSetWriter(out, kind="field", camera=cam.intrinsics_dict(), force=False) as w:
        w.add("000001", yuv, mask=mask, camera_pose=T, truth={...})
    """

    def __init__(self, out: str | Path, kind: str, camera: dict, classes: list[str] | None = None,
                 force: bool = False, extra_meta: dict | None = None):
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}")
        self.out = Path(out)
        self.meta = {"format": FORMAT, "kind": kind, "camera": dict(camera),
                     "classes": list(classes or CANONICAL_CLASSES)}
        if extra_meta:
            self.meta.update(copy.deepcopy(extra_meta))
        self.force = force
        self.frames: list[FrameRecord] = []
        self._ctx = None
        self.tmp: Path | None = None

    def __enter__(self):
        self._ctx = atomic_dir(self.out, self.force)
        self.tmp = self._ctx.__enter__()
        return self

    def add(self, frame_id: str, image: np.ndarray, mask: np.ndarray | None = None, *,
            image_file: str | None = None, mask_file: str | None = None, **meta) -> FrameRecord:
        """Write one frame (and mask) as frames/<id>.png (masks/<id>.png), or under the given relative
        `image_file` / `mask_file` names (a command that rewrites a set keeps its file names)."""
        image = np.asarray(image)
        if image.shape != (self.meta["camera"]["height"], self.meta["camera"]["width"], 3):
            raise ValueError(f"frame {frame_id}: shape {image.shape} does not match the set's camera")
        for name in (image_file, mask_file):
            if name is not None and (Path(name).is_absolute() or ".." in Path(name).parts):
                raise ValueError(f"frame {frame_id}: file name {name!r} must be relative, inside the set")
        rec = FrameRecord(id=frame_id, image=image_file or f"frames/{frame_id}.png", **meta)
        write_png(self.tmp / rec.image, image)
        if mask is not None:
            rec.mask = mask_file or f"masks/{frame_id}.png"
            write_png(self.tmp / rec.mask, np.asarray(mask, np.uint8))
        self.frames.append(rec)
        return rec

    def __exit__(self, et, ev, tb):
        if et is None:
            write_json(self.tmp / "set.json", {**self.meta, "frames": [f.to_json() for f in self.frames]})
        return self._ctx.__exit__(et, ev, tb)
