"""Vector input: OSM extracts (.osm.pbf, .osm XML) through GDAL's OSM driver (pyogrio).

The only features module that touches files. Returned layers are in WGS84 (EPSG:4326).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import geopandas as gpd
import pandas as pd
import pyogrio

from tan_gis._errors import FileFormatError

__all__ = ["OSM_ROAD_CLASSES", "read_lines", "read_osm"]

#: OSM ``highway`` values kept as roads, and the class each maps to. Paths, footways, steps,
#: cycleways, tracks, platforms and construction are left out: they are rarely visible from the
#: air or are not in the road network a vehicle uses.
OSM_ROAD_CLASSES: dict[str, str] = {
    "motorway": "primary",
    "motorway_link": "primary",
    "trunk": "primary",
    "trunk_link": "primary",
    "primary": "primary",
    "primary_link": "primary",
    "secondary": "secondary",
    "secondary_link": "secondary",
    "tertiary": "tertiary",
    "tertiary_link": "tertiary",
    "residential": "residential",
    "living_street": "residential",
    "unclassified": "unclassified",
    "service": "unclassified",
    "road": "unclassified",
}


def _tag(other_tags: pd.Series, key: str) -> pd.Series:
    """Value of ``key`` in GDAL's hstore-like ``other_tags`` column ('"k"=>"v","k2"=>"v2"')."""
    return other_tags.fillna("").str.extract(rf'"{key}"=>"([^"]*)"', expand=False)


def read_osm(path: str | Path) -> dict[str, gpd.GeoDataFrame]:
    """Read roads, water, forest and buildings from an OSM file.

    Returns
    -------
    dict
        ``roads`` (LineString: ``osm_id``, ``highway`` as in the file, ``road_class`` mapped by
        :data:`OSM_ROAD_CLASSES`), ``water`` (polygons: natural=water, waterway=riverbank,
        landuse=reservoir/basin), ``forest`` (landuse=forest, natural=wood) and ``buildings``
        (polygons with a ``building`` tag; ``height``: the ``height`` tag as text, where
        tagged), all EPSG:4326. Invalid OSM polygons (unclosed
        rings, as real extracts contain) are skipped.
    """
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"OSM file {path} does not exist")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # GDAL's notes on unclosed rings
            lines = pyogrio.read_dataframe(path, layer="lines", columns=["osm_id", "highway", "other_tags"])
            polys = pyogrio.read_dataframe(
                path,
                layer="multipolygons",
                columns=["osm_id", "osm_way_id", "building", "landuse", "natural", "other_tags"],
                on_invalid="ignore",
            )
    except pyogrio.errors.DataSourceError as e:
        raise FileFormatError(f"OSM file {path}: cannot be read by GDAL's OSM driver ({e})") from e
    except pyogrio.errors.DataLayerError as e:
        raise FileFormatError(f"OSM file {path}: missing the OSM layers 'lines'/'multipolygons' ({e})") from e
    lines = lines.set_crs(4326, allow_override=True)
    polys = polys[polys.geometry.notna() & ~polys.geometry.is_empty].set_crs(4326, allow_override=True)
    roads = lines[lines.highway.isin(list(OSM_ROAD_CLASSES))].copy()
    roads["road_class"] = roads.highway.map(OSM_ROAD_CLASSES)
    waterway = _tag(polys.other_tags, "waterway")
    water = polys[
        (polys.natural == "water") | (waterway == "riverbank") | polys.landuse.isin(["reservoir", "basin"])
    ]
    forest = polys[polys.landuse.isin(["forest"]) | (polys.natural == "wood")]
    buildings = polys[polys.building.notna()]
    keep = ["osm_id", "geometry"]
    return {
        "roads": roads[["osm_id", "highway", "road_class", "geometry"]].reset_index(drop=True),
        "water": water[keep].reset_index(drop=True),
        "forest": forest[keep].reset_index(drop=True),
        "buildings": buildings[keep]
        .assign(height=_tag(buildings.other_tags, "height"))
        .reset_index(drop=True),
    }


def read_lines(path: str | Path, *, layer: str | None = None) -> gpd.GeoDataFrame:
    """Read a line layer (any OGR format). A GeoPackage defaults to ``road_centrelines``, or its
    only layer; a file without a CRS is refused."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"vector file {path} does not exist")
    try:
        names = [n for n, _ in pyogrio.list_layers(path)]
    except pyogrio.errors.DataSourceError as e:
        raise FileFormatError(f"vector file {path}: cannot be read ({e})") from e
    if layer is None:
        layer = "road_centrelines" if "road_centrelines" in names else names[0]
    if layer not in names:
        raise FileFormatError(f"vector file {path}: no layer {layer!r}; it has {names}")
    gdf = pyogrio.read_dataframe(path, layer=layer)
    if gdf.crs is None:
        from tan_gis._errors import CRSError

        raise CRSError(f"vector file {path}, layer {layer!r}: no CRS; set one (e.g. with ogr2ogr -a_srs)")
    lines = gdf[gdf.geom_type.isin(["LineString", "MultiLineString"])]
    if len(lines) == 0:
        raise FileFormatError(f"vector file {path}, layer {layer!r}: no line geometries")
    return lines.reset_index(drop=True)
