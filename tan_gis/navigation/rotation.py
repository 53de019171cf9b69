"""Small rotation helpers for the strapdown loop (scalar-speed Rodrigues, skew matrices)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

__all__ = ["exp_so3", "log_so3", "skew"]


def skew(v: Array) -> Array:
    """``[v×]`` ``(3, 3)`` of a vector ``(3,)``: ``skew(a) @ b == cross(a, b)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def exp_so3(phi: Array) -> Array:
    """Rotation matrix ``(3, 3)`` of a rotation vector ``phi`` ``(3,)`` (radians), Rodrigues.

    Hand-written rather than ``scipy.spatial.transform.Rotation``: it runs once per IMU sample
    inside the strapdown loop, where scipy's per-call overhead (~20 µs) would dominate.
    """
    a = math.sqrt(float(phi @ phi))
    K = skew(phi)
    if a < 1e-8:
        return np.eye(3) + K + 0.5 * (K @ K)
    return np.eye(3) + (math.sin(a) / a) * K + ((1.0 - math.cos(a)) / (a * a)) * (K @ K)


def log_so3(R: NDArray[np.float64]) -> Array:
    """Rotation vectors ``(..., 3)`` of rotation matrices ``(..., 3, 3)`` (radians)."""
    from scipy.spatial.transform import Rotation

    shape = R.shape[:-2]
    out: Array = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape((*shape, 3))
    return out
