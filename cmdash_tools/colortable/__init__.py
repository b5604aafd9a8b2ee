"""Colour tables: training (train.py), CMVision colors.txt and Tekkotsu .tm/.col interchange
(interchange.py, convert.py), and the onboard segmentation's Python face (onboard.py, segment.py).
See docs/colortable.md."""
