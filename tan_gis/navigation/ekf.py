"""Error-state EKF on filterpy: the INS carries the state, the filter its 15 errors.

Error state ``δx = (δp, δv, φ, δb_a, δb_g)`` (NED position m, NED velocity m/s, attitude error
rad with ``R_true = exp([φ×]) R_est``, accelerometer bias m/s², gyro bias rad/s; biases in
body axes), all "true minus estimated". Continuous dynamics::

    δṗ = δv
    δv̇ = −[f_n×] φ − R δb_a − R n_a       (f_n = R f: specific force in NED)
    φ̇  = −R δb_g − R n_g
    δḃ_a = w_a,   δḃ_g = w_g               (bias random walks)

filterpy's :class:`~filterpy.kalman.ExtendedKalmanFilter` holds ``δx`` and ``P``: its
``predict`` propagates the covariance with the discretised transition (second order, every
``cov_every`` IMU steps), its ``update`` applies a measurement; after each accepted update the
error is injected into the INS state and reset to zero (the standard indirect filter).
Innovations are gated by their NIS against a chi-square quantile before they are applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from numpy.typing import NDArray
from scipy.stats import chi2

from tan_gis._errors import ValidationError
from tan_gis.navigation.imu import ImuErrorModel
from tan_gis.navigation.ins import NavState, strapdown_step
from tan_gis.navigation.rotation import exp_so3, skew

__all__ = ["InitialSigma", "NavFilter", "UpdateOutcome"]

Array = NDArray[np.float64]

_P, _V, _A, _BA, _BG = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)


@dataclass(frozen=True)
class InitialSigma:
    """1-σ uncertainty of the initial state (per axis).

    Attributes
    ----------
    position_m : float
        Horizontal and vertical position, metres (default 3, a GNSS fix before the outage).
    velocity_m_s : float
        m/s (default 0.2).
    tilt_deg, heading_deg : float
        Roll/pitch and yaw error, degrees (defaults 0.1 and 0.5: an aligned INS).
    use_imu_bias : bool
        Initial bias uncertainty equals the IMU model's turn-on bias (default True).
    """

    position_m: float = 3.0
    velocity_m_s: float = 0.2
    tilt_deg: float = 0.1
    heading_deg: float = 0.5
    use_imu_bias: bool = True

    def covariance(self, imu: ImuErrorModel) -> Array:
        """Diagonal ``(15, 15)`` initial covariance of the error state."""
        tilt, head = math.radians(self.tilt_deg), math.radians(self.heading_deg)
        ba = imu.accel_bias_m_s2 if self.use_imu_bias else 0.0
        bg = imu.gyro_bias_rad_s if self.use_imu_bias else 0.0
        d = [self.position_m] * 3 + [self.velocity_m_s] * 3 + [tilt, tilt, head] + [ba] * 3 + [bg] * 3
        return np.diag(np.maximum(np.square(d), 1e-18))

    def sample(self, truth_state: NavState, *, seed: int = 0) -> NavState:
        """An initial estimate: ``truth_state`` plus errors drawn from this uncertainty (seeded)."""
        rng = np.random.default_rng(seed)
        tilt, head = math.radians(self.tilt_deg), math.radians(self.heading_deg)
        phi = rng.normal(0.0, [tilt, tilt, head])
        return NavState(
            truth_state.time_s,
            truth_state.position_ned_m + rng.normal(0.0, self.position_m, 3),
            truth_state.velocity_ned_m_s + rng.normal(0.0, self.velocity_m_s, 3),
            exp_so3(-phi) @ truth_state.R_ned_body,
        )


@dataclass(frozen=True)
class UpdateOutcome:
    """What one measurement update did.

    Attributes
    ----------
    accepted : bool
    nis : float
        Normalised innovation squared ``yᵀ S⁻¹ y``.
    dof : int
        Measurement dimension.
    gate : float
        The chi-square threshold it was compared with.
    innovation : (dof,) ndarray of float
    reason : str
        ``"accepted"`` or why not.
    """

    accepted: bool
    nis: float
    dof: int
    gate: float
    innovation: Array
    reason: str

    def __bool__(self) -> bool:
        return self.accepted


class NavFilter:
    """INS mechanisation plus an error-state EKF.

    Parameters
    ----------
    initial : NavState
        Initial estimate.
    imu_model : ImuErrorModel
        Error model of the IMU (the process noise and initial bias uncertainty come from it).
    initial_sigma : InitialSigma, optional
    dt_s : float
        IMU sample interval, seconds.
    cov_every : int
        Propagate the covariance every this many IMU steps (default 10, i.e. 10 Hz at 100 Hz).
    gate_probability : float
        Chi-square quantile of the NIS gate (default 0.9999).
    process_noise_scale : float
        Factor on the IMU noise densities in Q, to cover unmodelled errors (scale factors,
        the flat-Earth approximation); default 1.5.
    """

    def __init__(
        self,
        initial: NavState,
        imu_model: ImuErrorModel,
        *,
        initial_sigma: InitialSigma | None = None,
        dt_s: float = 0.01,
        cov_every: int = 10,
        gate_probability: float = 0.9999,
        process_noise_scale: float = 1.5,
    ) -> None:
        if not 0.5 < gate_probability < 1.0:
            raise ValidationError(f"gate_probability must be in (0.5, 1), got {gate_probability}")
        if cov_every < 1:
            raise ValidationError(f"cov_every must be ≥ 1, got {cov_every}")
        if not dt_s > 0:
            raise ValidationError(f"dt_s must be > 0, got {dt_s}")
        self.time_s = float(initial.time_s)
        self.p = initial.position_ned_m.copy()
        self.v = initial.velocity_ned_m_s.copy()
        self.R = initial.R_ned_body.copy()
        self.ba = initial.accel_bias_m_s2.copy()
        self.bg = initial.gyro_bias_rad_s.copy()
        self.dt_s = float(dt_s)
        self.cov_every = int(cov_every)
        self.gate_probability = float(gate_probability)
        self._kf = ExtendedKalmanFilter(dim_x=15, dim_z=3)
        self._kf.x = np.zeros((15, 1))
        self._kf.P = (initial_sigma or InitialSigma()).covariance(imu_model)
        s = process_noise_scale**2
        self._qc = np.diag(
            [0.0] * 3
            + [s * imu_model.accel_noise_m_s_sqrt_s**2] * 3
            + [s * imu_model.gyro_noise_rad_sqrt_s**2] * 3
            + [s * imu_model.accel_bias_rw_m_s2_sqrt_s**2] * 3
            + [s * imu_model.gyro_bias_rw_rad_s_sqrt_s**2] * 3
        )
        self._steps = 0
        self._f_sum = np.zeros(3)

    # --- state access -------------------------------------------------------------------
    @property
    def P(self) -> Array:
        """Error-state covariance ``(15, 15)``."""
        out: Array = self._kf.P
        return out

    @property
    def state(self) -> NavState:
        """The current estimate."""
        return NavState(self.time_s, self.p, self.v, self.R, self.ba, self.bg)

    # --- propagation --------------------------------------------------------------------
    def propagate(self, gyro_rad_s: Array, accel_m_s2: Array) -> None:
        """Advance by one IMU sample (raw measurement; the bias estimates are removed here)."""
        f = accel_m_s2 - self.ba
        self.p, self.v, R1 = strapdown_step(self.p, self.v, self.R, gyro_rad_s - self.bg, f, self.dt_s)
        self._f_sum += self.R @ f
        self.R = R1
        self.time_s += self.dt_s
        self._steps += 1
        if self._steps >= self.cov_every:
            self.flush_covariance()

    def flush_covariance(self) -> None:
        """Propagate the covariance over the IMU steps since the last propagation."""
        if self._steps == 0:
            return
        T = self._steps * self.dt_s
        fn = self._f_sum / self._steps
        F = np.zeros((15, 15))
        F[_P, _V] = np.eye(3)
        F[_V, _A] = -skew(fn)
        F[_V, _BA] = -self.R
        F[_A, _BG] = -self.R
        FT = F * T
        Phi = np.eye(15) + FT + 0.5 * (FT @ FT)
        # Q: the noise densities are isotropic, so R Qc Rᵀ = Qc; trapezoidal discretisation.
        kf = self._kf
        kf.F = Phi
        kf.Q = 0.5 * (Phi @ self._qc @ Phi.T + self._qc) * T
        kf.predict()
        kf.P = 0.5 * (kf.P + kf.P.T)
        self._steps = 0
        self._f_sum = np.zeros(3)

    # --- updates ------------------------------------------------------------------------
    def _update(self, y: Array, H: Array, Rm: Array, *, force: bool, what: str) -> UpdateOutcome:
        self.flush_covariance()
        dof = int(y.size)
        if not np.all(np.isfinite(y)) or not np.all(np.isfinite(Rm)):
            return UpdateOutcome(False, math.nan, dof, math.nan, y, f"{what}: not finite")
        S = H @ self.P @ H.T + Rm
        try:
            nis = float(y @ np.linalg.solve(S, y))
        except np.linalg.LinAlgError:
            return UpdateOutcome(False, math.nan, dof, math.nan, y, f"{what}: singular innovation covariance")
        gate = float(chi2.ppf(self.gate_probability, dof))
        if nis > gate and not force:
            return UpdateOutcome(
                False,
                nis,
                dof,
                gate,
                y,
                f"{what}: NIS {nis:.1f} > gate {gate:.1f} (χ²{dof}, p={self.gate_probability})",
            )
        kf = self._kf
        kf.dim_z = dof
        kf.x = np.zeros((15, 1))
        kf.update(y.reshape(-1, 1), lambda _x: H, lambda x: H @ x, R=Rm)
        kf.P = 0.5 * (kf.P + kf.P.T)
        dx = kf.x.ravel()
        self.p = self.p + dx[_P]
        self.v = self.v + dx[_V]
        self.R = exp_so3(dx[_A]) @ self.R
        self.ba = self.ba + dx[_BA]
        self.bg = self.bg + dx[_BG]
        kf.x = np.zeros((15, 1))
        return UpdateOutcome(True, nis, dof, gate, y, "accepted" if not force else "accepted (forced)")

    def update_position(
        self, position_ned_m: Array, covariance_m2: Array, *, force: bool = False
    ) -> UpdateOutcome:
        """Absolute position fix: NED ``(3,)`` with ``(3, 3)`` covariance, or North/East ``(2,)`` with ``(2, 2)``.

        ``force`` skips the gate (used to re-anchor after consistent rejections).
        """
        z = np.asarray(position_ned_m, dtype=float)
        C = np.asarray(covariance_m2, dtype=float)
        m = z.size
        if m not in (2, 3) or C.shape != (m, m):
            raise ValidationError(
                f"position fix must be (2,) or (3,) with a matching covariance, got {z.shape}, {C.shape}"
            )
        H = np.zeros((m, 15))
        H[:, :m] = np.eye(m)
        return self._update(z - self.p[:m], H, C, force=force, what="position fix")

    def update_velocity(self, velocity_ne_m_s: Array, covariance: Array) -> UpdateOutcome:
        """Horizontal ground velocity (North, East) m/s ``(2,)`` with ``(2, 2)`` covariance."""
        z = np.asarray(velocity_ne_m_s, dtype=float)
        H = np.zeros((2, 15))
        H[:, 3:5] = np.eye(2)
        return self._update(
            z - self.v[:2], H, np.asarray(covariance, dtype=float), force=False, what="flow velocity"
        )

    def update_down(self, down_m: float, variance_m2: float) -> UpdateOutcome:
        """Height as NED down (m; from a barometer) with variance m²."""
        H = np.zeros((1, 15))
        H[0, 2] = 1.0
        return self._update(
            np.array([down_m - self.p[2]]), H, np.array([[variance_m2]]), force=False, what="baro"
        )

    def inflate_position(self, extra_m2: Array) -> None:
        """Add ``(3, 3)`` to the position covariance (after evidence that the filter drifted)."""
        self.flush_covariance()
        self._kf.P[_P, _P] += np.asarray(extra_m2, dtype=float)
