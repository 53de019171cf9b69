"""Ground projection: pixel → world point on a constant-height surface or a DEM, and back.

Geometry chain (``docs/conventions.md``): a camera model's reference frame sits on the body by
its mount (``R_body_ref``, lever arm); the body sits in local NED by the pose attitude; NED sits
in ECEF at the pose position. All ray work is done in ECEF (metres), so Earth curvature is
exact; results are WGS84 ``(N, 3)`` arrays of (lat_deg, lon_deg, h_m) with ellipsoidal heights.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS
from shapely.geometry import Polygon

from tan_gis import settings
from tan_gis._errors import ValidationError
from tan_gis.camera.mount import Mount
from tan_gis.frames.crs import to_projected, utm_crs_for
from tan_gis.frames.geodetic import (
    WGS84_A,
    WGS84_B,
    ecef_to_geodetic,
    geodetic_to_ecef,
    up_normal_ecef,
)
from tan_gis.frames.pose import Pose
from tan_gis.imagery.dem import DEM

__all__ = [
    "CameraModel",
    "camera_pose_ecef",
    "footprint",
    "gsd_at_pixel",
    "intersect_dem",
    "intersect_height",
    "pixel_rays_ecef",
    "pixel_to_ground",
    "world_to_pixel",
]

Array = NDArray[np.float64]


class CameraModel(Protocol):
    """What every camera model offers (pinhole, CAHVOR)."""

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    @property
    def mount(self) -> Mount: ...

    @property
    def name(self) -> str: ...

    @property
    def model_name(self) -> str: ...

    @property
    def center(self) -> Array: ...

    def project(self, points: ArrayLike) -> Array: ...

    def unproject(self, pixels: ArrayLike) -> Array: ...


def camera_pose_ecef(camera: CameraModel, pose: Pose) -> tuple[Array, Array]:
    """Origin (ECEF metres, ``(3,)``) and ``R_ecef_ref`` ``(3, 3)`` of a camera's reference frame."""
    R_ecef_body = pose.R_ecef_body
    R_ecef_ref = R_ecef_body @ camera.mount.R_body_ref
    origin = pose.position_ecef + R_ecef_body @ np.asarray(camera.mount.lever_arm_m)
    return origin, R_ecef_ref


def pixel_rays_ecef(camera: CameraModel, pose: Pose, pixels: ArrayLike) -> tuple[Array, Array]:
    """Viewing rays of pixels ``(N, 2)``: origins ``(N, 3)`` and unit directions ``(N, 3)``, ECEF."""
    origin, R = camera_pose_ecef(camera, pose)
    d = camera.unproject(pixels) @ R.T
    o = np.broadcast_to(origin + R @ camera.center, d.shape).copy()
    return o, d


def intersect_height(origins: ArrayLike, dirs: ArrayLike, height_m: ArrayLike) -> Array:
    """Ray parameter t (metres along unit ``dirs``) where rays reach an ellipsoidal height.

    The surface of constant height h is not an ellipsoid, so the hit on the ellipsoid of
    semi-axes (a + h, b + h) is refined by Newton steps on ``height(o + t d) − h`` until it is
    exact to ~1e-9 m. Rays that miss, or would have to go backwards, give NaN.

    Parameters
    ----------
    origins, dirs : (N, 3) array_like
        ECEF origins (m) and unit directions.
    height_m : float or (N,) array_like
        Target ellipsoidal height in metres.
    """
    o = np.asarray(origins, dtype=float)
    d = np.asarray(dirs, dtype=float)
    h = np.broadcast_to(np.asarray(height_m, dtype=float), o.shape[:-1])
    scale = np.stack([WGS84_A + h, WGS84_A + h, WGS84_B + h], axis=-1)
    os_, ds = o / scale, d / scale
    qa = np.einsum("...i,...i", ds, ds)
    qb = 2 * np.einsum("...i,...i", os_, ds)
    qc = np.einsum("...i,...i", os_, os_) - 1.0
    disc = qb * qb - 4 * qa * qc
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
        # Outside the surface take the near root, inside the far one.
        t = np.where(qc > 0, (-qb - root) / (2 * qa), (-qb + root) / (2 * qa))
    for _ in range(4):
        p = o + t[..., None] * d
        lat, lon, hp = ecef_to_geodetic(p)
        rate = np.einsum("...i,...i", d, up_normal_ecef(lat, lon))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = t - (hp - h) / rate
    t = np.where(np.isfinite(t) & (t >= 0), t, np.nan)
    return np.asarray(t, dtype=float)


