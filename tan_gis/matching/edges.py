"""Map outlines against the frame's image edges: the building tie-break of the association.

A town grid repeats itself: one block over, a frame's roads fit a vector DB nearly as well as
at the right place, and the line evidence refuses the frame as ambiguous. The buildings do not
repeat: their footprints (OSM ``building=*``, a cadastre) differ from block to block. At the
right placement the DB's building outlines, taken into the frame, run along the frame's roof
edges; one block over they cross roofs, yards and streets at random. :func:`outline_contrast`
measures that as the mean gradient magnitude of the frame's grey image at the outline samples,
relative to the frame's mean gradient (1 = no better than anywhere; right placements on the
benchmark worlds score 2.3–5.6 and their grid rivals 0.8–2.4). It needs no classification of the
frame, so roofs the colour classes call road or bare count as well.

The gradient is taken as the maximum within ``tolerance_m`` of each pixel, so that an outline a
metre off the roof edge still finds it: footprints traced at the ground under roofs traced from
above, and relief displacement (a 10 m building 150 m from nadir, seen from 300 m: 5 m), put
real outlines off the edges they stand for. This tolerance is the method's weak point on real
imagery of tall buildings: the benchmark worlds render roofs flat on the ground.

Frames: the edge map is on the grid of the image the frame's features were extracted on (the
frame placed by the prior, metres in the DB's projected CRS); outlines are DB metres, taken to
that placement by the inverse of a hypothesis (:class:`~tan_gis.matching.result.Rigid2D`,
prior placement → DB).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
import shapely
from affine import Affine
from numpy.typing import NDArray

from tan_gis.imagery.raster import LUMA_WEIGHTS, GeoImage
from tan_gis.matching.lines import sample_lines
from tan_gis.matching.result import Rigid2D

_REMAP_MAX = 32_000  # OpenCV's remap: maps and image under 2^15 (32 767) on a side
_REMAP_IMAGE_MAX = _REMAP_MAX

__all__ = ["EdgeMap", "edge_map", "outline_contrast", "outline_contrasts", "outline_samples"]


@dataclass(frozen=True)
class EdgeMap:
    """The frame's normalised gradient magnitude on its grid.

    Attributes
    ----------
    magnitude : (rows, cols) ndarray of float32
        Sobel gradient magnitude of the grey image, grey-dilated over ``tolerance_m`` and
        divided by the mean of the undilated magnitude over ``core`` (dimensionless).
    core : (rows, cols) ndarray of bool
        Valid pixels away from the footprint's edge (whose gradient is the edge itself).
    to_pixel : affine.Affine
        Map metres → continuous pixel (col, row) with (0, 0) the *corner* of the top-left pixel.
    """

    magnitude: NDArray[np.float32]
    core: NDArray[np.bool_]
    to_pixel: Affine

    @cached_property
    def _lookup(self) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
        """The magnitude with 0 outside the core, and the core as 0/1: the two images that
        :func:`outline_contrasts` samples."""
        return np.where(self.core, self.magnitude, 0).astype(np.float32), self.core.astype(np.uint8)

    @cached_property
    def gap_px(self) -> NDArray[np.float32]:
        """``(rows, cols)`` distance of each pixel to the core, pixels (0 inside it; OpenCV's
        3 × 3 L2 approximation)."""
        gap = cv2.distanceTransform((~self.core).astype(np.uint8), cv2.DIST_L2, 3)
        return gap.astype(np.float32, copy=False)


def edge_map(image: GeoImage, *, tolerance_m: float = 0.0, edge_m: float = 2.0) -> EdgeMap | None:
    """The :class:`EdgeMap` of ``image`` (the frame under the prior), or None when fewer than
    1000 of its pixels are ``edge_m`` metres inside its valid area or the image is flat.

    ``tolerance_m``: radius (metres) of the maximum filter (a square of side ``2 r + 1`` pixels).
    """
    d = image.data
    # the luminance of GeoImage.grey (LUMA_WEIGHTS), by OpenCV (one pass instead of numpy's five: 5 → 1 ms
    # on a 1273 × 1261 colour frame), 0 outside the valid area
    grey = (
        d[..., 0].astype(np.float32)
        if d.shape[2] == 1
        else cv2.transform(np.ascontiguousarray(d[..., :3], dtype=np.float32), np.array([LUMA_WEIGHTS]))
    )
    np.copyto(grey, 0.0, where=~image.valid)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    mag = cv2.magnitude(gx, gy)
    k = 2 * max(int(round(edge_m / image.gsd_m)), 1) + 1
    core = cv2.erode(image.valid.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    if np.count_nonzero(core) < 1000:
        return None
    mean = cv2.mean(mag, core.view(np.uint8))[0]
    if not mean > 0:
        return None
    r = max(int(round(tolerance_m / image.gsd_m)), 0)
    if r:
        mag = cv2.dilate(mag, np.ones((2 * r + 1, 2 * r + 1), np.uint8))
    return EdgeMap((mag / mean).astype(np.float32), core, ~image.transform)


def outline_samples(polygons: Iterable[shapely.Geometry], step_m: float = 0.5) -> NDArray[np.float64]:
    """Points every ``step_m`` metres along the rings (exterior and holes) of ``polygons``,
    ``(N, 2)`` metres in their CRS."""
    geoms = np.asarray(list(polygons), dtype=object)
    if len(geoms) == 0:
        return np.empty((0, 2))
    return sample_lines(shapely.get_rings(shapely.get_parts(geoms)), step_m)


def outline_contrast(edges: EdgeMap, outlines_xy: NDArray[np.float64], motion: Rigid2D) -> tuple[float, int]:
    """Mean normalised edge strength of the frame at the DB outline samples ``outlines_xy``
    (``(N, 2)`` DB metres) under ``motion`` (prior placement → DB), and how many samples fell
    inside the edge map's core; NaN and 0 when none did."""
    if len(outlines_xy) == 0:
        return float("nan"), 0
    g, n = outline_contrasts(
        edges, outlines_xy, np.array([motion.theta_rad]), np.array([motion.tx]), np.array([motion.ty]),
        (motion.cx, motion.cy),
    )  # fmt: skip
    return float(g[0]), int(n[0])


