"""`cmdash core build` and `cmdash core test`: the standalone onboard core and its GoogleTest suite."""

from __future__ import annotations

import subprocess
import sys

import click

from .common import emit, json_option, log
from .groups import core


@core.command("build")
@click.option("--sanitize", is_flag=True, help="AddressSanitizer + UndefinedBehaviorSanitizer build.")
@json_option
def build_cmd(sanitize, as_json):
    """Configure and build firmware_core: library, tests, benchmark."""
    from ..core import build_core

    try:
        bd = build_core(sanitize=sanitize, quiet=as_json)
    except (subprocess.CalledProcessError, RuntimeError) as e:
        click.echo(f"error: core build failed: {e}", err=True)
        sys.exit(1)
    emit({"build_dir": str(bd), "sanitize": sanitize}, as_json, f"built firmware_core in {bd}")


@core.command("test")
@click.option("--sanitize", is_flag=True, help="Run the suite under ASan + UBSan.")
@json_option
def test_cmd(sanitize, as_json):
    """Build the core and run its GoogleTest suite (ctest)."""
    from ..core import test_core

    log(f"building and testing firmware_core{' (sanitized)' if sanitize else ''} ...")
    try:
        r = test_core(sanitize=sanitize, quiet=True)
    except (subprocess.CalledProcessError, RuntimeError) as e:
        click.echo(f"error: core build failed: {e}", err=True)
        sys.exit(1)
    tail = [ln for ln in r.stdout.splitlines() if "tests passed" in ln or "tests failed" in ln]
    if as_json:
        emit({"ok": r.returncode == 0, "sanitize": sanitize, "summary": tail[-1] if tail else ""}, True, "")
    else:
        click.echo(r.stdout if r.returncode else (tail[-1] if tail else r.stdout))
    if r.returncode:
        click.echo(r.stderr, err=True)
        sys.exit(1)
