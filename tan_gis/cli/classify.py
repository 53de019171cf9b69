"""``tan classify train``: a supervised road classifier from image + mask pairs."""

from __future__ import annotations

from pathlib import Path

import click

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.group()
def classify() -> None:
    """Classification models."""


@classify.command()
@click.option(
    "--image",
    "images",
    type=_FILE,
    multiple=True,
    required=True,
    help="Training image (repeat). Georeferenced, or plain with --gsd-m.",
)
@click.option(
    "--mask",
    "masks",
    type=_FILE,
    multiple=True,
    required=True,
    help="Its road mask, same size (non-zero = road); one per --image.",
)
@click.option("--gsd-m", type=float, help="Ground sample distance of plain (not georeferenced) images, m/px.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Model file (.skops).",
)
def train(
    images: tuple[Path, ...], masks: tuple[Path, ...], gsd_m: float | None, seed: int, output: Path
) -> None:
    """Train a road / not-road random forest and save it in skops' safe format."""
    if len(images) != len(masks):
        raise click.UsageError(f"give one --mask per --image (got {len(images)} images, {len(masks)} masks)")
    from tan_gis.imagery.io import read_image, read_mask, read_plain_image
    from tan_gis.imagery.supervised import SupervisedRoadClassifier, save_model

    imgs = [read_plain_image(p, gsd_m=gsd_m) if gsd_m else read_image(p) for p in images]
    mks = [read_mask(m, img.shape, image_path=p) for m, img, p in zip(masks, imgs, images, strict=True)]
    clf = SupervisedRoadClassifier(seed=seed).fit(imgs, mks)
    save_model(clf, output)
    click.echo(f"trained on {len(imgs)} image(s), features {', '.join(clf.feature_names_)}; wrote {output}")