def outline_contrasts(
    edges: EdgeMap,
    outlines_xy: NDArray[np.float64],
    theta_rad: NDArray[np.float64],
    tx: NDArray[np.float64],
    ty: NDArray[np.float64],
    centre: tuple[float, float],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """:func:`outline_contrast` under ``M`` motions at once: rotations ``theta_rad`` and
    translations ``tx``, ``ty`` (each ``(M,)``, metres) about ``centre`` (prior placement → DB,
    as :class:`~tan_gis.matching.result.Rigid2D`). Returns the ``(M,)`` contrasts (NaN where no
    sample fell in the core) and sample counts."""
    # Each motion maps a sample's DB coordinates (relative to the centre, metres) to a
    # continuous pixel by one affine map, col = p x + q y + r: the M × N maps are two
    # float32 matrix products, floored to the pixel that holds the sample ((0, 0) is the
    # corner here), and OpenCV's remap looks those pixels up, 0 outside the image (its nearest
    # neighbour would round a continuous map half to even: a sample on a boundary would go
    # left at odd columns and right at even ones). Against numpy's index arithmetic and
    # gathers: 37 → 6 ms for the resolver's scan of 605 motions × 2000 samples (one core).
    rel = np.asarray(outlines_xy, dtype=np.float64) - np.asarray(centre, dtype=np.float64)
    th = np.asarray(theta_rad, dtype=np.float64)
    tx, ty = np.asarray(tx, dtype=np.float64), np.asarray(ty, dtype=np.float64)
    cos, sin = np.cos(th), np.sin(th)
    a = edges.to_pixel
    c0 = a.a * centre[0] + a.b * centre[1] + a.c
    r0 = a.d * centre[0] + a.e * centre[1] + a.f
    m = th.size
    coef = np.empty((2 * m, 3), np.float32)
    for rows_, (u, v, w0) in ((slice(0, m), (a.a, a.b, c0)), (slice(m, 2 * m), (a.d, a.e, r0))):
        p, q = u * cos - v * sin, u * sin + v * cos
        coef[rows_, 0], coef[rows_, 1], coef[rows_, 2] = p, q, w0 - p * tx - q * ty
    mag, core = edges._lookup
    total, n = np.zeros(m), np.zeros(m, dtype=np.int64)
    for i in range(0, rel.shape[0], _REMAP_MAX):  # the maps in blocks
        blk = rel[i : i + _REMAP_MAX]
        pts = np.empty((3, len(blk)), np.float32)
        pts[0], pts[1], pts[2] = blk[:, 0], blk[:, 1], 1.0
        for j in range(0, m, _REMAP_MAX):
            rows_ = np.r_[j : min(j + _REMAP_MAX, m)]
            maps = np.floor(coef[np.r_[rows_, rows_ + m]] @ pts)
            mx, my = maps[: rows_.size], maps[rows_.size :]
            g, k = (
                _gather(mag, core, mx, my)
                if max(mag.shape) >= _REMAP_IMAGE_MAX
                else (
                    cv2.remap(mag, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0),
                    cv2.remap(core, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0),
                )
            )
            total[rows_] += cv2.reduce(g, 1, cv2.REDUCE_SUM, dtype=cv2.CV_64F)[:, 0]
            n[rows_] += cv2.reduce(k, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[:, 0].astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, total / n, np.nan), n


def _gather(
    mag: NDArray[np.float32], core: NDArray[np.uint8], mx: NDArray[np.float32], my: NDArray[np.float32]
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """``cv2.remap``'s lookups of ``mag`` and ``core`` at the whole-pixel maps ``mx``, ``my``
    (0 outside the image) by numpy, for an image of 32 000 pixels or more on a side, which remap
    refuses."""
    rows, cols = mag.shape
    inside = (mx >= 0) & (my >= 0) & (mx < cols) & (my < rows)  # False at NaN
    flat = np.where(inside, my * np.float64(cols) + mx, 0).astype(np.intp)
    g = np.where(inside, mag.ravel()[flat], np.float32(0.0)).astype(np.float32)
    k = np.where(inside, core.ravel()[flat], 0).astype(np.uint8)
    return g, k
