"""``tan extract``: semantic features of a georeferenced image, as GeoPackage layers."""

from __future__ import annotations

from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer
from tan_gis.features.extract import LAYERS, extract_features
from tan_gis.imagery import read_image
from tan_gis.imagery.io import write_mask
from tan_gis.imagery.supervised import load_model
from tan_gis.vector_io import write_layers


@click.command()
@click.argument("image", type=click.Path(exists=True, dir_okay=False, path_type=Path))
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
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Supervised road model (tan classify train) instead of the unsupervised classifier.",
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
) -> None:
    """Extract intersections, road centrelines, water bodies, shorelines and vegetation edges."""
    img = read_image(image)
    classification = load_model(model_path).classify(img) if model_path else None
    with progress_renderer(ctx.obj["progress"]) as progress:
        fs = extract_features(
            img, classification=classification, source=source, epoch=epoch, seed=seed, progress=progress
        )
    write_layers(output, {name: fs.layers[name] for name in LAYERS})
    if mask_path:
        write_mask(fs.road_mask, img, mask_path)
    counts = ", ".join(f"{len(fs.layers[n])} {n}" for n in LAYERS)
    click.echo(
        f"{image.name}: {img.shape[1]} × {img.shape[0]} px at {img.gsd_m:.3f} m, {fs.context.kind} scene: {counts}"
    )
    click.echo(f"wrote {output}")
