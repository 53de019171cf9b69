"""Strapdown INS mechanisation in a flat-Earth local NED frame.

The navigation frame is the local tangent plane of :class:`~tan_gis.navigation.local.LocalNED`,
treated as inertial, with constant gravity ``(0, 0, g)``. Per IMU interval ``dt``::

    R ← R · exp([ω dt ×])            (attitude, R = R_ned_body)
    v ← v + (R_start f + g) dt        (velocity, NED)
    p ← p + ½ (v_start + v_end) dt    (position, trapezoidal)

What this neglects, and what it costs (bounds in ``docs/navigation.md``): Earth rotation
(15 °/h, i.e. 7.3e-5 rad/s, seen by a real gyro — comparable to a MEMS gyro bias and absorbed
by the gyro-bias states), Coriolis ``2 Ω × v`` (≤ 0.005 m/s² at 30 m/s), transport rate
``v / R`` (5e-6 rad/s at 30 m/s), the variation of gravity over the area and the Schuler
feedback (whose period, 84 min, is far longer than the drift it would bound between updates).
Simulated IMU data are generated with the same model, so simulation and mechanisation agree
exactly; on a real IMU these terms are errors the filter's bias states must absorb.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.rotations import dcm_to_euler_321, euler_321_to_dcm
from tan_gis.navigation.flight import GRAVITY_M_S2, TruthTrajectory
from tan_gis.navigation.imu import ImuData
from tan_gis.navigation.rotation import exp_so3

__all__ = ["NavState", "strapdown", "strapdown_step"]

Array = NDArray[np.float64]
_G = np.array([0.0, 0.0, GRAVITY_M_S2])


@dataclass(frozen=True, eq=False)
class NavState:
    """A navigation solution.

    Attributes
    ----------
    time_s : float
    position_ned_m : (3,) ndarray of float
        Local NED, metres.
    velocity_ned_m_s : (3,) ndarray of float
    R_ned_body : (3, 3) ndarray of float
    accel_bias_m_s2, gyro_bias_rad_s : (3,) ndarray of float
        Estimated IMU biases (body axes), subtracted from the measurements.
    """

    time_s: float
    position_ned_m: Array
    velocity_ned_m_s: Array
    R_ned_body: Array
    accel_bias_m_s2: Array = field(default_factory=lambda: np.zeros(3))
    gyro_bias_rad_s: Array = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name, shape in (
            ("position_ned_m", (3,)),
            ("velocity_ned_m_s", (3,)),
            ("R_ned_body", (3, 3)),
            ("accel_bias_m_s2", (3,)),
            ("gyro_bias_rad_s", (3,)),
        ):
            v = np.array(getattr(self, name), dtype=float)
            if v.shape != shape or not np.all(np.isfinite(v)):
                raise ValidationError(f"NavState {name} must be finite with shape {shape}, got {v.shape}")
            object.__setattr__(self, name, v)

    @property
    def euler_deg(self) -> Array:
        """(roll, pitch, yaw) in degrees, aerospace 3-2-1."""
        yaw, pitch, roll = dcm_to_euler_321(self.R_ned_body)
        return np.degrees(np.array([roll, pitch, yaw], dtype=float))

    @classmethod
    def from_truth(cls, truth: TruthTrajectory, index: int = 0) -> NavState:
        """The true state at sample ``index`` of a simulated flight, with zero bias estimates."""
        return cls(
            float(truth.time_s[index]),
            truth.position_ned_m[index],
            truth.velocity_ned_m_s[index],
            truth.R_ned_body[index],
        )

    @classmethod
    def from_euler(
        cls,
        time_s: float,
        position_ned_m: Array,
        velocity_ned_m_s: Array,
        roll_deg: float,
        pitch_deg: float,
        yaw_deg: float,
    ) -> NavState:
        """A state from an attitude given as aerospace 3-2-1 angles in degrees."""
        R = euler_321_to_dcm(np.radians(yaw_deg), np.radians(pitch_deg), np.radians(roll_deg))
        return cls(time_s, position_ned_m, velocity_ned_m_s, R)


def strapdown_step(
    p: Array, v: Array, R: Array, gyro_rad_s: Array, accel_m_s2: Array, dt_s: float
) -> tuple[Array, Array, Array]:
    """One mechanisation step over ``dt_s`` with bias-corrected body rate and specific force.

    Parameters
    ----------
    p, v : (3,) ndarray
        Position (m) and velocity (m/s), NED, at the start of the interval.
    R : (3, 3) ndarray
        ``R_ned_body`` at the start.
    gyro_rad_s, accel_m_s2 : (3,) ndarray
        Mean body rate and specific force over the interval.
    dt_s : float

    Returns
    -------
    p, v, R at the end of the interval.
    """
    v1 = v + (R @ accel_m_s2 + _G) * dt_s
    p1 = p + 0.5 * (v + v1) * dt_s
    R1 = R @ exp_so3(gyro_rad_s * dt_s)
    return p1, v1, R1


def strapdown(initial: NavState, imu: ImuData) -> tuple[Array, Array, Array, Array]:
    """Free-inertial navigation from ``initial`` through every IMU sample (no updates).

    Parameters
    ----------
    initial : NavState
        State at ``imu.time_s[0]``; its bias estimates are subtracted from the samples.
    imu : ImuData

    Returns
    -------
    time_s : (N + 1,) ndarray
    position_ned_m : (N + 1, 3) ndarray
    velocity_ned_m_s : (N + 1, 3) ndarray
    R_ned_body : (N + 1, 3, 3) ndarray
    """
    n, dt = len(imu), imu.dt_s
    P = np.empty((n + 1, 3))
    V = np.empty((n + 1, 3))
    Rs = np.empty((n + 1, 3, 3))
    p, v, R = initial.position_ned_m, initial.velocity_ned_m_s, initial.R_ned_body
    gyro = imu.gyro_rad_s - initial.gyro_bias_rad_s
    accel = imu.accel_m_s2 - initial.accel_bias_m_s2
    P[0], V[0], Rs[0] = p, v, R
    # Recursive by nature: each step needs the previous attitude, so this is a loop over samples.
    for k in range(n):
        p, v, R = strapdown_step(p, v, R, gyro[k], accel[k], dt)
        P[k + 1], V[k + 1], Rs[k + 1] = p, v, R
    t = np.append(imu.time_s, imu.time_s[-1] + dt)
    return t, P, V, Rs
