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

__all__ = ["FileRasterSource", "open_raster", "read_dem", "write_dem"]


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


class FileRasterSource:
    """A raster file opened through rasterio, read by window (see :class:`~tan_gis.imagery.source.RasterSource`).

    uint16/float bands are scaled to uint8 by the 2nd–98th percentiles of an overview read, so
    11-bit imagery in uint16 renders correctly. The alpha band, nodata and the dataset mask
    give the validity; only the first three colour bands are returned.
    """

    def __init__(self, path: str | Path) -> None:
        self.name = str(path)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                self._ds = rasterio.open(path)
        except RasterioIOError as e:
            raise RasterError(f"raster {path}: cannot be read ({e})") from e
        ds = self._ds
        if ds.crs is None or ds.transform.is_identity:
            ds.close()
            raise RasterError(f"raster {path}: no CRS or geotransform; expected a georeferenced raster")
        from tan_gis.frames.crs import as_crs

        self.crs = as_crs(ds.crs.to_wkt(), name=f"raster {path} CRS")
        self.transform = ds.transform
        self.width, self.height = ds.width, ds.height
        colour = [i + 1 for i, c in enumerate(ds.colorinterp) if c.name != "alpha"][:3]
        self._bands = colour or [1]
        self.count = len(self._bands)
        self._scale: tuple[np.ndarray, np.ndarray] | None = None
        if ds.dtypes[self._bands[0] - 1] != "uint8":
            small = ds.read(
                self._bands,
                out_shape=(len(self._bands), min(ds.height, 512), min(ds.width, 512)),
                masked=True,
            )
            lo = np.array([np.percentile(b.compressed(), 2) for b in small], dtype=float)
            hi = np.array([np.percentile(b.compressed(), 98) for b in small], dtype=float)
            self._scale = (lo, np.maximum(hi - lo, 1e-9))

    def read(
        self, col0: int, row0: int, width: int, height: int, out_shape: tuple[int, int]
    ) -> tuple[np.ndarray, np.ndarray]:
        from rasterio.enums import Resampling
        from rasterio.windows import Window

        win = Window(col0, row0, width, height)
        data = self._ds.read(
            self._bands, window=win, out_shape=(self.count, *out_shape), resampling=Resampling.average
        )
        mask = self._ds.read_masks(1, window=win, out_shape=out_shape, resampling=Resampling.nearest) > 0
        if self._scale is not None:
            lo, span = self._scale
            data = np.clip(
                (data.astype(float) - lo[:, None, None]) / span[:, None, None] * 255.0, 0, 255
            ).astype(np.uint8)
        return data.astype(np.uint8), mask

    def close(self) -> None:
        self._ds.close()

    def __enter__(self) -> FileRasterSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_raster(path: str | Path) -> FileRasterSource:
    """Open a georeferenced raster for windowed reads (use as a context manager)."""
    path = Path(path)
    if not path.exists():
        raise RasterError(f"raster {path} does not exist")
    return FileRasterSource(path)
