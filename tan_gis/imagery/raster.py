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
    # the percentiles from the values near them only (:func:`_percentiles`), the scaling in
    # place; 17 images of the chain's checks, 0.3 m frames 105–161 → 45–78 ms CPU, the 1024 × 768
    # crop 66 → 22 ms, the same numbers; tests/imagery/test_stretch.py)
    flat = data.reshape(valid.size, -1)
    picked = flat if valid.all() else flat.take(np.flatnonzero(valid), axis=0)
    vals = picked.astype(np.float32, copy=picked is flat).reshape(-1)  # our own copy
    if vals.size == 0:
        return np.zeros(data.shape, dtype=np.float32)
    lo, hi = _percentiles(vals, [low, high])
    x = data if data.dtype == np.float32 else data.astype(np.float32)
    out = np.subtract(x, lo)  # float64: lo is numpy's float64 (as before)
    out /= max(float(hi - lo), 1e-9)
    return np.clip(out, 0.0, 1.0, out=out)


#: Values that :func:`_percentiles` samples to bracket each order statistic, and the margin
#: (sample ranks) each bracket spans either side; a bracket that misses only costs a retry.
_BRACKET_SAMPLE = 20_000
_BRACKET_MARGIN = 200


def _percentiles(vals: NDArray[np.floating], q: list[float]) -> NDArray[np.float64]:
    """``np.percentile(vals, q)`` (method "linear") of a 1-D float array, the same floats;
    ``vals`` may be reordered.

    NumPy partitions the whole array to find the two order statistics around each
    percentile's virtual index (a 3.9 Mpx frame's values: ~35 ms). Here a seeded sample of
    the values brackets each pair, the values below a bracket are counted and those inside
    it partitioned (~12 ms); a bracket that misses its ranks (or a NaN) falls back to
    NumPy's partition. The interpolation between the two is NumPy's own arithmetic
    (``numpy.lib._function_base_impl._lerp``: the difference times γ added to the lower
    value, or for γ ≥ 0.5 times 1 − γ subtracted from the upper one). Hand-written: NumPy has
    no selection that skips the values far from the ranks asked for;
    ``tests/imagery/test_stretch.py`` checks it against ``np.percentile``.
    """
    n = vals.size
    quantiles = np.true_divide(q, 100)
    virtual = (n - 1) * quantiles
    prev = np.floor(virtual)
    nxt = prev + 1
    above = virtual >= n - 1
    prev[above], nxt[above] = -1, -1
    prev_i, next_i = prev.astype(np.intp), nxt.astype(np.intp)
    ranks = np.unique(np.concatenate([prev_i, next_i]) % n)
    values = _order_statistics(vals, ranks)
    if values is None:  # NumPy's own partition
        return np.asarray(np.percentile(vals, q, overwrite_input=True), dtype=np.float64)
    at = dict(zip(ranks.tolist(), values.tolist(), strict=True))
    a = np.array([at[int(k) % n] for k in prev_i], dtype=vals.dtype)
    b = np.array([at[int(k) % n] for k in next_i], dtype=vals.dtype)
    gamma = np.asarray(virtual - prev_i, dtype=virtual.dtype)
    diff_b_a = b - a
    out = np.add(a, diff_b_a * gamma)
    np.subtract(
        b, diff_b_a * (1 - gamma), out=out, where=gamma >= 0.5, casting="unsafe", dtype=out.dtype.type
    )
    return np.asarray(out, dtype=np.float64)


def _order_statistics(vals: NDArray[np.floating], ranks: NDArray[np.intp]) -> NDArray[np.floating] | None:
    """``np.sort(vals)[ranks]`` (``ranks`` sorted, unique) from brackets around each rank, or
    None when a bracket misses or ``vals`` holds NaNs (small arrays: None, NumPy is as quick)."""
    n = vals.size
    if n < 20 * _BRACKET_SAMPLE:
        return None
    rng = np.random.default_rng(0)  # a fixed sample: the result does not depend on it anyway
    sample = np.sort(vals[rng.integers(0, n, _BRACKET_SAMPLE)])
    if np.isnan(sample[-1]):
        return None
    m = sample.size
    out = np.empty(ranks.size, dtype=vals.dtype)
    i = 0
    while i < ranks.size:
        j = i  # ranks close together share one bracket
        while j + 1 < ranks.size and ranks[j + 1] - ranks[i] <= n // m:
            j += 1
        s0 = int(ranks[i]) * m // n - _BRACKET_MARGIN
        s1 = int(ranks[j]) * m // n + _BRACKET_MARGIN
        lo = sample[s0] if s0 >= 0 else -np.inf
        hi = sample[s1] if s1 < m else np.inf
        below = int(np.count_nonzero(vals < lo))
        inside = vals[(vals >= lo) & (vals <= hi)]
        k = ranks[i : j + 1] - below
        if k[0] < 0 or k[-1] >= inside.size:
            return None
        inside.partition(k)
        out[i : j + 1] = inside[k]
        i = j + 1
    if np.isnan(vals).any():  # NaNs compare false everywhere: NumPy puts them last
        return None
    return out


#: Luminance weights of red, green and blue (ITU-R BT.601), for :attr:`GeoImage.grey` and
#: every other grey tone of a colour image.
LUMA_WEIGHTS = (0.299, 0.587, 0.114)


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
        wr, wg, wb = LUMA_WEIGHTS
        return (wr * r + wg * g + wb * b).astype(np.float32)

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
