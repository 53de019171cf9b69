"""``tan register``: frames → absolute fixes against a reference DB."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.command()
@click.argument("frame", type=_FILE, required=False)
@click.option(
    "--frames",
    "frames_csv",
    type=_FILE,
    help="Batch: CSV file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg.",
)
@click.option("--db", "db_path", type=_FILE, required=True, help="Reference DB (tan db build).")
@click.option("--camera", "camera_path", type=_FILE, required=True, help="Camera model JSON or .cahvor.")
@click.option("--prior", "prior_path", type=_FILE, help="Prior pose JSON (single frame).")
@click.option(
    "--sigma-h-m", type=float, default=50.0, show_default=True, help="Prior horizontal 1-σ, metres."
)
@click.option(
    "--sigma-yaw-deg", type=float, default=5.0, show_default=True, help="Prior heading 1-σ, degrees."
)
@click.option("--ground-alt-m", type=float, help="Ellipsoidal height of flat ground, metres.")
@click.option("--dem", "dem_path", type=_FILE, help="Terrain model instead of flat ground.")
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Single frame: fix JSON. Batch: fixes CSV, or a point layer when it ends in .gpkg.",
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--anchor",
    type=click.Choice(["fallback", "fixed", "warm", "standardised", "off"]),
    default="fallback",
    show_default=True,
    help="Against an imagery DB: classify the frame with the stored classifier of the DB tile "
    "under it (fixed centres; warm: a few FCM steps from them; standardised: on the frame's "
    "own feature scale); fallback: fixed, then the frame's own classifier when that gives no "
    "fix; off: the frame's own classifier. Vector DBs store none.",
)
@click.option(
    "--ridge-road/--no-ridge-road",
    default=False,
    show_default=True,
    help="Grey frames: add the width-tested ridge road to the extraction's road mask (opt-in).",
)
@click.option(
    "--ridge-fallback/--no-ridge-fallback",
    default=True,
    show_default=True,
    help="When the colour classes give no fix, try the road from the frame's tone alone "
    "(dark bars of road width) under a stricter fit test.",
)
@click.pass_context
def register(
    ctx: click.Context,
    frame: Path | None,
    frames_csv: Path | None,
    db_path: Path,
    camera_path: Path,
    prior_path: Path | None,
    sigma_h_m: float,
    sigma_yaw_deg: float,
    ground_alt_m: float | None,
    dem_path: Path | None,
    output: Path | None,
    seed: int,
    anchor: str,
    ridge_road: bool,
    ridge_fallback: bool,
) -> None:
    """Register FRAME (or every frame of --frames) to the reference DB: where the camera really is.

    Prints {"ok": true, "lat_deg", "lon_deg", "alt_m", "yaw_deg", "sigma_h_m", "n_matches",
    "modules", "time_ms"} or {"ok": false, "reason"}; a failed registration is an answer, not
    an error (exit code 0).
    """
    from tan_gis._atomic import atomic_write_text
    from tan_gis._errors import ValidationError
    from tan_gis.camera import read_camera, read_pose
    from tan_gis.cli._progress import progress_renderer
    from tan_gis.imagery import read_dem
    from tan_gis.matching.io import fix_row, read_frames_csv, register_file, register_files, write_fixes
    from tan_gis.refdb.io import ReferenceDB

    if (frame is None) == (frames_csv is None):
        raise click.UsageError("give either FRAME (with --prior) or --frames CSV")
    if frame is not None and prior_path is None:
        raise click.UsageError("a single FRAME needs --prior pose.json")
    if (ground_alt_m is None) == (dem_path is None):
        raise ValidationError("give exactly one of --ground-alt-m and --dem")
    for option, value in (("--sigma-h-m", sigma_h_m), ("--sigma-yaw-deg", sigma_yaw_deg)):
        if not (math.isfinite(value) and value > 0):
            raise ValidationError(f"{option} (the prior's 1-σ) must be a finite number > 0, got {value}")
    if ground_alt_m is not None and not math.isfinite(ground_alt_m):
        raise ValidationError(f"--ground-alt-m must be a finite height in metres, got {ground_alt_m}")
    db = ReferenceDB.open(db_path)
    cam = read_camera(camera_path)
    dem = read_dem(dem_path) if dem_path else None
    kw = dict(
        sigma_h_m=sigma_h_m,
        sigma_yaw_deg=sigma_yaw_deg,
        height_m=ground_alt_m,
        dem=dem,
        seed=seed,
        anchor=anchor,
        ridge_road=ridge_road,
        ridge_fallback=ridge_fallback,
    )
    with progress_renderer(ctx.obj["progress"]) as progress:
        if frame is not None:
            assert prior_path is not None
            res = register_file(frame, db, cam, read_pose(prior_path), progress=progress, **kw)  # type: ignore[arg-type]
            text = json.dumps(res.to_dict())
            if output:
                atomic_write_text(output, text + "\n")
            click.echo(text)
            return
        assert frames_csv is not None
        rows = []
        for path, res in register_files(read_frames_csv(frames_csv), db, cam, progress=progress, **kw):
            rows.append(fix_row(path, res))
            if output is None:
                click.echo(json.dumps({"file": path.name, **res.to_dict()}))
    if output is not None:
        write_fixes(rows, output)
        n_ok = sum(bool(r["ok"]) for r in rows)
        click.echo(f"{n_ok} of {len(rows)} frames registered; wrote {output}")
