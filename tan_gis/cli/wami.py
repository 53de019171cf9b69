"""``tan wami``: calibrate a WAMI rig from map features / GCPs, geo-correct mover tracks.

Option parsing and printing only; the work is :func:`tan_gis.wami.run.calibrate_dir` and
:func:`tan_gis.wami.run.correct_dir`.
"""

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
@click.option(
    "--frames", "max_frames", type=click.IntRange(1), default=None, help="Use only the first N frame sets."
)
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
    from tan_gis.wami.run import calibrate_dir, write_calibration

    if db_path is None and gcp_path is None:
        raise ValidationError("tan wami calibrate needs --db (automatic) or --gcps (manual), or both")
    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        res = calibrate_dir(wami_dir, db=db_path, gcps=gcp_path, max_frames=max_frames, progress=progress)
    for issue in res.issues:
        click.echo(f"warning: {issue}", err=True)
    write_calibration(res, out_path)
    for name, v in res.solution.per_camera.items():
        click.echo(
            f"{name}: {v['points']} points ({v['rejected']} rejected), "
            f"RMS {v['rms_before_px']:.2f} px -> {v['rms_after_px']:.2f} px"
            + ("" if v.get("calibrated", True) else "  NOT CALIBRATED")
        )
    click.echo(res.message)
    click.echo(json.dumps(res.correction.summary()))
    if not res.consistent:
        click.echo("warning: " + res.message, err=True)
    if res.uncalibrated:
        click.echo(
            f"warning: cameras {list(res.uncalibrated)} not calibrated (no usable correspondences): "
            "nominal mount + the shared attitude/position correction; σ from the mount prior",
            err=True,
        )


@wami.command()
@click.argument("wami_dir", type=_DIR)
@click.option("--rig", "rig_path", type=_FILE, required=True, help="Corrected (or nominal) rig JSON.")
@click.option("--detections", "det_path", type=_FILE, default=None, help="CSV frame,camera,col,row,time.")
@click.option(
    "--frames", "max_frames", type=click.IntRange(1), default=None, help="Use only the first N frame sets."
)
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
    from tan_gis.wami.run import correct_dir, write_correction

    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        movers, tracks, s = correct_dir(
            wami_dir, rig_path, detections=det_path, max_frames=max_frames, progress=progress
        )
    write_correction(out_path, movers, tracks)
    if s.uncalibrated:
        click.echo(
            f"warning: {rig_path.name} flags cameras {list(s.uncalibrated)} as not calibrated: their movers "
            "keep the mount error (sigma_m from the mount prior)",
            err=True,
        )
    click.echo(f"{s.detections} detections, {s.movers} in {s.tracks} tracks -> {out_path}")
