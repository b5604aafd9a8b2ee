"""Overhead-camera ground truth (docs/overhead.md): `calibrate overhead`, `overhead align`,
`overhead track`, `overhead overlay`, `synth overhead`."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import DataError
from .common import SEED, emit, force_option, json_option, progress, run_command
from .groups import calibrate, overhead, synth


def _report_dir(out: Path, report: str | None, no_report: bool) -> Path | None:
    if no_report:
        return None
    if report:
        return Path(report)
    stem = out.name[:-5] if out.name.endswith(".json") else out.name
    return out.with_name(stem + "_report")


def _load_align(align_path, intrinsics_path):
    from ..overhead.align import load_alignment
    from ..overhead.intrinsics import load_intrinsics

    intr = load_intrinsics(intrinsics_path) if intrinsics_path else None
    al = load_alignment(align_path, intr)
    return al


# ----------------------------------------------------------------------------- calibrate overhead

@calibrate.command("overhead")
@click.argument("images", type=click.Path())
@click.option("--board", "board_path", required=True, type=click.Path(), help="Board file (chessboard or ChArUco).")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False), help="OVERHEAD.json to write.")
@click.option("--model", type=click.Choice(["standard", "fisheye"]), default="standard", show_default=True,
              help="OpenCV's standard (k1 k2 p1 p2 k3) or fisheye (k1..k4) lens model.")
@click.option("--alpha", type=click.FloatRange(0, 1), default=1.0, show_default=True,
              help="Undistorted view: 1 keeps every raw pixel in view, 0 only fully valid pixels.")
@click.option("--report", "report", type=click.Path(file_okay=False),
              help="Report folder (default: OUT's name with _report).")
@click.option("--no-report", is_flag=True, help="Write no report.")
@force_option
@json_option
@run_command
def calibrate_overhead_cmd(images, board_path, out, model, alpha, report, no_report, force, as_json):
    """Intrinsic calibration of the overhead camera from a folder of board IMAGES.

    Views where the board is not found are listed, not fatal. Writes the camera matrix, distortion,
    image size, RMS and per-view reprojection errors, and a report with an undistorted view.
    """
    from ..io.atomic import atomic_dir, check_output, write_json
    from ..overhead.board import load_board
    from ..overhead.intrinsics import calibrate_folder, opencv_reference_rms, write_report

    out = Path(out)
    check_output(out, force)
    rdir = _report_dir(out, report, no_report)
    if rdir is not None:
        check_output(rdir, force)
    board = load_board(board_path)
    intr = calibrate_folder(board, images, model, alpha, progress=lambda it: _iter_progress(it, "detecting board"))
    doc = intr.to_json()
    doc["images"] = str(images)
    # what OpenCV's own calibration, left to itself, reaches on the same detections
    doc["opencv_reference_rms_px"] = opencv_reference_rms(intr.views, intr.size, model)
    if rdir is not None:
        with atomic_dir(rdir, force) as tmp:
            write_report(intr, images, tmp)
        doc["report"] = str(rdir)
    write_json(out, doc)
    K = intr.lens.K
    used = [v for v in intr.views if v.found]
    summary = {"out": str(out), "model": model, "image_size": list(intr.size), "camera_matrix": K.tolist(),
               "distortion": intr.lens.dist.tolist(), "rms_px": intr.rms_px,
               "opencv_reference_rms_px": doc["opencv_reference_rms_px"], "views_used": len(used),
               "views": len(intr.views), "not_found": doc["not_found"],
               "per_view_rms_px": {v.image: v.rms_px for v in used}, "report": doc.get("report")}
    lines = [f"wrote {out}: {model} model, {len(used)}/{len(intr.views)} views, RMS {intr.rms_px:.4f} px "
             f"(OpenCV alone on the same detections: {doc['opencv_reference_rms_px']:.4f} px)",
             f"  fx {K[0, 0]:.3f} fy {K[1, 1]:.3f} cx {K[0, 2]:.3f} cy {K[1, 2]:.3f} px; distortion "
             + " ".join(f"{d:.5g}" for d in intr.lens.dist)]
    if doc["not_found"]:
        lines.append(f"  board not found in: {', '.join(doc['not_found'])}")
    if rdir is not None:
        lines.append(f"  report: {rdir}/index.html")
    emit(summary, as_json, lines)


def _iter_progress(items, label):
    items = list(items)
    with progress(items, label) as bar:
        for x in bar:
            yield x


# ----------------------------------------------------------------------------- overhead align

@overhead.command("align")
@click.option("--intrinsics", "intrinsics_path", required=True, type=click.Path(), help="OVERHEAD.json.")
@click.option("--points", "points_path", type=click.Path(), help="POINTS.json: image and field correspondences.")
@click.option("--auto", "auto_path", type=click.Path(),
              help="An overhead image (or a folder of frames, whose median is used): fit the field's own lines.")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False), help="ALIGN.json to write.")
@click.option("--ransac-mm", type=click.FloatRange(min=0, min_open=True), default=50.0, show_default=True,
              help="RANSAC inlier threshold on the field (with five or more points).")
@click.option("--field", "field_path", type=click.Path(), help="Field model (default: the shipped 2005 field).")
@click.option("--report", "report", type=click.Path(file_okay=False), help="Also write a report folder here.")
@force_option
@json_option
@run_command
def overhead_align_cmd(intrinsics_path, points_path, auto_path, out, ransac_mm, field_path, report, force, as_json):
    """Image-to-field homography of the undistorted overhead view.

    From four or more clicked correspondences (--points; RANSAC from five), or (--auto) by finding the
    field's lines in an overhead image and fitting the field model to them. With both, the points
    give the first guess and the lines refine it. Residuals are in mm on the field.
    """
    import numpy as np

    from ..io.atomic import atomic_dir, check_output, write_json
    from ..model.field import load_field
    from ..overhead.align import align_auto, align_points, median_image, read_points
    from ..overhead.images import list_images, read_bgr
    from ..overhead.intrinsics import load_intrinsics

    if not points_path and not auto_path:
        raise click.UsageError("give --points POINTS.json or --auto IMAGE")
    out = Path(out)
    check_output(out, force)
    if report:
        check_output(report, force)
    intr = load_intrinsics(intrinsics_path)
    fld = load_field(field_path)
    al = None
    if points_path:
        img, fp, view = read_points(points_path)
        al = align_points(intr, img, fp, view, ransac_mm, source=points_path, fld=fld)
    if auto_path:
        p = Path(auto_path)
        if p.is_dir():
            raw = median_image(list_images(p))
        else:
            raw = read_bgr(p) if p.exists() else None
            if raw is None:
                raise DataError(p, "no such image")
        al = align_auto(intr, raw, fld, initial=al, source=auto_path)
        if points_path:
            al.method = "points+auto"
    doc = al.to_json(fld)
    doc["intrinsics_file"] = str(intrinsics_path)
    if report:
        with atomic_dir(report, force) as tmp:
            _align_report(al, fld, raw if auto_path else None, tmp)
        doc["report"] = str(report)
    write_json(out, doc)
    res = np.asarray(al.residuals_mm)
    inl = np.asarray(al.inliers, bool)
    summary = {"out": str(out), "method": al.method, "median_mm": doc["median_mm"], "rms_mm": doc["rms_mm"],
               "max_mm": doc["max_mm"], "inliers": int(inl.sum()), "correspondences": int(len(res)),
               "camera_center": doc["camera_center"], "homography": doc["homography"]}
    if al.method == "points":
        summary["residuals_mm"] = res.tolist()
    emit(summary, as_json, [f"wrote {out}: {al.method} alignment, {int(inl.sum())}/{len(res)} inliers, residual "
                            f"median {doc['median_mm']:.2f} mm, rms {doc['rms_mm']:.2f} mm, max {doc['max_mm']:.2f} mm",
                            "  camera at ({:.0f}, {:.0f}, {:.0f}) mm".format(*doc["camera_center"])])


def _align_report(al, fld, raw, out_dir):
    import numpy as np

    from ..evaluate.report import Report, new_figure
    from ..overhead.overlay import draw_estimates

    rep = Report("Overhead camera: field alignment")
    rep.text(f"Method {al.method}; residual median {np.median(al.residuals_mm):.2f} mm over "
             f"{len(al.residuals_mm)} correspondences.")
    if raw is not None:
        und = al.lens.undistort_image(raw, al.K_u)
        img = draw_estimates(und, al, [], draw_field=True, fld=fld)
        rep.image(np.ascontiguousarray(img[..., ::-1]), "field_model.png", "The field model over the undistorted view")
    fig = new_figure(5, 3)
    ax = fig.add_subplot(1, 1, 1)
    ax.hist(np.asarray(al.residuals_mm), bins=40, color="#37a")
    ax.set_xlabel("residual (mm)")
    ax.set_ylabel("count")
    rep.figure(fig, "residuals.png", "Residuals on the field")
    rep.numbers = {"median_mm": float(np.median(al.residuals_mm))}
    rep.write(out_dir)


# ----------------------------------------------------------------------------- overhead track

@overhead.command("track")
@click.argument("frames_dir", type=click.Path())
@click.option("--align", "align_path", required=True, type=click.Path(), help="ALIGN.json.")
@click.option("--intrinsics", "intrinsics_path", type=click.Path(),
              help="OVERHEAD.json (default: the copy inside ALIGN.json).")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False), help="TRACKS.json to write.")
@click.option("--fps", type=click.FloatRange(0, min_open=True), default=30.0, show_default=True, help="Frame rate when FRAMES has no frames.json.")
@click.option("--teams", default="red,blue", show_default=True, help="Uniform colours, comma-separated.")
@click.option("--marker-color", default="yellow", show_default=True, help="Colour of the heading markers.")
@click.option("--robot-height", type=click.FloatRange(0, 2000), default=200.0, show_default=True,
              help="Height of the uniform patch above the carpet (mm).")
@click.option("--robot", "robot_id",
              help="Track id or team colour that --truth-out/--warmup-out follow (default: the longest track; "
                   "with --warmup, its team).")
@click.option("--truth-out", type=click.Path(dir_okay=False),
              help="Write that robot's trajectory [[t, x, y, theta], ...] (a warm-up run's truth) here.")
@click.option("--warmup", "warmup_path", type=click.Path(dir_okay=False),
              help="A cmdash-warmup/1 file whose runs the frames show (frames.json 'run' per frame).")
@click.option("--warmup-out", type=click.Path(dir_okay=False),
              help="Write --warmup with each run's truth replaced by the tracked trajectory.")
@force_option
@json_option
@run_command
def overhead_track_cmd(frames_dir, align_path, intrinsics_path, out, fps, teams, marker_color, robot_height,
                       robot_id, truth_out, warmup_path, warmup_out, force, as_json):
    """Robot and ball positions on the field per frame, from the overhead FRAMES folder.

    FRAMES holds ordinary colour images (PNG/JPEG) and optionally frames.json with each frame's time
    (and warm-up run); without it the images are taken in name order at --fps.
    """
    from ..io.atomic import check_output, write_json
    from ..overhead.images import load_frames
    from ..overhead.track import HUE_BANDS, TrackerParams, robot_truth, score_tracks, track_frames

    out = Path(out)
    check_output(out, force)
    for p in (truth_out, warmup_out):
        if p:
            check_output(p, force)
    if bool(warmup_path) != bool(warmup_out):
        raise click.UsageError("--warmup and --warmup-out go together")
    team_list = tuple(t.strip() for t in teams.split(",") if t.strip())
    for c in team_list + (marker_color,):
        if c not in HUE_BANDS:
            raise click.BadParameter(f"unknown colour {c!r}; known: {', '.join(HUE_BANDS)}")
    al = _load_align(align_path, intrinsics_path)
    frames = load_frames(frames_dir, fps)
    wu = None
    if warmup_path:
        from ..io.warmup import load_warmup

        wu = load_warmup(warmup_path)
    params = TrackerParams(teams=team_list, marker_color=marker_color, robot_height=robot_height)
    tracks = track_frames(frames, al, params, progress=lambda it: _iter_progress(it, "tracking"))
    tracks["frames_dir"] = str(frames_dir)
    tracks["align"] = str(align_path)
    summary = {"out": str(out), "frames": len(frames), "tracks": tracks["tracks"],
               "ball_frames": sum(f["ball"] is not None for f in tracks["frames"])}
    if any(f.truth for f in frames):
        summary["errors"] = score_tracks(tracks, frames)
    truth_rows = None
    if truth_out:
        rid, truth_rows = robot_truth(tracks, robot_id, source=frames_dir)
        summary["truth_robot"] = rid
        summary["truth_samples"] = len(truth_rows)
    new_wu = None
    if wu is not None:
        new_wu = _warmup_with_tracks(wu, tracks, robot_id, frames_dir, warmup_path)
        summary["warmup_runs"] = len(new_wu.runs)
    write_json(out, tracks)
    if truth_out:
        write_json(truth_out, truth_rows.tolist())
    if new_wu is not None:
        from ..io.warmup import write_warmup

        write_warmup(warmup_out, new_wu, force=True)
    lines = [f"wrote {out}: {len(frames)} frames, {len(tracks['tracks'])} robot track(s), ball in "
             f"{summary['ball_frames']} frames"]
    for i, s in tracks["tracks"].items():
        lines.append(f"  {i}: {s['frames']} frames, heading in {s['with_heading']}")
    if "errors" in summary:
        e = summary["errors"]
        fmt = (lambda v: "n/a" if v is None else f"{v:.1f}")
        lines.append(f"  against the frames' truth: robot median {fmt(e['robot_mm']['median'])} mm, ball median "
                     f"{fmt(e['ball_mm']['median'])} mm, heading median "
                     f"{fmt(None if e['heading_rad']['median'] is None else e['heading_rad']['median'] * 57.29578)} deg")
    if truth_out:
        lines.append(f"  wrote {truth_out}: {len(truth_rows)} poses of {summary['truth_robot']}")
    if new_wu is not None:
        lines.append(f"  wrote {warmup_out}: {len(new_wu.runs)} runs with tracked truth")
    emit(summary, as_json, lines)


def _warmup_with_tracks(wu, tracks, robot_id, frames_dir, warmup_path):
    """The warm-up with every run's truth replaced by the tracked robot's trajectory in that run."""
    import copy

    from ..overhead.track import robot_truth

    runs_seen = sorted({f["run"] for f in tracks["frames"] if f.get("run") is not None})
    if not runs_seen:
        if len(wu.runs) != 1:
            raise DataError(frames_dir, f"frames.json gives no 'run' per frame, and {warmup_path} has "
                                        f"{len(wu.runs)} runs: cannot tell which frames show which run")
        runs_seen = [None]
    new = copy.deepcopy(wu)
    for k in runs_seen:
        idx = 0 if k is None else k
        if idx >= len(new.runs):
            raise DataError(frames_dir, f"frames show run {k}, but {warmup_path} has only {len(new.runs)} runs")
        _, rows = robot_truth(tracks, robot_id, run=k, source=frames_dir)
        if len(rows) < 2:
            raise DataError(frames_dir, f"run {idx}: the robot was tracked (with heading) in {len(rows)} frame(s)")
        new.runs[idx].truth = rows
        new.runs[idx].extra["truth_source"] = "cmdash overhead track"
    new.extra["truth_source"] = "cmdash overhead track"
    return new


# ----------------------------------------------------------------------------- overhead overlay

@overhead.command("overlay")
@click.argument("frames_dir", type=click.Path())
@click.option("--align", "align_path", required=True, type=click.Path(), help="ALIGN.json.")
@click.option("--intrinsics", "intrinsics_path", type=click.Path(),
              help="OVERHEAD.json (default: the copy inside ALIGN.json).")
@click.option("--estimates", "est_path", required=True, type=click.Path(), help="EST.json (cmdash-estimates/1).")
@click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False), help="Folder of PNGs to write.")
@click.option("--fps", type=click.FloatRange(0, min_open=True), default=30.0, show_default=True, help="Frame rate when FRAMES has no frames.json.")
@click.option("--sigma", type=click.FloatRange(0, 100, min_open=True), default=2.0, show_default=True, help="Ellipse size in standard deviations.")
@click.option("--fov-deg", type=click.FloatRange(0, 180, min_open=True, max_open=True), default=56.9, show_default=True, help="The robot camera's horizontal FOV.")
@click.option("--fov-range", type=click.FloatRange(0, 1e5, min_open=True), default=1500.0, show_default=True, help="Length of the FOV wedge (mm).")
@click.option("--draw-field", is_flag=True, help="Also draw the field model's lines.")
@force_option
@json_option
@run_command
def overhead_overlay_cmd(frames_dir, align_path, intrinsics_path, est_path, out, fps, sigma, fov_deg, fov_range,
                         draw_field, force, as_json):
    """Draw a robot's own estimates (pose with a 2-sigma ellipse, its camera's field of view, its
    ball) onto the undistorted overhead frames, as Figure 11 of the CMDash'05 report does."""
    import cv2

    from ..io.atomic import atomic_dir, check_output, write_json
    from ..overhead.images import check_size, load_frames, read_bgr
    from ..overhead.overlay import load_estimates, match_estimates, overlay_frame

    out = Path(out)
    check_output(out, force)
    al = _load_align(align_path, intrinsics_path)
    frames = load_frames(frames_dir, fps)
    est = load_estimates(est_path)
    pairs = match_estimates(frames, est)
    if not pairs:
        raise DataError(est_path, f"no estimate matches a frame of {frames_dir} (by image name or time)")
    written = []
    with atomic_dir(out, force) as tmp:
        for f, e in _iter_progress(pairs, "overlay"):
            raw = read_bgr(f.image)
            check_size(f.image, raw, al.lens.size, "the alignment's image size")
            img = overlay_frame(raw, al, e["robots"], sigma=sigma, fov_deg=fov_deg, fov_range=fov_range,
                                draw_field=draw_field)
            name = Path(f.image.name).with_suffix(".png").name
            if not cv2.imwrite(str(Path(tmp) / name), img):
                raise OSError(f"could not write {name}")
            written.append(name)
        write_json(Path(tmp) / "overlay.json", {"frames": written, "estimates": str(est_path),
                                                "align": str(align_path)})
    emit({"out": str(out), "frames": len(written), "skipped": len(frames) - len(written)}, as_json,
         f"wrote {len(written)} overlay frame(s) to {out}" + (f" ({len(frames) - len(written)} frame(s) had no "
                                                              "estimate)" if len(frames) > len(written) else ""))


