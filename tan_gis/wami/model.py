"""The WAMI geo-coding model and its correction: per-camera mount rotations and a navigation bias.

A camera ``i`` at frame ``k`` sees a ground point through

    ``R_ecef_cam = R_ecef_ned(k) @ R_ned_body_rec(k) @ R_b @ Exp(ω_i) @ R_body_cam_i``

with the origin at the recorded position moved by a NED offset ``d_ned``. The estimated
parameters are the per-camera mount corrections ``ω_i`` (rotation vectors, body frame, radians),
one aircraft attitude bias ``R_b = Exp(β)`` and one position bias ``d_ned`` (metres), shared by
all cameras and frames.

Gauge: ``R_b`` and a common ``Exp(ω)`` on every camera are the same thing (one absorbs the
other exactly), so the solver fixes the gauge with ``Σ_i ω_i = 0``: the common part of the
mount errors is reported as the attitude bias. For a level (stabilised) platform an error of
the recorded roll, pitch and yaw *is* a body-frame rotation, so nothing is lost. Only the
composite camera pointing is physically meaningful; compare corrections by it
(:func:`camera_rotations`), not by the split.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, pixel_to_ground
from tan_gis.camera.mount import Mount
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.geodetic import R_ecef_ned, ecef_to_geodetic, geodetic_to_ecef
from tan_gis.frames.pose import Pose

__all__ = [
    "MOUNT_PRIOR_SIGMA_DEG",
    "RigCorrection",
    "apply_to_pose",
    "apply_to_rig",
    "camera_rotations",
    "geocode",
    "mark_uncalibrated",
]

Array = NDArray[np.float64]

#: 1-sigma per axis (degrees) of a mount nobody has calibrated: the issue's mount errors are
#: 0.1–0.5° about a random axis; 0.3° per axis is a magnitude of ~0.5°, the top of that range.
#: Used for the geo-coding uncertainty of the nominal rig and of cameras left uncalibrated.
MOUNT_PRIOR_SIGMA_DEG = 0.3


@dataclass(frozen=True, eq=False)
class RigCorrection:
    """Estimated corrections of a rig and of the recorded navigation.

    Attributes
    ----------
    camera_names : tuple of str
        Cameras in the order of ``mount_rotvec_rad``.
    mount_rotvec_rad : (n_cameras, 3) ndarray
        Mount correction of each camera as a rotation vector in body axes (radians),
        ``R_body_cam_corrected = Exp(ω_i) @ R_body_cam_nominal``.
    attitude_rotvec_rad : (3,) ndarray
        Aircraft attitude bias (body axes, radians): ``R_ned_body_true = R_ned_body_rec @ Exp(β)``.
    position_ned_m : (3,) ndarray
        Position bias in local NED metres: true position = recorded + ``position_ned_m``.
    covariance : (n_params, n_params) ndarray or None
        Covariance of the estimated parameters (order: ω of each camera, β, d_ned), or None.
    calibrated : tuple of bool or None
        Per camera: its mount was estimated from correspondences (False: it had none that
        passed the checks, so it keeps its nominal mount and only gets the shared attitude and
        position correction; see :func:`mark_uncalibrated`). None: every camera calibrated.
    """

    camera_names: tuple[str, ...]
    mount_rotvec_rad: Array
    attitude_rotvec_rad: Array = field(default_factory=lambda: np.zeros(3))
    position_ned_m: Array = field(default_factory=lambda: np.zeros(3))
    covariance: Array | None = None
    calibrated: tuple[bool, ...] | None = None

    def __post_init__(self) -> None:
        m = np.asarray(self.mount_rotvec_rad, dtype=float).reshape(-1, 3)
        if m.shape[0] != len(self.camera_names):
            raise ValidationError(
                f"RigCorrection: {m.shape[0]} mount corrections for {len(self.camera_names)} cameras"
            )
        object.__setattr__(self, "camera_names", tuple(self.camera_names))
        object.__setattr__(self, "mount_rotvec_rad", m)
        for name in ("attitude_rotvec_rad", "position_ned_m"):
            v = np.asarray(getattr(self, name), dtype=float).reshape(3)
            if not np.all(np.isfinite(v)):
                raise ValidationError(f"RigCorrection: {name} must be finite, got {v}")
            object.__setattr__(self, name, v)
        if self.calibrated is not None:
            flags = tuple(bool(b) for b in self.calibrated)
            if len(flags) != len(self.camera_names):
                raise ValidationError(
                    f"RigCorrection: {len(flags)} calibrated flags for {len(self.camera_names)} cameras"
                )
            object.__setattr__(self, "calibrated", flags)
        if self.covariance is not None:
            c = np.asarray(self.covariance, dtype=float)
            k = 3 * len(self.camera_names) + 6
            if c.shape != (k, k):
                raise ValidationError(f"RigCorrection: covariance of shape {c.shape}, expected ({k}, {k})")
            object.__setattr__(self, "covariance", c)

    @property
    def calibrated_flags(self) -> tuple[bool, ...]:
        """Per camera: True when its mount was estimated (``calibrated`` with None as all True)."""
        return self.calibrated if self.calibrated is not None else (True,) * len(self.camera_names)

    @property
    def uncalibrated_cameras(self) -> tuple[str, ...]:
        """Names of the cameras whose mount was not estimated."""
        return tuple(c for c, ok in zip(self.camera_names, self.calibrated_flags, strict=True) if not ok)

    @classmethod
    def zero(cls, rig: CameraRig) -> RigCorrection:
        """No correction (the nominal model)."""
        return cls(tuple(c.name for c in rig.cameras), np.zeros((len(rig), 3)))

    def as_vector(self) -> Array:
        """Parameters as one vector ``(3 n + 6,)``: ω of each camera, β, d_ned."""
        return np.concatenate([self.mount_rotvec_rad.ravel(), self.attitude_rotvec_rad, self.position_ned_m])

    @classmethod
    def from_vector(
        cls,
        names: Sequence[str],
        x: ArrayLike,
        covariance: Array | None = None,
        calibrated: Sequence[bool] | None = None,
    ) -> RigCorrection:
        """Inverse of :meth:`as_vector`."""
        v = np.asarray(x, dtype=float)
        n = len(names)
        if v.shape != (3 * n + 6,):
            raise ValidationError(f"RigCorrection: {v.size} parameters for {n} cameras, expected {3 * n + 6}")
        flags = None if calibrated is None else tuple(bool(b) for b in calibrated)
        return cls(
            tuple(names), v[: 3 * n].reshape(n, 3), v[3 * n : 3 * n + 3], v[3 * n + 3 :], covariance, flags
        )

    def summary(self) -> dict[str, object]:
        """Corrections in degrees and metres (for reports and JSON)."""
        sig = np.sqrt(np.clip(np.diag(self.covariance), 0, None)) if self.covariance is not None else None
        n = len(self.camera_names)
        out: dict[str, object] = {
            "mount_correction_deg": {
                c: np.degrees(self.mount_rotvec_rad[i]).round(5).tolist()
                for i, c in enumerate(self.camera_names)
            },
            "attitude_bias_deg": np.degrees(self.attitude_rotvec_rad).round(5).tolist(),
            "position_bias_ned_m": self.position_ned_m.round(3).tolist(),
            "calibrated": dict(zip(self.camera_names, self.calibrated_flags, strict=True)),
        }
        if sig is not None:
            out["sigma_mount_deg"] = {
                c: np.degrees(sig[3 * i : 3 * i + 3]).round(5).tolist()
                for i, c in enumerate(self.camera_names)
            }
            out["sigma_attitude_deg"] = np.degrees(sig[3 * n : 3 * n + 3]).round(5).tolist()
            out["sigma_position_m"] = sig[3 * n + 3 :].round(3).tolist()
        return out


def mark_uncalibrated(
    corr: RigCorrection,
    calibrated: ArrayLike,
    *,
    mount_sigma_deg: float = MOUNT_PRIOR_SIGMA_DEG,
) -> RigCorrection:
    """Flag cameras whose mount was not estimated and give them the mount prior as uncertainty.

    Such a camera keeps its nominal mount (``ω_i`` as the solver left it: held at zero by the
    prior) and gets the shared attitude and position correction. Why that model and not the
    fully nominal one (no correction at all): with the gauge ``Σ ω_j = 0`` over the *solved*
    cameras the estimated attitude bias is ``β + mean_j(ω_j)``, so the flagged camera's pointing
    error is ``mean_j(ω_j) − ω_i`` (variance ``σ² (1 + 1/n)`` per axis for ``n`` solved cameras
    with independent mount errors of ``σ``), while the fully nominal model leaves ``β + ω_i``
    *and* the position bias (variance ``σ_β² + σ² + σ_d²``): with the scenario's ranges (σ ≈ 0.29°,
    σ_β ≈ 0.17° per axis, σ_d ≈ 17 m ≈ 0.2° at 5 km) the expected error per axis is ~0.32°
    against ~0.39°.
    A single camera may still be better off uncorrected by luck (cam6 at 5 km, 3.8 m), but not
    in expectation.

    The covariance block of the flagged camera's mount is replaced by ``σ² (1 + 1/n) I``
    (``σ = mount_sigma_deg``, cross terms zero): the fit covariance there only reflects the
    solver's weak regularising prior, not what is known about the mount.

    Parameters
    ----------
    corr : RigCorrection
        A solution (its covariance may be None: then one is made from the prior alone for the
        mounts and zero for the rest).
    calibrated : (n_cameras,) array_like of bool
        Per camera: True when its mount was estimated.
    mount_sigma_deg : float
        1-sigma per axis of an uncalibrated mount, degrees.

    Returns
    -------
    RigCorrection
        ``corr`` with ``calibrated`` set and the covariance adjusted.
    """
    flags = np.asarray(calibrated, dtype=bool).ravel()
    n = len(corr.camera_names)
    if flags.size != n:
        raise ValidationError(f"mark_uncalibrated: {flags.size} flags for {n} cameras")
    if mount_sigma_deg <= 0:
        raise ValidationError(f"mount_sigma_deg must be > 0, got {mount_sigma_deg}")
    cov = np.zeros((3 * n + 6, 3 * n + 6)) if corr.covariance is None else corr.covariance.copy()
    var = np.radians(mount_sigma_deg) ** 2 * (1.0 + 1.0 / max(int(flags.sum()), 1))
    for i in np.nonzero(~flags)[0]:
        sl = slice(3 * i, 3 * i + 3)
        cov[sl, :] = 0.0
        cov[:, sl] = 0.0
        cov[sl, sl] = np.eye(3) * var
    return dataclasses.replace(corr, covariance=cov, calibrated=tuple(bool(b) for b in flags))


def _with_mount(cam: CameraModel, mount: Mount) -> CameraModel:
    return dataclasses.replace(cam, mount=mount)  # type: ignore[type-var]


def apply_to_rig(rig: CameraRig, corr: RigCorrection, *, include_attitude: bool = True) -> CameraRig:
    """The corrected rig: each mount rotated by ``Exp(ω_i)`` (and the attitude bias, by default).

    With ``include_attitude`` the shared attitude bias ``Exp(β)`` is folded into every mount
    (exact: a body-frame attitude error is a common mount rotation), so the corrected rig with
    the recorded attitude gives the corrected camera pointing.
    """
    if tuple(c.name for c in rig.cameras) != corr.camera_names:
        raise ValidationError(
            f"correction is for cameras {list(corr.camera_names)}, the rig has {[c.name for c in rig.cameras]}"
        )
    Rb = Rotation.from_rotvec(corr.attitude_rotvec_rad).as_matrix() if include_attitude else np.eye(3)
    cams = []
    for cam, w in zip(rig.cameras, corr.mount_rotvec_rad, strict=True):
        R = Rb @ Rotation.from_rotvec(w).as_matrix() @ cam.mount.R_body_ref
        cams.append(_with_mount(cam, cam.mount.with_rotation(R)))
    return CameraRig(tuple(cams), name=rig.name)


def apply_to_pose(pose: Pose, position_ned_m: ArrayLike) -> Pose:
    """The recorded pose moved by a NED offset (metres); attitude unchanged."""
    d = np.asarray(position_ned_m, dtype=float).reshape(3)
    xyz = pose.position_ecef + R_ecef_ned(pose.lat_deg, pose.lon_deg) @ d
    lat, lon, h = ecef_to_geodetic(xyz)
    return dataclasses.replace(pose, lat_deg=float(lat), lon_deg=float(lon), alt_m=float(h))


def camera_rotations(rig: CameraRig, corr: RigCorrection | None = None) -> Array:
    """``R_body_cam`` of every camera ``(n, 3, 3)`` after a correction (attitude bias folded in)."""
    r = rig if corr is None else apply_to_rig(rig, corr)
    return np.stack([c.mount.R_body_ref for c in r.cameras])


def geocode(
    rig: CameraRig,
    corr: RigCorrection | None,
    poses: Sequence[Pose],
    camera_index: ArrayLike,
    frame_index: ArrayLike,
    pixels: ArrayLike,
    *,
    height_m: float = 0.0,
) -> Array:
    """Ground positions of image detections through the (corrected) model, on a constant height.

    Parameters
    ----------
    rig : CameraRig
        The nominal rig.
    corr : RigCorrection or None
        Correction to apply (None: the nominal model, i.e. the uncorrected baseline).
    poses : sequence of Pose
        Recorded pose per frame.
    camera_index, frame_index : (N,) array_like of int
        Camera (index into ``rig.cameras``) and frame of each detection.
    pixels : (N, 2) array_like
        (col, row), (0, 0) the centre of the top-left pixel.
    height_m : float
        Ellipsoidal height of the ground plane, metres.

    Returns
    -------
    (N, 3) ndarray
        (lat_deg, lon_deg, h_m); NaN rows for rays that miss the ground.
    """
    ci = np.asarray(camera_index, dtype=int).ravel()
    fi = np.asarray(frame_index, dtype=int).ravel()
    px = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if not (ci.size == fi.size == px.shape[0]):
        raise ValidationError(f"geocode: {ci.size} cameras, {fi.size} frames and {px.shape[0]} pixels")
    out = np.full((px.shape[0], 3), np.nan)
    r = rig if corr is None else apply_to_rig(rig, corr)
    d = np.zeros(3) if corr is None else corr.position_ned_m
    for k in np.unique(fi):
        pose = apply_to_pose(poses[int(k)], d)
        for i in np.unique(ci[fi == k]):
            sel = (fi == k) & (ci == i)
            out[sel] = pixel_to_ground(r.cameras[int(i)], pose, px[sel], height_m=height_m)
    return out


def ground_distance_m(a_lla: ArrayLike, b_lla: ArrayLike) -> Array:
    """Horizontal-ish distance (metres, ECEF chord at the given heights) between WGS84 points ``(N, 3)``."""
    a = np.asarray(a_lla, dtype=float).reshape(-1, 3)
    b = np.asarray(b_lla, dtype=float).reshape(-1, 3)
    xa = geodetic_to_ecef(a[:, 0], a[:, 1], a[:, 2])
    xb = geodetic_to_ecef(b[:, 0], b[:, 1], b[:, 2])
    return np.asarray(np.linalg.norm(xa - xb, axis=1), dtype=float)
