"""`cmdash log` and `cmdash view`'s server end to end on a small run, read back by the mcap package's
own reader; the live stream; bad input."""

from __future__ import annotations

import json
import threading
import urllib.request

import pytest

from .conftest import run_cli
from .run_fixture import make_run

FRAMES = 6
SEED = 11  # a seed the other tests of the log and the viewer share (development set)

ALWAYS = {"/frame", "/camera/image", "/camera/segmented", "/vision/segmentation", "/camera/info",
          "/vision/percepts", "/odometry", "/truth/pose", "/truth/percepts", "/debug/text"}


def _localization_in_build() -> bool:
    from cmdash_tools.core import _core

    return hasattr(_core, "Localizer")


def _world_in_build() -> bool:
    from cmdash_tools.core import _core

    return _localization_in_build() and hasattr(_core, "WorldModel")


if _localization_in_build():  # issue 16's stage, merged from branch localization
    ALWAYS |= {"/localization/estimate", "/localization/samples"}
if _world_in_build():  # issue 17's stage, merged from branch worldmodel
    ALWAYS |= {"/world"}
SOURCES = {"vision", "possession", "kick", "kick_failed", "game_manager", "teammate"}


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    root = tmp_path_factory.mktemp("log")
    s = root / "set"
    r = run_cli(["synth", "field", s, "--frames", FRAMES, "--seed", SEED, "--supersample", 1, "--no-distortion"])
    assert r.exit_code == 0, r.output
    t = root / "tables"
    r = run_cli(["train", "colortable", s, "-o", t, "--holdout", 0])
    assert r.exit_code == 0, r.output
    run = make_run(s, root / "run", events_at=3)
    out = root / "run.mcap"
    r = run_cli(["log", "--tables", t, run, "-o", out, "--json"])
    assert r.exit_code == 0, r.stderr
    return root, run, t, out, json.loads(r.stdout)


def read_all(path):
    """Every message, by the mcap package's own reader: {log_time: {topic: decoded}}, and the schemas."""
    from mcap.reader import make_reader

    frames, schemas = {}, {}
    with open(path, "rb") as f:
        r = make_reader(f)
        for schema, channel, msg in r.iter_messages():
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            schemas[channel.topic] = (schema.name, json.loads(schema.data))
            frames.setdefault(msg.log_time, {})[channel.topic] = json.loads(msg.data)
    return frames, schemas


def test_every_topic_for_every_frame(logged):
    root, run, t, out, summary = logged
    frames, schemas = read_all(out)
    assert summary["frames"] == FRAMES and len(frames) == FRAMES
    for lt, msgs in frames.items():
        assert set(msgs) == ALWAYS, lt
    assert set(summary["topics"]) == ALWAYS and all(n == FRAMES for n in summary["topics"].values())
    assert schemas["/camera/image"][0] == "foxglove.CompressedImage"
    assert schemas["/camera/segmented"][0] == "foxglove.CompressedImage"
    for topic, (name, schema) in schemas.items():
        assert schema["title"] == name and schema["type"] == "object"
        for key in schema.get("required", []):
            assert all(key in m[topic] for m in frames.values()), (topic, key)


def test_log_times_and_frames_follow_the_run(logged):
    from cmdash_tools.io.imageset import load_imageset

    root, run, t, out, _ = logged
    frames, _ = read_all(out)
    im = load_imageset(run)
    times = sorted(frames)
    for k, lt in enumerate(times):
        m = frames[lt]
        fr = im.frames[k]
        assert lt == round(fr.extra["t"] * 1e9)
        assert m["/frame"] == {"index": k, "id": fr.id, "t": fr.extra["t"], "run": str(im.root)}
        assert m["/odometry"]["odometry"] == pytest.approx(fr.extra["odometry"])
        assert m["/truth/pose"]["pose"] == pytest.approx(fr.robot_pose)
        assert m["/truth/pose"]["events"] == (["kidnapped"] if k == 3 else [])
        assert m["/truth/percepts"] == fr.truth
        assert m["/camera/info"]["T_robot_camera"] == fr.camera_pose.tolist()
        assert m["/debug/text"]["lines"][0].startswith(f"frame {k} ")


