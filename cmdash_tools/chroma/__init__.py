"""Chromatic distortion of the ERS-7 camera: the model, its simplex fit, and table generation."""
