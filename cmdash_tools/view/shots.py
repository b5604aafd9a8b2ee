"""Screenshots of the viewer for docs/: `python -m cmdash_tools.view.shots LOG.mcap OUT_DIR [--frame K]`.

Serves LOG.mcap, opens the page in headless chromium (Debian's, through Playwright), steps to frame
K with the Right arrow and writes OUT_DIR/viewer.png, then hides the percepts and the camera view
and writes OUT_DIR/viewer_layers_off.png.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def shoot(log_path, out_dir, frame: int = 3) -> list[str]:
    from playwright.sync_api import sync_playwright

    from .server import LogSource, ViewServer

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    with ViewServer(LogSource(log_path)) as srv, sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        page = b.new_page(viewport={"width": 1110, "height": 900})
        page.goto(srv.url)
        page.wait_for_function("window.cmdashView && window.cmdashView.ready && window.cmdashView.k === 0")
        for k in range(1, frame + 1):
            page.keyboard.press("ArrowRight")
            page.wait_for_function(f"window.cmdashView.ready && window.cmdashView.k === {k}")
        page.screenshot(path=str(out_dir / "viewer.png"))
        written.append(str(out_dir / "viewer.png"))
        for layer in ("percepts", "field_percepts", "camera_view"):
            page.locator(f'input[data-layer="{layer}"]').uncheck()
            page.wait_for_function("window.cmdashView.ready")
        page.screenshot(path=str(out_dir / "viewer_layers_off.png"))
        written.append(str(out_dir / "viewer_layers_off.png"))
        b.close()
    return written


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("log")
    p.add_argument("out_dir")
    p.add_argument("--frame", type=int, default=3)
    a = p.parse_args()
    for w in shoot(a.log, a.out_dir, a.frame):
        print(w)


if __name__ == "__main__":
    main()
