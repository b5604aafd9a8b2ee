"""The Python face of the onboard core: the nanobind module, and the standalone CMake build.

Python never re-implements a per-frame stage: evaluation goes through `_core`, which is built from
exactly the sources in firmware_core/src.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from .paths import FIRMWARE_CORE, ROOT

try:
    from . import _core  # noqa: F401
except ImportError as e:  # pragma: no cover - only without a built package
    raise ImportError(
        "cmdash_tools._core (the onboard core's binding) is not built; install the package with "
        "`python -m pip install -e \".[test]\"`") from e

STATUS_OK = 0


def build_dir(sanitize: bool = False) -> Path:
    """Where `cmdash core build` puts the standalone build (override with CMDASH_CORE_BUILD)."""
    base = Path(os.environ.get("CMDASH_CORE_BUILD", ROOT / "build"))
    return base / ("core-sanitize" if sanitize else "core")


def _run(cmd: list[str], quiet: bool) -> None:
    out = subprocess.DEVNULL if quiet else sys.stderr
    subprocess.run(cmd, check=True, stdout=out, stderr=subprocess.STDOUT if quiet else sys.stderr)


def build_core(sanitize: bool = False, quiet: bool = False, jobs: int | None = None) -> Path:
    """Configure and build firmware_core (library, GoogleTest suite, benchmark); returns the build folder."""
    if shutil.which("cmake") is None:
        raise RuntimeError("cmake is not installed")
    bd = build_dir(sanitize)
    gen = ["-G", "Ninja"] if shutil.which("ninja") and not (bd / "Makefile").exists() else []
    cfg = ["cmake", "-S", str(FIRMWARE_CORE), "-B", str(bd), *gen, "-DCMDASH_WERROR=ON",
           f"-DCMAKE_BUILD_TYPE={'RelWithDebInfo' if sanitize else 'Release'}",
           f"-DCMDASH_SANITIZE={'ON' if sanitize else 'OFF'}"]
    _run(cfg, quiet)
    _run(["cmake", "--build", str(bd), "-j", str(jobs or os.cpu_count() or 2)], quiet)
    return bd


def test_core(sanitize: bool = False, quiet: bool = False) -> subprocess.CompletedProcess:
    """Build the core and run its GoogleTest suite through ctest."""
    bd = build_core(sanitize=sanitize, quiet=quiet)
    env = dict(os.environ)
    if sanitize:
        env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=1")
        env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    return subprocess.run(["ctest", "--test-dir", str(bd), "--output-on-failure", "-j", "2"],
                          capture_output=True, text=True, env=env)
