"""True (undistorted) YUV colours of the scene's materials and the class each one is labelled with.

U and V are centred on 128. The renderer and the uniform-surface sets both take their colours from
here, so the colour calibration sees the same surfaces that the field scenes show.
"""

from __future__ import annotations

# name: (Y, U, V), class name
MATERIALS = {
    "carpet": ((95.0, 112.0, 108.0), "green"),
    "line": ((205.0, 128.0, 127.0), "white"),
    "white_wall": ((200.0, 127.0, 129.0), "white"),
    "beacon_white": ((200.0, 128.0, 128.0), "white"),
    "ball": ((140.0, 80.0, 192.0), "orange"),
    "yellow_goal": ((185.0, 55.0, 152.0), "yellow"),
    "skyblue_goal": ((150.0, 172.0, 84.0), "skyblue"),
    "pink": ((165.0, 140.0, 176.0), "pink"),
    "red_uniform": ((80.0, 108.0, 196.0), "red"),
    "blue_uniform": ((42.0, 152.0, 118.0), "blue"),
    "robot_body": ((175.0, 128.0, 130.0), "white"),
    # The other ERS-7 body colours (issue 13): black and dark grey segment as black, silver as white.
    "robot_black": ((30.0, 129.0, 127.0), "black"),
    "robot_darkgrey": ((58.0, 128.0, 128.0), "black"),
    "robot_silver": ((145.0, 130.0, 126.0), "white"),
    "robot_dark": ((40.0, 128.0, 128.0), "black"),
    "background": ((24.0, 128.0, 128.0), "black"),
    # The dark floor around the carpet (the field renderer's ground beyond the carpet).
    "floor": ((34.0, 126.0, 130.0), "black"),
    # What stands past the field's border (issue 13): walls and people's clothes, labelled with the
    # class a colour table would give them (white, orange and green among them, on purpose).
    "wall_white": ((190.0, 128.0, 129.0), "white"),
    "wall_grey": ((110.0, 128.0, 128.0), "none"),
    "wall_blue": ((90.0, 150.0, 112.0), "none"),
    "wall_beige": ((160.0, 118.0, 140.0), "none"),
    "cloth_white": ((195.0, 127.0, 129.0), "white"),
    "cloth_orange": ((135.0, 84.0, 188.0), "orange"),
    "cloth_green": ((92.0, 110.0, 106.0), "green"),
    "cloth_dark": ((38.0, 130.0, 126.0), "black"),
    "cloth_jeans": ((70.0, 148.0, 118.0), "none"),
    "skin": ((150.0, 116.0, 150.0), "none"),
}

# Body colours of the ERS-7s a field holds, by the name the truth gives them.
BODY_MATERIALS = {"white": "robot_body", "black": "robot_black", "dark_grey": "robot_darkgrey",
                  "silver": "robot_silver"}
WALL_MATERIALS = ("wall_white", "wall_grey", "wall_blue", "wall_beige", "background")
CLOTH_MATERIALS = ("cloth_white", "cloth_orange", "cloth_green", "cloth_dark", "cloth_jeans")

# The flat surfaces of a uniform (colour calibration) set, as the report used them.
UNIFORM_SURFACES = {"yellow_goal": "yellow_goal", "skyblue_goal": "skyblue_goal", "white_wall": "white_wall"}


def material_yuv(name: str) -> tuple[float, float, float]:
    return MATERIALS[name][0]


def material_class(name: str) -> str:
    return MATERIALS[name][1]
