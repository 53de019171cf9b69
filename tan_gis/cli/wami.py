"""``tan wami``: calibrate a WAMI rig from map features / GCPs, geo-correct mover tracks."""

from __future__ import annotations

import json
from pathlib import Path

import click

from tan_gis._errors import ValidationError
from tan_gis.cli._progress import progress_renderer

_DIR = click.Path(exists=True, file_okay=False, path_type=Path)
_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.group()
def wami() -> None:
    """WAMI mapping: rig calibration and geo-correction of movers."""


@wami.command()
@click.argument("wami_dir", type=_DIR)
@click.option("--db", "db_path", type=_FILE, default=None, help="Reference DB (automatic calibration).")
@click.option("--gcps", "gcp_path", type=_FILE, default=None, help="GCPs: CSV or ODM gcp_list.txt (manual).")
@click.option("--frames", "max_frames", type=int, default=None, help="Use only the first N frame sets.")
@click.option("-o", "--out", "out_path", type=click.Path(dir_okay=False, path_type=Path), required=True)
@click.pass_context
def calibrate(
    ctx: click.Context,
    wami_dir: Path,
    db_path: Path | None,
    gcp_path: Path | None,
    max_frames: int | None,
    out_path: Path,
) -> None:
    """Estimate mount corrections and the navigation bias; write the corrected rig JSON.

    With --gcps: phase 1 (least squares on the GCPs; bad lines are reported, never fatal
    unless fewer than 8 points remain). With --db: phase 2 (DB intersections found in every
    frame). Both: GCPs first, then the automatic pass starts from their solution.
    """
    from tan_gis.wami.calibrate import residual_table, solve_rig
    from tan_gis.wami.io import load_map_features, read_frame_gray, read_gcps, read_wami, write_corrected_rig
    from tan_gis.wami.pipeline import auto_calibrate, gcp_correspondences

    if db_path is None and gcp_path is None:
        raise ValidationError("tan wami calibrate needs --db (automatic) or --gcps (manual), or both")
    data = read_wami(wami_dir)
    frames = data.frames
    if max_frames is not None:
        frames = frames[frames.frame < max_frames]
    rep: dict[str, object] = {}
    initial = None
    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        if gcp_path is not None:
            gcps = read_gcps(gcp_path, data.rig)
            for issue in gcps.issues:
                click.echo(f"warning: {gcps.source}: {issue}", err=True)
            obs = gcp_correspondences(gcps, data.rig, data.poses)
            sol = solve_rig(data.rig, data.poses, obs, loss="linear")
            initial = sol.correction
            rep["manual"] = {
                "points": len(obs),
                "message": sol.message,
                "per_camera": sol.per_camera,
                "residuals": residual_table(data.rig, data.poses, obs, sol),
                "bad_lines": [str(i) for i in gcps.issues],
            }
        if db_path is not None:
            feats = load_map_features(db_path)
            res = auto_calibrate(
                frames, read_frame_gray, data.rig, data.poses, feats, initial=initial, progress=progress
            )
            sol = res.solution
            rep["automatic"] = {"passes": res.passes, "message": sol.message, "per_camera": sol.per_camera}
    rep["correction"] = sol.correction.summary()
    write_corrected_rig(data.rig, sol.correction, out_path, rep)
    for name, v in sol.per_camera.items():
        click.echo(
            f"{name}: {v['points']} points ({v['rejected']} rejected), RMS {v['rms_before_px']:.2f} px -> {v['rms_after_px']:.2f} px"
        )
    click.echo(sol.message)
    click.echo(json.dumps(sol.correction.summary()))
    if not sol.consistent:
        click.echo("warning: " + sol.message, err=True)


@wami.command()
@click.argument("wami_dir", type=_DIR)
@click.option("--rig", "rig_path", type=_FILE, required=True, help="Corrected (or nominal) rig JSON.")
@click.option("--detections", "det_path", type=_FILE, default=None, help="CSV frame,camera,col,row,time.")
@click.option("--frames", "max_frames", type=int, default=None, help="Use only the first N frame sets.")
@click.option("-o", "--out", "out_path", type=click.Path(dir_okay=False, path_type=Path), required=True)
@click.pass_context
def correct(
    ctx: click.Context,
    wami_dir: Path,
    rig_path: Path,
    det_path: Path | None,
    max_frames: int | None,
    out_path: Path,
) -> None:
    """Detect (or read) movers, geo-code them through the rig, track them; write movers.gpkg.

    Layers ``movers`` (points) and ``tracks`` (lines). With the nominal rig.json the output is
    the uncorrected baseline.
    """
    from tan_gis.wami.io import read_corrected_rig, read_detections, read_wami, write_mover_layers
    from tan_gis.wami.movers import mover_layers
    from tan_gis.wami.pipeline import detect_all, geocode_tracks

    data = read_wami(wami_dir)
    rig, corr = read_corrected_rig(rig_path)
    if [c.name for c in rig.cameras] != [c.name for c in data.rig.cameras]:
        raise ValidationError(
            f"{rig_path}: cameras {[c.name for c in rig.cameras]} are not those of {wami_dir}/rig.json"
        )
    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        if det_path is not None:
            det = read_detections(det_path, data.rig, len(data.poses))
        else:
            frames = data.frames if max_frames is None else data.frames[data.frames.frame < max_frames]
            det = detect_all(frames, data.rig, data.poses, data.times_s, progress=progress)
        out = geocode_tracks(rig, corr, data.poses, data.times_s, det)
    movers, tracks = mover_layers(
        out["lla"],
        out["raw_lla"],
        out["time_s"],
        out["track_id"],
        out["camera_id"],
        out["sigma_m"],
        out["crs"],
    )
    write_mover_layers(out_path, movers, tracks)
    click.echo(f"{len(det)} detections, {len(movers)} in {len(tracks)} tracks -> {out_path}")
