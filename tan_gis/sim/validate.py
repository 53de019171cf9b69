"""Check the frame renderer against the camera model: markers at known ground points.

Bright Gaussian dots are painted into a copy of an orthophoto at known pixel centres, a frame is
rendered, and each dot's intensity centroid in the frame is compared with where the camera
model projects its ground point (:func:`tan_gis.camera.world_to_pixel`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tan_gis.camera.ground import CameraModel, world_to_pixel
from tan_gis.frames.crs import from_projected
from tan_gis.frames.pose import Pose
from tan_gis.imagery.source import ArraySource, RasterSource
from tan_gis.sim.render import render_frame

__all__ = ["marker_reprojection_errors", "paint_markers"]


def paint_markers(
    data: NDArray[np.uint8], cols: ArrayLike, rows: ArrayLike, *, sigma_px: float = 1.5, ring_px: float = 6.0
) -> NDArray[np.uint8]:
    """Copy of ``data`` ``(bands, rows, cols)`` with bright dots (σ ``sigma_px``) on black disks."""
    out = data.astype(float).copy()
    rr, cc = np.mgrid[0 : data.shape[1], 0 : data.shape[2]]
    for c, r in zip(np.asarray(cols, float), np.asarray(rows, float), strict=True):
        d2 = (cc - c) ** 2 + (rr - r) ** 2
        out[:, d2 <= ring_px**2] = 0.0
        out += 255.0 * np.exp(-d2 / (2 * sigma_px**2))[None]
    return np.clip(out, 0, 255).astype(np.uint8)


def marker_reprojection_errors(
    source: RasterSource,
    camera: CameraModel,
    pose: Pose,
    height_m: float,
    cols: ArrayLike,
    rows: ArrayLike,
    *,
    window_px: int = 4,
) -> NDArray[np.float64]:
    """Pixel distances between rendered markers and their camera-model projections.

    Parameters
    ----------
    source : RasterSource
        The orthophoto (read whole: keep it small).
    camera, pose, height_m
        Rendering setup; the markers' ground points are at ``height_m``.
    cols, rows : array_like
        Ortho pixel centres ((0, 0) the centre of the top-left pixel) of the markers.

    Returns
    -------
    (K,) ndarray
        One error per marker that lands at least ``window_px + 3`` px inside the frame. The
        centroid window must stay inside the marker's black disk (``ring_px`` ortho pixels),
        or the real texture around it biases the centroid.
    """
    data, valid = source.read(0, 0, source.width, source.height, (source.height, source.width))
    marked = ArraySource(
        paint_markers(data, cols, rows), source.transform, source.crs, valid, name=f"{source.name} + markers"
    )
    T = source.transform
    x, y = T @ (np.asarray(cols, float) + 0.5, np.asarray(rows, float) + 0.5)  # type: ignore[operator]
    lat, lon = from_projected(x, y, source.crs)
    frame = render_frame(marked, camera, pose, height_m=height_m)
    predicted = world_to_pixel(camera, pose, np.column_stack([lat, lon, np.full(lat.size, height_m)]))
    gray = frame.image.astype(float).mean(axis=2)
    k = window_px
    errors = []
    for u, v in predicted:
        if not (k + 3 <= u < camera.width - k - 3 and k + 3 <= v < camera.height - k - 3):
            continue
        r0, c0 = int(round(v)), int(round(u))
        win = np.clip(gray[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1] - 20.0, 0, None)
        vv, uu = np.mgrid[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1]
        errors.append(np.hypot((win * uu).sum() / win.sum() - u, (win * vv).sum() / win.sum() - v))
    return np.asarray(errors)
