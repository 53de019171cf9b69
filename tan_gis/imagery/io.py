"""Raster input through rasterio (GDAL). The only imagery module that touches files."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import rasterio
from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

from tan_gis._atomic import atomic_path
from tan_gis._errors import RasterError
from tan_gis.imagery.dem import DEM

__all__ = ["read_dem", "write_dem"]


def read_dem(path: str | Path, *, band: int = 1, geoid_offset_m: float = 0.0) -> DEM:
    """Read a DEM raster (any GDAL format and CRS) into memory.

    Nodata cells (the band's nodata value, or its mask) become NaN.

    Raises
    ------
    RasterError
        When the file cannot be opened, has no CRS or geotransform, lacks ``band``, or is all
        nodata; the message names the file.
    """
    path = Path(path)
    try:
        with warnings.catch_warnings():
            # A missing geotransform is reported below as a clear error, not as GDAL's warning.
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            src = rasterio.open(path)
        with src:
            if src.crs is None:
                raise RasterError(f"DEM {path}: the raster has no CRS; expected a georeferenced DEM")
            if src.transform.is_identity:
                raise RasterError(f"DEM {path}: the raster has no geotransform")
            if not 1 <= band <= src.count:
                raise RasterError(f"DEM {path}: band {band} requested, the raster has {src.count}")
            data = src.read(band, masked=True).astype(float)
            heights = np.ma.filled(data, np.nan)
            return DEM(heights, src.transform, src.crs.to_wkt(), geoid_offset_m, name=str(path))
    except RasterioIOError as e:
        raise RasterError(f"DEM {path}: cannot be read as a raster ({e})") from e


def write_dem(dem: DEM, path: str | Path) -> Path:
    """Write a DEM as a tiled, compressed float32 GeoTIFF (NaN as nodata), atomically."""
    path = Path(path)
    rows, cols = dem.shape
    profile = {
        "driver": "GTiff",
        "width": cols,
        "height": rows,
        "count": 1,
        "dtype": "float32",
        "crs": dem.crs.to_wkt(),
        "transform": dem.transform,
        "nodata": float("nan"),
        "tiled": True,
        "blockxsize": 256,
        "blockysize": 256,
        "compress": "deflate",
    }
    with atomic_path(path) as tmp, rasterio.open(tmp, "w", **profile) as dst:
        dst.write(dem.heights.astype("float32"), 1)
    return path