@pytest.mark.skipif(not _localization_in_build(), reason="this build has no localization stage")
def test_localization_reads_no_truth(logged, tmp_path):
    """The estimate comes from the odometry and the percepts alone: the same run without its truth
    (robot_pose, events, truth, masks) logs the same estimates and samples, and no /truth channels."""
    import numpy as np

    root, run, t, out, _ = logged
    bare = tmp_path / "bare"
    import shutil

    shutil.copytree(run, bare)
    meta = json.loads((bare / "set.json").read_text())
    for f in meta["frames"]:
        for k in ("robot_pose", "events", "truth", "mask"):
            f.pop(k, None)
    (bare / "set.json").write_text(json.dumps(meta))
    o = tmp_path / "bare.mcap"
    assert run_cli(["log", "--tables", t, bare, "-o", o]).exit_code == 0
    a, b = read_all(out)[0], read_all(o)[0]
    assert not any(topic.startswith("/truth/") for m in b.values() for topic in m)
    for lt in a:
        assert b[lt]["/localization/estimate"] == a[lt]["/localization/estimate"]
        assert b[lt]["/localization/samples"] == a[lt]["/localization/samples"]
        if _world_in_build():
            assert b[lt]["/world"] == a[lt]["/world"]
            w = a[lt]["/world"]
            assert all(h["source"] in SOURCES and len(h["state"]) == 4 for h in w["hypotheses"])
            assert w["ball"] is None or w["ball"]["hypothesis"] in {h["id"] for h in w["hypotheses"]}
        cov = np.array(a[lt]["/localization/estimate"]["cov"])
        assert cov.shape == (3, 3) and np.allclose(cov, cov.T) and np.all(np.diag(cov) >= 0)
        s = np.array(a[lt]["/localization/samples"]["samples"])
        assert s.ndim == 2 and s.shape[1] == 4 and len(s) > 0


def test_odometry_delta_is_the_motion_since_the_previous_frame(logged):
    import math

    _, run, _, out, _ = logged
    frames, _ = read_all(out)
    od = [frames[lt]["/odometry"] for lt in sorted(frames)]
    assert od[0]["delta"] == [0.0, 0.0, 0.0]
    for a, b in zip(od, od[1:]):
        th = a["odometry"][2]
        dx, dy = b["odometry"][0] - a["odometry"][0], b["odometry"][1] - a["odometry"][1]
        assert b["delta"][0] == pytest.approx(math.cos(th) * dx + math.sin(th) * dy)
        assert b["delta"][1] == pytest.approx(-math.sin(th) * dx + math.cos(th) * dy)


def test_percepts_are_the_onboard_detectors(logged, tmp_path):
    """The log's percepts are exactly what `cmdash detect` finds with the same tables."""
    root, run, t, out, _ = logged
    det = tmp_path / "det.json"
    r = run_cli(["detect", "--tables", t, root / "set", "-o", det])
    assert r.exit_code == 0, r.output
    want = [f["detections"] for f in json.loads(det.read_text())["frames"]]
    frames, _ = read_all(out)
    got = [frames[lt]["/vision/percepts"] for lt in sorted(frames)]
    assert got == json.loads(json.dumps(want))
    assert sum(len(g["lines"]) for g in got) > 0


def _decode(msg):
    import base64

    import cv2
    import numpy as np

    bgr = cv2.imdecode(np.frombuffer(base64.b64decode(msg["data"]), np.uint8), cv2.IMREAD_COLOR)
    return bgr[..., ::-1].astype(int)


