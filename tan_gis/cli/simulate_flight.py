"""``tan simulate flight``: a UAV flight over waypoints with IMU, truth and rendered frames."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis._errors import ValidationError
from tan_gis.cli._progress import progress_renderer

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.command("flight")
@click.option("--ortho", type=_FILE, required=True, help="Georeferenced orthophoto to fly over.")
@click.option(
    "--waypoints",
    type=_FILE,
    required=True,
    help="CSV: lat_deg,lon_deg,alt_agl_m,speed_m_s (one waypoint a line).",
)
@click.option("--camera", "camera_path", type=_FILE, required=True, help="Nadir pinhole camera JSON.")
@click.option(
    "--ground-alt-m",
    type=float,
    default=0.0,
    show_default=True,
    help="Ellipsoidal height of the flat ground.",
)
@click.option("--imu-rate-hz", type=float, default=100.0, show_default=True)
@click.option("--frame-interval-s", type=float, default=1.0, show_default=True, help="Time between frames.")
@click.option("--effects", default=None, help='Photometric changes of the frames, e.g. "blur=0.6,noise=2".')
@click.option(
    "--seed", type=int, default=0, show_default=True, help="Seeds the IMU errors and frame effects."
)
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), required=True)
@click.pass_context
def flight(
    ctx: click.Context,
    ortho: Path,
    waypoints: Path,
    camera_path: Path,
    ground_alt_m: float,
    imu_rate_hz: float,
    frame_interval_s: float,
    effects: str | None,
    seed: int,
    out_dir: Path,
) -> None:
    """Fly waypoints with coordinated turns; write frames/, truth.csv, imu.csv and flight.json.

    The IMU has the MEMS error model of tan_gis.navigation.ImuErrorModel (defaults), seeded.
    """
    from tan_gis.camera import read_camera
    from tan_gis.camera.pinhole import PinholeCamera
    from tan_gis.imagery import open_raster
    from tan_gis.navigation.io import read_waypoints, write_flight

    cam = read_camera(camera_path)
    if not isinstance(cam, PinholeCamera):
        raise ValidationError(
            f"{camera_path}: the flight camera must be a pinhole model, got {cam.model_name}"
        )
    wps = read_waypoints(waypoints)
    with (
        open_raster(ortho) as source,
        progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress,
    ):
        files = write_flight(
            out_dir,
            wps,
            ortho=source,
            camera=cam,
            ground_alt_m=ground_alt_m,
            imu_rate_hz=imu_rate_hz,
            frame_interval_s=frame_interval_s,
            effects=effects,
            seed=seed,
            progress=progress,
        )
    for name, path in files.items():
        click.echo(f"{name:<8} {path}")
