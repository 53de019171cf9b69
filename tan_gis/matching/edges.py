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

import cv2
import numpy as np
import shapely
from affine import Affine
from numpy.typing import NDArray

from tan_gis.imagery.raster import GeoImage
from tan_gis.matching.lines import sample_lines
from tan_gis.matching.result import Rigid2D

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


def edge_map(image: GeoImage, *, tolerance_m: float = 0.0, edge_m: float = 2.0) -> EdgeMap | None:
    """The :class:`EdgeMap` of ``image`` (the frame under the prior), or None when fewer than
    1000 of its pixels are ``edge_m`` metres inside its valid area or the image is flat.

    ``tolerance_m``: radius (metres) of the maximum filter (a square of side ``2 r + 1`` pixels).
    """
    grey = np.where(image.valid, image.grey, 0.0).astype(np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    mag = cv2.magnitude(gx, gy)
    k = 2 * max(int(round(edge_m / image.gsd_m)), 1) + 1
    core = cv2.erode(image.valid.astype(np.uint8), np.ones((k, k), np.uint8)).astype(bool)
    if np.count_nonzero(core) < 1000:
        return None
    mean = float(mag[core].mean())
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
    # float32 on coordinates relative to the centre (metres: a few hundred), the affine maps
    # folded into one per motion: M × N pixel lookups at a quarter of the float64 traffic
    rel = (np.asarray(outlines_xy, dtype=np.float64) - np.asarray(centre, dtype=np.float64)).astype(
        np.float32
    )
    th = np.asarray(theta_rad, dtype=np.float64)
    cos, sin = np.cos(th).astype(np.float32)[:, None], np.sin(th).astype(np.float32)[:, None]
    dx = rel[None, :, 0] - np.asarray(tx, dtype=np.float32)[:, None]
    dy = rel[None, :, 1] - np.asarray(ty, dtype=np.float32)[:, None]
    x = cos * dx + sin * dy  # prior placement, relative to the centre
    y = cos * dy - sin * dx
    a = edges.to_pixel
    c0 = np.float32(a.a * centre[0] + a.b * centre[1] + a.c)
    r0 = np.float32(a.d * centre[0] + a.e * centre[1] + a.f)
    ci = np.floor(np.float32(a.a) * x + np.float32(a.b) * y + c0).astype(np.intp)
    ri = np.floor(np.float32(a.d) * x + np.float32(a.e) * y + r0).astype(np.intp)
    rows, cols = edges.core.shape
    inside = (ci >= 0) & (ri >= 0) & (ci < cols) & (ri < rows)
    flat = np.where(inside, ri * cols + ci, 0)
    keep = inside & edges.core.ravel()[flat]
    n = keep.sum(axis=1)
    total = np.where(keep, edges.magnitude.ravel()[flat], np.float32(0.0)).sum(axis=1, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, total / n, np.nan), n
