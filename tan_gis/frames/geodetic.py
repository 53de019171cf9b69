"""WGS84 geodetic coordinates, ECEF, and local NED / ENU frames.

Conventions (``docs/conventions.md``): latitude/longitude in degrees at the API edge, heights
ellipsoidal in metres; arrays of points are ``(..., 3)``; ``R_a_b`` is the rotation that maps
vectors in frame b to frame a.

These closed forms are written in numpy rather than called through pyproj because they are
needed per ray and per filter step on small arrays, where a PROJ transformer call costs far
more than the arithmetic, and because the tests need them exact to the last bits (they are
cross-checked against pyproj in ``tests/frames``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "WGS84_A",
    "WGS84_B",
    "WGS84_E2",
    "WGS84_F",
    "R_ecef_enu",
    "R_ecef_ned",
    "ecef_to_enu",
    "ecef_to_geodetic",
    "ecef_to_ned",
    "enu_to_ecef",
    "geodetic_to_ecef",
    "ned_to_ecef",
    "up_normal_ecef",
]

#: WGS84 semi-major axis (m) and inverse flattening (EPSG:7030).
WGS84_A: float = 6378137.0
WGS84_INV_F: float = 298.257223563
WGS84_F: float = 1.0 / WGS84_INV_F
WGS84_B: float = WGS84_A * (1.0 - WGS84_F)
WGS84_E2: float = WGS84_F * (2.0 - WGS84_F)
_F_LD = np.longdouble(1) / np.longdouble(WGS84_INV_F)
_E2_LD = _F_LD * (2 - _F_LD)

Array = NDArray[np.float64]


def geodetic_to_ecef(
    lat_deg: ArrayLike, lon_deg: ArrayLike, h_m: ArrayLike, *, precise: bool = False
) -> Array:
    """WGS84 geodetic (latitude, longitude, ellipsoidal height) to ECEF.

    Parameters
    ----------
    lat_deg, lon_deg : array_like of float, broadcastable
        Geodetic latitude and longitude in degrees.
    h_m : array_like of float
        Height above the WGS84 ellipsoid in metres.
    precise : bool
        Compute in extended precision (``np.longdouble``, 64-bit mantissa on x86-64) and round
        once at the end, so the result is within half an ulp (~5e-10 m) of exact. About 3×
        slower; the default float64 path is within a few ulp (~3e-9 m).

    Returns
    -------
    (..., 3) ndarray of float
        Earth-centred, Earth-fixed x, y, z in metres.

    Examples
    --------
    >>> geodetic_to_ecef(0.0, 0.0, 0.0).tolist()
    [6378137.0, 0.0, 0.0]
    """
    dt = np.longdouble if precise else np.float64
    lat = np.radians(np.asarray(lat_deg, dtype=dt))
    lon = np.radians(np.asarray(lon_deg, dtype=dt))
    h = np.asarray(h_m, dtype=dt)
    a, e2 = dt(WGS84_A), _E2_LD if precise else WGS84_E2
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = a / np.sqrt(1 - e2 * sin_lat**2)
    x = (n + h) * cos_lat * np.cos(lon)
    y = (n + h) * cos_lat * np.sin(lon)
    z = (n * (1 - e2) + h) * sin_lat
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1).astype(np.float64)


def ecef_to_geodetic(xyz: ArrayLike, *, precise: bool = False) -> tuple[Array, Array, Array]:
    """ECEF to WGS84 geodetic latitude, longitude (degrees) and ellipsoidal height (m).

    Fixed-point iteration on latitude, ``lat = atan2(z + e² N sin(lat), p)``, which contracts by
    about e² ≈ 0.0067 per step and is well defined at the poles; the height is the distance to
    the foot point along the normal, stable everywhere. Ten steps reach double precision for
    |h| < 1000 km. In float64 a round trip agrees to a few ulp of the Earth radius (one ulp of
    an ECEF coordinate is 9.3e-10 m); with ``precise=True`` (extended precision, ~3× slower) the
    only error left is the rounding of the input coordinates themselves, under 1e-9 m.

    Parameters
    ----------
    xyz : (..., 3) array_like of float
        ECEF coordinates in metres.
    precise : bool
        Compute in ``np.longdouble``.

    Returns
    -------
    lat_deg, lon_deg, h_m : ndarray of float, shape ``xyz.shape[:-1]``
    """
    dt = np.longdouble if precise else np.float64
    p3 = np.asarray(xyz, dtype=dt)
    a, e2 = dt(WGS84_A), _E2_LD if precise else WGS84_E2
    x, y, z = p3[..., 0], p3[..., 1], p3[..., 2]
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    lat = np.arctan2(z, p * (1 - e2))
    for _ in range(12 if precise else 10):
        sin_lat = np.sin(lat)
        n = a / np.sqrt(1 - e2 * sin_lat**2)
        lat = np.arctan2(z + e2 * n * sin_lat, p)
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = a / np.sqrt(1 - e2 * sin_lat**2)
    # Height as the projection of (point − foot point) on the normal: subtracting first keeps
    # the rounding at about one ulp of the Earth radius.
    h = (p - n * cos_lat) * cos_lat + (z - n * (1 - e2) * sin_lat) * sin_lat
    return (
        np.degrees(lat).astype(np.float64),
        np.degrees(lon).astype(np.float64),
        np.asarray(h).astype(np.float64),
    )


def R_ecef_ned(lat_deg: ArrayLike, lon_deg: ArrayLike) -> Array:
    """Rotation mapping local NED vectors to ECEF at a geodetic position.

    Columns are the North, East and Down unit vectors expressed in ECEF.

    Returns
    -------
    (..., 3, 3) ndarray of float
    """
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    zero = np.zeros_like(sl * so)
    north = np.stack(np.broadcast_arrays(-sl * co, -sl * so, cl), axis=-1)
    east = np.stack(np.broadcast_arrays(-so, co, zero), axis=-1)
    down = np.stack(np.broadcast_arrays(-cl * co, -cl * so, -sl), axis=-1)
    return np.stack([north, east, down], axis=-1)


_R_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def R_ecef_enu(lat_deg: ArrayLike, lon_deg: ArrayLike) -> Array:
    """Rotation mapping local ENU vectors to ECEF (columns East, North, Up). ``(..., 3, 3)``."""
    out: Array = R_ecef_ned(lat_deg, lon_deg) @ _R_NED_ENU
    return out


def up_normal_ecef(lat_deg: ArrayLike, lon_deg: ArrayLike) -> Array:
    """Unit ellipsoid normal (geodetic "up") in ECEF, ``(..., 3)``."""
    return -R_ecef_ned(lat_deg, lon_deg)[..., :, 2]


def _local(xyz: ArrayLike, lat0: float, lon0: float, h0: float, rot: Array) -> Array:
    origin = geodetic_to_ecef(lat0, lon0, h0)
    d = np.asarray(xyz, dtype=float) - origin
    out: Array = d @ rot  # (R^T d) for row vectors
    return out


def ecef_to_ned(xyz: ArrayLike, lat0_deg: float, lon0_deg: float, h0_m: float) -> Array:
    """ECEF points ``(..., 3)`` to NED metres about the origin (lat0, lon0, h0)."""
    return _local(xyz, lat0_deg, lon0_deg, h0_m, R_ecef_ned(lat0_deg, lon0_deg))


def ecef_to_enu(xyz: ArrayLike, lat0_deg: float, lon0_deg: float, h0_m: float) -> Array:
    """ECEF points ``(..., 3)`` to ENU metres about the origin (lat0, lon0, h0)."""
    return _local(xyz, lat0_deg, lon0_deg, h0_m, R_ecef_enu(lat0_deg, lon0_deg))


def ned_to_ecef(ned: ArrayLike, lat0_deg: float, lon0_deg: float, h0_m: float) -> Array:
    """NED points ``(..., 3)`` in metres about (lat0, lon0, h0) to ECEF."""
    rot = R_ecef_ned(lat0_deg, lon0_deg)
    out: Array = np.asarray(ned, dtype=float) @ rot.T + geodetic_to_ecef(lat0_deg, lon0_deg, h0_m)
    return out


def enu_to_ecef(enu: ArrayLike, lat0_deg: float, lon0_deg: float, h0_m: float) -> Array:
    """ENU points ``(..., 3)`` in metres about (lat0, lon0, h0) to ECEF."""
    rot = R_ecef_enu(lat0_deg, lon0_deg)
    out: Array = np.asarray(enu, dtype=float) @ rot.T + geodetic_to_ecef(lat0_deg, lon0_deg, h0_m)
    return out
