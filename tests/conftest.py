import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
TEKKOTSU = ROOT / "tests" / "data" / "tekkotsu"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def run_cli(args, **kw):
    """Run `cmdash ARGS` in-process; returns click's Result."""
    from click.testing import CliRunner

    from cmdash_tools.cli import main

    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, **kw)


@pytest.fixture
def cli():
    return run_cli