def _height_above_dem(points: Array, dem: DEM) -> Array:
    lat, lon, h = ecef_to_geodetic(points)
    return h - dem.sample_geodetic(lat, lon)


def intersect_dem(
    origins: ArrayLike,
    dirs: ArrayLike,
    dem: DEM,
    *,
    step_fraction: float | None = None,
    tolerance_m: float | None = None,
    chunk: int = 4096,
) -> Array:
    """Ray parameter t (metres) of the first crossing of each ray with a DEM surface.

    The rays are clipped to the slab between the DEM's lowest and highest heights, marched in
    steps whose horizontal length is ``step_fraction`` of the DEM cell, and the first step that
    ends below the terrain is refined by bisection until the point is within ``tolerance_m`` of
    the bilinear DEM surface, vertically.

    Error bound: the returned point lies on the ray and within ``tolerance_m`` (vertical) of the
    bilinearly interpolated DEM. A ridge thinner than one marching step (by default half a cell)
    that the ray grazes can be passed through unseen. Rays that leave the DEM or meet nodata
    before a crossing give NaN.
    """
    step_fraction = settings.dem_ray_step_fraction if step_fraction is None else step_fraction
    tolerance_m = settings.dem_ray_tolerance_m if tolerance_m is None else tolerance_m
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    out = np.full(o.shape[0], np.nan)
    hmin, hmax = dem.height_range_m
    _, _, h0 = ecef_to_geodetic(o)
    t_top = np.where(h0 <= hmax + 1.0, 0.0, intersect_height(o, d, hmax + 1.0))
    t_bot = intersect_height(o, d, hmin - 1.0)
    lat0, lon0, _ = ecef_to_geodetic(o)
    up = up_normal_ecef(lat0, lon0)
    horizontal = np.sqrt(np.clip(1.0 - np.einsum("ij,ij->i", d, up) ** 2, 0.0, 1.0))
    step = step_fraction * dem.cell_size_m / np.maximum(horizontal, 1e-6)
    ok = np.isfinite(t_top) & np.isfinite(t_bot) & (t_bot > t_top)
    idx = np.nonzero(ok)[0]
    n_steps = np.ceil((t_bot[idx] - t_top[idx]) / step[idx]).astype(int).clip(1, 200_000)
    for start in range(0, idx.size, chunk):
        sel = idx[start : start + chunk]
        k = int(n_steps[start : start + chunk].max())
        dt = (t_bot[sel] - t_top[sel]) / k
        ts = t_top[sel, None] + dt[:, None] * np.arange(k + 1)[None, :]
        pts = o[sel, None, :] + ts[..., None] * d[sel, None, :]
        f = _height_above_dem(pts.reshape(-1, 3), dem).reshape(ts.shape)
        below = f <= 0  # NaN (off the DEM or nodata) compares False: never a crossing
        has = below.any(axis=1)
        first = np.argmax(below, axis=1)
        rows = np.nonzero(has & (first > 0))[0]
        # A crossing at sample 0 means the camera is already below the terrain: no valid hit.
        lo = ts[rows, first[rows] - 1]
        hi = ts[rows, first[rows]]
        oo, dd = o[sel[rows]], d[sel[rows]]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            fm = _height_above_dem(oo + mid[:, None] * dd, dem)
            above = ~(fm <= 0)
            lo = np.where(above, mid, lo)
            hi = np.where(above, hi, mid)
            if np.all(np.abs(fm[np.isfinite(fm)]) < tolerance_m) and np.all(np.isfinite(fm)):
                break
        out[sel[rows]] = hi
    return out


def pixel_to_ground(
    camera: CameraModel,
    pose: Pose,
    pixels: ArrayLike,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
) -> Array:
    """Ground points seen at pixels, on a constant ellipsoidal height or on a DEM.

    Parameters
    ----------
    camera : CameraModel
        Pinhole or CAHVOR model with its mount.
    pose : Pose
        Body pose (WGS84 position, NED attitude).
    pixels : (N, 2) array_like
        (col, row) pixels, (0, 0) the centre of the top-left pixel.
    height_m : float, optional
        Ellipsoidal height (m) of the ground surface. Exactly one of ``height_m``, ``dem``.
    dem : DEM, optional
        Terrain model; see :func:`intersect_dem` for the error bound.

    Returns
    -------
    (N, 3) ndarray
        (lat_deg, lon_deg, h_m) per pixel; NaN rows for rays that miss (above the horizon,
        off the DEM).
    """
    if (height_m is None) == (dem is None):
        raise ValidationError("pixel_to_ground needs exactly one of height_m or dem")
    o, d = pixel_rays_ecef(camera, pose, pixels)
    t = intersect_dem(o, d, dem) if dem is not None else intersect_height(o, d, float(height_m))  # type: ignore[arg-type]
    t = t.reshape(o.shape[:-1])
    lat, lon, h = ecef_to_geodetic(o + t[..., None] * d)
    return np.stack([lat, lon, h], axis=-1)


