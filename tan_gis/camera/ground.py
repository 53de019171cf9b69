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
from tan_gis.frames.crs import metric_crs_for, to_projected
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


def _height_roots(o: Array, d: Array, h: Array) -> tuple[Array, Array]:
    """Both ray parameters t1 ≤ t2 where rays meet ellipsoidal height h (NaN where they miss).

    Start from the hits on the ellipsoid of semi-axes (a + h, b + h) and refine each by Newton
    steps on ``height(o + t d) − h`` (the constant-height surface is not exactly an ellipsoid).
    t1 is where the ray enters (descends through) the surface, t2 where it leaves (climbs).
    """
    scale = np.stack([WGS84_A + h, WGS84_A + h, WGS84_B + h], axis=-1)
    os_, ds = o / scale, d / scale
    qa = np.einsum("...i,...i", ds, ds)
    qb = 2 * np.einsum("...i,...i", os_, ds)
    qc = np.einsum("...i,...i", os_, os_) - 1.0
    with np.errstate(invalid="ignore"):
        root = np.sqrt(qb * qb - 4 * qa * qc)
    out = []
    for t in ((-qb - root) / (2 * qa), (-qb + root) / (2 * qa)):
        for _ in range(4):
            lat, lon, hp = ecef_to_geodetic(o + t[..., None] * d)
            rate = np.einsum("...i,...i", d, up_normal_ecef(lat, lon))
            with np.errstate(divide="ignore", invalid="ignore"):
                t = t - (hp - h) / rate
        out.append(np.where(np.isfinite(t), t, np.nan))
    return out[0], out[1]


def intersect_height(origins: ArrayLike, dirs: ArrayLike, height_m: ArrayLike) -> Array:
    """Ray parameter t (metres along unit ``dirs``) where rays come down to an ellipsoidal height.

    Exact to ~1e-9 m on the curved Earth. Only a descending crossing ahead of the origin counts:
    a ray from below the surface (a camera under the "ground"), a ray that misses, or one that
    would have to go backwards gives NaN.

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
    t1, _ = _height_roots(o, d, h)
    return np.where(t1 >= 0, t1, np.nan)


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

    Each ray is clipped to the slab between the DEM's lowest and highest heights (or, for a
    ray that never comes down to the lowest, to where it climbs out of the slab or passes the
    DEM's far corner), marched in steps whose horizontal length is ``step_fraction`` of the DEM
    cell, and the first step from above the terrain to below it is refined by bisection.

    Error bound: a returned point lies on the ray and within ``tolerance_m`` (vertically) of
    the bilinearly interpolated DEM; this is checked for every hit, and a ray whose refined
    point fails the check gives NaN. A ridge thinner than one marching step (by default half a
    cell) that the ray grazes can be passed through unseen. Rays that leave the DEM, or meet
    nodata, before a crossing give NaN, as do rays from a camera below the terrain.
    """
    step_fraction = settings.dem_ray_step_fraction if step_fraction is None else step_fraction
    tolerance_m = settings.dem_ray_tolerance_m if tolerance_m is None else tolerance_m
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(dirs, dtype=float).reshape(-1, 3)
    out = np.full(o.shape[0], np.nan)
    hmin, hmax = dem.height_range_m
    lat0, lon0, h0 = ecef_to_geodetic(o)
    top_in, top_out = _height_roots(o, d, np.full(o.shape[0], hmax + 1.0))
    bot_in, _ = _height_roots(o, d, np.full(o.shape[0], hmin - 1.0))
    above = h0 > hmax + 1.0
    t_top = np.where(above, top_in, 0.0)
    # How far the DEM can be: the largest distance from the origin to a DEM corner.
    w, s_, e, n = dem.bounds_geographic()
    corners = geodetic_to_ecef(
        np.array([s_, s_, n, n]), np.array([w, e, w, e]), np.full(4, 0.5 * (hmin + hmax))
    )
    reach = (
        np.max(np.linalg.norm(o[:, None, :] - corners[None, :, :], axis=-1), axis=1) + 2.0 * dem.cell_size_m
    )
    t_end = np.where(bot_in >= 0, bot_in, np.where(top_out >= t_top, top_out, np.inf))
    t_end = np.fmin(t_end, reach + (hmax - hmin) + 10.0)
    up = up_normal_ecef(lat0, lon0)
    horizontal = np.sqrt(np.clip(1.0 - np.einsum("ij,ij->i", d, up) ** 2, 0.0, 1.0))
    step = step_fraction * dem.cell_size_m / np.maximum(horizontal, 1e-6)
    ok = np.isfinite(t_top) & np.isfinite(t_end) & (t_end > t_top)
    idx = np.nonzero(ok)[0]
    n_steps = np.ceil((t_end[idx] - t_top[idx]) / step[idx]).astype(int).clip(1, 200_000)
    for start in range(0, idx.size, chunk):
        sel = idx[start : start + chunk]
        k = int(n_steps[start : start + chunk].max())
        dt = (t_end[sel] - t_top[sel]) / k
        ts = t_top[sel, None] + dt[:, None] * np.arange(k + 1)[None, :]
        pts = o[sel, None, :] + ts[..., None] * d[sel, None, :]
        f = _height_above_dem(pts.reshape(-1, 3), dem).reshape(ts.shape)
        # A crossing: a finite sample above the terrain followed by a finite one at or below it.
        # (NaN — off the DEM or nodata — is neither, so re-entering the DEM below its surface
        # after a stretch of nodata is not taken for a crossing.)
        crossing = (f[:, :-1] > 0) & (f[:, 1:] <= 0)
        has = crossing.any(axis=1)
        rows = np.nonzero(has)[0]
        first = np.argmax(crossing[rows], axis=1)
        # A camera below the terrain: the first finite sample is already below it.
        first_finite = np.argmax(np.isfinite(f[rows]), axis=1)
        below_start = f[rows, first_finite] <= 0
        rows, first = rows[~below_start], first[~below_start]
        lo = ts[rows, first]
        hi = ts[rows, first + 1]
        oo, dd = o[sel[rows]], d[sel[rows]]
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            fm = _height_above_dem(oo + mid[:, None] * dd, dem)
            down = fm <= 0
            lo = np.where(down, lo, mid)
            hi = np.where(down, mid, hi)
            if np.all(hi - lo < 1e-6):
                break
        t = 0.5 * (lo + hi)
        good = np.abs(_height_above_dem(oo + t[:, None] * dd, dem)) <= tolerance_m
        out[sel[rows[good]]] = t[good]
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


