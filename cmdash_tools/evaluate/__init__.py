"""Scorers and reports (JSON figures, PNG plots, one HTML page per report)."""
