"""Where the shipped data lives."""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
ROOT = PACKAGE_DIR.parent
CALIB_DATA = ROOT / "calib_data"
FIRMWARE_CORE = ROOT / "firmware_core"
