"""The JPL CAHVOR camera model (Yakimovsky & Cunningham 1978; Gennery 2001).

Vectors, all in the model's reference frame (metres where they are positions):

- ``C`` projection centre; ``A`` unit optical axis (pointing out of the camera);
- ``H = hs·H' + hc·A`` and ``V = vs·V' + vc·A`` (pixels), with H', V' unit image axes;
- ``O`` unit axis of the radial distortion, ``R = (r0, r1, r2)`` its coefficients.

Projection of a point P (Gennery): ``p = P − C``, ``ζ = p·O``, ``λ = p − ζO``,
``τ = λ·λ / ζ²``, ``μ = r0 + r1 τ + r2 τ²``, ``p' = p + μ λ``, then
``col = (p'·H)/(p'·A)``, ``row = (p'·V)/(p'·A)``. Pixels follow the project convention:
(col, row), (0, 0) the centre of the top-left pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tan_gis import settings
from tan_gis._errors import CameraModelError
from tan_gis.camera import _validate as v
from tan_gis.camera.mount import NADIR, Mount
from tan_gis.camera.pinhole import _pixels2, _points3

__all__ = ["CAHVORCamera"]

Array = NDArray[np.float64]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class CAHVORCamera:
    """JPL CAHVOR camera; O = A and R = 0 make it a CAHV (pure pinhole) model.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    C, A, H, V, O, R : tuple of 3 float
        The model vectors (see module docstring). A and O must be unit vectors.
    mount : Mount
        How the reference frame sits on the body (default nadir: the reference frame is a
        camera frame, x right, y down, z forward).
    name : str
        Free label.

    Examples
    --------
    >>> cam = CAHVORCamera(640, 480, C=(0, 0, 0), A=(0, 0, 1), H=(500, 0, 319.5),
    ...                    V=(0, 500, 239.5), O=(0, 0, 1), R=(0, 0, 0))
    >>> cam.project([[1.0, 0.0, 10.0]]).tolist()
    [[369.5, 239.5]]
    >>> (cam.hs, cam.hc, cam.vs, cam.vc)
    (500.0, 319.5, 500.0, 239.5)
    """

    width: int
    height: int
    C: Vec3
    A: Vec3
    H: Vec3
    V: Vec3
    O: Vec3 = (0.0, 0.0, 0.0)
    R: Vec3 = (0.0, 0.0, 0.0)
    mount: Mount = field(default=NADIR)
    name: str = ""

    model_name = "cahvor"

    def __post_init__(self) -> None:
        w, h = v.image_size("CAHVOR", self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)
        for key in ("C", "A", "H", "V", "O", "R"):
            object.__setattr__(self, key, v.vector3("CAHVOR", key, getattr(self, key)))
        if self.O == (0.0, 0.0, 0.0):  # CAHV: distortion axis defaults to the optical axis
            object.__setattr__(self, "O", self.A)
        for key in ("A", "O"):
            vec = np.array(getattr(self, key))
            n = float(np.linalg.norm(vec))
            # Files print 6 decimals (JPL's "%13f"), so unit vectors arrive with norms off by ~1e-6:
            # accept up to 1e-4 and renormalise.
            if abs(n - 1.0) > 1e-4:
                raise CameraModelError(f"CAHVOR camera: {key} must be a unit vector, its norm is {n:.9g}")
            object.__setattr__(self, key, tuple(float(x) for x in vec / n))
        a, hh, vv = np.array(self.A), np.array(self.H), np.array(self.V)
        hs, vs = float(np.linalg.norm(np.cross(a, hh))), float(np.linalg.norm(np.cross(a, vv)))
        if hs < 1e-3 * w or vs < 1e-3 * h:
            raise CameraModelError(
                f"CAHVOR camera: zero or implausibly small focal length (hs = {hs:g}, vs = {vs:g} px for a "
                f"{w} × {h} image): H and V must not be (nearly) parallel to A"
            )
        hp = (hh - float(a @ hh) * a) / hs
        vp = (vv - float(a @ vv) * a) / vs
        skew = abs(90.0 - math.degrees(math.acos(float(np.clip(hp @ vp, -1, 1)))))
        if skew > settings.cahvor_max_skew_deg:
            raise CameraModelError(
                f"CAHVOR camera: H' and V' are {90 - skew:.3f}° or {90 + skew:.3f}° apart, not "
                f"orthogonal (skew {skew:.3f}° > {settings.cahvor_max_skew_deg}° allowed)"
            )
        if float(np.cross(hp, vp) @ a) < 0:
            raise CameraModelError(
                "CAHVOR camera: H' × V' points against A, i.e. the image is mirrored; expected a "
                "right-handed (col right, row down, A forward) model"
            )
        if float(np.array(self.O) @ a) < math.cos(math.radians(45.0)):
            raise CameraModelError("CAHVOR camera: O is more than 45° from A")
        limit = settings.max_principal_point_offset
        v.principal_point("CAHVOR", "hc", float(a @ hh), w, limit)
        v.principal_point("CAHVOR", "vc", float(a @ vv), h, limit)
        r0, r1, r2 = self.R
        if 1.0 + r0 <= 0:
            raise CameraModelError(f"CAHVOR camera: r0 = {r0:g} makes 1 + r0 ≤ 0 (image inverted)")
        # The image must lie inside the monotonic range of the distortion about O: take the
        # distorted tangent (from O) of a dense ring of border pixels and compare with the fold.
        border = np.concatenate(
            [
                np.column_stack([np.linspace(-0.5, w - 0.5, 33), np.full(33, -0.5)]),
                np.column_stack([np.linspace(-0.5, w - 0.5, 33), np.full(33, h - 0.5)]),
                np.column_stack([np.full(33, -0.5), np.linspace(-0.5, h - 0.5, 33)]),
                np.column_stack([np.full(33, w - 0.5), np.linspace(-0.5, h - 0.5, 33)]),
            ]
        )
        rd_max = float(np.max(self._distorted_tangent(border)))
        r_fold = math.sqrt(self.max_radius2)
        if math.isfinite(r_fold) and r_fold * (1 + r0 + r1 * r_fold**2 + r2 * r_fold**4) <= rd_max:
            raise CameraModelError(
                "CAHVOR camera: the radial distortion folds back (is not monotonic) inside the image, so some "
                "pixels would have two viewing rays; check R"
            )

    def _distorted_tangent(self, pixels: Array) -> Array:
        """tan of the angle from O of the CAHV (distorted) ray of each pixel."""
        d = self._cahv_rays(pixels)
        o = np.array(self.O)
        zeta = d @ o
        return np.linalg.norm(d - zeta[..., None] * o, axis=-1) / zeta

    def _cahv_rays(self, uv: Array) -> Array:
        a, hh, vv = (np.array(x) for x in (self.A, self.H, self.V))
        d = np.cross(vv - uv[..., 1:2] * a, hh - uv[..., 0:1] * a)
        d *= np.sign(d @ a)[..., None]
        out: Array = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return out

    @property
    def max_radius2(self) -> float:
        """Largest τ = tan² (angle from O) before the radial distortion folds back (inf if never)."""
        r0, r1, r2 = self.R
        return v.first_fold_r2([1.0 + r0, 3.0 * r1, 5.0 * r2])

    # ------------------------------------------------------------------ derived quantities
    @property
    def hs(self) -> float:
        """Horizontal scale |A × H| (pixels): the focal length along the image columns."""
        return float(np.linalg.norm(np.cross(self.A, self.H)))

    @property
    def vs(self) -> float:
        """Vertical scale |A × V| (pixels)."""
        return float(np.linalg.norm(np.cross(self.A, self.V)))

    @property
    def hc(self) -> float:
        """Horizontal centre A·H: principal point column (pixels)."""
        return float(np.dot(self.A, self.H))

    @property
    def vc(self) -> float:
        """Vertical centre A·V: principal point row (pixels)."""
        return float(np.dot(self.A, self.V))

    @property
    def H_prime(self) -> Array:
        """Unit image column axis H' = (H − hc A) / hs, ``(3,)``."""
        return (np.array(self.H) - self.hc * np.array(self.A)) / self.hs

    @property
    def V_prime(self) -> Array:
        """Unit image row axis V' = (V − vc A) / vs, ``(3,)``."""
        return (np.array(self.V) - self.vc * np.array(self.A)) / self.vs

    @property
    def theta_deg(self) -> float:
        """Angle between H' and V' in degrees (90 for an orthogonal model)."""
        return math.degrees(math.acos(float(np.clip(self.H_prime @ self.V_prime, -1.0, 1.0))))

    @property
    def center(self) -> Array:
        """Projection centre C in the reference frame, ``(3,)``."""
        return np.array(self.C)

    @property
    def has_distortion(self) -> bool:
        return self.R != (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ projection
    def project(self, points: ArrayLike) -> Array:
        """Reference-frame points ``(N, 3)`` to pixels ``(N, 2)``; NaN behind the camera."""
        p = _points3(points) - np.array(self.C)
        o, a = np.array(self.O), np.array(self.A)
        zeta = p @ o
        lam = p - zeta[..., None] * o
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.einsum("...i,...i->...", lam, lam) / zeta**2
            r0, r1, r2 = self.R
            mu = r0 + tau * (r1 + tau * r2)
            pd = p + mu[..., None] * lam
            alpha = pd @ a
            uv = np.stack([pd @ np.array(self.H) / alpha, pd @ np.array(self.V) / alpha], axis=-1)
        uv[(p @ a <= 0) | (zeta <= 0) | (tau >= self.max_radius2)] = np.nan
        return uv

    def unproject(self, pixels: ArrayLike) -> Array:
        """Pixels ``(N, 2)`` to unit rays ``(N, 3)`` in the reference frame (from C).

        The CAHV ray ``(V − row·A) × (H − col·A)`` is the distorted direction p'; the radial
        distortion about O is then inverted by Newton's method on
        ``r_d = r (1 + r0 + r1 r² + r2 r⁴)`` (r, r_d: tangents of the angle from O).
        """
        uv = _pixels2(pixels)
        o = np.array(self.O)
        d = self._cahv_rays(uv)
        if not self.has_distortion:
            return d
        zeta = d @ o
        lam = d - zeta[..., None] * o
        lam_n = np.linalg.norm(lam, axis=-1)
        rd = lam_n / zeta
        r0, r1, r2 = self.R
        # Newton on the unfolded branch only: r is kept in [0, r_fold).
        r_fold = math.sqrt(self.max_radius2)
        r = np.minimum(rd / (1.0 + r0), 0.999 * r_fold)
        for _ in range(settings.undistort_max_iterations):
            f = r * (1.0 + r0 + r * r * (r1 + r * r * r2)) - rd
            if np.nanmax(np.abs(f), initial=0.0) < settings.undistort_tolerance:
                break
            step = f / (1.0 + r0 + r * r * (3.0 * r1 + 5.0 * r2 * r * r))
            r = np.clip(r - step, 0.0, 0.999999 * r_fold if math.isfinite(r_fold) else np.inf)
        f = r * (1.0 + r0 + r * r * (r1 + r * r * r2)) - rd
        r = np.where(np.abs(f) < 1e3 * settings.undistort_tolerance * np.maximum(1.0, rd), r, np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit_lam = np.where(lam_n[..., None] > 0, lam / lam_n[..., None], 0.0)
        rays = o + r[..., None] * unit_lam
        out: Array = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
        return out
