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
    "robot_dark": ((40.0, 128.0, 128.0), "black"),
    "background": ((24.0, 128.0, 128.0), "black"),
    # The dark floor around the carpet (the field renderer's ground beyond the carpet).
    "floor": ((34.0, 126.0, 130.0), "black"),
}

# The flat surfaces of a uniform (colour calibration) set, as the report used them.
UNIFORM_SURFACES = {"yellow_goal": "yellow_goal", "skyblue_goal": "skyblue_goal", "white_wall": "white_wall"}


def material_yuv(name: str) -> tuple[float, float, float]:
    return MATERIALS[name][0]


def material_class(name: str) -> str:
    return MATERIALS[name][1]
