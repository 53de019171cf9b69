"""Measurement sources the navigator asks at each camera frame, and their simulated versions.

The navigator and the measurement pipelines talk through three small protocols, so a recorded
flight (frames + IMU) and a simulated one run the same code:

- :class:`FixSource` — an absolute position fix for a frame (the registration stage of
  ``tan_gis.matching`` will provide one; :class:`SimulatedFixSource` draws fixes from truth);
- :class:`FlowSource` — the ground displacement between two consecutive frames (optical flow;
  :class:`SimulatedFlowSource` from truth, :class:`tan_gis.navigation.io.FrameFlowSource` from
  the images);
- :class:`HeightSource` — barometric height (:class:`SimulatedBaro`).

A source that cannot measure returns a falsy :class:`Failure` carrying its reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.pose import Pose
from tan_gis.frames.rotations import dcm_to_euler_321
from tan_gis.navigation.flight import TruthTrajectory
from tan_gis.navigation.local import LocalNED

__all__ = [
    "Displacement",
    "Failure",
    "Fix",
    "FixSource",
    "FlightFrame",
    "FlowSource",
    "HeightMeasurement",
    "HeightSource",
    "NavPrior",
    "SimulatedBaro",
    "SimulatedFixSource",
    "SimulatedFlowSource",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FlightFrame:
    """A camera frame of a flight: its time and, for a recorded or rendered flight, its file."""

    index: int
    time_s: float
    path: Path | None = None


@dataclass(frozen=True, eq=False)
class NavPrior:
    """The navigator's estimate at a frame, before that frame's updates.

    Attributes
    ----------
    frame : LocalNED
    time_s : float
    position_ned_m, velocity_ned_m_s : (3,) ndarray of float
    R_ned_body : (3, 3) ndarray of float
    covariance_ned_m2 : (3, 3) ndarray of float
        Position covariance (NED, m²): the search region for a registration.
    """

    frame: LocalNED
    time_s: float
    position_ned_m: Array
    velocity_ned_m_s: Array
    R_ned_body: Array
    covariance_ned_m2: Array

    @property
    def height_agl_m(self) -> float:
        """Height above the (flat) ground, metres."""
        return float(-self.position_ned_m[2])

    @property
    def pose(self) -> Pose:
        """The prior as a WGS84 :class:`~tan_gis.frames.Pose` (ellipsoidal height)."""
        lat, lon, alt = self.frame.to_geodetic(self.position_ned_m)
        yaw, pitch, roll = (math.degrees(float(a)) for a in dcm_to_euler_321(self.R_ned_body))
        return Pose(float(lat), float(lon), float(alt), roll, pitch, yaw)


@dataclass(frozen=True)
class Failure:
    """A measurement that could not be made; falsy, with its reason."""

    reason: str

    def __bool__(self) -> bool:
        return False


@dataclass(frozen=True, eq=False)
class Fix:
    """An absolute position fix.

    Attributes
    ----------
    lat_deg, lon_deg : float
        WGS84, degrees.
    alt_m : float or None
        Ellipsoidal height, metres, when the fix is 3-D.
    covariance_ned_m2 : (2, 2) or (3, 3) ndarray of float
        North/East (and Down) covariance, m²; 3×3 needs ``alt_m``.
    source : str
        Which pipeline produced it (``"simulated"``, ``"registration"``…).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float | None
    covariance_ned_m2: Array
    source: str = ""

    def __post_init__(self) -> None:
        C = np.array(self.covariance_ned_m2, dtype=float)
        m = 3 if self.alt_m is not None else 2
        if C.shape != (m, m):
            raise ValidationError(
                f"Fix covariance must be {m}×{m} (alt_m given: {self.alt_m is not None}), got {C.shape}"
            )
        if not np.allclose(C, C.T) or np.any(np.linalg.eigvalsh(0.5 * (C + C.T)) <= 0):
            raise ValidationError(f"Fix covariance must be symmetric positive definite, got {C.tolist()}")
        object.__setattr__(self, "covariance_ned_m2", C)

    def __bool__(self) -> bool:
        return True


@dataclass(frozen=True, eq=False)
class Displacement:
    """Horizontal ground displacement of the body between two frames.

    Attributes
    ----------
    d_ne_m : (2,) ndarray of float
        North, East displacement from frame A to frame B, metres.
    covariance_m2 : (2, 2) ndarray of float
    n_inliers : int
        Feature matches behind it (0 for simulated).
    """

    d_ne_m: Array
    covariance_m2: Array
    n_inliers: int = 0

    def __bool__(self) -> bool:
        return True


@dataclass(frozen=True)
class HeightMeasurement:
    """Barometric height: ellipsoidal ``alt_m`` with 1-σ ``sigma_m``."""

    alt_m: float
    sigma_m: float

    def __bool__(self) -> bool:
        return True


@runtime_checkable
class FixSource(Protocol):
    """Produces absolute fixes: ``fix(frame, time_s, prior) -> Fix | Failure``."""

    def fix(self, frame: FlightFrame, time_s: float, prior: NavPrior) -> Fix | Failure: ...


@runtime_checkable
class FlowSource(Protocol):
    """Ground displacement between consecutive frames."""

    def displacement(
        self, frame_a: FlightFrame, frame_b: FlightFrame, prior_a: NavPrior, prior_b: NavPrior
    ) -> Displacement | Failure: ...


