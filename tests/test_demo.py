"""`cmdash demo` runs the whole workflow on the bundled samples and writes one report page."""

import json


def test_demo_end_to_end(tmp_path, cli):
    out = tmp_path / "demo"
    r = cli(["demo", out, "--json"])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert set(s["steps"]) == {"tables", "color calibration", "correction", "colour table", "vision", "localization",
                               "odometry", "overhead", "world model", "log"}
    # Every figure beside its target; the summary names each one that misses it.
    figures = [f for step in s["steps"].values() for f in step.get("figures", [])]
    assert {"colour table", "vision", "odometry"} <= {n for n, st in s["steps"].items() if st.get("figures")}
    # A figure with nothing to score (no goals or beacons in the sample truth) is n/a, never "met".
    assert all(isinstance(f["met"], bool) == (f["value"] is not None) for f in figures if f["target"] is not None)
    assert s["not_met"] == [f["figure"] for f in figures if f["met"] is False]
    assert any(f["figure"].startswith("recall of ") for f in s["steps"]["colour table"]["figures"])
    # It logs its run and says how to view it.
    from cmdash_tools.io.mcaplog import LogReader

    assert f"cmdash view {out / 'run.mcap'}" in s["steps"]["log"]["headline"]
    with LogReader(out / "run.mcap") as log:
        assert len(log) == s["steps"]["log"]["frames"] > 0 and "/vision/percepts" in log.topics
    page = (out / "index.html").read_text()
    for img in ("color_radial_U.png", "segmentation.png", "odometry_square.png", "overhead_overlay_report.png",
                "localization_trajectory.png"):
        assert img in page and (out / img).is_file()
    assert any(p.name.startswith("vision_overlay_") for p in out.iterdir())
    assert "localization/index.html" in page and (out / "localization" / "index.html").is_file()
    # The bundle it built holds every deployable table and passes inspection.
    r = cli(["tables", "inspect", out / "tables", "--json"])
    assert set(json.loads(r.stdout)["tables"]) >= {"radius", "correction_y", "correction_u", "correction_v",
                                                    "colortable", "odometry"}
    assert cli(["demo", out]).exit_code == 1  # exists: refused without --force
