"""The field model handed to the core's localization, from calib_data (model.field): the one place the
core's matching gets its field facts. Field frame, mm, rad."""

from __future__ import annotations

import numpy as np

from ..model.field import Field, load_field

COLORS = {"pink": 0, "yellow": 1, "skyblue": 2}
CORNER_TYPES = {"L": 0, "T": 1, "X": 2}


def goal_posts(fld: Field) -> list[tuple[str, float, float]]:
    """(colour, x, y) of every goal post (model.field.Field.goal_posts: the middle of each side wall's
    front face at the carpet), mm."""
    return [(g["color"], float(x), float(y)) for g in fld.goals for x, y in fld.goal_posts(g)]


def core_field(fld: Field | None = None) -> dict:
    """The keyword arrays of _core.Localizer's field: segments (N, 4), corners (N, 4: type code, x, y,
    heading), posts (N, 3: colour code, x, y), beacons (N, 4: top, bottom colour codes, x, y), sizes."""
    fld = fld or load_field()
    seg = np.array([[*s.start, *s.end] for s in fld.lines], np.float64).reshape(-1, 4)
    cor = np.array([[CORNER_TYPES[c.type], *c.point, c.heading] for c in fld.corners], np.float64).reshape(-1, 4)
    posts = np.array([[COLORS[c], x, y] for c, x, y in goal_posts(fld)], np.float64).reshape(-1, 3)
    bea = np.array([[COLORS[b["bands"][0]], COLORS[b["bands"][1]], *b["position"]] for b in fld.beacons],
                   np.float64).reshape(-1, 4)
    sizes = {"line_width": fld.line_width, "half_length": fld.length / 2, "half_width": fld.width / 2,
             "carpet_margin": fld.carpet_margin, "circle_radius": fld.center_circle_radius}
    return {"segments": seg, "corners": cor, "posts": posts, "beacons": bea, "sizes": sizes}
