"""``tan navigate``: INS/EKF navigation of a flight folder into a trajectory GeoPackage."""

from __future__ import annotations

import json
from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer


@click.command()
@click.option(
    "--flight",
    "flight_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    required=True,
    help="Flight folder (flight.json, imu.csv, truth.csv, frames/), e.g. from 'tan simulate flight'.",
)
@click.option(
    "--fixes",
    type=click.Choice(["registration", "simulated", "none"]),
    default=None,
    help="Absolute fixes: 'registration' = each frame registered to --db (the default when --db is "
    "given); 'simulated' = SIMULATED fixes drawn from the flight's truth (noise, dropouts, optional false "
    "fixes), NOT image registration (the default without --db); 'none' = no fixes.",
)
@click.option(
    "--db",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Reference GeoPackage (tan db build): registration fixes.",
)
@click.option(
    "--camera",
    "camera_path",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Camera model for registration (default: the one in flight.json).",
)
@click.option(
    "--ground-alt-m", type=float, default=0.0, show_default=True, help="Flat ground height for registration."
)
@click.option(
    "--flow",
    type=click.Choice(["frames", "simulated", "none"]),
    default="frames",
    show_default=True,
    help="Velocity from optical flow between the frames, simulated from truth, or none.",
)
@click.option("--no-baro", is_flag=True, help="Do not use (simulated) barometric height.")
@click.option("--fix-sigma-m", type=float, default=4.0, show_default=True, help="Simulated fix 1-σ per axis.")
@click.option("--fix-availability", type=float, default=0.8, show_default=True)
@click.option(
    "--false-fixes",
    type=float,
    default=0.0,
    show_default=True,
    help="Fraction of simulated fixes off by 20–300 m.",
)
@click.option(
    "--plot", type=click.Path(dir_okay=False, path_type=Path), help="PNG of error and σ (needs truth)."
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
@click.option("-o", "--out", "out_path", type=click.Path(dir_okay=False, path_type=Path), required=True)
@click.pass_context
def navigate(
    ctx: click.Context,
    flight_dir: Path,
    fixes: str | None,
    db: Path | None,
    camera_path: Path | None,
    ground_alt_m: float,
    flow: str,
    no_baro: bool,
    fix_sigma_m: float,
    fix_availability: float,
    false_fixes: float,
    plot: Path | None,
    seed: int,
    as_json: bool,
    out_path: Path,
) -> None:
    """Fuse IMU, optical flow and fixes; write layers trajectory, trajectory_line and fixes."""
    from tan_gis.navigation.io import navigate_flight, read_flight

    fixes = fixes or ("registration" if db is not None else "simulated")
    fix_source: object = None if fixes == "none" else fixes
    if fixes == "registration":
        if db is None:
            raise click.UsageError("--fixes registration needs --db ref.gpkg")
        from tan_gis.camera import read_camera
        from tan_gis.matching.io import RegistrationFixSource
        from tan_gis.refdb.io import ReferenceDB

        cam = read_camera(camera_path) if camera_path else read_flight(flight_dir).camera
        if cam is None:
            raise click.UsageError(f"{flight_dir}/flight.json has no camera: pass --camera")
        fix_source = RegistrationFixSource(ReferenceDB.open(db), cam, height_m=ground_alt_m, seed=seed)

    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        out = navigate_flight(
            flight_dir,
            out_path,
            fixes=fix_source,  # type: ignore[arg-type]
            flow=None if flow == "none" else flow,
            baro=not no_baro,
            fix_sigma_m=fix_sigma_m,
            fix_availability=fix_availability,
            outlier_fraction=false_fixes,
            plot=plot,
            seed=seed,
            progress=progress,
        )
    summary = out["summary"]
    if as_json:
        click.echo(json.dumps({**summary, "paths": {k: str(v) for k, v in out["paths"].items()}}))
        return
    for k, v in summary.items():
        click.echo(f"{k:<18} {v:.3f}" if isinstance(v, float) else f"{k:<18} {v}")
    for k, v in out["paths"].items():
        click.echo(f"{k:<18} {v}")