def world_to_pixel(camera: CameraModel, pose: Pose, lla: ArrayLike) -> Array:
    """WGS84 points ``(N, 3)`` of (lat_deg, lon_deg, h_m) to pixels ``(N, 2)``.

    Points behind the camera give NaN; points outside the image get pixels outside
    ``[-0.5, width − 0.5] × [-0.5, height − 0.5]`` (test with :func:`in_image`).
    """
    p = np.asarray(lla, dtype=float)
    if p.shape[-1] != 3:
        raise ValidationError(f"world points must be (N, 3) of lat_deg, lon_deg, h_m; got shape {p.shape}")
    xyz = geodetic_to_ecef(p[..., 0], p[..., 1], p[..., 2])
    origin, R = camera_pose_ecef(camera, pose)
    return camera.project((xyz - origin) @ R)


def in_image(camera: CameraModel, pixels: ArrayLike) -> NDArray[np.bool_]:
    """True for pixels inside the image area (pixel edges included)."""
    uv = np.asarray(pixels, dtype=float)
    with np.errstate(invalid="ignore"):
        return (
            (uv[..., 0] >= -0.5)
            & (uv[..., 0] <= camera.width - 0.5)
            & (uv[..., 1] >= -0.5)
            & (uv[..., 1] <= camera.height - 0.5)
        )


def border_pixels(width: int, height: int, per_edge: int) -> Array:
    """Pixels along the image border, clockwise from the top-left corner, ``(4·per_edge, 2)``."""
    s = np.linspace(0.0, 1.0, per_edge, endpoint=False)
    x0, x1, y0, y1 = -0.5, width - 0.5, -0.5, height - 0.5
    top = np.column_stack([x0 + s * (x1 - x0), np.full_like(s, y0)])
    right = np.column_stack([np.full_like(s, x1), y0 + s * (y1 - y0)])
    bottom = np.column_stack([x1 - s * (x1 - x0), np.full_like(s, y1)])
    left = np.column_stack([np.full_like(s, x0), y1 - s * (y1 - y0)])
    return np.vstack([top, right, bottom, left])


def footprint(
    camera: CameraModel,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    crs: CRS | None = None,
    per_edge: int | None = None,
) -> Polygon:
    """Ground footprint of the image border as a polygon in ``crs`` (default: UTM of the pose).

    Raises
    ------
    ValidationError
        When part of the border does not reach the ground (the camera sees the horizon, or
        looks off the DEM): the footprint would be unbounded.
    """
    per_edge = settings.footprint_points_per_edge if per_edge is None else per_edge
    px = border_pixels(camera.width, camera.height, per_edge)
    g = pixel_to_ground(camera, pose, px, height_m=height_m, dem=dem)
    missing = int(np.count_nonzero(~np.isfinite(g[:, 0])))
    if missing:
        raise ValidationError(
            f"camera {camera.name or camera.model_name!r}: {missing} of {len(px)} border rays do not "
            "reach the ground (horizon in view, or off the DEM); the footprint is unbounded"
        )
    crs = utm_crs_for(pose.lat_deg, pose.lon_deg) if crs is None else crs
    x, y = to_projected(g[:, 0], g[:, 1], crs)
    return Polygon(np.column_stack([x, y]))


def gsd_at_pixel(
    camera: CameraModel,
    pose: Pose,
    pixel: tuple[float, float] | None = None,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
) -> float:
    """Ground sample distance (m/px) at a pixel (default: the image centre).

    The geometric mean of the ground distances of one-pixel steps along the columns and the
    rows, so it is the square root of the ground area of one pixel there.
    """
    if pixel is None:
        pixel = ((camera.width - 1) / 2.0, (camera.height - 1) / 2.0)
    c, r = pixel
    g = pixel_to_ground(camera, pose, [[c, r], [c + 1.0, r], [c, r + 1.0]], height_m=height_m, dem=dem)
    xyz = geodetic_to_ecef(g[:, 0], g[:, 1], g[:, 2])
    return float(np.sqrt(np.linalg.norm(xyz[1] - xyz[0]) * np.linalg.norm(xyz[2] - xyz[0])))
