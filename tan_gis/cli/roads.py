"""``tan roads score``: road-extraction metrics of predicted vs reference centrelines."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.group()
def roads() -> None:
    """Road-extraction tools."""


@roads.command()
@click.option(
    "--pred",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    required=True,
    help="Predicted centrelines (any OGR file; for a GeoPackage the 'road_centrelines' layer).",
)
@click.option(
    "--truth",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    required=True,
    help="Reference centrelines.",
)
@click.option("--buffer-m", type=float, default=2.0, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print JSON for machines.")
def score(pred: Path, truth: Path, buffer_m: float, as_json: bool) -> None:
    """Completeness, correctness, quality (length-based, buffer in metres) and APLS-style."""
    from tan_gis.features.io import read_lines
    from tan_gis.metrics import score_roads

    t = read_lines(truth)
    if t.crs.is_geographic:  # score in metres: the reference's UTM zone
        t = t.to_crs(t.estimate_utm_crs())
    s = score_roads(read_lines(pred).to_crs(t.crs), t, buffer_m=buffer_m)
    if as_json:
        click.echo(json.dumps(s.as_dict()))
        return
    click.echo(
        f"completeness {s.completeness:.3f}  correctness {s.correctness:.3f}  quality {s.quality:.3f}  APLS-style {s.apls:.3f}  "
        f"(buffer {buffer_m} m; predicted {s.pred_length_m:.0f} m, reference {s.truth_length_m:.0f} m)"
    )
