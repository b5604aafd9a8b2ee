"""The canonical colour classes of the 2005 field (docs/formats.md)."""

from __future__ import annotations

CANONICAL_CLASSES = ["none", "green", "white", "orange", "yellow", "skyblue", "pink", "red", "blue", "black"]

# Display colours (RGB) for drawing class maps; not used for classification.
CLASS_COLORS_RGB = {
    "none": (128, 128, 128), "green": (40, 160, 60), "white": (255, 255, 255), "orange": (255, 140, 0),
    "yellow": (250, 230, 40), "skyblue": (90, 190, 250), "pink": (250, 110, 200), "red": (220, 30, 30),
    "blue": (30, 40, 180), "black": (20, 20, 20),
}


def class_index(classes: list[str], name: str) -> int:
    """Index of `name` in a set's class list, or -1 when the set has no such class."""
    try:
        return classes.index(name)
    except ValueError:
        return -1