@pytest.mark.parametrize("fmt", ["jpeg", "png"])
def test_images_decode_to_the_frames(logged, tmp_path, fmt):
    """/camera/image is the frame as seen (JPEG by default, within its quantisation; PNG exactly);
    /camera/segmented is the onboard class map in the log's class colours, exactly."""
    import numpy as np

    from cmdash_tools.evaluate.report import yuv_to_rgb
    from cmdash_tools.io.imageset import load_imageset
    from cmdash_tools.log.record import Pixels

    _, run, t, out, _ = logged
    if fmt == "png":
        out = tmp_path / "png.mcap"
        assert run_cli(["log", "--tables", t, run, "-o", out, "--images", "png"]).exit_code == 0
    frames, _ = read_all(out)
    im = load_imageset(run)
    px = Pixels(t, im.width, im.height, im.json_path)
    for k, lt in enumerate(sorted(frames)):
        msg = frames[lt]["/camera/image"]
        assert msg["format"] == fmt
        assert msg["timestamp"]["sec"] * 10**9 + msg["timestamp"]["nsec"] == lt
        want = yuv_to_rgb(im.read_image(k)).astype(int)
        if fmt == "png":
            assert np.array_equal(_decode(msg), want)
        else:  # quality 90 on frames with pixel noise: a few levels; another frame is far off
            assert np.abs(_decode(msg) - want).mean() < 6.0
            other = yuv_to_rgb(im.read_image((k + 1) % len(im))).astype(int)
            assert np.abs(_decode(msg) - other).mean() > 3 * np.abs(_decode(msg) - want).mean()
        seg = frames[lt]["/camera/segmented"]
        assert seg["format"] == "png"
        colors = np.array(frames[lt]["/vision/segmentation"]["colors"])
        assert np.array_equal(_decode(seg), colors[px.classmap_of(im.read_image(k))])


def test_reader_reads_frames_by_index(logged):
    from cmdash_tools.io.mcaplog import LogReader

    _, run, _, out, _ = logged
    frames, _ = read_all(out)
    with LogReader(out) as r:
        assert len(r) == FRAMES and r.times == sorted(frames)
        for k in (3, 0, FRAMES - 1, 3):
            assert r.frame(k) == frames[r.times[k]]
        assert r.frame_at(r.times[2] + 1) == 2
        with pytest.raises(IndexError):
            r.frame(FRAMES)


def _get(url):
    with urllib.request.urlopen(url, timeout=10) as resp:
        return resp.status, resp.headers.get("Content-Type"), resp.read()


def test_view_server_answers_the_logs_messages(logged):
    from cmdash_tools.view.server import LogSource, ViewServer

    _, _, _, out, _ = logged
    frames, _ = read_all(out)
    with ViewServer(LogSource(out)) as srv:
        meta = json.loads(_get(srv.url + "api/meta")[2])
        assert meta["frames"] == FRAMES and not meta["live"] and set(meta["topics"]) == ALWAYS
        times = sorted(frames)
        for k in (0, 4):
            f = json.loads(_get(srv.url + f"api/frame/{k}")[2])
            assert f["index"] == k and f["messages"] == frames[times[k]]
        status, ctype, body = _get(srv.url)
        assert status == 200 and ctype.startswith("text/html") and b"viewer.js" in body
        assert b"cmdashView" in _get(srv.url + "static/viewer.js")[2]
        with pytest.raises(urllib.error.HTTPError) as e:
            _get(srv.url + f"api/frame/{FRAMES}")
        assert e.value.code == 404


def test_live_stream_sends_the_same_messages(logged, tmp_path):
    """record() with a LiveSource sink: an event-stream client receives every frame as it is logged,
    message for message what the file holds."""
    from cmdash_tools.log.record import record
    from cmdash_tools.view.server import LiveSource, ViewServer

    root, run, t, _, _ = logged
    live = LiveSource()
    got, connected = [], threading.Event()

    def client(url):
        with urllib.request.urlopen(url + "api/events", timeout=30) as resp:
            connected.set()
            event = None
            for raw in resp:
                line = raw.decode().rstrip("\n")
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: "):
                    got.append((event, json.loads(line[6:])))
                    if event == "done":
                        return

    with ViewServer(live) as srv:
        th = threading.Thread(target=client, args=(srv.url,))
        th.start()
        assert connected.wait(10)
        out = tmp_path / "live.mcap"
        with open(out, "wb") as f:
            record(run, t, f, sink=live)
        live.finish()
        th.join(30)
        meta = json.loads(_get(srv.url + "api/meta")[2])
    assert [e for e, _ in got] == ["frame"] * FRAMES + ["done"]
    frames, _ = read_all(out)
    for (_, ev), lt in zip(got, sorted(frames)):
        assert ev["messages"] == frames[lt]
    assert meta["live"] and meta["done"] and meta["frames"] == FRAMES


