"""`cmdash log` on worker processes, and the encoders that make it fast: the log of `--workers 2`
is the one of `--workers 1`, byte for byte; the palette PNG, the JSON encoder and the YUV rendering
each against an independent decoder or oracle."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from .conftest import run_cli
from .test_log import logged, read_all  # noqa: F401 (the shared 6-frame run, seed 11: a development set)


def _log(run, tables, out, *extra):
    r = run_cli(["log", "--tables", tables, run, "-o", out, "--json", *extra])
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout)


def test_two_workers_write_the_one_worker_log(logged, tmp_path):  # noqa: F811
    """Same bytes without the timings; with them, every message but the debug text's milliseconds."""
    _, run, t, _, _ = logged
    one, two = tmp_path / "one.mcap", tmp_path / "two.mcap"
    s1 = _log(run, t, one, "--workers", 1, "--no-timings")
    s2 = _log(run, t, two, "--workers", 2, "--no-timings")
    assert s1["workers"] == "serial" and s2["workers"] == "processes 2"
    # The CPU time counts the workers' (their frames' decoding, stages and encoding), the load apart.
    assert s1["workers_cpu_seconds"] == 0 and s2["workers_cpu_seconds"] > 0
    assert s2["cpu_seconds"] > s2["logger_cpu_seconds"] and s1["load_seconds"] > 0
    assert one.read_bytes() == two.read_bytes()
    assert not any("ms]" in line for m in read_all(one)[0].values() for line in m["/debug/text"]["lines"])

    timed1, timed2 = tmp_path / "t1.mcap", tmp_path / "t2.mcap"
    _log(run, t, timed1, "--workers", 1)
    _log(run, t, timed2, "--workers", 2)
    a, b = read_all(timed1)[0], read_all(timed2)[0]
    assert a.keys() == b.keys()
    untimed = read_all(one)[0]
    strip = lambda lines: [re.sub(r" \[[0-9.]+ ms\]$", "", x) for x in lines]  # noqa: E731
    for lt in a:
        assert {k: v for k, v in a[lt].items() if k != "/debug/text"} == \
               {k: v for k, v in b[lt].items() if k != "/debug/text"} == \
               {k: v for k, v in untimed[lt].items() if k != "/debug/text"}
        assert strip(a[lt]["/debug/text"]["lines"]) == strip(b[lt]["/debug/text"]["lines"]) \
            == untimed[lt]["/debug/text"]["lines"]
        assert any(line.endswith(" ms]") for line in a[lt]["/debug/text"]["lines"])


def test_a_broken_frame_on_a_worker_is_one_line_and_no_log(logged, tmp_path):  # noqa: F811
    import shutil

    _, run, t, _, _ = logged
    bad = tmp_path / "bad"
    shutil.copytree(run, bad)
    meta = json.loads((bad / "set.json").read_text())
    broken = bad / meta["frames"][4]["image"]
    broken.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    out = tmp_path / "bad.mcap"
    r = run_cli(["log", "--tables", t, bad, "-o", out, "--workers", 2])
    assert r.exit_code == 1, r.output
    errors = [line for line in r.stderr.splitlines() if not line.startswith("logging ")]  # progress lines aside
    assert errors == [f"error: {broken}: not a readable image"] and "Traceback" not in r.output
    assert not out.exists() and not list(tmp_path.glob(".bad.mcap.*"))


# --- the segmented image's palette PNG, against PIL's and OpenCV's decoders


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_palette_png_decodes_to_its_indices_and_colours(h, w, n, seed):
    import io

    import cv2
    from PIL import Image

    from cmdash_tools.log.images import palette_png

    rng = np.random.default_rng(seed)
    cm = rng.integers(0, n, (h, w), dtype=np.uint8)
    pal = rng.integers(0, 256, (256, 3), dtype=np.uint8)
    data = palette_png(cm, pal)
    im = Image.open(io.BytesIO(data))
    assert im.mode == "P" and im.size == (w, h)
    assert np.array_equal(np.asarray(im), cm)
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert np.array_equal(bgr[..., ::-1], pal[cm])


def test_palette_png_refuses_an_index_without_a_colour():
    from cmdash_tools.log.images import palette_png

    with pytest.raises(ValueError, match="class index 5"):
        palette_png(np.full((4, 4), 5, np.uint8), np.zeros((5, 3), np.uint8))


# --- the messages' JSON encoder


def test_encode_writes_numpy_and_tuples_as_plain_json():
    from cmdash_tools.io.mcaplog import encode

    a = np.arange(12, dtype=float).reshape(3, 4) / 7
    msg = {"a": a, "t": (1, (2.5, np.float64(0.1))), "s": a[:, ::2], "i": np.int64(3), "b": np.bool_(True),
           "n": None, "txt": "ü", "f": np.float32(0.5)}
    want = {"a": a.tolist(), "t": [1, [2.5, 0.1]], "s": a[:, ::2].tolist(), "i": 3, "b": True, "n": None,
            "txt": "ü", "f": 0.5}
    got = encode(msg)
    assert isinstance(got, bytes) and b" " not in got
    assert json.loads(got) == want
    # Floats keep every digit: the standard library reads back the same doubles.
    assert json.loads(encode({"x": 0.1 + 0.2}))["x"] == 0.1 + 0.2
    assert json.loads(encode({"x": float("nan")})) == {"x": None}
    with pytest.raises(TypeError):
        encode({"x": object()})


# --- the frame as seen: the display rendering, against the formula it replaced


def test_yuv_rendering_is_bt601_in_both_channel_orders():
    import cv2

    from cmdash_tools.evaluate.report import yuv_to_bgr, yuv_to_rgb

    yuv = np.random.default_rng(3).integers(0, 256, (160, 208, 3), dtype=np.uint8)
    oracle = cv2.cvtColor(np.ascontiguousarray(yuv[..., [0, 2, 1]]), cv2.COLOR_YCrCb2RGB)
    assert np.array_equal(yuv_to_rgb(yuv), oracle)
    assert np.array_equal(yuv_to_bgr(yuv), oracle[..., ::-1])
    # Spot-check the BT.601 full-range matrix: grey stays grey, +V is red, +U is blue.
    px = lambda y, u, v: yuv_to_rgb(np.array([[[y, u, v]]], np.uint8))[0, 0].astype(int)  # noqa: E731
    assert list(px(100, 128, 128)) == [100, 100, 100]
    r, g, b = px(100, 128, 178)
    assert r > 160 and g < 80 and b == 100
    r, g, b = px(100, 178, 128)
    assert b > 180 and r == 100 and g < 100
