"""Overhead-camera ground truth (docs/overhead.md): lens and intrinsics, field alignment, robot and
ball tracking, overlays of a robot's estimates. Offline Python on OpenCV; nothing here runs onboard."""
