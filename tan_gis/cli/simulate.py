"""``tan simulate``: procedural worlds and camera frames."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)

# The default world centre, as in tan_gis.sim.world.DEFAULT_ORIGIN: repeated here (a test checks
# they agree) because importing tan_gis.sim.world pulls in geopandas and scipy, which would make
# every `tan --help` slow.
DEFAULT_ORIGIN: tuple[float, float] = (-34.90, 138.60)


@click.group()
def simulate() -> None:
    """Simulation: procedural worlds (vectors, orthophotos, movers) and rendered frames."""


@simulate.command()
@click.option(
    "-o",
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="Output folder.",
)
@click.option("--size-km", type=float, default=3.0, show_default=True, help="Side of the square world.")
@click.option(
    "--gsd-m", type=float, default=0.5, show_default=True, help="Orthophoto ground sample distance, m/px."
)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--epochs",
    type=click.IntRange(1, 2),
    default=2,
    show_default=True,
    help="1, or 2 for a second season with changes.",
)
@click.option(
    "--osm",
    "osm_path",
    type=_FILE,
    help="Lay the world out from a real OSM extract (.osm.pbf or .osm) instead.",
)
@click.option(
    "--lat",
    type=float,
    default=DEFAULT_ORIGIN[0],
    show_default=True,
    help="Centre latitude (procedural worlds).",
)
@click.option(
    "--lon",
    type=float,
    default=DEFAULT_ORIGIN[1],
    show_default=True,
    help="Centre longitude (procedural worlds).",
)
@click.option("--movers", "n_movers", type=int, default=40, show_default=True, help="Vehicles to drive.")
@click.option("--workers", type=int, default=None, help="Processes for rendering (default: CPU count).")
@click.pass_context
def world(
    ctx: click.Context,
    out_dir: Path,
    size_km: float,
    gsd_m: float,
    seed: int,
    epochs: int,
    osm_path: Path | None,
    lat: float,
    lon: float,
    n_movers: int,
    workers: int | None,
) -> None:
    """Generate a georeferenced world: vectors.gpkg, orthophotos per epoch, movers."""
    from tan_gis.sim.io import write_world
    from tan_gis.sim.world import WorldSpec, layout_from_osm

    spec = WorldSpec(
        size_m=size_km * 1000.0, gsd_m=gsd_m, seed=seed, epochs=epochs, origin_lat_deg=lat, origin_lon_deg=lon
    )
    with progress_renderer(ctx.obj["progress"]) as progress:
        layout = layout_from_osm(osm_path, spec) if osm_path else None
        files = write_world(
            layout.spec if layout else spec,
            out_dir,
            layout=layout,
            n_movers=n_movers,
            workers=workers,
            progress=progress,
        )
    for name, path in files.items():
        click.echo(f"{name:<15} {path}")


@simulate.command()
@click.option("--ortho", type=_FILE, required=True, help="Georeferenced orthophoto to fly over.")
@click.option("--camera", "camera_path", type=_FILE, help="Camera file (JSON or .cahvor).")
@click.option("--rig", "rig_path", type=_FILE, help="Rig JSON instead: one frame per camera per pose.")
@click.option(
    "--poses", type=_FILE, required=True, help="CSV: time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg."
)
@click.option("--ground-alt-m", type=float, help="Ellipsoidal height of flat ground, metres.")
@click.option("--dem", "dem_path", type=_FILE, help="DEM for the ground instead.")
@click.option("--effects", default=None, help='Photometric changes, e.g. "season=autumn,blur=1.2,jpeg=80".')
@click.option(
    "--movers", "movers_path", type=_FILE, help="movers.gpkg of a world: vehicles drawn at each frame's time."
)
@click.option("--format", "image_format", type=click.Choice(["png", "jpg"]), default="png", show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), required=True)
@click.pass_context
def frames(
    ctx: click.Context,
    ortho: Path,
    camera_path: Path | None,
    rig_path: Path | None,
    poses: Path,
    ground_alt_m: float | None,
    dem_path: Path | None,
    effects: str | None,
    movers_path: Path | None,
    image_format: str,
    seed: int,
    out_dir: Path,
) -> None:
    """Render camera frames over an orthophoto at given poses, with truth.csv."""
    if (camera_path is None) == (rig_path is None):
        raise click.UsageError("give exactly one of --camera or --rig")
    if (ground_alt_m is None) == (dem_path is None):
        raise click.UsageError("give exactly one of --ground-alt-m or --dem")
    from tan_gis.camera import read_camera, read_poses_csv, read_rig
    from tan_gis.imagery import open_raster, read_dem
    from tan_gis.sim.io import read_movers, write_frames

    cams = read_rig(rig_path) if rig_path else read_camera(camera_path)  # type: ignore[arg-type]
    times, pose_list = read_poses_csv(poses)
    dem = read_dem(dem_path) if dem_path else None
    movers = read_movers(movers_path) if movers_path else None
    with open_raster(ortho) as source, progress_renderer(ctx.obj["progress"]) as progress:
        files = write_frames(
            source,
            cams,
            times,
            pose_list,
            out_dir,
            height_m=ground_alt_m,
            dem=dem,
            effects=effects,
            movers=movers,
            image_format=image_format,
            seed=seed,
            progress=progress,
        )
    click.echo(f"wrote {len(pose_list)} pose(s) to {files['frames']} and {files['truth']}")
    if files["poor_frames"]:
        click.echo(
            f"warning: {files['poor_frames']} frame(s) have less than half of their pixels on the ortho (truth.csv: valid_fraction)",
            err=True,
        )
