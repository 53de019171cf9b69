"""Vector output: GeoPackage layers written atomically (the only generic vector I/O module)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import geopandas as gpd

from tan_gis._atomic import atomic_path
from tan_gis._errors import CRSError, ValidationError

__all__ = ["write_layers"]


def write_layers(path: str | Path, layers: Mapping[str, gpd.GeoDataFrame]) -> Path:
    """Write several GeoDataFrames as layers of one GeoPackage, atomically.

    The file is built beside ``path`` and renamed over it only when every layer is written, so
    an interrupted write (crash, Ctrl-C) leaves the previous file, or nothing. Each layer gets
    the GeoPackage R-tree spatial index.

    Raises
    ------
    ValidationError
        No layers, or a layer name that is empty.
    CRSError
        A layer without a CRS.
    """
    path = Path(path)
    if not layers:
        raise ValidationError(f"{path}: no layers to write")
    for name, gdf in layers.items():
        if not name:
            raise ValidationError(f"{path}: a layer name is empty")
        if gdf.crs is None:
            raise CRSError(f"{path}: layer {name!r} has no CRS; set one before writing")
    with atomic_path(path) as tmp:
        for name, gdf in layers.items():
            gdf.to_file(tmp, layer=name, driver="GPKG", engine="pyogrio", SPATIAL_INDEX="YES")
    return path
