"""IMU measurements and a MEMS error model.

An :class:`ImuData` holds one sample per IMU interval: the mean angular rate (body, rad/s) and
the mean specific force (body, m/s²) over ``[time_s[k], time_s[k] + dt_s)``. :func:`corrupt_imu`
applies an :class:`ImuErrorModel` (turn-on bias, bias random walk, white noise, scale factor)
to ideal measurements, seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError

__all__ = ["ImuData", "ImuErrorModel", "ImuErrors", "corrupt_imu"]

Array = NDArray[np.float64]

_DEG_H = math.pi / 180.0 / 3600.0  # 1 °/h in rad/s
_MG = 9.80665e-3  # 1 mg in m/s²


@dataclass(frozen=True, eq=False)
class ImuData:
    """IMU samples at a fixed rate.

    Attributes
    ----------
    time_s : (N,) ndarray of float
        Start of each sample interval, seconds, strictly increasing with step ``dt_s``.
    gyro_rad_s : (N, 3) ndarray of float
        Mean angular rate of the body relative to the (non-rotating, flat-Earth) navigation
        frame over the interval, body axes (x forward, y right, z down), rad/s.
    accel_m_s2 : (N, 3) ndarray of float
        Mean specific force (acceleration minus gravity) over the interval, body axes, m/s².
        A level IMU at rest reads ``(0, 0, -g)``.
    """

    time_s: Array
    gyro_rad_s: Array
    accel_m_s2: Array

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float)
        g = np.asarray(self.gyro_rad_s, dtype=float)
        a = np.asarray(self.accel_m_s2, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValidationError(f"ImuData time_s must be 1-D with ≥ 2 samples, got shape {t.shape}")
        if g.shape != (t.size, 3) or a.shape != (t.size, 3):
            raise ValidationError(
                f"ImuData gyro_rad_s and accel_m_s2 must be ({t.size}, 3), got {g.shape} and {a.shape}"
            )
        dt = np.diff(t)
        if not np.all(np.isfinite(t)) or not np.all(dt > 0):
            raise ValidationError("ImuData time_s must be finite and strictly increasing")
        if np.ptp(dt) > 1e-6 * max(dt.mean(), 1e-12) + 1e-9:
            raise ValidationError(
                f"ImuData must be at a fixed rate; intervals range {dt.min():.6g}–{dt.max():.6g} s"
            )
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(a))):
            raise ValidationError("ImuData gyro_rad_s / accel_m_s2 contain NaN or infinity")
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "gyro_rad_s", g)
        object.__setattr__(self, "accel_m_s2", a)

    @property
    def dt_s(self) -> float:
        """Sample interval, seconds."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    def __len__(self) -> int:
        return int(self.time_s.size)


@dataclass(frozen=True)
class ImuErrorModel:
    """Error model of a MEMS IMU (per axis, independent, Gaussian).

    The defaults describe a good industrial MEMS unit (the class of an ADIS16490 or a
    Sensonor STIM300 in its datasheet's lower grade): free-inertial drift of a few hundred
    metres in 10 minutes, which is what the thesis cites for a UAV without GNSS.

    Attributes
    ----------
    gyro_bias_rad_s : float
        1-σ turn-on gyro bias, rad/s (default 1 °/h).
    gyro_bias_rw_rad_s_sqrt_s : float
        Gyro bias random walk, rad/s per √s (default 0.01 °/h/√s).
    gyro_noise_rad_sqrt_s : float
        Angle random walk (white rate noise density), rad/√s (default 0.15 °/√h).
    gyro_scale_ppm : float
        1-σ gyro scale-factor error, parts per million (default 100).
    accel_bias_m_s2 : float
        1-σ turn-on accelerometer bias, m/s² (default 0.05 mg).
    accel_bias_rw_m_s2_sqrt_s : float
        Accelerometer bias random walk, m/s² per √s (default 0.001 mg/√s).
    accel_noise_m_s_sqrt_s : float
        Velocity random walk (white specific-force noise density), m/s/√s (default 0.06 m/s/√h).
    accel_scale_ppm : float
        1-σ accelerometer scale-factor error, ppm (default 100).
    """

    gyro_bias_rad_s: float = 1.0 * _DEG_H
    gyro_bias_rw_rad_s_sqrt_s: float = 0.01 * _DEG_H
    gyro_noise_rad_sqrt_s: float = 0.15 * math.pi / 180.0 / 60.0
    gyro_scale_ppm: float = 100.0
    accel_bias_m_s2: float = 0.05 * _MG
    accel_bias_rw_m_s2_sqrt_s: float = 0.001 * _MG
    accel_noise_m_s_sqrt_s: float = 0.06 / 60.0
    accel_scale_ppm: float = 100.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise ValidationError(f"ImuErrorModel {name} must be a finite number ≥ 0, got {v!r}")

    @classmethod
    def perfect(cls) -> ImuErrorModel:
        """An error-free IMU (every term 0)."""
        return cls(**{name: 0.0 for name in cls.__dataclass_fields__})


