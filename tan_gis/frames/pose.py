"""Vehicle pose: WGS84 position with ellipsoidal height and aerospace attitude."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.geodetic import R_ecef_ned, geodetic_to_ecef
from tan_gis.frames.rotations import euler_321_to_dcm

__all__ = ["Pose"]


@dataclass(frozen=True)
class Pose:
    """Position and attitude of a body (aircraft, UAV) in WGS84 / NED.

    Attributes
    ----------
    lat_deg, lon_deg : float
        WGS84 geodetic latitude and longitude, degrees.
    alt_m : float
        Height above the WGS84 ellipsoid, metres.
    roll_deg, pitch_deg, yaw_deg : float
        Aerospace 3-2-1 attitude of the body frame relative to local NED, degrees
        (yaw 0 = heading North, positive clockwise seen from above).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
                raise ValidationError(f"pose {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if abs(self.lat_deg) > 90:
            raise ValidationError(f"pose lat_deg must be within [-90, 90], got {self.lat_deg}")
        if abs(self.lon_deg) > 360:
            raise ValidationError(f"pose lon_deg must be within [-360, 360], got {self.lon_deg}")
        if abs(self.pitch_deg) > 90:
            raise ValidationError(f"pose pitch_deg must be within [-90, 90], got {self.pitch_deg}")

    @property
    def position_ecef(self) -> NDArray[np.float64]:
        """Body origin in ECEF metres, ``(3,)``."""
        return geodetic_to_ecef(self.lat_deg, self.lon_deg, self.alt_m)

    @property
    def R_ned_body(self) -> NDArray[np.float64]:
        """Attitude as ``R_ned_body`` ``(3, 3)``."""
        return euler_321_to_dcm(
            np.radians(self.yaw_deg), np.radians(self.pitch_deg), np.radians(self.roll_deg)
        )

    @property
    def R_ecef_body(self) -> NDArray[np.float64]:
        """``R_ecef_body = R_ecef_ned @ R_ned_body`` at the body's position, ``(3, 3)``."""
        out: NDArray[np.float64] = R_ecef_ned(self.lat_deg, self.lon_deg) @ self.R_ned_body
        return out
