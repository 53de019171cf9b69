"""``tan db``: build, describe and query the reference feature database."""

from __future__ import annotations

import json
from pathlib import Path

import click

from tan_gis.cli._progress import progress_renderer

_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


@click.group()
def db() -> None:
    """The reference feature database (one GeoPackage, R-tree indexed)."""


def _field_map(values: tuple[str, ...]) -> dict[str, str]:
    out = {}
    for v in values:
        key, sep, col = v.partition("=")
        if not sep or not key or not col:
            raise click.BadParameter(
                f"expected KEY=COLUMN (e.g. road_class=type), got {v!r}", param_hint="--field"
            )
        out[key] = col
    return out


@db.command()
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True, help="The DB to write."
)
@click.option("--imagery", type=_FILE, multiple=True, help="Georeferenced mosaic (GeoTIFF); repeatable.")
@click.option("--osm", type=_FILE, multiple=True, help="OSM extract (.osm.pbf or .osm); repeatable.")
@click.option(
    "--vectors",
    type=_FILE,
    multiple=True,
    help="GeoPackage with layers roads, water, forest, buildings, parcels (any present); repeatable.",
)
@click.option("--roads", type=_FILE, multiple=True, help="Road lines, any OGR format; repeatable.")
@click.option("--water", type=_FILE, multiple=True, help="Water polygons, any OGR format; repeatable.")
@click.option("--forest", type=_FILE, multiple=True, help="Forest polygons, any OGR format; repeatable.")
@click.option(
    "--buildings",
    type=_FILE,
    multiple=True,
    help="Building footprint polygons, any OGR format; repeatable (OSM extracts bring their own).",
)
@click.option(
    "--parcels",
    type=_FILE,
    multiple=True,
    help="Land parcel (field) polygons of a parcel register or cadastre, any OGR format; repeatable.",
)
@click.option("--field", "fields", multiple=True, help="Column of --roads files: road_class=COLUMN.")
@click.option("--crs", default=None, help="Projected CRS of the DB (default: UTM of the inputs' centre).")
@click.option("--epoch", default="", help="Value of the 'epoch' column (e.g. 2024).")
@click.option(
    "--tile-size-m", type=float, default=1000.0, show_default=True, help="Imagery tile core size, metres."
)
@click.option(
    "--overlap-m", type=float, default=60.0, show_default=True, help="Imagery tile overlap, metres."
)
@click.option(
    "--workers", type=click.IntRange(min=1), default=1, show_default=True, help="Processes for imagery tiles."
)
@click.option(
    "--ridge-layers/--no-ridge-layers",
    default=True,
    show_default=True,
    help="Imagery: also store the roads of the tone alone (dark bars of road width) as the layers "
    "ridge_intersections and ridge_centrelines, what a frame's dark-ridge fallback is matched against.",
)
@click.option("--keep-work", is_flag=True, help="Keep the per-tile cache after a successful build.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.pass_context
def build(
    ctx: click.Context,
    output: Path,
    imagery: tuple[Path, ...],
    osm: tuple[Path, ...],
    vectors: tuple[Path, ...],
    roads: tuple[Path, ...],
    water: tuple[Path, ...],
    forest: tuple[Path, ...],
    buildings: tuple[Path, ...],
    parcels: tuple[Path, ...],
    fields: tuple[str, ...],
    crs: str | None,
    epoch: str,
    tile_size_m: float,
    overlap_m: float,
    workers: int,
    ridge_layers: bool,
    keep_work: bool,
    seed: int,
) -> None:
    """Build a reference DB from imagery, OSM and vector files (written atomically)."""
    from tan_gis.refdb import ImageryParams, build_reference_db

    params = ImageryParams(tile_size_m=tile_size_m, overlap_m=overlap_m, seed=seed, ridge_layers=ridge_layers)
    with progress_renderer(ctx.obj["progress"] if ctx.obj else "none") as progress:
        result = build_reference_db(
            output,
            imagery=imagery,
            osm=osm,
            vectors=vectors,
            roads=roads,
            water=water,
            forest=forest,
            buildings=buildings,
            parcels=parcels,
            field_map=_field_map(fields),
            crs=crs,
            epoch=epoch,
            params=params,
            workers=workers,
            keep_work=keep_work,
            progress=progress,
        )
    counts = ", ".join(f"{v} {n}" for n, v in result.counts.items())
    click.echo(
        f"wrote {output} ({output.stat().st_size / 1e6:.2f} MB, {result.seconds['total']:.1f} s): {counts}"
    )


@db.command()
@click.argument("path", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def info(path: Path, as_json: bool) -> None:
    """Layers, counts, extent and sources of a reference DB."""
    from tan_gis.refdb import ReferenceDB

    d = ReferenceDB.open(path).info()
    if as_json:
        click.echo(json.dumps(d, indent=2))
        return
    click.echo(f"{d['path']}: schema {d['schema_version']}, {d['crs']}, {d['size_bytes'] / 1e6:.2f} MB")
    for name, layer in d["layers"].items():
        click.echo(
            f"  {name:<19} {layer['geometry_type']:<10} {layer['features']:>8}  rtree={'yes' if layer['rtree'] else 'NO'}"
        )
    if d["extent_wgs84"]:
        w, s, e, n = d["extent_wgs84"]
        click.echo(f"  extent (WGS84): lon {w:.5f}..{e:.5f}, lat {s:.5f}..{n:.5f}")
    for src in d["sources"]:
        click.echo(f"  source {src['kind']}: {src['name']} sha256 {src['sha256'][:12]}…")
    click.echo(f"  built {d['built_utc']} by {d['tool_version']}")


@db.command()
@click.argument("path", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--lat", type=click.FloatRange(-90, 90), required=True, help="Latitude, degrees (WGS84).")
@click.option("--lon", type=click.FloatRange(-180, 180), required=True, help="Longitude, degrees (WGS84).")
@click.option(
    "--radius-m", type=click.FloatRange(min=0, min_open=True), required=True, help="Search radius, metres."
)
@click.option("--n-branches", type=int, default=None, help="Only intersections with this many branches.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def query(path: Path, lat: float, lon: float, radius_m: float, n_branches: int | None, as_json: bool) -> None:
    """Features within a radius of a WGS84 position (for inspection)."""
    from tan_gis.refdb import ReferenceDB

    ref = ReferenceDB.open(path)
    region = ref.load_region(center=(lon, lat), radius_m=radius_m, crs="EPSG:4326")
    near = region.intersections_near(lon, lat, radius_m, n_branches=n_branches, crs="EPSG:4326")
    counts = {n: len(g) for n, g in region.layers.items()}
    rows = [
        {
            "intersection_id": int(r.intersection_id),
            "distance_m": round(float(r.distance_m), 2),
            "n_branches": int(r.n_branches),
            "branch_azimuths_deg": json.loads(r.branch_azimuths_deg),
            "source": r.source,
            "x": round(r.geometry.x, 2),
            "y": round(r.geometry.y, 2),
        }
        for r in near.itertuples()
    ]
    if as_json:
        click.echo(
            json.dumps({"crs": ref.crs.name, "counts_in_radius": counts, "intersections": rows}, indent=2)
        )
        return
    click.echo(
        f"within {radius_m:g} m of {lat:.6f}, {lon:.6f}: " + ", ".join(f"{v} {k}" for k, v in counts.items())
    )
    for r in rows:
        az = " ".join(f"{a:.0f}" for a in r["branch_azimuths_deg"])
        click.echo(
            f"  #{r['intersection_id']:<6} {r['distance_m']:8.1f} m  {r['n_branches']} branches  az {az}  ({r['source']})"
        )
