"""Digital elevation model held in memory, sampled bilinearly in its own CRS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from affine import Affine
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS
from scipy.ndimage import map_coordinates

from tan_gis._errors import RasterError, ValidationError
from tan_gis.frames.crs import as_crs, transformer

__all__ = ["DEM"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class DEM:
    """A height grid: ``heights[row, col]`` at the centres of the cells of ``transform``.

    Attributes
    ----------
    heights : (rows, cols) ndarray of float
        Terrain heights in metres; NaN where there is no data.
    transform : affine.Affine
        Rasterio/GDAL geotransform: maps (col, row) of cell *corners* to CRS (x, y); the
        centre of cell (row, col) is ``transform @ (col + 0.5, row + 0.5)``.
    crs : pyproj.CRS
        Horizontal CRS of the grid (geographic or projected).
    geoid_offset_m : float
        Added to every height to make it ellipsoidal (the geoid undulation N, since
        h = H + N). Most DEMs store orthometric heights; 0 treats them as ellipsoidal and is
        wrong by N (tens of metres in places): pass the undulation of the area.
    name : str
        Where the DEM came from (a path), used in messages.
    """

    heights: Array
    transform: Affine
    crs: CRS
    geoid_offset_m: float = 0.0
    name: str = "<array>"

    def __post_init__(self) -> None:
        h = np.asarray(self.heights, dtype=float)
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise RasterError(f"DEM {self.name}: heights must be a 2-D grid of at least 2×2, got {h.shape}")
        if not np.any(np.isfinite(h)):
            raise RasterError(f"DEM {self.name}: every cell is nodata")
        object.__setattr__(self, "heights", h)
        object.__setattr__(self, "crs", as_crs(self.crs, name=f"DEM {self.name} CRS"))
        if not np.isfinite(self.geoid_offset_m):
            raise ValidationError(
                f"DEM {self.name}: geoid_offset_m must be finite, got {self.geoid_offset_m}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.heights.shape
        return int(rows), int(cols)

    @property
    def cell_size(self) -> tuple[float, float]:
        """Cell size (x, y) in CRS units (degrees for geographic DEMs)."""
        return abs(self.transform.a), abs(self.transform.e)

    @property
    def cell_size_m(self) -> float:
        """Approximate cell size in metres (the smaller of x and y)."""
        sx, sy = self.cell_size
        if self.crs.is_geographic:
            lat = np.radians(self.bounds_geographic()[1::2].mean())
            return float(min(sx * 111320.0 * np.cos(lat), sy * 110540.0))
        return float(min(sx, sy))

    @property
    def height_range_m(self) -> tuple[float, float]:
        """(min, max) ellipsoidal height over the valid cells, metres."""
        return (
            float(np.nanmin(self.heights)) + self.geoid_offset_m,
            float(np.nanmax(self.heights)) + self.geoid_offset_m,
        )

    def bounds_geographic(self) -> Array:
        """(west, south, east, north) in WGS84 degrees."""
        rows, cols = self.shape
        xs = np.array([0, cols, cols, 0, cols / 2])
        ys = np.array([0, 0, rows, rows, rows / 2])
        x, y = self.transform @ (xs, ys)  # type: ignore[operator]
        lon, lat = transformer(self.crs, 4326).transform(np.asarray(x), np.asarray(y))
        return np.array([np.min(lon), np.min(lat), np.max(lon), np.max(lat)])

    def sample(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Bilinear ellipsoidal height (m) at CRS coordinates; NaN outside or near nodata."""
        inv = ~self.transform
        col, row = inv @ (np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        col = np.asarray(col) - 0.5
        row = np.asarray(row) - 0.5
        rows, cols = self.shape
        inside = (col >= 0) & (col <= cols - 1) & (row >= 0) & (row <= rows - 1)
        out = map_coordinates(self.heights, [np.ravel(row), np.ravel(col)], order=1, mode="nearest")
        out = out.reshape(np.shape(col))
        return np.where(inside, out + self.geoid_offset_m, np.nan)

    def sample_geodetic(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> Array:
        """Bilinear ellipsoidal height (m) at WGS84 latitude/longitude (degrees)."""
        x, y = transformer(4326, self.crs).transform(
            np.asarray(lon_deg, dtype=float), np.asarray(lat_deg, dtype=float)
        )
        return self.sample(x, y)
