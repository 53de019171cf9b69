"""``tan extract``: semantic features of a georeferenced image or an onboard frame, as GeoPackage layers."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis._errors import RasterError, ValidationError
from tan_gis.cli._progress import progress_renderer

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.command()
@click.argument("image", type=_FILE)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Output GeoPackage.",
)
@click.option(
    "--road-mask",
    "mask_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the road mask as a GeoTIFF (debugging).",
)
@click.option("--source", default="imagery", show_default=True, help="Value of the 'source' column.")
@click.option("--epoch", default="", help="Value of the 'epoch' column (e.g. 2014).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "--model",
    "model_path",
    type=_FILE,
    help="Supervised road model (tan classify train) instead of the unsupervised classifier.",
)
@click.option("--camera", "camera_path", type=_FILE, help="Onboard frame: its camera model (JSON/.cahvor).")
@click.option("--pose", "pose_path", type=_FILE, help="Onboard frame: the camera carrier's pose (JSON).")
@click.option(
    "--ground-alt-m",
    type=float,
    help="Onboard frame: ellipsoidal height of flat ground, metres (same datum as the pose).",
)
@click.option("--dem", "dem_path", type=_FILE, help="Onboard frame: terrain model instead of flat ground.")
@click.option("--gsd-m", type=float, help="Onboard frame: GSD of the rectified image (default: the frame's).")
@click.option(
    "--treat-as-image",
    is_flag=True,
    help="Extract from a single-band signed/float raster, which is otherwise refused as elevation data.",
)
@click.pass_context
def extract(
    ctx: click.Context,
    image: Path,
    output: Path,
    mask_path: Path | None,
    source: str,
    epoch: str,
    seed: int,
    model_path: Path | None,
    camera_path: Path | None,
    pose_path: Path | None,
    ground_alt_m: float | None,
    dem_path: Path | None,
    gsd_m: float | None,
    treat_as_image: bool,
) -> None:
    """Extract intersections, road centrelines, water bodies, shorelines and vegetation edges.

    IMAGE is a georeferenced raster (GeoTIFF or any GDAL raster); a single-band 0/1 or 0/255
    raster is taken as a road mask. An onboard frame (plain JPEG/PNG) needs --camera, --pose
    and --ground-alt-m or --dem: it is rectified onto the ground first.
    """
    from tan_gis.camera import read_camera, read_pose
    from tan_gis.features.extract import LAYERS, extract_features
    from tan_gis.imagery import read_dem, read_image
    from tan_gis.imagery.classify import Classification
    from tan_gis.imagery.io import raster_kind, read_plain_image, write_mask
    from tan_gis.imagery.onboard import rectify_frame
    from tan_gis.imagery.supervised import load_model
    from tan_gis.vector_io import write_layers

    onboard = camera_path is not None or pose_path is not None
    if onboard:
        if camera_path is None or pose_path is None:
            raise ValidationError("an onboard frame needs both --camera and --pose")
        if (ground_alt_m is None) == (dem_path is None):
            raise ValidationError("an onboard frame needs exactly one of --ground-alt-m and --dem")
        cam, pose = read_camera(camera_path), read_pose(pose_path)  # small files first: fail fast
        frame = read_plain_image(image, gsd_m=1.0)
        img = rectify_frame(
            frame,
            cam,
            pose,
            height_m=ground_alt_m,
            dem=read_dem(dem_path) if dem_path else None,
            gsd_m=gsd_m,
        )
        kind = "image"
    else:
        kind = raster_kind(image)
        if kind == "elevation" and not treat_as_image:
            raise RasterError(
                f"raster {image} is one band of signed or floating-point values: elevation or measurement "
                "data, not imagery; use it as --dem, or pass --treat-as-image to extract from it anyway"
            )
        img = read_image(image)
    if kind == "mask":
        classification: Classification | None = Classification.from_mask(img.grey > 0.5, img.valid)
    else:
        classification = load_model(model_path).classify(img) if model_path else None
    with progress_renderer(ctx.obj["progress"]) as progress:
        fs = extract_features(
            img, classification=classification, source=source, epoch=epoch, seed=seed, progress=progress
        )
    if mask_path:  # the debug raster first: should it fail, the features' GeoPackage is untouched
        write_mask(fs.road_mask, fs.image, mask_path)
    write_layers(output, {name: fs.layers[name] for name in LAYERS})
    counts = ", ".join(f"{len(fs.layers[n])} {n}" for n in LAYERS)
    what = "road mask" if kind == "mask" else "rectified frame" if onboard else f"{fs.context.kind} scene"
    click.echo(
        f"{image.name}: {fs.image.shape[1]} × {fs.image.shape[0]} px at {fs.image.gsd_m:.3f} m, {what}: {counts}"
    )
    click.echo(f"wrote {output}")
