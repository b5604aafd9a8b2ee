"""cmdash: calibration and vision toolkit for ERS-7 soccer robots (offline half)."""

__version__ = "0.1.0"
