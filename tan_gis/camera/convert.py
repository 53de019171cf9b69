"""Conversions between CAHVOR and pinhole models, with the residual of each conversion.

A conversion keeps the camera where it is on the body: the rotation between the CAHVOR
reference frame and the pinhole camera frame (``R_ref_cam``) and the CAHVOR centre C are folded
into the new model's :class:`~tan_gis.camera.Mount`, so both models see the same rays in the
body frame. The residual is measured exactly that way: a grid of pixels goes through the source
model's rays, in body coordinates, into the target model; RMS and max pixel distance (0 for an
exact conversion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from tan_gis.camera.cahvor import CAHVORCamera
from tan_gis.camera.mount import Mount
from tan_gis.camera.pinhole import PinholeCamera
from tan_gis.frames.rotations import nearest_rotation

__all__ = [
    "Conversion",
    "body_residual",
    "cahvor_to_pinhole",
    "mount_from_rotation",
    "pinhole_to_cahv",
    "pinhole_to_cahvor",
    "pixel_grid",
]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Conversion:
    """Result of a camera-model conversion.

    Attributes
    ----------
    camera : PinholeCamera or CAHVORCamera
        The converted model.
    R_ref_cam : (3, 3) ndarray
        For CAHVOR → pinhole: maps the pinhole camera frame to the CAHVOR reference frame.
        For pinhole → CAHVOR: the rotation used to place the CAHVOR vectors (identity by
        default: the CAHVOR reference frame is the pinhole camera frame).
    rms_px, max_px : float
        Reprojection residual of the conversion over a pixel grid.
    """

    camera: PinholeCamera | CAHVORCamera
    R_ref_cam: Array
    rms_px: float
    max_px: float


def pixel_grid(width: int, height: int, n: int = 25) -> Array:
    """``n × n`` pixels spread over the image, corners included, ``(n², 2)`` (col, row)."""
    cols = np.linspace(-0.5, width - 0.5, n)
    rows = np.linspace(-0.5, height - 0.5, n)
    cc, rr = np.meshgrid(cols, rows)
    return np.column_stack([cc.ravel(), rr.ravel()])


def mount_from_rotation(R_body_ref: Array, lever_arm_m: Array) -> Mount:
    """The :class:`Mount` (angles on the nadir base) whose ``R_body_ref`` is the given rotation."""
    return Mount().with_rotation(R_body_ref, lever_arm_m=lever_arm_m)


def body_residual(
    src: PinholeCamera | CAHVORCamera, dst: PinholeCamera | CAHVORCamera, grid: int = 25
) -> tuple[float, float]:
    """RMS and max pixel distance between two mounted models over a pixel grid of ``src``.

    Rays of ``src`` are taken to the body frame through its mount, placed 1 km out, and
    projected through ``dst`` and its mount.
    """
    pixels = pixel_grid(src.width, src.height, grid)
    R_s, R_d = src.mount.R_body_ref, dst.mount.R_body_ref
    origin = np.asarray(src.mount.lever_arm_m) + R_s @ src.center
    pts_body = origin + 1000.0 * (src.unproject(pixels) @ R_s.T)
    uv = dst.project((pts_body - np.asarray(dst.mount.lever_arm_m)) @ R_d)
    err = np.linalg.norm(uv - pixels, axis=-1)
    return float(np.sqrt(np.mean(err**2))), float(np.max(err))


def cahvor_to_pinhole(cam: CAHVORCamera, *, grid: int = 25, distortion: bool = True) -> Conversion:
    """Convert a CAHVOR model to a pinhole with OpenCV distortion.

    The pinhole frame is the rotation nearest to (H', V', A). When O = A and H' ⊥ V' the result
    is exact: ``fx = hs (1 + r0)``, ``fy = vs (1 + r0)``, ``cx = hc``, ``cy = vc``,
    ``k1 = r1 / (1 + r0)``, ``k2 = r2 / (1 + r0)``. Otherwise (tilted O, slight skew) this is the
    starting point of a least-squares fit of all nine pinhole parameters over a pixel grid, and
    the remaining residual is reported.

    Parameters
    ----------
    cam : CAHVORCamera
    grid : int
        Pixels per image side used for the fit and the residual.
    distortion : bool
        False fits a distortion-free pinhole (the residual then shows what is lost).
    """
    R_ref_cam, _ = nearest_rotation(np.column_stack([cam.H_prime, cam.V_prime, cam.A]))
    r0, r1, r2 = cam.R
    x0 = np.array(
        [cam.hs * (1 + r0), cam.vs * (1 + r0), cam.hc, cam.vc, r1 / (1 + r0), r2 / (1 + r0), 0, 0, 0]
    )
    if not distortion:
        x0[4:] = 0.0
    pixels = pixel_grid(cam.width, cam.height, grid)
    rays_cam = cam.unproject(pixels) @ R_ref_cam  # rays in the pinhole frame (R^T d)

    mount = mount_from_rotation(
        cam.mount.R_body_ref @ R_ref_cam,
        np.asarray(cam.mount.lever_arm_m) + cam.mount.R_body_ref @ cam.center,
    )

    def make(x: Array) -> PinholeCamera:
        fx, fy, cx, cy, k1, k2, p1, p2, k3 = (float(value) for value in x)
        return PinholeCamera(
            cam.width,
            cam.height,
            fx,
            fy,
            cx,
            cy,
            k1=k1,
            k2=k2,
            p1=p1,
            p2=p2,
            k3=k3,
            mount=mount,
            name=cam.name,
        )

    def resid(x: Array) -> Array:
        full = x0.copy()
        full[: x.size] = x
        p = make(full)
        return (p.project(rays_cam) - pixels).ravel()

    exact = np.allclose(cam.O, cam.A, atol=1e-12) and abs(cam.theta_deg - 90.0) < 1e-9
    x = x0
    if not exact:
        n_free = 9 if distortion else 4
        fit = least_squares(resid, x0[:n_free], method="lm", x_scale="jac")
        x = x0.copy()
        x[:n_free] = fit.x
    pin = make(x)
    rms, mx = body_residual(cam, pin, grid)
    return Conversion(pin, R_ref_cam, rms, mx)


def pinhole_to_cahvor(
    cam: PinholeCamera,
    *,
    R_ref_cam: Array | None = None,
    center: tuple[float, float, float] = (0.0, 0.0, 0.0),
    grid: int = 25,
    distortion: bool = True,
) -> Conversion:
    """Express a pinhole camera as CAHVOR (exact for k1, k2 only; p1, p2, k3 are not in CAHVOR).

    ``A = z``, ``H = fx·x + cx·A``, ``V = fy·y + cy·A`` with x, y, z the pinhole frame's axes
    in the reference frame (columns of ``R_ref_cam``, identity by default), ``O = A`` and
    ``R = (0, k1, k2)``. ``distortion=False`` gives the CAHV model (R = 0). The residual is
    measured over a pixel grid; it is non-zero when the pinhole has p1, p2, k3 (or distortion
    was dropped).
    """
    R = np.eye(3) if R_ref_cam is None else np.asarray(R_ref_cam, dtype=float)
    a = R[:, 2]
    H = cam.fx * R[:, 0] + cam.cx * a
    V = cam.fy * R[:, 1] + cam.cy * a
    Rv = (0.0, cam.k1, cam.k2) if distortion else (0.0, 0.0, 0.0)
    # The CAHVOR reference frame on the body: v_body = R_body_cam R_ref_cam^T v_ref, its origin
    # placed so that the projection centre C stays where the pinhole's centre was.
    if R_ref_cam is None and tuple(center) == (0.0, 0.0, 0.0):
        mount = cam.mount
    else:
        R_body_ref = cam.mount.R_body_ref @ R.T
        mount = mount_from_rotation(
            R_body_ref, np.asarray(cam.mount.lever_arm_m) - R_body_ref @ np.asarray(center, dtype=float)
        )
    out = CAHVORCamera(
        cam.width,
        cam.height,
        C=center,
        A=tuple(a),
        H=tuple(H),
        V=tuple(V),
        O=tuple(a),
        R=Rv,
        mount=mount,
        name=cam.name,
    )
    rms, mx = body_residual(cam, out, grid)
    return Conversion(out, R, rms, mx)


def pinhole_to_cahv(cam: PinholeCamera, **kwargs: object) -> Conversion:
    """Pinhole → CAHV (no distortion terms); the residual shows the distortion dropped."""
    return pinhole_to_cahvor(cam, distortion=False, **kwargs)  # type: ignore[arg-type]
