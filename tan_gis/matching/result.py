"""Registration results: a fix with its covariance, or a failure that says why (frozen values)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FailedRegistration", "Registration", "Rigid2D"]


@dataclass(frozen=True)
class Rigid2D:
    """A planar rigid motion in a projected CRS: ``p' = R(theta) (p - c) + c + t``.

    Attributes
    ----------
    theta_rad : float
        Rotation, radians, counter-clockwise in (easting, northing) — a map rotated by
        ``+theta`` has its features' azimuths (clockwise from North) decreased by ``theta``.
    tx, ty : float
        Translation, metres.
    cx, cy : float
        Centre of rotation, metres (e.g. the frame footprint's centre).
    """

    theta_rad: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    cx: float = 0.0
    cy: float = 0.0

    def apply(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Move points ``(N, 2)`` (metres)."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        c, s = np.cos(self.theta_rad), np.sin(self.theta_rad)
        d = p - (self.cx, self.cy)
        return np.column_stack(
            [c * d[:, 0] - s * d[:, 1] + self.cx + self.tx, s * d[:, 0] + c * d[:, 1] + self.cy + self.ty]
        )

    def inverse(self) -> Rigid2D:
        """The motion that undoes this one, about the same centre: ``p = R⁻¹ (p' − c − t) + c``
        (e.g. DB → prior placement for a correction prior placement → DB)."""
        c, s = np.cos(-self.theta_rad), np.sin(-self.theta_rad)
        return Rigid2D(
            -self.theta_rad, -(c * self.tx - s * self.ty), -(s * self.tx + c * self.ty), self.cx, self.cy
        )

    @property
    def shift_m(self) -> float:
        """Length of the translation, metres."""
        return float(np.hypot(self.tx, self.ty))


@dataclass(frozen=True)
class Registration:
    """An absolute fix of the camera from a frame matched to the reference DB.

    Attributes
    ----------
    lat_deg, lon_deg, alt_m : float
        Camera-carrier position, WGS84 degrees and ellipsoidal metres (the altitude is the
        prior's: a planar fit does not observe it).
    yaw_deg : float
        Corrected heading, degrees clockwise from true North.
    roll_deg, pitch_deg : float
        The prior's (not observed by a planar fit of a near-nadir frame).
    covariance_enu_m2 : (3, 3) ndarray
        Position covariance in local East-North-Up metres²; the Up variance is the prior's.
    sigma_yaw_deg : float
    correction : Rigid2D
        The ground motion from the prior's footprint to the DB, in the DB CRS.
    matches : int
        Number of associated features (intersections or line samples) behind the fit.
    residual_m : float
        Robust RMS residual of the fine alignment, metres.
    modules : tuple of str
        Modules that produced and verified the fix, in the order they ran.
    time_ms : float
    details : dict
        Per-module diagnostics (scores, ambiguity ratio, counts).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float
    yaw_deg: float
    roll_deg: float
    pitch_deg: float
    covariance_enu_m2: NDArray[np.float64]
    sigma_yaw_deg: float
    correction: Rigid2D
    matches: int
    residual_m: float
    modules: tuple[str, ...]
    time_ms: float
    details: dict[str, Any] = field(default_factory=dict)

    def __bool__(self) -> bool:
        return True

    @property
    def sigma_h_m(self) -> float:
        """Horizontal 1-σ (metres): the root of the larger eigenvalue of the EN covariance."""
        return float(np.sqrt(np.max(np.linalg.eigvalsh(self.covariance_enu_m2[:2, :2]))))

    def to_dict(self) -> dict[str, Any]:
        """The CLI contract's JSON fields."""
        return {
            "ok": True,
            "lat_deg": self.lat_deg,
            "lon_deg": self.lon_deg,
            "alt_m": self.alt_m,
            "yaw_deg": self.yaw_deg,
            "sigma_h_m": self.sigma_h_m,
            "sigma_yaw_deg": self.sigma_yaw_deg,
            "n_matches": self.matches,
            "residual_m": self.residual_m,
            "modules": list(self.modules),
            "time_ms": self.time_ms,
        }


@dataclass(frozen=True)
class FailedRegistration:
    """No fix, and why (falsy: ``if not result: print(result.reason)``)."""

    reason: str
    modules: tuple[str, ...] = ()
    time_ms: float = 0.0
    details: dict[str, Any] = field(default_factory=dict)

    def __bool__(self) -> bool:
        return False

    def to_dict(self) -> dict[str, Any]:
        return {"ok": False, "reason": self.reason, "modules": list(self.modules), "time_ms": self.time_ms}
