"""Image sets: round trip and the validation of every bad input."""

import json
import re

import cv2
import numpy as np
import pytest

from cmdash_tools.errors import DataError
from cmdash_tools.io.imageset import ImageSetWriter, load_imageset
from cmdash_tools.model import load_camera


def make_set(path, n=2, kind="field", masks=True):
    cam = load_camera()
    with ImageSetWriter(path, kind=kind, camera=cam.intrinsics_dict()) as w:
        for i in range(n):
            img = np.full((160, 208, 3), 100 + i, np.uint8)
            img[..., 1] = 50
            m = np.full((160, 208), 1, np.uint8) if masks else None
            w.add(f"{i + 1:06d}", img, mask=m, camera_pose=np.eye(4), surface="white_wall" if kind == "uniform" else None)
    return path


def test_round_trip_channel_order(tmp_path):
    s = load_imageset(make_set(tmp_path / "s"))
    img = s.read_image(0)
    assert img.shape == (160, 208, 3) and img[0, 0, 0] == 100 and img[0, 0, 1] == 50
    # PNG channel R holds Y: OpenCV reads B, G, R, so its last channel is Y.
    raw = cv2.imread(str(s.root / s.frames[0].image))
    assert raw[0, 0, 2] == 100
    assert s.read_mask(1).max() == 1
    assert np.allclose(s.frames[0].camera_pose, np.eye(4))


def test_writer_is_atomic(tmp_path):
    out = tmp_path / "s"
    with pytest.raises(RuntimeError):
        with ImageSetWriter(out, kind="field", camera=load_camera().intrinsics_dict()) as w:
            w.add("000001", np.zeros((160, 208, 3), np.uint8))
            raise RuntimeError("interrupted")
    assert not out.exists() and not list(tmp_path.iterdir())
    make_set(out)
    with pytest.raises(DataError, match="already exists"):
        make_set(out)


@pytest.mark.parametrize("case,needle", [
    ("missing_json", "missing set.json"),
    ("bad_json", "not valid JSON"),
    ("bad_format", "unknown format"),
    ("bad_kind", "unknown kind"),
    ("wrong_size", "is 100x80, set.json says 208x160"),
    ("gray_frame", "has 1 channel(s), expected 3"),
    ("sixteen_bit", "16-bit"),
    ("missing_frame", "missing image file"),
    ("mask_class", "outside the set's"),
    ("bad_pose", "camera_pose"),
])
def test_bad_sets(tmp_path, case, needle):
    root = make_set(tmp_path / "s")
    js = root / "set.json"
    meta = json.loads(js.read_text())
    frame = root / "frames" / "000001.png"
    if case == "missing_json":
        js.unlink()
    elif case == "bad_json":
        js.write_text("{")
    elif case == "bad_format":
        meta["format"] = "cmdash-imageset/9"
        js.write_text(json.dumps(meta))
    elif case == "bad_kind":
        meta["kind"] = "video"
        js.write_text(json.dumps(meta))
    elif case == "wrong_size":
        cv2.imwrite(str(frame), np.zeros((80, 100, 3), np.uint8))
    elif case == "gray_frame":
        cv2.imwrite(str(frame), np.zeros((160, 208), np.uint8))
    elif case == "sixteen_bit":
        cv2.imwrite(str(frame), np.zeros((160, 208, 3), np.uint16))
    elif case == "missing_frame":
        frame.unlink()
    elif case == "mask_class":
        cv2.imwrite(str(root / "masks" / "000001.png"), np.full((160, 208), 42, np.uint8))
    elif case == "bad_pose":
        meta["frames"][0]["camera_pose"] = [[1, 0], [0, 1]]
        js.write_text(json.dumps(meta))
    with pytest.raises(DataError, match=re.escape(needle)) as e:
        s = load_imageset(root)
        s.read_image(0)
        s.read_mask(0)
    assert str(root) in str(e.value)
