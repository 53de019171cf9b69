"""Coordinate frames: WGS84 geodetic, ECEF, local NED/ENU, projected CRSs, rotations, poses.

See ``docs/conventions.md``. ``R_a_b`` maps vectors in b to a; ``R_a_c = R_a_b @ R_b_c``.
"""

from tan_gis.frames.crs import (
    WGS84_GEOGRAPHIC,
    as_crs,
    from_projected,
    metric_crs_for,
    to_projected,
    transformer,
    utm_crs_for,
    utm_crs_for_bounds,
    utm_zone,
)
from tan_gis.frames.geodetic import (
    WGS84_A,
    WGS84_B,
    WGS84_E2,
    WGS84_F,
    R_ecef_enu,
    R_ecef_ned,
    ecef_to_enu,
    ecef_to_geodetic,
    ecef_to_ned,
    enu_to_ecef,
    geodetic_to_ecef,
    ned_to_ecef,
    up_normal_ecef,
)
from tan_gis.frames.pose import Pose
from tan_gis.frames.rotations import (
    R_BODY_CAM_NADIR,
    Rx,
    Ry,
    Rz,
    dcm_to_euler_321,
    euler_321_to_dcm,
    is_rotation,
    mount_rotation,
    nearest_rotation,
)

__all__ = [
    "R_BODY_CAM_NADIR",
    "WGS84_A",
    "WGS84_B",
    "WGS84_E2",
    "WGS84_F",
    "WGS84_GEOGRAPHIC",
    "Pose",
    "R_ecef_enu",
    "R_ecef_ned",
    "Rx",
    "Ry",
    "Rz",
    "as_crs",
    "dcm_to_euler_321",
    "ecef_to_enu",
    "ecef_to_geodetic",
    "ecef_to_ned",
    "enu_to_ecef",
    "euler_321_to_dcm",
    "from_projected",
    "geodetic_to_ecef",
    "is_rotation",
    "metric_crs_for",
    "mount_rotation",
    "nearest_rotation",
    "ned_to_ecef",
    "to_projected",
    "transformer",
    "up_normal_ecef",
    "utm_crs_for",
    "utm_crs_for_bounds",
    "utm_zone",
]
