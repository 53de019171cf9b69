"""An image with its georeference, in a metric working CRS (pure value object)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import shapely
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import RasterError, ValidationError

__all__ = ["GeoImage", "percentile_stretch"]


def percentile_stretch(
    data: NDArray[np.floating] | NDArray[np.integer],
    valid: NDArray[np.bool_],
    *,
    low: float = 2.0,
    high: float = 98.0,
) -> NDArray[np.float32]:
    """Scale ``(rows, cols, bands)`` to [0, 1] by the ``low``–``high`` percentiles of all bands
    together over the valid pixels, so 8-bit, 11-bit-in-uint16 and float imagery look alike.

    One stretch for all bands (not one per band) keeps grey surfaces grey: colour rules
    downstream rely on the balance between bands.
    """
    # (the same numbers as ``np.clip((data.astype(np.float32) - lo) / (hi - lo), 0, 1)`` with
    # ``lo, hi = np.percentile(data[valid].astype(np.float32), [low, high])``, in fewer passes:
    # the valid pixels by flat indices (a 2-D boolean index of a 3-band image is 3× slower),
    # the percentiles partitioning that copy in place, the scaling in place; a 0.3 m
    # registration frame: 63–132 → 35–65 ms CPU; tests/imagery/test_stretch.py)
    flat = data.reshape(valid.size, -1)
    picked = flat if valid.all() else flat.take(np.flatnonzero(valid), axis=0)
    vals = picked.astype(np.float32, copy=picked is flat)  # our own copy to partition
    if vals.size == 0:
        return np.zeros(data.shape, dtype=np.float32)
    lo, hi = np.percentile(vals, [low, high], overwrite_input=True)
    x = data if data.dtype == np.float32 else data.astype(np.float32)
    out = np.subtract(x, lo)  # float64: lo is numpy's float64 (as before)
    out /= max(float(hi - lo), 1e-9)
    return np.clip(out, 0.0, 1.0, out=out)


@dataclass(frozen=True, eq=False)
class GeoImage:
    """Pixels plus georeference, ready for extraction.

    Attributes
    ----------
    data : (rows, cols, bands) ndarray of float32
        Radiometry stretched to [0, 1] (1 band: grey; 3 bands: RGB).
    valid : (rows, cols) ndarray of bool
        False for nodata, alpha-transparent or outside-the-footprint pixels.
    transform : affine.Affine
        Pixel-corner geotransform into ``crs`` (metres).
    crs : pyproj.CRS or None
        A metric (projected) CRS; None for a plain image read with an assumed GSD (training and
        scoring on image + mask pairs), whose features can then not be written to a GeoPackage.
    gsd_m : float
        Ground sample distance, metres per pixel.
    name : str
        Where it came from.
    """

    data: NDArray[np.float32]
    valid: NDArray[np.bool_]
    transform: Affine
    crs: CRS | None
    gsd_m: float
    name: str = "<array>"

    def __post_init__(self) -> None:
        d = np.asarray(self.data)
        if d.ndim == 2:
            d = d[..., None]
        if d.ndim != 3 or d.shape[0] < 8 or d.shape[1] < 8 or d.shape[2] not in (1, 3):
            raise RasterError(
                f"image {self.name}: expected (rows, cols, 1 or 3 bands) of at least 8 × 8 pixels, got {np.shape(self.data)}"
            )
        object.__setattr__(self, "data", d.astype(np.float32, copy=False))
        if self.valid.shape != d.shape[:2]:
            raise RasterError(
                f"image {self.name}: valid mask {self.valid.shape} does not match the image {d.shape[:2]}"
            )
        if not self.valid.any():
            raise RasterError(f"image {self.name}: every pixel is nodata")
        if not (np.isfinite(self.gsd_m) and self.gsd_m > 0):
            raise RasterError(f"image {self.name}: ground sample distance must be > 0 m, got {self.gsd_m}")
        if self.crs is not None and self.crs.is_geographic:
            raise RasterError(
                f"image {self.name}: the working CRS must be metric, got geographic {self.crs.name}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.data.shape[0]), int(self.data.shape[1])

    def to_rgb8(self) -> NDArray[np.uint8]:
        """The image as ``(3, rows, cols)`` uint8, band-first (grey repeated in three bands);
        values in [0, 1] scaled by 255 and truncated. Invalid pixels are left as they are."""
        d = np.clip(self.data * 255.0, 0.0, 255.0).astype(np.uint8)
        if d.shape[2] == 1:
            d = np.repeat(d, 3, axis=2)
        return np.ascontiguousarray(np.moveaxis(d, -1, 0))

    @property
    def grey(self) -> NDArray[np.float32]:
        """Luminance (rows, cols) in [0, 1]."""
        if self.data.shape[2] == 1:
            return self.data[..., 0]
        r, g, b = self.data[..., 0], self.data[..., 1], self.data[..., 2]
        return (0.299 * r + 0.587 * g + 0.114 * b).astype(np.float32)

    def bounds_box(self) -> shapely.Polygon:
        """The image's extent as a polygon in its CRS."""
        rows, cols = self.shape
        x0, y0 = self.transform @ (0, 0)
        x1, y1 = self.transform @ (cols, rows)
        return shapely.box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))

    def pixel_to_xy(
        self, cols: NDArray[np.float64], rows: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pixel (col, row) — (0, 0) the centre of the top-left pixel — to CRS metres."""
        x, y = self.transform @ (np.asarray(cols, float) + 0.5, np.asarray(rows, float) + 0.5)  # type: ignore[operator]
        return np.asarray(x), np.asarray(y)

    def resampled(self, gsd_m: float) -> GeoImage:
        """An area-averaged copy at a coarser ground sample distance ``gsd_m`` (metres/pixel).

        Returns ``self`` when the image is already at least that coarse. A coarse pixel is valid
        only when every fine pixel under it is. The extent is kept: the pixel size becomes
        ``extent / new_shape``, within a fraction of a pixel of ``gsd_m``.
        """
        if not (np.isfinite(gsd_m) and gsd_m > 0):
            raise ValidationError(f"gsd_m must be a positive number of metres, got {gsd_m}")
        f = gsd_m / self.gsd_m
        if f <= 1.0 + 1e-6:
            return self
        rows, cols = self.shape
        new = (max(8, round(cols / f)), max(8, round(rows / f)))  # (width, height) for OpenCV
        data = cv2.resize(self.data, new, interpolation=cv2.INTER_AREA)
        valid = cv2.resize(self.valid.astype(np.float32), new, interpolation=cv2.INTER_AREA) > 0.999
        sx, sy = cols / new[0], rows / new[1]
        return GeoImage(
            np.asarray(data, dtype=np.float32).reshape(new[1], new[0], -1),
            valid,
            self.transform @ Affine.scale(sx, sy),
            self.crs,
            self.gsd_m * float(np.sqrt(sx * sy)),
            self.name,
        )
