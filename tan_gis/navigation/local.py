"""The local navigation frame: a flat-Earth NED tangent plane over the flight area.

Positions are NED metres about an origin on the ground (``lat0_deg, lon0_deg, h0_m``, the
ellipsoidal height of the ground). North and East are tangent-plane coordinates (exact through
ECEF); *down* is taken as minus the height above the origin's ellipsoid height, i.e. the
tangent plane's curvature drop ``r² / (2 R)`` is ignored in the vertical only (0.08 m at 1 km,
2 m at 5 km, 7.8 m at 10 km from the origin): ``alt_m = h0_m − d``. Horizontal positions are
exact; see ``docs/navigation.md`` for what the flat-Earth mechanisation neglects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.geodetic import (
    R_ecef_ned,
    ecef_to_geodetic,
    ecef_to_ned,
    geodetic_to_ecef,
    ned_to_ecef,
    up_normal_ecef,
)

__all__ = ["LocalNED"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LocalNED:
    """Origin of a flight's local NED frame.

    Attributes
    ----------
    lat0_deg, lon0_deg : float
        WGS84 origin, degrees.
    h0_m : float
        Ellipsoidal height of the origin (the ground), metres; ``-d`` is height above it.
    """

    lat0_deg: float
    lon0_deg: float
    h0_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat0_deg", "lon0_deg", "h0_m"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ValidationError(f"LocalNED {name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if abs(self.lat0_deg) > 89.0:
            raise ValidationError(f"LocalNED lat0_deg must be within ±89°, got {self.lat0_deg}")

    def to_geodetic(self, ned: ArrayLike) -> tuple[Array, Array, Array]:
        """NED ``(..., 3)`` metres to (lat_deg, lon_deg, alt_m ellipsoidal), each ``(...)``."""
        p = np.asarray(ned, dtype=float)
        flat = np.concatenate([p[..., :2], np.zeros((*p.shape[:-1], 1))], axis=-1)
        lat, lon, _ = ecef_to_geodetic(ned_to_ecef(flat, self.lat0_deg, self.lon0_deg, self.h0_m))
        return np.asarray(lat), np.asarray(lon), self.h0_m - p[..., 2]

    def from_geodetic(self, lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike) -> Array:
        """(lat_deg, lon_deg, alt_m ellipsoidal) to NED ``(..., 3)`` metres; inverse of :meth:`to_geodetic`."""
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        alt = np.asarray(alt_m, dtype=float)
        # Every point on the ellipsoid normal through (lat, lon) has that lat/lon: intersect the
        # normal with the tangent plane (d = 0). Exact.
        q = ecef_to_ned(
            geodetic_to_ecef(lat, lon, np.full_like(lat, self.h0_m)), self.lat0_deg, self.lon0_deg, self.h0_m
        )
        up = up_normal_ecef(lat, lon) @ R_ecef_ned(self.lat0_deg, self.lon0_deg)
        s = -q[..., 2] / up[..., 2]
        n = q[..., 0] + s * up[..., 0]
        e = q[..., 1] + s * up[..., 1]
        out: Array = np.stack([n, e, self.h0_m - alt], axis=-1)
        return out