@runtime_checkable
class HeightSource(Protocol):
    """Barometric height at a time."""

    def height(self, time_s: float, prior: NavPrior) -> HeightMeasurement | Failure: ...


@dataclass
class SimulatedFixSource:
    """Fixes from truth: SIMULATED, not from images. Gaussian noise, dropouts and false fixes.

    Parameters
    ----------
    truth : TruthTrajectory
    sigma_m : float
        1-σ horizontal error per axis, metres (reported as the fix covariance).
    sigma_up_m : float or None
        Vertical 1-σ for 3-D fixes; None gives 2-D (North/East) fixes.
    availability : float
        Probability that a frame yields a fix at all (the rest fail: "no registration").
    outlier_fraction : float
        Probability that a produced fix is false: offset by a uniformly random 20–300 m
        (``outlier_range_m``) in a random direction, still reporting ``sigma_m``.
    seed : int

    Attributes
    ----------
    outlier_times_s : list of float
        Times of the false fixes it produced (for scoring the gating).
    """

    truth: TruthTrajectory
    sigma_m: float = 4.0
    sigma_up_m: float | None = None
    availability: float = 0.8
    outlier_fraction: float = 0.0
    outlier_range_m: tuple[float, float] = (20.0, 300.0)
    seed: int = 0
    outlier_times_s: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma_m) and self.sigma_m > 0):
            raise ValidationError(
                f"sigma_m (the simulated fix's 1-σ, --fix-sigma-m) must be a finite number > 0 metres, got {self.sigma_m}"
            )
        for name, option, value in (
            ("availability", "--fix-availability", self.availability),
            ("outlier_fraction", "--false-fixes", self.outlier_fraction),
        ):
            if not 0.0 <= value <= 1.0:  # NaN fails too
                raise ValidationError(f"{name} ({option}) must be a fraction in [0, 1], got {value}")
        lo, hi = self.outlier_range_m
        if not 0 <= lo <= hi:
            raise ValidationError(
                f"outlier_range_m must be (low, high) with 0 ≤ low ≤ high, got {self.outlier_range_m}"
            )
        self._rng = np.random.default_rng(self.seed)

    def fix(self, frame: FlightFrame, time_s: float, prior: NavPrior) -> Fix | Failure:
        """A simulated fix at ``time_s`` (``frame`` and ``prior`` are not used)."""
        rng = self._rng
        u_avail, u_out = rng.random(2)
        noise = rng.normal(0.0, 1.0, 3)
        direction = rng.uniform(0.0, 2 * math.pi)
        offset = rng.uniform(*self.outlier_range_m)
        if u_avail >= self.availability:
            return Failure("no fix (simulated unavailability)")
        k = int(self.truth.index_at(np.array([time_s]))[0])
        p = self.truth.position_ned_m[k].copy()
        p[:2] += self.sigma_m * noise[:2]
        if self.sigma_up_m is not None:
            p[2] += self.sigma_up_m * noise[2]
        if u_out < self.outlier_fraction:
            p[:2] += offset * np.array([math.cos(direction), math.sin(direction)])
            self.outlier_times_s.append(float(time_s))
        lat, lon, alt = self.truth.frame.to_geodetic(p)
        if self.sigma_up_m is None:
            return Fix(float(lat), float(lon), None, np.eye(2) * self.sigma_m**2, "simulated")
        cov = np.diag([self.sigma_m**2, self.sigma_m**2, self.sigma_up_m**2])
        return Fix(float(lat), float(lon), float(alt), cov, "simulated")


@dataclass
class SimulatedFlowSource:
    """Frame-to-frame displacement from truth plus noise: SIMULATED optical flow.

    The 1-σ error per axis is ``sigma_m + scale_sigma · |d|`` (a floor plus a scale error from
    the altitude), reported as the covariance.
    """

    truth: TruthTrajectory
    sigma_m: float = 0.3
    scale_sigma: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def displacement(
        self, frame_a: FlightFrame, frame_b: FlightFrame, prior_a: NavPrior, prior_b: NavPrior
    ) -> Displacement | Failure:
        """Truth displacement between the frames' times, with noise."""
        ka, kb = self.truth.index_at(np.array([frame_a.time_s, frame_b.time_s]))
        d = self.truth.position_ned_m[kb, :2] - self.truth.position_ned_m[ka, :2]
        s = self.sigma_m + self.scale_sigma * float(np.hypot(*d))
        return Displacement(d + self._rng.normal(0.0, s, 2), np.eye(2) * s * s)


@dataclass
class SimulatedBaro:
    """Barometric height from truth plus white noise (SIMULATED)."""

    truth: TruthTrajectory
    sigma_m: float = 1.5
    seed: int = 0

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def height(self, time_s: float, prior: NavPrior) -> HeightMeasurement | Failure:
        """Ellipsoidal height at ``time_s`` with noise."""
        k = int(self.truth.index_at(np.array([time_s]))[0])
        alt = self.truth.frame.h0_m - self.truth.position_ned_m[k, 2]
        return HeightMeasurement(float(alt + self._rng.normal(0.0, self.sigma_m)), self.sigma_m)
