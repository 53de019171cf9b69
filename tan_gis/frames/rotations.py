"""Rotations: aerospace Euler 3-2-1 angles, DCMs, and camera mounts.

Internally every rotation is a 3×3 matrix ``R_a_b`` mapping vectors in frame b to frame a
(``v_a = R_a_b @ v_b``, ``R_a_c = R_a_b @ R_b_c``). Euler angles appear only at the edges.

Aerospace 3-2-1 (yaw ψ about z, then pitch θ about the new y, then roll φ about the new x):
``R_ned_body = Rz(ψ) @ Ry(θ) @ Rx(φ)``. With all angles zero the body x axis points North,
y East and z Down.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tan_gis._errors import ValidationError

__all__ = [
    "R_BODY_CAM_NADIR",
    "Rx",
    "Ry",
    "Rz",
    "dcm_to_euler_321",
    "euler_321_to_dcm",
    "is_rotation",
    "mount_rotation",
    "nearest_rotation",
]

Array = NDArray[np.float64]


def Rx(angle_rad: ArrayLike) -> Array:
    """Frame rotation about x by ``angle_rad``: ``(..., 3, 3)``; maps rotated-frame vectors back."""
    a = np.asarray(angle_rad, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def Ry(angle_rad: ArrayLike) -> Array:
    """Rotation about y by ``angle_rad``, ``(..., 3, 3)``."""
    a = np.asarray(angle_rad, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def Rz(angle_rad: ArrayLike) -> Array:
    """Rotation about z by ``angle_rad``, ``(..., 3, 3)``."""
    a = np.asarray(angle_rad, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def euler_321_to_dcm(yaw_rad: ArrayLike, pitch_rad: ArrayLike, roll_rad: ArrayLike) -> Array:
    """Aerospace 3-2-1 Euler angles (radians) to ``R_ned_body``, ``(..., 3, 3)``.

    Examples
    --------
    >>> import numpy as np
    >>> R = euler_321_to_dcm(np.pi / 2, 0.0, 0.0)  # heading East
    >>> np.round(R @ [1.0, 0.0, 0.0], 12).tolist()  # body x (forward) in NED
    [0.0, 1.0, 0.0]
    """
    out: Array = Rz(yaw_rad) @ Ry(pitch_rad) @ Rx(roll_rad)
    return out


def dcm_to_euler_321(R: ArrayLike) -> tuple[Array, Array, Array]:
    """``R_ned_body`` ``(..., 3, 3)`` to aerospace 3-2-1 (yaw, pitch, roll) in radians.

    Yaw and roll are in (−π, π], pitch in [−π/2, π/2]. At gimbal lock (|pitch| = π/2) roll is
    set to 0 and the whole rotation about the vertical goes into yaw.
    """
    m = np.asarray(R, dtype=float)
    sin_pitch = np.clip(-m[..., 2, 0], -1.0, 1.0)
    pitch = np.arcsin(sin_pitch)
    # cos(pitch) from the two other entries of the first column is better conditioned near lock.
    cos_pitch = np.hypot(m[..., 0, 0], m[..., 1, 0])
    pitch = np.arctan2(sin_pitch, cos_pitch)
    locked = cos_pitch < 1e-12
    yaw = np.where(locked, np.arctan2(-m[..., 0, 1], m[..., 1, 1]), np.arctan2(m[..., 1, 0], m[..., 0, 0]))
    roll = np.where(locked, 0.0, np.arctan2(m[..., 2, 1], m[..., 2, 2]))
    return yaw, pitch, roll


def is_rotation(R: ArrayLike, *, atol: float = 1e-9) -> bool:
    """True when ``R`` ``(3, 3)`` is orthonormal with determinant +1 within ``atol``."""
    m = np.asarray(R, dtype=float)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        return False
    return bool(np.allclose(m @ m.T, np.eye(3), atol=atol) and abs(np.linalg.det(m) - 1) < atol)


def nearest_rotation(M: ArrayLike) -> tuple[Array, float]:
    """Closest rotation to a 3×3 matrix (Frobenius norm, via SVD) and the distance to it.

    Returns
    -------
    R : (3, 3) ndarray
        The orthonormal, right-handed matrix nearest to ``M``.
    residual : float
        ``‖M − R‖_F``: 0 for an exact rotation.
    """
    m = np.asarray(M, dtype=float)
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    R: Array = u @ np.diag([1.0, 1.0, d]) @ vt
    return R, float(np.linalg.norm(m - R))


#: Default camera mount, ``R_body_cam``: camera z = body z (down), camera x = body y (right),
#: camera y = −body x. With yaw 0 and level attitude the image top points North and the image
#: right points East.
R_BODY_CAM_NADIR: Array = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
R_BODY_CAM_NADIR.setflags(write=False)


def mount_rotation(roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float = 0.0) -> Array:
    """``R_body_cam`` of a camera mount given as 3-2-1 angles relative to the nadir mount.

    ``R_body_cam = R_321(yaw, pitch, roll) @ R_BODY_CAM_NADIR``: a camera with mount angles
    (r, p, y) on a level aircraft looks where a nadir camera looks on an aircraft whose attitude
    is (r, p, y). So ``pitch_deg = +20`` tilts the view 20° forward, ``roll_deg = +10`` tilts it
    10° to the left of the track (right wing down tilts a nadir camera's view to the left) and
    ``yaw_deg`` turns the image about the vertical.
    """
    for name, value in (("roll_deg", roll_deg), ("pitch_deg", pitch_deg), ("yaw_deg", yaw_deg)):
        if not np.isfinite(value):
            raise ValidationError(f"mount {name} must be a finite number of degrees, got {value!r}")
    out: Array = (
        euler_321_to_dcm(np.radians(yaw_deg), np.radians(pitch_deg), np.radians(roll_deg)) @ R_BODY_CAM_NADIR
    )
    return out