# ----------------------------------------------------------------------------- synth overhead

@synth.command("overhead")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--frames", "n_frames", type=click.IntRange(1), default=30, show_default=True, help="Scene frames.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=10.0, show_default=True)
@click.option("--robots", type=click.IntRange(0, 8), default=4, show_default=True)
@click.option("--boards", type=click.IntRange(0), default=15, show_default=True, help="Calibration board images.")
@click.option("--board", "board_type", type=click.Choice(["chessboard", "charuco"]), default="chessboard",
              show_default=True)
@click.option("--model", type=click.Choice(["standard", "fisheye"]), default="standard", show_default=True,
              help="The true lens's distortion model.")
@click.option("--width", type=click.IntRange(160), default=640, show_default=True)
@click.option("--height", type=click.IntRange(120), default=480, show_default=True)
@click.option("--seed", type=SEED, default=0, show_default=True)
@click.option("--warmup-seed", type=SEED, default=None,
              help="Instead of a game, film the warm-up runs of the odometry simulator's robot of this seed "
                   "(with a perfect camera); writes warmup.json and warmup.truth.json.")
@click.option("--warmup", "warmup_path", type=click.Path(dir_okay=False),
              help="Instead of a game, film the runs of this cmdash-warmup/1 file (its truth as the path).")
