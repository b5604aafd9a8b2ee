"""Outputs never replace inputs (except the in-place bundle update), permissions follow the umask,
SIGTERM / SIGINT clean up and exit 143 / 130, piped progress is lines (issue 20)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from cmdash_tools.cli import main

from . import independent_data as D
from .conftest import TEKKOTSU

TM, COL = TEKKOTSU / "7general.tm", TEKKOTSU / "default.col"


def invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_mtime_ns, p.stat().st_size) for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("outputs")
    D.uniform_set(d / "uni", 8, seed=7)
    D.field_set(d / "field", 3)
    for args in (["calibrate", "color", d / "uni", "-o", d / "T"],
                 ["tables", "import", TM, "--colors", COL, "-o", d / "T", "--tables", d / "T"]):
        res = invoke(args)
        assert res.exit_code == 0, res.stderr
    return d


@pytest.mark.parametrize("args,named", [
    (["segment", "--tables", "{d}/T", "{d}/field", "-o", "{d}/T", "--force"], "is the input --tables"),
    (["correct", "--tables", "{d}/T", "{d}/field", "-o", "{d}/field", "--force"], "is the input SET"),
    (["correct", "--tables", "{d}/T", "{d}/field", "-o", "{d}/field/corrected"], "lies inside the input SET"),
    (["correct", "--tables", "{d}/T", "{d}/field", "-o", "{d}", "--force"], "contains the input"),
    (["detect", "--tables", "{d}/T", "{d}/field", "-o", "{d}/field/set.json", "--force"], "lies inside the input"),
    (["train", "colortable", "{d}/field", "-o", "{d}/field", "--force"], "is the input LABELLED_SET"),
    (["tables", "export", "{d}/T", "--to", "tm", "-o", "{d}/T/x.tm"], "lies inside the input TABLES_PATH"),
], ids=["segment-onto-tables", "correct-onto-set", "correct-inside-set", "correct-onto-parent", "detect-onto-set-json",
        "train-onto-set", "export-into-bundle"])
def test_an_output_that_is_contains_or_lies_in_an_input_is_refused(base, tmp_path, args, named):
    d = tmp_path / "in"
    shutil.copytree(base, d)
    before = tree(tmp_path)
    res = invoke([a.format(d=d) for a in args])
    assert res.exit_code == 1, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0], res.stderr
    assert tree(tmp_path) == before  # the input untouched, nothing written


def test_the_in_place_bundle_update_is_allowed(base, tmp_path):
    d = tmp_path / "in"
    shutil.copytree(base, d)
    res = invoke(["tables", "import", TM, "--colors", COL, "--tables", d / "T", "-o", d / "T", "--json"])
    assert res.exit_code == 0, res.stderr
    manifest = json.loads((d / "T" / "manifest.json").read_text())
    assert {"radius", "colortable"} <= set(manifest["tables"])


def _modes(root: Path) -> set[tuple[str, int]]:
    out = {("d" if root.is_dir() else "f", stat.S_IMODE(root.stat().st_mode))}
    for p in root.rglob("*"):
        out.add(("d" if p.is_dir() else "f", stat.S_IMODE(p.stat().st_mode)))
    return out


@pytest.mark.parametrize("umask,files,dirs", [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700), (0o002, 0o664, 0o775)])
def test_outputs_honour_the_umask(base, tmp_path, umask, files, dirs):
    old = os.umask(umask)
    try:
        for args in (["segment", "--tables", base / "T", base / "field", "-o", tmp_path / "seg"],
                     ["tables", "import", TM, "--colors", COL, "-o", tmp_path / "bundle"],
                     ["synth", "warmup", tmp_path / "w.json", "--seed", "1"]):
            res = invoke(args)
            assert res.exit_code == 0, res.stderr
    finally:
        os.umask(old)
    for out in ("seg", "bundle", "w.json", "w.truth.json"):
        assert _modes(tmp_path / out) <= {("f", files), ("d", dirs)}, (out, _modes(tmp_path / out))


def _cmdash(args, **kw):
    return subprocess.Popen([sys.executable, "-c", "from cmdash_tools.cli import main; main()", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_mid_run_cleans_up_and_exits_with_its_code(tmp_path, sig, code):
    out = tmp_path / "F"
    p = _cmdash(["synth", "field", out, "--frames", "2000", "--supersample", "1"])
    try:
        deadline = time.time() + 120
        # Wait until the render is under way: its temporary folder beside OUT holds frames.
        while time.time() < deadline and not any(tmp_path.glob(".F.*/frames/*.png")):
            assert p.poll() is None, p.communicate()
            time.sleep(0.1)
        assert any(tmp_path.glob(".F.*/frames/*.png"))
        p.send_signal(sig)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("error: ")
    assert list(tmp_path.iterdir()) == []  # no output, no temporary, no sidecar


def test_piped_progress_is_lines(base, tmp_path):
    p = _cmdash(["correct", "--tables", base / "T", base / "field", "-o", tmp_path / "C"])
    _, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "correcting 3/3" in err.splitlines()


@pytest.mark.parametrize("args,last", [
    (["synth", "field", "{t}/F", "--frames", "2", "--supersample", "1"], "rendering 2/2"),
    (["synth", "run", "{t}/R", "--seconds", "1", "--rate", "5", "--supersample", "1"], "rendering 5/5"),
])
def test_piped_progress_of_the_renderers_is_lines(args, last, tmp_path):
    p = _cmdash([a.format(t=tmp_path) for a in args])
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert last in err.splitlines() and "rendering 1/" in err, err
