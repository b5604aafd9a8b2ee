"""The viewer in a real headless browser: Debian's chromium driven by Playwright (no browser download).

Opens the page on a logged run, steps forward and back (keys and buttons), checks the frame index and
the drawn pose against the log's, hides layers and checks the pixels that change, plays to the end,
and follows a live stream. Skipped, with the reason, when no chromium or Playwright is installed,
except in CI (CI=true), where their absence fails.
"""

from __future__ import annotations

import os
import shutil
import threading

import pytest

from .test_log import FRAMES, logged, read_all  # noqa: F401  (the module's fixture, reused)

CHROMIUM = os.environ.get("CMDASH_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


def _browser_or_skip():
    why = None
    if not os.path.exists(CHROMIUM):
        why = f"no chromium at {CHROMIUM} (apt-get install chromium; .ci/run installs it)"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            why = "Playwright is not installed (pip install playwright; no `playwright install` needed)"
    if why:
        if os.environ.get("CI") == "true":
            pytest.fail(why)
        pytest.skip(why)


@pytest.fixture(scope="module")
def browser():
    _browser_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


def _wait_frame(page, k: int) -> None:
    page.wait_for_function(f"window.cmdashView && window.cmdashView.ready && window.cmdashView.k === {k}",
                           timeout=20000)


def _pixel(page, canvas: str, uv) -> list:
    return page.evaluate(f"([u, v]) => Array.from(document.getElementById('{canvas}').getContext('2d')"
                         f".getImageData(Math.round(u), Math.round(v), 1, 1).data)", list(uv))


def _snapshot(page, canvas: str) -> None:
    """Keep the canvas's pixels in the page (window._snap) for _changed."""
    page.evaluate(f"() => {{ const c = document.getElementById('{canvas}'); "
                  f"window._snap = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; }}")


def _changed(page, canvas: str) -> int:
    """How many of the canvas's pixels differ (in R, G or B) from the last _snapshot."""
    return page.evaluate(f"() => {{ const c = document.getElementById('{canvas}'); "
                         f"const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data, s = window._snap; "
                         f"let n = 0; for (let i = 0; i < d.length; i += 4) "
                         f"if (d[i] !== s[i] || d[i + 1] !== s[i + 1] || d[i + 2] !== s[i + 2]) n++; return n; }}")


def _has_percepts(p: dict) -> bool:
    """Whether a /vision/percepts message holds anything drawn over the image."""
    return any(p.get(k) for k in ("lines", "corners", "robots", "goals", "beacons", "ball", "center_circle"))


def _layer(page, name: str, on: bool) -> None:
    box = page.locator(f'input[data-layer="{name}"]')
    (box.check if on else box.uncheck)()
    page.wait_for_function("window.cmdashView.ready")


def test_step_toggle_and_play_in_chromium(logged, browser, tmp_path):  # noqa: F811
    from cmdash_tools.view.server import LogSource, ViewServer

    _, _, _, out, _ = logged
    frames, _ = read_all(out)
    times = sorted(frames)
    with ViewServer(LogSource(out)) as srv:
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(srv.url)
        _wait_frame(page, 0)
        assert page.inner_text("#frame-index") == f"frame 1 / {FRAMES}"

        page.keyboard.press("ArrowRight")
        _wait_frame(page, 1)
        page.keyboard.press("ArrowRight")
        _wait_frame(page, 2)
        assert page.inner_text("#frame-index") == f"frame 3 / {FRAMES}"
        page.keyboard.press("ArrowLeft")
        _wait_frame(page, 1)
        page.click("#prev")
        _wait_frame(page, 0)
        page.click("#next")
        page.click("#next")
        _wait_frame(page, 2)

        # The drawn poses are the log's: the estimate (when the build has localization) in magenta,
        # on top, and the truth in green; the percepts are placed at the estimate, else the truth.
        drawn = page.evaluate("window.cmdashView.drawn")
        m2 = frames[times[2]]
        assert drawn["frame"] == 2
        assert drawn["truth"] == pytest.approx(m2["/truth/pose"]["pose"])
        if "/localization/estimate" in m2:
            assert drawn["placed_by"] == "estimate"
            assert drawn["estimate"] == pytest.approx(m2["/localization/estimate"]["pose"])
            assert _pixel(page, "field", drawn["estimate_px"])[:3] == [255, 96, 255]
        else:
            assert drawn["placed_by"] == "truth" and page.locator('input[data-layer="estimate"]').is_disabled()
        od = drawn["odometry"]
        assert od[:2] != pytest.approx(drawn["truth"][:2], abs=1.0)  # the run's odometry drifts off the truth
        assert _pixel(page, "field", drawn["truth_px"])[:3] == [0, 255, 0]

        # Hiding a layer changes pixels where it was drawn, and only then.
        _layer(page, "truth", False)
        assert _pixel(page, "field", drawn["truth_px"])[:3] != [0, 255, 0]
        assert "truth" not in page.evaluate("window.cmdashView.drawn")
        _layer(page, "truth", True)
        _layer(page, "debug", False)
        assert page.inner_text("#debug") == ""
        _layer(page, "debug", True)
        assert page.inner_text("#debug").startswith("frame 2 ")
        # A layer is enabled exactly when one of its channels is in the log.
        assert page.evaluate("LAYERS.every(([name, , topics]) => document.querySelector("
                             "`input[data-layer=\"${name}\"]`).disabled === !topics.some((t) => t in V.meta.topics))")

        # The percepts drawn over the frame: on the first frame that has any, hiding them changes pixels,
        # showing them again restores every one.
        k = next(i for i, t in enumerate(times) if _has_percepts(frames[t]["/vision/percepts"]))
        page.keyboard.press("Home")
        _wait_frame(page, 0)
        for i in range(k):
            page.keyboard.press("ArrowRight")
            _wait_frame(page, i + 1)
        _snapshot(page, "img-raw")
        _layer(page, "percepts", False)
        assert _changed(page, "img-raw") > 20
        _layer(page, "percepts", True)
        assert _changed(page, "img-raw") == 0

        page.screenshot(path=str(tmp_path / "viewer.png"))
        assert (tmp_path / "viewer.png").stat().st_size > 10000

        page.keyboard.press(" ")
        _wait_frame(page, FRAMES - 1)
        page.wait_for_function("!window.cmdashView.playing")
        assert page.inner_text("#frame-index") == f"frame {FRAMES} / {FRAMES}"
        assert errors == []


def test_follows_a_live_stream_in_chromium(logged, browser, tmp_path):  # noqa: F811
    from cmdash_tools.log.record import record
    from cmdash_tools.view.server import LiveSource, ViewServer

    _, run, t, _, _ = logged
    live = LiveSource()
    with ViewServer(live) as srv:
        page = browser.new_page()
        page.goto(srv.url)
        page.wait_for_function("window.cmdashView && window.cmdashView.started", timeout=20000)
        assert page.is_visible("#live-badge")
        out = tmp_path / "live.mcap"

        def go():
            with open(out, "wb") as f:
                record(run, t, f, sink=live)
            live.finish()

        th = threading.Thread(target=go)
        th.start()
        th.join(60)
        _wait_frame(page, FRAMES - 1)
        frames, _ = read_all(out)
        last = frames[max(frames)]
        assert page.evaluate("window.cmdashView.drawn.truth") == pytest.approx(last["/truth/pose"]["pose"])
        page.wait_for_function("!document.getElementById('live-badge').offsetParent")  # the stream ended
        page.keyboard.press("ArrowLeft")
        _wait_frame(page, FRAMES - 2)