@dataclass(frozen=True, eq=False)
class ImuErrors:
    """The error realisation :func:`corrupt_imu` drew (for analysis and tests).

    Attributes
    ----------
    gyro_bias_rad_s, accel_bias_m_s2 : (N, 3) ndarray of float
        Bias at each sample (turn-on bias plus random walk), body axes.
    gyro_scale, accel_scale : (3,) ndarray of float
        Scale-factor errors (dimensionless, 1e-6 = 1 ppm).
    """

    gyro_bias_rad_s: Array
    accel_bias_m_s2: Array
    gyro_scale: Array = field(default_factory=lambda: np.zeros(3))
    accel_scale: Array = field(default_factory=lambda: np.zeros(3))


def corrupt_imu(ideal: ImuData, model: ImuErrorModel, *, seed: int = 0) -> tuple[ImuData, ImuErrors]:
    """Apply a MEMS error model to ideal IMU samples.

    ``measured = (1 + s) · ideal + b(t) + w``, per axis, with ``b(t)`` a turn-on bias plus a
    random walk and ``w`` white noise of standard deviation ``density / √dt`` (the mean of
    white noise over a sample interval).

    Parameters
    ----------
    ideal : ImuData
        Error-free samples.
    model : ImuErrorModel
    seed : int
        Seed of the generator; the same seed gives the same errors.

    Returns
    -------
    ImuData
        Corrupted samples at the same times.
    ImuErrors
        The biases and scale factors drawn.
    """
    rng = np.random.default_rng(seed)
    n, dt = len(ideal), ideal.dt_s

    def bias(turn_on: float, rw: float) -> Array:
        b0 = rng.normal(0.0, turn_on, 3)
        steps = rng.normal(0.0, rw * math.sqrt(dt), (n, 3))
        steps[0] = 0.0
        out: Array = b0 + np.cumsum(steps, axis=0)
        return out

    bg = bias(model.gyro_bias_rad_s, model.gyro_bias_rw_rad_s_sqrt_s)
    ba = bias(model.accel_bias_m_s2, model.accel_bias_rw_m_s2_sqrt_s)
    sg = rng.normal(0.0, model.gyro_scale_ppm * 1e-6, 3)
    sa = rng.normal(0.0, model.accel_scale_ppm * 1e-6, 3)
    wg = rng.normal(0.0, model.gyro_noise_rad_sqrt_s / math.sqrt(dt), (n, 3))
    wa = rng.normal(0.0, model.accel_noise_m_s_sqrt_s / math.sqrt(dt), (n, 3))
    gyro = (1.0 + sg) * ideal.gyro_rad_s + bg + wg
    accel = (1.0 + sa) * ideal.accel_m_s2 + ba + wa
    return ImuData(ideal.time_s.copy(), gyro, accel), ImuErrors(bg, ba, sg, sa)
