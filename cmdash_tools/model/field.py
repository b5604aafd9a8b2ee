"""The 2005 Four-Legged League field as data: lines, arcs, corners, goals, beacons (field frame, mm)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..paths import CALIB_DATA


@dataclass(frozen=True)
class Segment:
    name: str
    start: np.ndarray  # (2,) mm, field frame
    end: np.ndarray


@dataclass(frozen=True)
class Arc:
    name: str
    center: np.ndarray
    radius: float
    start_angle: float
    end_angle: float


@dataclass(frozen=True)
class Corner:
    type: str          # "L", "T" or "X"
    point: np.ndarray  # (2,) mm
    heading: float     # rad, field frame: along an L's bisector, or a T's stem away from its bar


@dataclass
class Field:
    """The field model. Every length in mm, every angle in rad, field frame."""

    name: str
    line_width: float
    length: float
    width: float
    carpet_margin: float
    center_circle_radius: float
    penalty_depth: float
    penalty_width: float
    goal_width: float
    goal_height: float
    goal_depth: float
    beacon_diameter: float
    beacon_height: float
    ball_diameter: float
    lines: list[Segment] = dc_field(default_factory=list)
    arcs: list[Arc] = dc_field(default_factory=list)
    corners: list[Corner] = dc_field(default_factory=list)
    goals: list[dict] = dc_field(default_factory=list)
    beacons: list[dict] = dc_field(default_factory=list)
    # The 2005 rules' proportions, for field files that do not give them (docs/synth.md).
    goal_wall: float = 20.0           # side wall thickness; a post is a side wall's front face
    beacon_base_height: float = 200.0  # the white base, 0 .. base
    beacon_band_height: float = 100.0  # each coloured band above it; bands[0] on top

    @property
    def carpet_half_extent(self) -> tuple[float, float]:
        """Half length and half width of the green carpet (mm)."""
        return self.length / 2 + self.carpet_margin, self.width / 2 + self.carpet_margin

    @property
    def beacon_border_height(self) -> float:
        """Height (mm) of the border between a beacon's two bands (300 mm on the 2005 field)."""
        return self.beacon_base_height + self.beacon_band_height

    def goal_posts(self, goal: dict) -> np.ndarray:
        """A goal's two post points (2, 2), field frame mm: the middle of each side wall's front face
        at the carpet, left post (larger y) first. From the goal's `posts` when the file gives them,
        else from its mouth centre, the goal width and the wall thickness."""
        if "posts" in goal:
            p = np.array(goal["posts"], float)
        else:
            m = np.array(goal["mouth_center"], float)
            inward = np.array(goal["inward"], float)
            side = np.array([-inward[1], inward[0]]) * (self.goal_width + self.goal_wall) / 2
            p = np.array([m + side, m - side])
        return p[np.argsort(-p[:, 1])]


def load_field(path: str | Path | None = None) -> Field:
    """Load a field file (`cmdash-field/1`); the shipped 2005 field by default."""
    path = Path(path) if path else CALIB_DATA / "field_2005.json"
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(path, "no such file") from None
    except json.JSONDecodeError as e:
        raise DataError(path, f"not valid JSON ({e.msg}, line {e.lineno})") from None
    if d.get("format") != "cmdash-field/1":
        raise DataError(path, f"unknown format {d.get('format')!r}, expected 'cmdash-field/1'")
    try:
        return Field(
            name=d["name"], line_width=float(d["line_width"]), length=float(d["field_length"]),
            width=float(d["field_width"]), carpet_margin=float(d["carpet_margin"]),
            center_circle_radius=float(d["center_circle_radius"]),
            penalty_depth=float(d["penalty_area"]["depth"]), penalty_width=float(d["penalty_area"]["width"]),
            goal_width=float(d["goal"]["width"]), goal_height=float(d["goal"]["height"]),
            goal_depth=float(d["goal"]["depth"]), beacon_diameter=float(d["beacon"]["diameter"]),
            beacon_height=float(d["beacon"]["height"]), ball_diameter=float(d["ball_diameter"]),
            lines=[Segment(s["name"], np.array(s["start"], float), np.array(s["end"], float)) for s in d["lines"]],
            arcs=[Arc(a["name"], np.array(a["center"], float), float(a["radius"]), float(a["start_angle"]),
                      float(a["end_angle"])) for a in d["arcs"]],
            corners=[Corner(c["type"], np.array(c["point"], float), float(c["heading"])) for c in d["corners"]],
            goals=list(d["goals"]), beacons=list(d["beacons"]),
            goal_wall=float(d["goal"].get("wall_thickness", 20.0)),
            beacon_base_height=float(d["beacon"].get("base_height", float(d["beacon"]["height"]) / 2)),
            beacon_band_height=float(d["beacon"].get("band_height", float(d["beacon"]["height"]) / 4)),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise DataError(path, f"field file is missing or has a bad entry: {e}") from None
