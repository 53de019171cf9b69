"""Rig calibration by least squares: mount corrections and a navigation bias from correspondences.

Both phases use :func:`solve_rig`: phase 1 with a user's ground control points
(:mod:`tan_gis.wami.gcps`), phase 2 with correspondences found automatically between the frames
and the reference DB (:mod:`tan_gis.wami.correspond`). The model and its gauge are described in
:mod:`tan_gis.wami.model`.

The residuals are reprojection errors in pixels (the ground point projected through the
corrected model minus the observed pixel), divided by ``sigma_px``. Weak priors keep the
nearly degenerate directions defined (with one frame, a horizontal position bias and an
attitude bias move the image almost alike); the gauge row ``Σ ω_i = 0`` removes the exact
degeneracy between the attitude bias and a common mount rotation.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from tan_gis._errors import ValidationError
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.geodetic import R_ecef_ned, geodetic_to_ecef
from tan_gis.frames.pose import Pose
from tan_gis.wami.model import MOUNT_PRIOR_SIGMA_DEG, RigCorrection, mark_uncalibrated

__all__ = ["Correspondences", "Solution", "project_with", "solve_rig"]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Correspondences:
    """Image points matched to ground points.

    Attributes
    ----------
    camera_index : (N,) ndarray of int
        Index of the camera in the rig.
    frame_index : (N,) ndarray of int
        Index of the frame (into the poses list).
    pixels : (N, 2) ndarray
        Observed (col, row), (0, 0) the centre of the top-left pixel.
    lla : (N, 3) ndarray
        Ground points (lat_deg, lon_deg, h_m ellipsoidal).
    """

    camera_index: NDArray[np.int64]
    frame_index: NDArray[np.int64]
    pixels: Array
    lla: Array

    def __post_init__(self) -> None:
        ci = np.asarray(self.camera_index, dtype=np.int64).ravel()
        fi = np.asarray(self.frame_index, dtype=np.int64).ravel()
        px = np.asarray(self.pixels, dtype=float).reshape(-1, 2)
        g = np.asarray(self.lla, dtype=float).reshape(-1, 3)
        if not (ci.size == fi.size == px.shape[0] == g.shape[0]):
            raise ValidationError(
                f"correspondences: {ci.size} cameras, {fi.size} frames, {px.shape[0]} pixels, {g.shape[0]} ground points"
            )
        if not (np.all(np.isfinite(px)) and np.all(np.isfinite(g))):
            raise ValidationError("correspondences: pixels and ground points must be finite")
        for k, v in (("camera_index", ci), ("frame_index", fi), ("pixels", px), ("lla", g)):
            object.__setattr__(self, k, v)

    def __len__(self) -> int:
        return int(self.camera_index.size)

    def subset(self, keep: NDArray[np.bool_]) -> Correspondences:
        """The correspondences where ``keep`` is True."""
        return Correspondences(
            self.camera_index[keep], self.frame_index[keep], self.pixels[keep], self.lla[keep]
        )

    @staticmethod
    def concat(parts: Sequence[Correspondences]) -> Correspondences:
        """All correspondences of ``parts`` in one set."""
        if not parts:
            return Correspondences(
                np.empty(0, np.int64), np.empty(0, np.int64), np.empty((0, 2)), np.empty((0, 3))
            )
        return Correspondences(
            np.concatenate([p.camera_index for p in parts]),
            np.concatenate([p.frame_index for p in parts]),
            np.concatenate([p.pixels for p in parts]),
            np.concatenate([p.lla for p in parts]),
        )


@dataclass(frozen=True, eq=False)
class Solution:
    """Result of :func:`solve_rig`.

    Attributes
    ----------
    correction : RigCorrection
        Estimated corrections with their covariance.
    residuals_before_px, residuals_after_px : (N,) ndarray
        Reprojection error norm (pixels) of every correspondence with the nominal and with the
        corrected model.
    inliers : (N,) ndarray of bool
        Correspondences kept by the outlier rejection.
    per_camera : dict
        Per camera: points used, RMS residual before/after (px).
    consistent : bool
        False when the cross-camera check failed (see ``message``).
    message : str
        What happened (iterations, rejected points, consistency).
    """

    correction: RigCorrection
    residuals_before_px: Array
    residuals_after_px: Array
    inliers: NDArray[np.bool_]
    per_camera: dict[str, dict[str, float]]
    consistent: bool
    message: str

    def __bool__(self) -> bool:
        return self.consistent


class _Geometry:
    """Per-correspondence quantities that do not depend on the parameters (ECEF)."""

    def __init__(self, rig: CameraRig, poses: Sequence[Pose], obs: Correspondences) -> None:
        self.rig = rig
        self.obs = obs
        fr = np.unique(obs.frame_index)
        if fr.size and (fr.min() < 0 or fr.max() >= len(poses)):
            raise ValidationError(
                f"correspondences refer to frames {fr.min()}..{fr.max()}, {len(poses)} poses given"
            )
        if len(obs) and (obs.camera_index.min() < 0 or obs.camera_index.max() >= len(rig)):
            raise ValidationError(f"correspondences refer to cameras outside the {len(rig)} of the rig")
        Rb = np.stack([p.R_ecef_body for p in poses])
        Rn = np.stack([R_ecef_ned(p.lat_deg, p.lon_deg) for p in poses])
        o = np.stack([p.position_ecef for p in poses])
        fi, ci = obs.frame_index, obs.camera_index
        self.R_ecef_body = Rb[fi]
        self.R_ecef_ned = Rn[fi]
        lever = np.stack([np.asarray(c.mount.lever_arm_m) for c in rig.cameras])
        self.origin = o[fi] + np.einsum("nij,nj->ni", self.R_ecef_body, lever[ci])
        self.R_body_ref = np.stack([c.mount.R_body_ref for c in rig.cameras])
        self.X = geodetic_to_ecef(obs.lla[:, 0], obs.lla[:, 1], obs.lla[:, 2])
        self.groups = [np.nonzero(ci == i)[0] for i in range(len(rig))]


def _project(geo: _Geometry, x: Array) -> Array:
    n = len(geo.rig)
    W = Rotation.from_rotvec(x[: 3 * n].reshape(n, 3)).as_matrix()
    B = Rotation.from_rotvec(x[3 * n : 3 * n + 3]).as_matrix()
    d = x[3 * n + 3 : 3 * n + 6]
    R_body_ref = W @ geo.R_body_ref  # (n, 3, 3)
    origin = geo.origin + geo.R_ecef_ned @ d
    v_body = np.einsum("nji,nj->ni", geo.R_ecef_body, geo.X - origin)  # R_ecef_body^T (X - o)
    v_body = v_body @ B  # B^T v
    out = np.full((len(geo.obs), 2), np.nan)
    for i, idx in enumerate(geo.groups):
        if idx.size:
            p_ref = v_body[idx] @ R_body_ref[i]  # R_body_ref^T v
            out[idx] = geo.rig.cameras[i].project(p_ref)
    return out


def project_with(
    rig: CameraRig, corr: RigCorrection | None, poses: Sequence[Pose], obs: Correspondences
) -> Array:
    """Pixels ``(N, 2)`` where the ground points of ``obs`` project through the corrected model."""
    x = (RigCorrection.zero(rig) if corr is None else corr).as_vector()
    return _project(_Geometry(rig, poses, obs), x)


def solve_rig(
    rig: CameraRig,
    poses: Sequence[Pose],
    obs: Correspondences,
    *,
    sigma_px: float = 1.0,
    loss: str = "soft_l1",
    estimate_bias: bool = True,
    prior_mount_deg: float = 2.0,
    prior_attitude_deg: float = 2.0,
    prior_position_m: float = 50.0,
    reject_k: float = 4.0,
    min_points_per_camera: int = 3,
    max_rounds: int = 4,
    initial: RigCorrection | None = None,
    mount_sigma_deg: float = MOUNT_PRIOR_SIGMA_DEG,
) -> Solution:
    """Estimate per-camera mount corrections and a shared navigation bias from correspondences.

    Parameters
    ----------
    rig : CameraRig
        The nominal rig (what the user believes).
    poses : sequence of Pose
        Recorded aircraft pose per frame (errors included).
    obs : Correspondences
        Observed pixels matched to ground points; at least ``min_points_per_camera`` per camera
        solved (cameras with fewer keep a zero correction, held by the prior).
    sigma_px : float
        Measurement noise (pixels); scales residuals and the covariance.
    loss : str
        ``scipy.optimize.least_squares`` loss (``"linear"`` for ordinary least squares,
        ``"soft_l1"``, ``"huber"``, ``"cauchy"`` for robust fits), scale ``3 sigma_px``.
    estimate_bias : bool
        Also estimate the shared attitude and position bias (else only the mounts, each then
        absorbing the attitude bias).
    prior_mount_deg, prior_attitude_deg, prior_position_m : float
        Standard deviations of the zero-mean priors (weak; they define nearly degenerate
        directions, e.g. position against attitude from a single frame).
    reject_k : float
        Outlier rejection: after each round, points with a residual above
        ``reject_k × 1.4826 × MAD`` (and above ``3 sigma_px``) are dropped and the fit repeated.
    max_rounds : int
        Rounds of fit and rejection.
    initial : RigCorrection, optional
        Starting point (e.g. the solution of earlier frames).
    mount_sigma_deg : float
        1-sigma per axis (degrees) of a mount without correspondences: cameras with fewer than
        ``min_points_per_camera`` inliers are flagged ``calibrated = False`` and get this prior
        as the uncertainty of their mount (:func:`tan_gis.wami.model.mark_uncalibrated`).

    Returns
    -------
    Solution
        ``solution.correction.calibrated`` flags the cameras solved; ``per_camera[name]``
        has ``calibrated`` too.
    """
    n = len(rig)
    names = [c.name for c in rig.cameras]
    if len(obs) == 0:
        raise ValidationError("solve_rig: no correspondences")
    if sigma_px <= 0:
        raise ValidationError(f"sigma_px must be > 0, got {sigma_px}")
    geo_all = _Geometry(rig, poses, obs)
    before = np.linalg.norm(_project(geo_all, np.zeros(3 * n + 6)) - obs.pixels, axis=1)
    counts = np.bincount(obs.camera_index, minlength=n)
    solved = counts >= min_points_per_camera
    if not solved.any():
        raise ValidationError(
            f"solve_rig: every camera has fewer than {min_points_per_camera} correspondences ({counts.tolist()})"
        )
    x0 = np.zeros(3 * n + 6) if initial is None else initial.as_vector().copy()
    priors = np.concatenate(
        [
            np.full(3 * n, np.radians(prior_mount_deg)),
            np.full(3, np.radians(prior_attitude_deg) if estimate_bias else 1e-9),
            np.full(3, prior_position_m if estimate_bias else 1e-6),
        ]
    )
    inl = np.isfinite(before)
    msg = []
    res = None
    for rnd in range(max_rounds):
        sub = obs.subset(inl)
        geo = _Geometry(rig, poses, sub)
        has = np.bincount(sub.camera_index, minlength=n) >= min_points_per_camera

        def fun(
            x: Array, geo: _Geometry = geo, sub: Correspondences = sub, has: NDArray[np.bool_] = has
        ) -> Array:
            r = ((_project(geo, x) - sub.pixels) / sigma_px).ravel()
            w = x[: 3 * n].reshape(n, 3)
            gauge = w[has].sum(axis=0) / np.radians(0.001) if estimate_bias else np.zeros(3)
            return np.concatenate([np.nan_to_num(r, nan=1e3), x / priors, gauge])

        res = least_squares(fun, x0, loss=loss, f_scale=3.0, x_scale=priors, method="trf", max_nfev=200)
        x0 = res.x
        pred = _project(geo_all, res.x)
        err = np.linalg.norm(pred - obs.pixels, axis=1)
        med = float(np.median(err[inl]))
        mad = float(np.median(np.abs(err[inl] - med))) * 1.4826
        thr = max(med + reject_k * mad, 3.0 * sigma_px)
        new = np.isfinite(err) & (err <= thr)
        msg.append(f"round {rnd + 1}: {int(inl.sum())} points, median {med:.2f} px, threshold {thr:.2f} px")
        if np.array_equal(new, inl):
            break
        inl = new
    assert res is not None
    # Covariance from the Jacobian at the solution (Gauss–Newton), scaled by the residual variance.
    J = res.jac
    dof = max(int(inl.sum()) * 2 - (3 * int(solved.sum()) + (6 if estimate_bias else 0)), 1)
    s2 = float(np.sum(np.minimum(err[inl] / sigma_px, 1e3) ** 2) / dof)
    try:
        cov = np.linalg.pinv(J.T @ J) * max(s2, 1e-12) * 1.0
    except np.linalg.LinAlgError:
        cov = None
    cal = np.bincount(obs.camera_index[inl], minlength=n) >= min_points_per_camera
    corr = mark_uncalibrated(
        RigCorrection.from_vector(names, res.x, cov), cal, mount_sigma_deg=mount_sigma_deg
    )
    after = err
    per_camera = {}
    for i, name in enumerate(names):
        sel = obs.camera_index == i
        k = sel & inl
        per_camera[name] = {
            "points": int(k.sum()),
            "rejected": int((sel & ~inl).sum()),
            "rms_before_px": float(np.sqrt(np.mean(before[sel] ** 2))) if sel.any() else float("nan"),
            "rms_after_px": float(np.sqrt(np.mean(after[k] ** 2))) if k.any() else float("nan"),
            "calibrated": bool(cal[i]),
        }
    consistent, why = _consistency(corr, per_camera, sigma_px)
    msg.append(why)
    return Solution(corr, before, after, inl, per_camera, consistent, "; ".join(msg))


def _consistency(
    corr: RigCorrection, per_camera: dict[str, dict[str, float]], sigma_px: float
) -> tuple[bool, str]:
    """Cross-camera check: no camera's correction far from the others', no camera fitting badly."""
    w = np.degrees(np.linalg.norm(corr.mount_rotvec_rad, axis=1))
    rms = np.array([v["rms_after_px"] for v in per_camera.values()])
    problems = []
    big = w > 2.0
    if big.any():
        problems.append(
            f"mount corrections above 2° for {[corr.camera_names[i] for i in np.nonzero(big)[0]]}"
        )
    finite = rms[np.isfinite(rms)]
    if finite.size:
        ref = max(float(np.median(finite)), sigma_px)
        bad = np.isfinite(rms) & (rms > 5 * ref)
        if bad.any():
            problems.append(
                f"cameras {[corr.camera_names[i] for i in np.nonzero(bad)[0]]} fit {rms[bad].round(1).tolist()} px RMS, "
                f"the others {ref:.1f} px"
            )
    if problems:
        return False, "cross-camera check failed: " + "; ".join(problems)
    return True, f"cross-camera check passed (largest mount correction {w.max():.3f}°)"


def residual_table(
    rig: CameraRig, poses: Sequence[Pose], obs: Correspondences, solution: Solution
) -> list[dict[str, object]]:
    """Per-point residuals before and after (pixels), for a report."""
    names = [c.name for c in rig.cameras]
    return [
        {
            "camera": names[int(obs.camera_index[j])],
            "frame": int(obs.frame_index[j]),
            "col": float(obs.pixels[j, 0]),
            "row": float(obs.pixels[j, 1]),
            "before_px": round(float(solution.residuals_before_px[j]), 3),
            "after_px": round(float(solution.residuals_after_px[j]), 3),
            "inlier": bool(solution.inliers[j]),
        }
        for j in range(len(obs))
    ]
