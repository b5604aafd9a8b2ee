"""`cmdash demo` runs the whole workflow on the bundled samples and writes one report page."""

import json


def test_demo_end_to_end(tmp_path, cli):
    out = tmp_path / "demo"
    r = cli(["demo", out, "--json"])
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert set(s["steps"]) == {"tables", "color calibration", "correction", "colour table", "vision", "odometry",
                               "overhead", "log"}
    # It logs its run and says how to view it.
    from cmdash_tools.io.mcaplog import LogReader

    assert f"cmdash view {out / 'run.mcap'}" in s["steps"]["log"]["headline"]
    with LogReader(out / "run.mcap") as log:
        assert len(log) == s["steps"]["log"]["frames"] > 0 and "/vision/percepts" in log.topics
    page = (out / "index.html").read_text()
    for img in ("color_radial_U.png", "segmentation.png", "odometry_square.png", "overhead_overlay_report.png"):
        assert img in page and (out / img).is_file()
    assert any(p.name.startswith("vision_overlay_") for p in out.iterdir())
    # The bundle it built holds every deployable table and passes inspection.
    r = cli(["tables", "inspect", out / "tables", "--json"])
    assert set(json.loads(r.stdout)["tables"]) >= {"radius", "correction_y", "correction_u", "correction_v",
                                                    "colortable", "odometry"}
    assert cli(["demo", out]).exit_code == 1  # exists: refused without --force
