"""The navigation loop: IMU propagation between frames, updates at each frame.

At every camera frame the navigator asks its sources, in this order: the flow source for the
displacement since the previous frame (applied as a ground-velocity update), the fix source
for an absolute position, the height source for barometric height. Each update is NIS-gated;
every outcome (accepted or rejected, with the reason) is recorded.

Re-anchoring: if ``recover_after`` consecutive fixes are rejected and their residuals agree
with one another (spread within the chi-square gate of the fix covariance), the filter has
drifted rather than the fixes being false (false fixes scatter 20–300 m at random): the
position covariance is inflated by the residual's outer product and the last fix is applied
ungated. The filter therefore rejects and reports inconsistent fixes but cannot lock itself
out of consistent ones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from tan_gis._errors import ValidationError
from tan_gis.frames.rotations import dcm_to_euler_321
from tan_gis.navigation.ekf import InitialSigma, NavFilter
from tan_gis.navigation.flight import TruthTrajectory
from tan_gis.navigation.imu import ImuData, ImuErrorModel
from tan_gis.navigation.ins import NavState
from tan_gis.navigation.local import LocalNED
from tan_gis.navigation.sources import FixSource, FlightFrame, FlowSource, HeightSource, NavPrior
from tan_gis.progress import ProgressCallback, report

__all__ = ["NavResult", "UpdateRecord", "navigate", "nees", "position_errors"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class UpdateRecord:
    """One measurement offered to the filter.

    Attributes
    ----------
    time_s : float
    frame_index : int
    kind : str
        ``"fix"``, ``"flow"`` or ``"baro"``.
    accepted : bool
    reason : str
        ``"accepted"``, the gate's verdict, or the source's failure reason.
    nis : float
        NaN when the source failed.
    lat_deg, lon_deg : float
        The fix position (NaN for other kinds or failures).
    """

    time_s: float
    frame_index: int
    kind: str
    accepted: bool
    reason: str
    nis: float = math.nan
    lat_deg: float = math.nan
    lon_deg: float = math.nan


@dataclass(frozen=True, eq=False)
class NavResult:
    """The estimated trajectory at every frame (after that frame's updates).

    Attributes
    ----------
    frame : LocalNED
    time_s : (M,) ndarray of float
    position_ned_m, velocity_ned_m_s : (M, 3) ndarray of float
    euler_deg : (M, 3) ndarray of float
        (roll, pitch, yaw), degrees.
    covariance_ned_m2 : (M, 3, 3) ndarray of float
        Position covariance, m².
    updates : tuple of UpdateRecord
    """

    frame: LocalNED
    time_s: Array
    position_ned_m: Array
    velocity_ned_m_s: Array
    euler_deg: Array
    covariance_ned_m2: Array
    updates: tuple[UpdateRecord, ...]

    @property
    def sigma_ned_m(self) -> Array:
        """``(M, 3)`` 1-σ position uncertainty per NED axis, metres."""
        out: Array = np.sqrt(np.diagonal(self.covariance_ned_m2, axis1=1, axis2=2))
        return out

    def count(self, kind: str, accepted: bool | None = None) -> int:
        """Number of updates of ``kind`` (``accepted`` True/False; None: offered with a measurement)."""
        rows = [u for u in self.updates if u.kind == kind]
        if accepted is None:
            return sum(1 for u in rows if math.isfinite(u.nis))
        return sum(1 for u in rows if u.accepted == accepted and math.isfinite(u.nis))


def navigate(
    imu: ImuData,
    initial: NavState,
    frames: Sequence[FlightFrame],
    frame: LocalNED,
    *,
    imu_model: ImuErrorModel | None = None,
    initial_sigma: InitialSigma | None = None,
    fixes: FixSource | None = None,
    flow: FlowSource | None = None,
    height: HeightSource | None = None,
    gate_probability: float = 0.9999,
    recover_after: int = 5,
    process_noise_scale: float = 1.5,
    progress: ProgressCallback | None = None,
) -> NavResult:
    """Run the INS/EKF over a flight.

    Parameters
    ----------
    imu : ImuData
        Raw IMU samples; ``imu.time_s[0]`` is the time of ``initial``.
    initial : NavState
        Initial estimate (e.g. the last GNSS-aided solution before the outage).
    frames : sequence of FlightFrame
        Camera frames in time order, within the IMU span; updates happen at their times
        (rounded to IMU steps).
    frame : LocalNED
        The local frame ``initial`` is expressed in.
    imu_model : ImuErrorModel, optional
        The filter's model of the IMU (default: :class:`ImuErrorModel` defaults).
    initial_sigma : InitialSigma, optional
    fixes, flow, height : sources, optional
        Absent sources are not asked (``fixes=flow=height=None`` is free-inertial navigation).
    gate_probability : float
        Chi-square quantile of every NIS gate.
    recover_after : int
        Consecutive mutually consistent rejected fixes that re-anchor the filter (0: never).
    process_noise_scale : float
        See :class:`~tan_gis.navigation.ekf.NavFilter`.
    progress : callable, optional

    Returns
    -------
    NavResult
    """
    if not frames:
        raise ValidationError("navigate needs at least one frame time")
    dt = imu.dt_s
    t0 = float(imu.time_s[0])
    times = np.array([f.time_s for f in frames], dtype=float)
    if np.any(np.diff(times) <= 0):
        raise ValidationError("frames must be in strictly increasing time order")
    t_end = t0 + len(imu) * dt
    if times[0] < t0 - 1e-9 or times[-1] > t_end + 1e-9:
        raise ValidationError(
            f"frame times {times[0]:.3f}–{times[-1]:.3f} s lie outside the IMU span {t0:.3f}–{t_end:.3f} s"
        )
    model = imu_model or ImuErrorModel()
    nav = NavFilter(
        initial,
        model,
        initial_sigma=initial_sigma,
        dt_s=dt,
        gate_probability=gate_probability,
        process_noise_scale=process_noise_scale,
    )
    steps = np.rint((times - t0) / dt).astype(int)
    out_p, out_v, out_e, out_c = [], [], [], []
    records: list[UpdateRecord] = []
    rejected: list[tuple[Array, Array]] = []  # consecutive rejected fix residuals and covariances
    prev: tuple[FlightFrame, NavPrior] | None = None
    k = 0
    for j, (fr, step) in enumerate(zip(frames, steps, strict=True)):
        # Recursive filter: one propagation per IMU sample, in order (cannot be vectorised).
        while k < step:
            nav.propagate(imu.gyro_rad_s[k], imu.accel_m_s2[k])
            k += 1
        nav.flush_covariance()
        prior = NavPrior(
            frame, t0 + step * dt, nav.p.copy(), nav.v.copy(), nav.R.copy(), nav.P[:3, :3].copy()
        )
        t = prior.time_s
        if flow is not None and prev is not None:
            d = flow.displacement(prev[0], fr, prev[1], prior)
            if d:
                interval = prior.time_s - prev[1].time_s
                d_ins = prior.position_ned_m[:2] - prev[1].position_ned_m[:2]
                v_meas = nav.v[:2] + (d.d_ne_m - d_ins) / interval  # type: ignore[union-attr]
                o = nav.update_velocity(v_meas, d.covariance_m2 / interval**2)  # type: ignore[union-attr]
                records.append(UpdateRecord(t, fr.index, "flow", o.accepted, o.reason, o.nis))
            else:
                records.append(UpdateRecord(t, fr.index, "flow", False, d.reason))  # type: ignore[union-attr]
        if fixes is not None:
            fx = fixes.fix(fr, t, prior)
            if fx:
                m = 3 if fx.alt_m is not None else 2  # type: ignore[union-attr]
                z = frame.from_geodetic(fx.lat_deg, fx.lon_deg, fx.alt_m if fx.alt_m is not None else 0.0)  # type: ignore[union-attr]
                C = fx.covariance_ned_m2  # type: ignore[union-attr]
                o = nav.update_position(z[:m], C)
                reason = o.reason
                if not o.accepted:
                    rejected.append((o.innovation, C))
                    if (
                        recover_after
                        and len(rejected) >= recover_after
                        and _consistent(rejected[-recover_after:], gate_probability)
                    ):
                        y = o.innovation
                        extra = np.zeros((3, 3))
                        extra[:m, :m] = np.outer(y, y)
                        nav.inflate_position(extra)
                        o = nav.update_position(z[:m], C, force=True)
                        reason = f"accepted: re-anchored after {len(rejected)} consistent rejections"
                        rejected.clear()
                else:
                    rejected.clear()
                records.append(
                    UpdateRecord(t, fr.index, "fix", o.accepted, reason, o.nis, fx.lat_deg, fx.lon_deg)  # type: ignore[union-attr]
                )
            else:
                records.append(UpdateRecord(t, fr.index, "fix", False, fx.reason))  # type: ignore[union-attr]
        if height is not None:
            hm = height.height(t, prior)
            if hm:
                o = nav.update_down(frame.h0_m - hm.alt_m, hm.sigma_m**2)  # type: ignore[union-attr]
                records.append(UpdateRecord(t, fr.index, "baro", o.accepted, o.reason, o.nis))
            else:
                records.append(UpdateRecord(t, fr.index, "baro", False, hm.reason))  # type: ignore[union-attr]
        out_p.append(nav.p.copy())
        out_v.append(nav.v.copy())
        yaw, pitch, roll = dcm_to_euler_321(nav.R)
        out_e.append(np.degrees([float(roll), float(pitch), float(yaw)]))
        out_c.append(nav.P[:3, :3].copy())
        prev = (fr, NavPrior(frame, t, nav.p.copy(), nav.v.copy(), nav.R.copy(), nav.P[:3, :3].copy()))
        report(progress, "navigate", (j + 1) / len(frames), f"frame {j + 1}/{len(frames)}")
    return NavResult(
        frame,
        times.copy(),
        np.array(out_p),
        np.array(out_v),
        np.array(out_e),
        np.array(out_c),
        tuple(records),
    )


def _consistent(rows: list[tuple[Array, Array]], gate_probability: float) -> bool:
    """Do these fix residuals agree with their mean within the fix covariance's gate?"""
    ys = np.array([y for y, _ in rows])
    mean = ys.mean(axis=0)
    gate = float(chi2.ppf(gate_probability, ys.shape[1]))
    return all(float((y - mean) @ np.linalg.solve(C, y - mean)) <= gate for y, C in rows)


def position_errors(result: NavResult, truth: TruthTrajectory) -> Array:
    """Estimated minus true position at each result time, NED metres ``(M, 3)``."""
    k = truth.index_at(result.time_s)
    out: Array = result.position_ned_m - truth.position_ned_m[k]
    return out


def nees(result: NavResult, truth: TruthTrajectory, *, horizontal: bool = True) -> Array:
    """Normalised estimation error squared of the position at each result time ``(M,)``.

    ``eᵀ P⁻¹ e`` over North/East (``horizontal``) or all three axes; for a consistent filter it
    is chi-square distributed with 2 (or 3) degrees of freedom.
    """
    e = position_errors(result, truth)
    m = 2 if horizontal else 3
    C = result.covariance_ned_m2[:, :m, :m]
    out: Array = np.einsum("ni,ni->n", e[:, :m], np.linalg.solve(C, e[:, :m, None])[..., 0])
    return out
