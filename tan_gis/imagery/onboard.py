"""Onboard frames: a plain image plus its camera model and pose → a ground-rectified GeoImage.

An onboard frame has no geotransform; what georeferences it is the camera model and the pose
(measured, or a prior). Resampling the frame onto a ground grid (plane at a known height, or a
DEM) turns it into the same kind of :class:`~tan_gis.imagery.raster.GeoImage` a satellite tile
is, so the extraction chain runs on it unchanged and its features come out in map metres,
placed where the pose says the camera looked. With a prior pose, these are the features the
registration then moves onto the reference DB.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from typing import Any

import cv2
import numpy as np
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis import settings
from tan_gis._errors import CameraModelError, ValidationError
from tan_gis.camera.ground import CameraModel, footprint, gsd_at_pixel, world_to_pixel
from tan_gis.frames.crs import as_crs, from_projected, metric_crs_for
from tan_gis.frames.pose import Pose
from tan_gis.imagery.dem import DEM
from tan_gis.imagery.raster import GeoImage

__all__ = ["rectify_frame", "single_threaded"]

#: Ground cells between exact projections; the maps are bilinearly interpolated in between
#: (the projection is smooth over a few metres, so the error is far below a pixel).
_MAP_STEP = 8


def _upsample_nodes(nodes: NDArray[np.float32], rows: int, cols: int) -> NDArray[np.float32]:
    """Bilinear interpolation of ``nodes`` ``(n_r, n_c)`` float32, node (i, j) at cell
    (i·step, j·step) with step :data:`_MAP_STEP`, at every cell of a ``(rows, cols)`` grid
    (beyond the last node: its value).

    ``cv2.remap`` of the nodes at the cells' coordinates (k / step, exact in OpenCV's 1/32-pixel
    fixed point for step 8) as ``cv2.warpAffine`` by the scale 1 / step: OpenCV computes the
    same fixed-point source coordinates and interpolates with the same table, so the same
    floats (``tests/imagery/test_rectify_maps.py`` checks it against the remap), ~10× faster
    (no full-size coordinate maps to build and read: 1.6 Mpx 6–14 → 0.5–1.5 ms CPU).
    """
    scale = np.array([[1.0 / _MAP_STEP, 0.0, 0.0], [0.0, 1.0 / _MAP_STEP, 0.0]])
    out = cv2.warpAffine(
        nodes,
        scale,
        (cols, rows),
        flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_REPLICATE,
    )
    return np.asarray(out, dtype=np.float32)


@cache
def _thread_pools() -> Any:
    """threadpoolctl's view of the BLAS and OpenMP libraries loaded so far (found once: the
    search walks the process's shared libraries, ~3 ms; a controller's limit costs ~0.05 ms).
    None without threadpoolctl (scikit-learn's dependency, always there with it)."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - installed with scikit-learn
        return None
    return ThreadpoolController()


@contextmanager
def single_threaded() -> Iterator[None]:
    """Run the block with OpenCV and the BLAS / OpenMP libraries on one thread each.

    The per-frame chain (rectification, classification, morphology) is made of many calls of
    a few milliseconds each; on them the libraries' worker threads cost CPU time (spinning
    between calls, splitting small products) without shortening the wall time. Measured on
    three of the seed-7 registration frames (0.3 m, ~1.6 Mpx rectified, two shared cores), the
    extraction took 855 / 986 / 514 ms CPU with the default two threads of each and 351 / 501 /
    274 ms on one, its wall time 530 / 576 / 299 → 352 / 501 / 274 ms, the features the same
    bit for bit. The previous thread counts are restored on exit.

    The limits are process-wide (OpenCV's and the BLAS libraries' own settings): threads that
    run meanwhile run single-threaded too (their results are the same).
    """
    threads = cv2.getNumThreads()
    pools = _thread_pools()
    cv2.setNumThreads(1)
    try:
        if pools is None:  # pragma: no cover - see _thread_pools
            yield
        else:
            with pools.limit(limits=1):
                yield
    finally:
        cv2.setNumThreads(threads)


def rectify_frame(
    image: GeoImage,
    camera: CameraModel,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    gsd_m: float | None = None,
    crs: CRS | str | int | None = None,
) -> GeoImage:
    """Resample a frame onto the ground: the onboard case of the extraction chain.

    Parameters
    ----------
    image : GeoImage
        The frame's pixels (``read_plain_image``; its transform and CRS are ignored), of the
        camera's ``(height, width)``.
    camera : CameraModel
        Pinhole or CAHVOR model of the frame (pixel (col, row), (0, 0) the centre of the
        top-left pixel).
    pose : Pose
        Camera-carrier pose (WGS84 lat/lon in degrees, ellipsoidal height in metres, body
        roll/pitch/yaw in degrees) — measured or a prior.
    height_m : float, optional
        Ellipsoidal height of a flat ground (metres), in the same datum as ``pose.alt_m``.
    dem : DEM, optional
        Terrain instead of a flat ground; its height at the footprint centre sets the plane
        (the frame is small against terrain variation at onboard altitudes; a DEM-exact
        orthorectification is left to the reference side).
    gsd_m : float, optional
        Output ground sample distance in metres; default the frame's GSD at its centre, but
        no finer than :data:`tan_gis.settings.extract_work_gsd_m` (the extraction would
        average it down anyway).
    crs : CRS-like, optional
        Output metric CRS; default the UTM zone of the pose (UPS near the poles).

    Returns
    -------
    GeoImage
        North-up ground image in ``crs``; pixels outside the frame are invalid.

    Raises
    ------
    CameraModelError
        When the frame's size is not the camera's.
    ValidationError
        When neither or both of ``height_m`` and ``dem`` are given, or the frame sees the
        horizon (its footprint is unbounded).
    """
    if (height_m is None) == (dem is None):
        raise ValidationError("rectify_frame needs exactly one of height_m (flat ground) or dem")
    rows, cols = image.shape
    if (cols, rows) != (camera.width, camera.height):
        raise CameraModelError(
            f"frame {image.name} is {cols} × {rows} px but camera {camera.name or '?'} is "
            f"{camera.width} × {camera.height} px: wrong camera model for this frame"
        )
    if dem is not None:
        centre = np.asarray(dem.sample_geodetic(pose.lat_deg, pose.lon_deg), dtype=float)
        if not np.isfinite(centre).all():
            raise ValidationError(
                f"the DEM has no height under the pose ({pose.lat_deg:.6f}, {pose.lon_deg:.6f})"
            )
        height_m = float(centre)
    assert height_m is not None
    out_crs = metric_crs_for(pose.lat_deg, pose.lon_deg) if crs is None else as_crs(crs)
    poly = footprint(camera, pose, height_m=height_m, crs=out_crs)
    if gsd_m is None:
        gsd = max(gsd_at_pixel(camera, pose, height_m=height_m), settings.extract_work_gsd_m)
    else:
        gsd = float(gsd_m)
    if not (np.isfinite(gsd) and gsd > 0):
        raise ValidationError(f"output gsd_m must be a positive number of metres, got {gsd}")
    x0, y0, x1, y1 = poly.bounds
    out_cols, out_rows = int(np.ceil((x1 - x0) / gsd)), int(np.ceil((y1 - y0) / gsd))
    if out_cols * out_rows > 64e6:
        raise ValidationError(
            f"rectified frame would be {out_cols} × {out_rows} px at {gsd:.3f} m: "
            "the footprint is too large for this GSD (oblique view?); pass a coarser gsd_m"
        )
    transform = Affine(gsd, 0.0, x0, 0.0, -gsd, y1)
    # Exact frame pixels on a coarse grid of ground cells, then bilinear maps for every cell.
    gc = np.arange(0, out_cols + _MAP_STEP, _MAP_STEP, dtype=float)
    gr = np.arange(0, out_rows + _MAP_STEP, _MAP_STEP, dtype=float)
    cc, rr = np.meshgrid(gc, gr)
    x, y = transform @ (cc + 0.5, rr + 0.5)
    lat, lon = from_projected(np.ravel(x), np.ravel(y), out_crs)
    px = world_to_pixel(camera, pose, np.column_stack([lat, lon, np.full(lat.shape, height_m)]))
    map_c = px[:, 0].reshape(cc.shape).astype(np.float32)
    map_r = px[:, 1].reshape(cc.shape).astype(np.float32)
    # Bilinear interpolation of the coarse maps (node k at cell k·step) at every cell.
    full_c = _upsample_nodes(map_c, out_rows, out_cols)
    full_r = _upsample_nodes(map_r, out_rows, out_cols)
    # bilinear weights (≥ 0, summing to 1) of finite nodes give finite cells: the full-size
    # test only when a node is not (a ray behind the camera) or is huge (1.6 Mpx: ~2 ms)
    if not (np.abs(map_c).max() < 1e30 and np.abs(map_r).max() < 1e30):
        bad = ~(np.isfinite(full_c) & np.isfinite(full_r))
        full_c[bad], full_r[bad] = -1e6, -1e6
    data = cv2.remap(image.data, full_c, full_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    data = np.asarray(data, dtype=np.float32).reshape(out_rows, out_cols, -1)
    frame_in = cv2.remap(
        np.asarray(image.valid, dtype=bool).view(np.uint8),
        full_c,
        full_r,
        cv2.INTER_NEAREST,
        borderMode=cv2.BORDER_CONSTANT,
    )
    # One pixel of margin: bilinear samples at the frame's edge mix in the black border.
    # (0/1 bytes throughout, read as bool at the end: no copies)
    inside: NDArray[np.bool_] = np.asarray(
        cv2.erode(frame_in, np.ones((3, 3), np.uint8)), dtype=np.uint8
    ).view(bool)
    return GeoImage(data, inside, transform, out_crs, gsd, name=f"{image.name} (rectified)")
