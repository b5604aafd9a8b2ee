"""One HTML page per report, with its PNG figures and tables of numbers beside it.

    rep = Report("Colour calibration")
    rep.figure(fig, "radial_Y.png", "Mean deviation against radius, channel Y")   # a matplotlib figure
    rep.image(rgb_array, "overlay_000001.png", "Detections against truth")         # an RGB uint8 array
    rep.table(["channel", "before", "after"], rows, "Distortion energy")
    rep.text("...")
    rep.write(out_dir)   # writes index.html, figures, report.json (the figures' numbers)
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from ..io.atomic import write_json, write_text


def _matplotlib():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_figure(w: float = 6.0, h: float = 4.0):
    """A matplotlib figure on the non-interactive backend."""
    plt = _matplotlib()
    return plt.figure(figsize=(w, h), dpi=100)


def _ycrcb(yuv: np.ndarray) -> np.ndarray:
    import cv2

    y, u, v = cv2.split(np.asarray(yuv, np.uint8))
    return cv2.merge((y, v, u))  # Y, Cr=V, Cb=U (split and merge: 7x faster than a fancy-indexed copy)


def yuv_to_rgb(yuv: np.ndarray) -> np.ndarray:
    """YUV (U, V centred on 128; the ERS-7's layer) to RGB uint8 for display (BT.601)."""
    import cv2

    return cv2.cvtColor(_ycrcb(yuv), cv2.COLOR_YCrCb2RGB)


def yuv_to_bgr(yuv: np.ndarray) -> np.ndarray:
    """yuv_to_rgb's rendering in OpenCV's B, G, R order (for cv2.imencode), in one conversion."""
    import cv2

    return cv2.cvtColor(_ycrcb(yuv), cv2.COLOR_YCrCb2BGR)


def class_map_to_rgb(mask: np.ndarray, classes: list[str]) -> np.ndarray:
    from ..model.classes import CLASS_COLORS_RGB

    lut = np.array([CLASS_COLORS_RGB.get(c, (255, 0, 255)) for c in classes] + [(255, 0, 255)] * (256 - len(classes)),
                   np.uint8)
    return lut[np.asarray(mask, np.uint8)]


def contact_sheet(images: list[np.ndarray], cols: int = 4, scale: int = 1, pad: int = 2,
                  labels: list[str] | None = None, legend: list[str] | None = None) -> np.ndarray:
    """Tile RGB images (same size) into one sheet. `labels`: a heading above each column (what the
    column shows); `legend`: class names whose colours (class_map_to_rgb's) are keyed below the tiles."""
    if not images:
        raise ValueError("no images")
    h, w = images[0].shape[:2]
    rows = (len(images) + cols - 1) // cols
    top = LABEL_PX if labels else 0
    sheet = np.full((top + rows * (h * scale + pad) + pad, cols * (w * scale + pad) + pad, 3), 40, np.uint8)
    for k, im in enumerate(images):
        r, c = divmod(k, cols)
        big = np.repeat(np.repeat(im, scale, 0), scale, 1)
        y0, x0 = top + pad + r * (h * scale + pad), pad + c * (w * scale + pad)
        sheet[y0:y0 + h * scale, x0:x0 + w * scale] = big
    for c, text in enumerate((labels or [])[:cols]):
        _put_text(sheet, text, pad + c * (w * scale + pad) + 2, top - 7)
    if legend:
        sheet = np.concatenate([sheet, class_legend(legend, sheet.shape[1])], axis=0)
    return sheet


# Text in figures: OpenCV's plain font at a size readable at 1:1 (13 px capitals).
LABEL_PX = 24
_FONT_SCALE = 0.5


def _put_text(img: np.ndarray, text: str, x: int, y: int, color=(235, 235, 235)) -> None:
    import cv2

    cv2.putText(img, text, (int(x), int(y)), cv2.FONT_HERSHEY_SIMPLEX, _FONT_SCALE, color, 1, cv2.LINE_AA)


def class_legend(classes: list[str], width: int) -> np.ndarray:
    """A strip of colour swatches with the class names (the key of every class-map image)."""
    import cv2

    from ..model.classes import CLASS_COLORS_RGB

    items = [(c, CLASS_COLORS_RGB.get(c, (255, 0, 255))) for c in classes]
    sizes = [cv2.getTextSize(c, cv2.FONT_HERSHEY_SIMPLEX, _FONT_SCALE, 1)[0][0] + 30 for c, _ in items]
    lines, x = 1, 6
    for s in sizes:
        if x + s > width and x > 6:
            lines, x = lines + 1, 6
        x += s
    strip = np.full((lines * LABEL_PX + 4, width, 3), 40, np.uint8)
    x, y = 6, 4
    for (name, rgb), s in zip(items, sizes):
        if x + s > width and x > 6:
            x, y = 6, y + LABEL_PX
        strip[y + 4:y + 18, x:x + 14] = rgb
        cv2.rectangle(strip, (x, y + 4), (x + 13, y + 17), (200, 200, 200), 1)
        _put_text(strip, name, x + 19, y + 16)
        x += s
    return strip


def save_png(path: str | Path, rgb: np.ndarray) -> None:
    import cv2

    from ..io.atomic import write_bytes

    ok, buf = cv2.imencode(".png", np.ascontiguousarray(np.asarray(rgb, np.uint8)[..., ::-1]))
    if not ok:
        raise OSError(f"{path}: could not encode PNG")
    write_bytes(path, buf.tobytes())


class Report:
    def __init__(self, title: str):
        self.title = title
        self.parts: list[str] = []
        self.files: dict[str, object] = {}
        self.numbers: dict = {}

    def heading(self, text: str) -> None:
        self.parts.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str) -> None:
        self.parts.append(f"<p>{html.escape(text)}</p>")

    def figure(self, fig, name: str, caption: str = "") -> None:
        self.files[name] = ("fig", fig)
        self._img(name, caption)

    def image(self, rgb: np.ndarray, name: str, caption: str = "", scale: int = 1) -> None:
        if scale > 1:
            rgb = np.repeat(np.repeat(rgb, scale, 0), scale, 1)
        self.files[name] = ("rgb", rgb)
        self._img(name, caption)

    def _img(self, name: str, caption: str) -> None:
        cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
        self.parts.append(f'<figure><img src="{html.escape(name)}" alt="{html.escape(caption or name)}">{cap}</figure>')

    def table(self, header: list[str], rows: list[list], caption: str = "") -> None:
        def cell(x):
            if isinstance(x, float):
                return f"{x:.4g}"
            return html.escape(str(x))

        h = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
        body = "".join("<tr>" + "".join(f"<td>{cell(c)}</td>" for c in r) + "</tr>" for r in rows)
        cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
        self.parts.append(f"<table>{cap}<tr>{h}</tr>{body}</table>")

    def write(self, out_dir: str | Path) -> Path:
        """Write index.html, the figures and report.json (the numbers) into out_dir."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for name, (kind, obj) in self.files.items():
            if kind == "fig":
                obj.savefig(out / name, bbox_inches="tight")
                _matplotlib().close(obj)
            else:
                save_png(out / name, obj)
        page = ("<!doctype html><html><head><meta charset='utf-8'>"
                f"<title>{html.escape(self.title)}</title><style>"
                "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
                "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
                "figure{display:inline-block;margin:0.5em;vertical-align:top}img{image-rendering:pixelated;max-width:100%}"
                "figcaption{font-size:0.85em;color:#555}</style></head><body>"
                f"<h1>{html.escape(self.title)}</h1>" + "\n".join(self.parts) + "</body></html>\n")
        write_text(out / "index.html", page)
        if self.numbers:
            write_json(out / "report.json", self.numbers)
        return out / "index.html"
