"""Odometry calibration from warm-up runs (CMDash'05 report, section 6.3) and the square test.

fit: max speeds, accelerations, scales and strafe_turn from a `cmdash-warmup/1` file.
pipeline: the Python face of the core's motion pipeline (the odometry table's parameters).
square: the UMBmark-style check through the core's pipeline. workflow: what the commands and the
demo call. sweep: the accuracy sweep over many simulated robots.
"""