def test_log_cli_serve_streams_and_exits(logged, tmp_path):
    root, run, t, _, _ = logged
    out = tmp_path / "served.mcap"
    r = run_cli(["log", "--tables", t, run, "-o", out, "--serve", 0, "--linger", 0, "--json"])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["url"].startswith("http://127.0.0.1:") and "live: http://127.0.0.1:" in r.stderr
    assert len(read_all(out)[0]) == FRAMES


def test_refuses_to_overwrite_and_writes_nothing_on_bad_data(logged, tmp_path):
    root, run, t, out, _ = logged
    r = run_cli(["log", "--tables", t, run, "-o", out])
    assert r.exit_code == 1 and "already exists" in r.stderr
    bad = tmp_path / "bad"
    import shutil

    shutil.copytree(run, bad)
    meta = json.loads((bad / "set.json").read_text())
    meta["frames"][2]["t"] = meta["frames"][1]["t"]
    (bad / "set.json").write_text(json.dumps(meta))
    o = tmp_path / "bad.mcap"
    r = run_cli(["log", "--tables", t, bad, "-o", o])
    assert r.exit_code == 1 and len(r.stderr.strip().splitlines()) == 1
    assert "set.json" in r.stderr and "not after the previous" in r.stderr
    assert not o.exists() and not list(tmp_path.glob(".bad.mcap.*"))
    meta["frames"][2]["t"] = 10.0
    meta["frames"][1]["odometry"] = [1, 2]
    (bad / "set.json").write_text(json.dumps(meta))
    r = run_cli(["log", "--tables", t, bad, "-o", o])
    assert r.exit_code == 1 and "frames/1/odometry: has 2 items, expected 3" in r.stderr and not o.exists()


def test_view_refuses_what_is_not_a_log(logged, tmp_path):
    root, *_ = logged
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    for path, words in ((junk, "not a readable MCAP log"), (tmp_path / "none.mcap", "no such log file"),
                        (root / "set" / "set.json", "not a readable MCAP log")):
        r = run_cli(["view", path, "--port", 0, "--seconds", 0])
        assert r.exit_code == 1, (path, r.output)
        assert words in r.stderr and str(path) in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_view_prints_its_address(logged):
    _, _, _, out, _ = logged
    r = run_cli(["view", out, "--port", 0, "--seconds", 0, "--json"])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["url"].startswith("http://127.0.0.1:") and s["frames"] == FRAMES


def test_rerun_export_holds_the_same_layers(logged, tmp_path):
    """--to rerun writes a .rrd (rerun-sdk, an optional extra) with every frame's images, percepts,
    poses and debug text, read back by rerun's own reader."""
    pytest.importorskip("rerun", reason="rerun-sdk is an optional extra: pip install 'cmdash-tools[rerun]'")
    from rerun.chunk import RrdReader

    root, run, t, _, _ = logged
    out = tmp_path / "run.rrd"
    r = run_cli(["log", "--tables", t, run, "-o", out, "--to", "rerun", "--json"])
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["to"] == "rerun" and not list(tmp_path.glob(".run.rrd.*"))
    rows = {}
    for ch in RrdReader(out).stream():
        if not ch.is_static:
            assert "frame" in ch.timeline_names
        rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
    for e in ("/camera/image", "/camera/segmented", "/camera/image/percepts/lines", "/field/truth",
              "/field/odometry", "/field/camera_view", "/debug"):
        assert rows.get(e) == FRAMES, (e, rows.get(e))
    assert rows.get("/field/lines") == 1  # the field, static
