"""Geodetic ↔ projected coordinates through pyproj, and UTM zone selection.

Axis order is always (x, y) = (easting, northing) or (longitude, latitude): transformers are
built with ``always_xy=True`` and cached.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError as _PyprojCRSError

from tan_gis._errors import CRSError, ValidationError

__all__ = [
    "WGS84_GEOGRAPHIC",
    "as_crs",
    "from_projected",
    "metric_crs_for",
    "to_projected",
    "transformer",
    "utm_crs_for",
    "utm_crs_for_bounds",
    "utm_zone",
]

#: WGS84 geographic 3D (lat, lon, ellipsoidal height).
WGS84_GEOGRAPHIC = CRS.from_epsg(4979)

Array = NDArray[np.float64]


def as_crs(crs: Any, *, name: str = "crs") -> CRS:
    """Any CRS spelling pyproj accepts (EPSG int, "EPSG:32633", WKT, CRS) to a ``pyproj.CRS``.

    Raises
    ------
    CRSError
        When ``crs`` is ``None`` or not understood; the message names ``name``.
    """
    if crs is None:
        raise CRSError(f"{name} is missing: a coordinate reference system is required")
    try:
        return CRS.from_user_input(crs)
    except _PyprojCRSError as e:
        raise CRSError(f"{name} {crs!r} is not a coordinate reference system pyproj knows") from e


@lru_cache(maxsize=64)
def _cached_transformer(src_wkt: str, dst_wkt: str) -> Transformer:
    return Transformer.from_crs(CRS.from_wkt(src_wkt), CRS.from_wkt(dst_wkt), always_xy=True)


def transformer(src: Any, dst: Any) -> Transformer:
    """A cached ``always_xy`` transformer from ``src`` to ``dst``."""
    return _cached_transformer(
        as_crs(src, name="source CRS").to_wkt(), as_crs(dst, name="target CRS").to_wkt()
    )


def utm_zone(lat_deg: float, lon_deg: float) -> int:
    """UTM zone number (1-60) of a point, with the Norway (32V) and Svalbard (31X-37X) exceptions.

    Written out rather than asked of the PROJ database because PROJ's zone extents do not carry
    these exceptions.

    Examples
    --------
    >>> utm_zone(60.5, 5.5)  # Bergen lies in the widened zone 32V
    32
    >>> utm_zone(78.2, 15.6)  # Longyearbyen, Svalbard
    33
    """
    if not (np.isfinite(lat_deg) and np.isfinite(lon_deg)) or abs(lat_deg) > 84 or abs(lon_deg) > 360:
        # longitudes wrap, as a Pose's do (within ±360°)
        raise ValidationError(
            "UTM needs latitude in [-84, 84] and longitude in [-360, 360] degrees, "
            f"got ({lat_deg}, {lon_deg})"
        )
    lon = ((lon_deg + 180.0) % 360.0) - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    elif 72.0 <= lat_deg <= 84.0 and 0.0 <= lon < 42.0:
        zone = 31 if lon < 9.0 else 33 if lon < 21.0 else 35 if lon < 33.0 else 37
    return min(zone, 60)


def utm_crs_for(lat_deg: float, lon_deg: float) -> CRS:
    """The WGS84 / UTM CRS (EPSG:326zz north, 327zz south) whose zone contains a point.

    Examples
    --------
    >>> utm_crs_for(60.17, 24.94).to_epsg()  # Helsinki
    32635
    >>> utm_crs_for(-8.5, 115.2).to_epsg()  # Bali
    32750
    """
    zone = utm_zone(lat_deg, lon_deg)
    return CRS.from_epsg((32600 if lat_deg >= 0 else 32700) + zone)


def metric_crs_for(lat_deg: float, lon_deg: float) -> CRS:
    """A metric projected CRS for a point: its UTM zone, or UPS beyond 84° N / 80° S.

    Examples
    --------
    >>> metric_crs_for(-34.9, 138.6).to_epsg(), metric_crs_for(88.0, 10.0).to_epsg()
    (32754, 32661)
    """
    if not (np.isfinite(lat_deg) and np.isfinite(lon_deg)) or abs(lat_deg) > 90:
        raise ValidationError(f"latitude must be within [-90, 90] degrees, got {lat_deg}")
    if lat_deg > 84.0:
        return CRS.from_epsg(32661)  # WGS 84 / UPS North (N,E)
    if lat_deg < -80.0:
        return CRS.from_epsg(32761)  # WGS 84 / UPS South (N,E)
    return utm_crs_for(lat_deg, lon_deg)


def utm_crs_for_bounds(west: float, south: float, east: float, north: float) -> CRS:
    """The WGS84 / UTM CRS for the centre of a lon/lat box (degrees)."""
    return utm_crs_for((south + north) / 2.0, (west + east) / 2.0)


def to_projected(lat_deg: ArrayLike, lon_deg: ArrayLike, crs: Any) -> tuple[Array, Array]:
    """WGS84 lat/lon (degrees) to (x, y) in ``crs`` (metres for projected CRSs)."""
    t = transformer(4326, crs)
    x, y = t.transform(np.asarray(lon_deg, dtype=float), np.asarray(lat_deg, dtype=float))
    return np.asarray(x, dtype=float), np.asarray(y, dtype=float)


def from_projected(x: ArrayLike, y: ArrayLike, crs: Any) -> tuple[Array, Array]:
    """(x, y) in ``crs`` to WGS84 (lat_deg, lon_deg)."""
    t = transformer(crs, 4326)
    lon, lat = t.transform(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
