"""``tan camera``: inspect, convert and project camera models.

Library modules are imported inside the commands (here and in every ``tan_gis.cli`` module) so
that ``tan --help`` and ``tan --version`` start fast.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.group()
def camera() -> None:
    """Camera models: info, convert (pinhole ↔ CAHVOR), footprint on the ground."""


@camera.command()
@click.argument("path", type=_FILE)
@click.option("--json", "as_json", is_flag=True, help="Print JSON for machines.")
def info(path: Path, as_json: bool) -> None:
    """Show a camera file (JSON or .cahvor) and its derived quantities."""
    from tan_gis.camera import CAHVORCamera, camera_to_dict, read_camera

    cam = read_camera(path)
    d = camera_to_dict(cam)
    if isinstance(cam, CAHVORCamera):
        d["derived"] = {"hs": cam.hs, "hc": cam.hc, "vs": cam.vs, "vc": cam.vc, "theta_deg": cam.theta_deg}
    else:
        d["derived"] = {"fov_deg": list(cam.fov_deg)}
    if as_json:
        click.echo(json.dumps(d, indent=2))
        return
    click.echo(f"{path}: {cam.model_name} camera, {cam.width} × {cam.height} px")
    for key, value in d.items():
        if key not in ("model", "width", "height"):
            click.echo(f"  {key:<11} {value}")


@camera.command()
@click.argument("path", type=_FILE)
@click.option(
    "--to", "target", type=click.Choice(["pinhole", "cahvor", "cahv"]), required=True, help="Target model."
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output file (.json, or .cahvor for CAHVOR).",
)
def convert(path: Path, target: str, output: Path) -> None:
    """Convert a camera model and report the conversion residual in pixels."""
    from tan_gis.camera import (
        CAHVORCamera,
        PinholeCamera,
        cahvor_to_pinhole,
        pinhole_to_cahvor,
        read_camera,
        write_camera,
    )

    cam = read_camera(path)
    if target == "pinhole":
        if not isinstance(cam, CAHVORCamera):
            raise click.UsageError(f"{path} is already a pinhole model")
        result = cahvor_to_pinhole(cam)
    else:
        if not isinstance(cam, PinholeCamera):
            raise click.UsageError(f"{path} is already a CAHVOR model")
        result = pinhole_to_cahvor(cam, distortion=target == "cahvor")
    write_camera(result.camera, output)
    click.echo(f"wrote {output}: residual RMS {result.rms_px:.3g} px, max {result.max_px:.3g} px")


@camera.command()
@click.argument("path", type=_FILE)
@click.option(
    "--pose",
    "pose_path",
    type=_FILE,
    required=True,
    help="Pose JSON (lat_deg, lon_deg, alt_m, roll/pitch/yaw_deg).",
)
@click.option("--rig", "is_rig", is_flag=True, help="PATH is a rig JSON: one footprint per camera.")
@click.option("--ground-alt-m", type=float, help="Ellipsoidal height of flat ground, metres.")
@click.option("--dem", "dem_path", type=_FILE, help="DEM raster for the ground instead.")
@click.option(
    "--geoid-offset-m",
    type=float,
    default=0.0,
    show_default=True,
    help="Added to DEM heights to make them ellipsoidal.",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output GeoPackage (layer 'footprints').",
)
def footprint(
    path: Path,
    pose_path: Path,
    is_rig: bool,
    ground_alt_m: float | None,
    dem_path: Path | None,
    geoid_offset_m: float,
    output: Path,
) -> None:
    """Project the image border of a camera (or every camera of a rig) onto the ground."""
    if (ground_alt_m is None) == (dem_path is None):
        raise click.UsageError("give exactly one of --ground-alt-m or --dem")
    from tan_gis.camera import footprint_layer, read_camera, read_pose, read_rig
    from tan_gis.imagery import read_dem
    from tan_gis.vector_io import write_layers

    cams = read_rig(path).cameras if is_rig else (read_camera(path),)
    dem = read_dem(dem_path, geoid_offset_m=geoid_offset_m) if dem_path else None
    layer = footprint_layer(cams, read_pose(pose_path), height_m=ground_alt_m, dem=dem)
    write_layers(output, {"footprints": layer})
    for row in layer.itertuples():
        click.echo(
            f"{row.camera_id:<12} area {row.area_m2 / 1e6:8.4f} km²  GSD {row.gsd_centre_m:.3f} m/px  AGL {row.alt_agl_m:.1f} m"
        )
    click.echo(f"wrote {output} (layer 'footprints', {layer.crs.to_string()})")
