"""`cmdash bench` suites "robots" and "pipeline": they build, run and report (timings are never asserted)."""

from __future__ import annotations

import json

from cmdash_tools import bench as harness
from cmdash_tools.bench.pipeline import STAGES, field_frames, make_pipeline, stage_split

from .conftest import run_cli


def test_suites_registered_and_run():
    res = run_cli(["bench", "--only", "robots", "--only", "pipeline", "--repeats", "1", "--min-time", "0.01", "--json"])
    assert res.exit_code == 0, res.output
    suites = json.loads(res.stdout)["suites"]
    assert set(suites) == {"robots", "pipeline"}
    names = [c["name"] for c in suites["robots"]]
    assert "robot detection on a segmented frame" in names
    det = suites["robots"][names.index("robot detection on a segmented frame")]
    assert det["ours"] > 0 and det["baseline"] > 0 and det["target_rate"] == 20_000.0 and "targets_met" in det
    for case in suites["pipeline"]:
        assert case["target_rate"] == 3_000.0 and case["ours"] > 0
        assert set(case["stages_us"]) == set(STAGES)


def test_stage_split_covers_every_stage():
    ff = field_frames()
    p = make_pipeline(ff)
    split = stage_split(p, ff, fused=False, repeats=1)
    assert all(split[s] > 0 for s in STAGES)
    fused = stage_split(p, ff, fused=True, repeats=1)
    assert fused["correct"] == 0 and fused["segment"] > 0
    assert p.frames == len(ff.frames)
    harness.load_suites()
    assert {"robots", "pipeline"} <= set(harness.SUITES)