#: The least height (metres) of a camera above the ground for a footprint: nearer, the image
#: covers (next to) nothing.
MIN_HEIGHT_ABOVE_GROUND_M = 1.0


def _check_above_ground(camera: CameraModel, pose: Pose, height_m: float | None, dem: DEM | None) -> None:
    """Refuse, with a message saying which, a ground height that is not a number and a camera
    (``pose.alt_m``) not above the ground (a DEM's under the pose, or its lowest where it has
    no height there)."""
    name = camera.name or camera.model_name
    if dem is not None:
        # the terrain under the pose, or (a void there: a lake's nodata) the DEM's lowest: the
        # rays need no height at nadir, and whether they reach the ground is the border's test
        g = float(np.asarray(dem.sample_geodetic(pose.lat_deg, pose.lon_deg)))
        what = "the DEM's ground"
        if not np.isfinite(g):
            g, what = dem.height_range_m[0], "the DEM's lowest ground"
    elif height_m is not None:
        g = float(height_m)
        if not np.isfinite(g):
            raise ValidationError(
                f"camera {name!r}: the ground height must be a finite number of metres, got {height_m}"
            )
        what = "the ground"
    else:
        return
    if not pose.alt_m - g >= MIN_HEIGHT_ABOVE_GROUND_M:
        raise ValidationError(
            f"camera {name!r} at {pose.alt_m:g} m is not above {what} at {g:g} m (by "
            f"{MIN_HEIGHT_ABOVE_GROUND_M:g} m or more): check the pose's altitude and the ground height"
        )


def footprint(
    camera: CameraModel,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    crs: CRS | None = None,
    per_edge: int | None = None,
) -> Polygon:
    """Ground footprint of the image border as a polygon in ``crs`` (default: UTM of the pose, UPS near the poles).

    Raises
    ------
    ValidationError
        When the ground height is not finite, the camera is not above the ground (by
        :data:`MIN_HEIGHT_ABOVE_GROUND_M`), or part of the border
        does not reach the ground (the camera sees the horizon, or looks off the DEM): the
        footprint would be empty or unbounded.
    """
    per_edge = settings.footprint_points_per_edge if per_edge is None else per_edge
    _check_above_ground(camera, pose, height_m, dem)
    px = border_pixels(camera.width, camera.height, per_edge)
    g = pixel_to_ground(camera, pose, px, height_m=height_m, dem=dem)
    missing = int(np.count_nonzero(~np.isfinite(g[:, 0])))
    if missing:
        off = ""
        if dem is not None and not np.isfinite(np.asarray(dem.sample_geodetic(pose.lat_deg, pose.lon_deg))):
            off = (
                f"; the DEM {dem.name} has no height under the pose ({pose.lat_deg:.6f}, {pose.lon_deg:.6f})"
            )
        raise ValidationError(
            f"camera {camera.name or camera.model_name!r}: {missing} of {len(px)} border rays do not "
            f"reach the ground (horizon in view, or off the DEM); the footprint is unbounded{off}"
        )
    crs = metric_crs_for(pose.lat_deg, pose.lon_deg) if crs is None else crs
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
