"""Raster sources: what the frame renderer and extractors read windows from.

A :class:`RasterSource` is anything with a CRS, a geotransform, a size and a ``read`` of a
window at a chosen output shape. :class:`ArraySource` holds arrays in memory (tests, small
worlds); :func:`tan_gis.imagery.io.open_raster` wraps a file through rasterio (using its
overviews for decimated reads).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import RasterError
from tan_gis.frames.crs import as_crs

__all__ = ["ArraySource", "RasterSource"]


class RasterSource(Protocol):
    """A georeferenced raster that can be read by window."""

    @property
    def crs(self) -> CRS: ...

    @property
    def transform(self) -> Affine: ...

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    @property
    def count(self) -> int: ...

    @property
    def name(self) -> str: ...

    def read(
        self, col0: int, row0: int, width: int, height: int, out_shape: tuple[int, int]
    ) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
        """Pixels ``(count, rows, cols)`` and validity ``(rows, cols)`` of a window, resampled
        (area average) to ``out_shape = (rows, cols)``. The window lies inside the raster."""
        ...


@dataclass(frozen=True, eq=False)
class ArraySource:
    """An in-memory raster: ``data`` ``(bands, rows, cols)`` uint8 and an optional validity mask."""

    data: NDArray[np.uint8]
    transform: Affine
    crs: CRS
    valid: NDArray[np.bool_] | None = None
    name: str = "<array>"

    def __post_init__(self) -> None:
        d = np.asarray(self.data)
        if d.ndim == 2:
            d = d[None]
        if d.ndim != 3 or d.shape[1] == 0 or d.shape[2] == 0:
            raise RasterError(
                f"raster {self.name}: data must be (bands, rows, cols), got shape {np.shape(self.data)}"
            )
        object.__setattr__(self, "data", d)
        object.__setattr__(self, "crs", as_crs(self.crs, name=f"raster {self.name} CRS"))

    @property
    def width(self) -> int:
        return int(self.data.shape[2])

    @property
    def height(self) -> int:
        return int(self.data.shape[1])

    @property
    def count(self) -> int:
        return int(self.data.shape[0])

    def read(
        self, col0: int, row0: int, width: int, height: int, out_shape: tuple[int, int]
    ) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
        import cv2

        win = self.data[:, row0 : row0 + height, col0 : col0 + width]
        valid = (
            np.ones((height, width), dtype=bool)
            if self.valid is None
            else self.valid[row0 : row0 + height, col0 : col0 + width]
        )
        if (height, width) == tuple(out_shape):
            return win, valid
        bands = np.stack(
            [cv2.resize(b, (out_shape[1], out_shape[0]), interpolation=cv2.INTER_AREA) for b in win]
        )
        v = (
            cv2.resize(valid.astype(np.uint8), (out_shape[1], out_shape[0]), interpolation=cv2.INTER_NEAREST)
            > 0
        )
        return bands, v
