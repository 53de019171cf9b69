"""Flight simulation: a UAV trajectory from waypoints, with the ideal IMU that flew it.

The aircraft flies at each waypoint's speed and height above ground, steering towards the next
waypoint with coordinated turns (bank ``φ = atan(V ω / g)``, turn rate limited by ``max_bank_deg``,
roll lagged by a first-order ``roll_tau_s``), climbing at most ``max_climb_m_s``. There is no wind:
the body x axis is along the ground track, pitch equals the flight-path angle.

The ideal IMU is derived from the sampled truth so that the strapdown mechanisation of
:mod:`tan_gis.navigation.ins` reproduces the truth to rounding error (the tests check 1 mm over
minutes): the gyro sample is the rotation vector between consecutive attitudes over ``dt``,
the specific force is ``R_body_ned (Δv/dt − g)`` at the interval's start attitude, and positions
integrate velocity by the trapezoidal rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.rotations import dcm_to_euler_321, euler_321_to_dcm
from tan_gis.navigation.imu import ImuData
from tan_gis.navigation.local import LocalNED
from tan_gis.navigation.rotation import log_so3

__all__ = ["GRAVITY_M_S2", "TruthTrajectory", "Waypoint", "fly_waypoints", "ideal_imu"]

Array = NDArray[np.float64]

#: Gravity magnitude of the flat-Earth model, m/s² (constant over the flight area; its variation
#: with latitude and height over a flight is < 0.01 %; see docs/navigation.md).
GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class Waypoint:
    """One waypoint of a flight plan.

    Attributes
    ----------
    lat_deg, lon_deg : float
        WGS84 position, degrees.
    alt_agl_m : float
        Height above the (flat) ground, metres, > 0.
    speed_m_s : float
        Ground speed to fly towards this waypoint, m/s, > 0.
    """

    lat_deg: float
    lon_deg: float
    alt_agl_m: float
    speed_m_s: float

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_agl_m", "speed_m_s"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
                raise ValidationError(f"waypoint {name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if abs(self.lat_deg) > 89.0:
            raise ValidationError(f"waypoint lat_deg must be within ±89°, got {self.lat_deg}")
        if self.alt_agl_m <= 0:
            raise ValidationError(f"waypoint alt_agl_m must be > 0, got {self.alt_agl_m}")
        if not 0 < self.speed_m_s <= 150:
            raise ValidationError(f"waypoint speed_m_s must be in (0, 150], got {self.speed_m_s}")


@dataclass(frozen=True, eq=False)
class TruthTrajectory:
    """True motion of the aircraft at every IMU step.

    Attributes
    ----------
    frame : LocalNED
        Origin of the local NED frame (on the ground).
    time_s : (N,) ndarray of float
        Sample times, seconds, fixed step.
    position_ned_m : (N, 3) ndarray of float
        Body origin in local NED, metres (``-d`` is height above ground).
    velocity_ned_m_s : (N, 3) ndarray of float
        Velocity in NED, m/s.
    R_ned_body : (N, 3, 3) ndarray of float
        Attitude.
    """

    frame: LocalNED
    time_s: Array
    position_ned_m: Array
    velocity_ned_m_s: Array
    R_ned_body: Array

    @property
    def dt_s(self) -> float:
        """Sample interval, seconds."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def euler_deg(self) -> Array:
        """``(N, 3)`` aerospace (roll, pitch, yaw) in degrees."""
        yaw, pitch, roll = dcm_to_euler_321(self.R_ned_body)
        out: Array = np.degrees(np.stack([roll, pitch, yaw], axis=-1))
        return out

    def index_at(self, times_s: NDArray[np.float64]) -> NDArray[np.intp]:
        """Indices of the samples nearest to ``times_s`` (frames are taken on IMU steps)."""
        k = np.rint((np.asarray(times_s, dtype=float) - self.time_s[0]) / self.dt_s).astype(np.intp)
        out: NDArray[np.intp] = np.clip(k, 0, self.time_s.size - 1)
        return out


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def fly_waypoints(
    waypoints: list[Waypoint],
    *,
    ground_alt_m: float = 0.0,
    imu_rate_hz: float = 100.0,
    max_bank_deg: float = 25.0,
    roll_tau_s: float = 1.0,
    max_climb_m_s: float = 3.0,
    capture_radius_m: float | None = None,
    max_duration_s: float = 7200.0,
) -> TruthTrajectory:
    """Fly a waypoint plan and sample the true motion at the IMU rate.

    The flight starts at the first waypoint, heading to the second, at its height and speed,
    level and unaccelerated; it ends on reaching the last waypoint (within ``capture_radius_m``).

    Parameters
    ----------
    waypoints : list of Waypoint
        At least two.
    ground_alt_m : float
        Ellipsoidal height of the (flat) ground, metres; the NED origin is on the ground below
        the first waypoint.
    imu_rate_hz : float
        Sampling rate, Hz.
    max_bank_deg : float
        Bank limit of the coordinated turns, degrees.
    roll_tau_s : float
        Time constant of the roll response, seconds.
    max_climb_m_s : float
        Climb/descent rate limit, m/s.
    capture_radius_m : float, optional
        A waypoint counts as reached within this distance (default: one turn radius at full bank).
    max_duration_s : float
        Refuse plans that would take longer (a waypoint the aircraft cannot reach).

    Returns
    -------
    TruthTrajectory

    Raises
    ------
    ValidationError
        Fewer than two waypoints, two waypoints at the same place, bad rates, or a plan that
        does not finish within ``max_duration_s``.
    """
    if len(waypoints) < 2:
        raise ValidationError(f"a flight needs at least 2 waypoints, got {len(waypoints)}")
    if not 1.0 <= imu_rate_hz <= 2000.0:
        raise ValidationError(f"imu_rate_hz must be within [1, 2000], got {imu_rate_hz}")
    if not 1.0 <= max_bank_deg <= 60.0:
        raise ValidationError(f"max_bank_deg must be within [1, 60], got {max_bank_deg}")
    frame = LocalNED(waypoints[0].lat_deg, waypoints[0].lon_deg, ground_alt_m)
    wp = frame.from_geodetic(
        [w.lat_deg for w in waypoints], [w.lon_deg for w in waypoints], [ground_alt_m] * len(waypoints)
    )[:, :2]
    for i in range(1, len(wp)):
        if np.hypot(*(wp[i] - wp[i - 1])) < 1.0:
            raise ValidationError(f"waypoints {i - 1} and {i} are less than 1 m apart")
    g = GRAVITY_M_S2
    dt = 1.0 / imu_rate_hz
    tan_max = math.tan(math.radians(max_bank_deg))
    # Scalar state machine, one step per IMU sample: guidance is sequential by nature (each
    # step depends on the previous heading), so it cannot be vectorised; it is cheap scalar math.
    n_max = int(max_duration_s * imu_rate_hz) + 1
    north, east = float(wp[0, 0]), float(wp[0, 1])
    h = waypoints[0].alt_agl_m
    V = waypoints[1].speed_m_s
    psi = math.atan2(wp[1, 1] - wp[0, 1], wp[1, 0] - wp[0, 0])
    phi = 0.0
    target = 1
    out_v = np.empty((n_max, 3))
    out_e = np.empty((n_max, 3))  # yaw, pitch, roll
    k = 0
    while True:
        w = waypoints[target]
        dn, de = wp[target, 0] - north, wp[target, 1] - east
        radius = capture_radius_m if capture_radius_m is not None else max(V * V / (g * tan_max), 2.0 * V)
        if math.hypot(dn, de) < radius:
            if target == len(waypoints) - 1:
                break
            target += 1
            continue
        # Speed and height track the target waypoint's values with first-order lags.
        V += (w.speed_m_s - V) * min(1.0, dt / 5.0)
        climb = float(np.clip((w.alt_agl_m - h) / 10.0, -max_climb_m_s, max_climb_m_s))
        # Heading guidance: turn rate proportional to the bearing error, bank-limited.
        err = _wrap(math.atan2(de, dn) - psi)
        omega_max = g * tan_max / V
        omega_cmd = float(np.clip(0.5 * err, -omega_max, omega_max))
        phi_cmd = math.atan(V * omega_cmd / g)
        phi += (phi_cmd - phi) * (1.0 - math.exp(-dt / roll_tau_s))
        omega = g * math.tan(phi) / V  # coordinated turn at the actual bank
        vh = math.sqrt(max(V * V - climb * climb, 1e-6))
        out_v[k] = (vh * math.cos(psi), vh * math.sin(psi), -climb)
        out_e[k] = (psi, math.atan2(climb, vh), phi)
        psi = _wrap(psi + omega * dt)
        north += out_v[k, 0] * dt
        east += out_v[k, 1] * dt
        h += climb * dt
        k += 1
        if k >= n_max:
            raise ValidationError(
                f"the flight did not reach waypoint {target} within max_duration_s={max_duration_s:g} s"
            )
    if k < 3:
        raise ValidationError("the flight plan is shorter than three IMU steps")
    vel = out_v[:k]
    R = euler_321_to_dcm(out_e[:k, 0], out_e[:k, 1], out_e[:k, 2])
    pos = np.empty((k, 3))
    pos[0] = (wp[0, 0], wp[0, 1], -waypoints[0].alt_agl_m)
    pos[1:] = pos[0] + np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt, axis=0)
    t: Array = np.arange(k, dtype=float) * dt
    return TruthTrajectory(frame, t, pos, vel, R)


def ideal_imu(truth: TruthTrajectory) -> ImuData:
    """Error-free IMU samples that reproduce ``truth`` through :func:`~tan_gis.navigation.ins.strapdown`.

    Sample ``k`` covers ``[t_k, t_k+1)``: ``gyro = log(R_k^T R_k+1) / dt`` (body rad/s) and
    ``accel = R_k^T ((v_k+1 − v_k) / dt − g_ned)`` (body m/s²), with ``g_ned = (0, 0, g)``.

    Returns
    -------
    ImuData
        ``N − 1`` samples for ``N`` truth samples.
    """
    dt = truth.dt_s
    R = truth.R_ned_body
    dR = np.einsum("nji,njk->nik", R[:-1], R[1:])  # R_k^T R_k+1
    gyro = log_so3(dR) / dt
    a_ned = np.diff(truth.velocity_ned_m_s, axis=0) / dt - np.array([0.0, 0.0, GRAVITY_M_S2])
    accel = np.einsum("nji,nj->ni", R[:-1], a_ned)
    return ImuData(truth.time_s[:-1].copy(), gyro, accel)