@click.option("--warmup-fps", type=click.FloatRange(min=0, min_open=True), default=10.0, show_default=True)
@force_option
@json_option
@run_command
def synth_overhead_cmd(out, n_frames, fps, robots, boards, board_type, model, width, height, seed, warmup_seed,
                       warmup_path, warmup_fps, force, as_json):
    """Render the overhead camera's view (known lens and pose) of game scenes or warm-up runs, and
    images of a calibration board through the same lens, with all the truth to test against."""
    from ..io.atomic import check_output
    from ..synth.overhead import clean_warmup, write_overhead_set

    check_output(out, force)
    if warmup_seed is not None and warmup_path:
        raise click.UsageError("give --warmup-seed or --warmup, not both")
    wu, wt = None, None
    if warmup_seed is not None:
        wu, wt = clean_warmup(warmup_seed)
    elif warmup_path:
        from ..io.warmup import load_warmup

        wu = load_warmup(warmup_path)

    def prog(items, label):
        return _iter_progress(items, label)

    s = write_overhead_set(out, n_frames, fps, robots, boards, board_type, model, width, height, seed, wu,
                           warmup_fps, wt, progress=prog, force=force)
    emit(s, as_json, f"wrote {out}: {s['frames']} overhead frames ({model} lens, {width}x{height}), "
                     f"{boards} {board_type} images, points.json, estimates.json"
                     + (f", {s['warmup_runs']} warm-up runs" if wu is not None else ""))
