"""Pinhole camera with OpenCV Brown–Conrady distortion (k1, k2, p1, p2, k3).

Frames and pixels (``docs/conventions.md``): points are in the camera frame (x right, y down,
z along the optical axis, metres); pixels are (col, row) with (0, 0) the centre of the top-left
pixel — the same convention as OpenCV, so projections agree with ``cv2.projectPoints``.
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

__all__ = ["PinholeCamera"]

Array = NDArray[np.float64]


def _points3(points: ArrayLike) -> Array:
    p = np.asarray(points, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise CameraModelError(f"points must have shape (N, 3), got {p.shape}")
    return p


def _pixels2(pixels: ArrayLike) -> Array:
    p = np.asarray(pixels, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 2:
        raise CameraModelError(f"pixels must have shape (N, 2) of (col, row), got {p.shape}")
    return p


@dataclass(frozen=True)
class PinholeCamera:
    """Pinhole camera with OpenCV radial/tangential distortion.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels (> 0).
    cx, cy : float
        Principal point in pixels, (0, 0) the centre of the top-left pixel.
    k1, k2, p1, p2, k3 : float
        OpenCV Brown–Conrady coefficients on normalised coordinates.
    mount : Mount
        Where the camera frame sits on the body (default: nadir).
    name : str
        Free label (e.g. the camera's id in a rig).

    Examples
    --------
    >>> cam = PinholeCamera(640, 480, fx=500.0, fy=500.0, cx=319.5, cy=239.5)
    >>> cam.project([[0.0, 0.0, 10.0]]).tolist()
    [[319.5, 239.5]]
    >>> cam.unproject([[319.5, 239.5]]).tolist()
    [[0.0, 0.0, 1.0]]
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    mount: Mount = field(default=NADIR)
    name: str = ""

    model_name = "pinhole"

    def __post_init__(self) -> None:
        w, h = v.image_size("pinhole", self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)
        for key in ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"):
            object.__setattr__(self, key, v.finite_number("pinhole", key, getattr(self, key)))
        v.focal_length("pinhole", "fx", self.fx, w)
        v.focal_length("pinhole", "fy", self.fy, h)
        limit = settings.max_principal_point_offset
        v.principal_point("pinhole", "cx", self.cx, w, limit)
        v.principal_point("pinhole", "cy", self.cy, h, limit)
        if not isinstance(self.mount, Mount):
            raise CameraModelError(f"pinhole camera: mount must be a Mount, got {self.mount!r}")
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
        rd_max = float(
            np.max(np.hypot((corners[:, 0] - self.cx) / self.fx, (corners[:, 1] - self.cy) / self.fy))
        )
        k1, k2, k3 = self.k1, self.k2, self.k3
        v.radial_invertible("pinhole", lambda r: r * (1 + k1 * r**2 + k2 * r**4 + k3 * r**6), rd_max)
        if self.has_distortion:
            # With tangential terms the map is 2-D: every pixel of a dense grid over the image
            # must have a viewing ray on the unfolded sheet of the distortion (see undistort).
            grid = np.stack(
                np.meshgrid(np.linspace(-0.5, w - 0.5, 33), np.linspace(-0.5, h - 0.5, 33)), -1
            ).reshape(-1, 2)
            xd = np.column_stack([(grid[:, 0] - self.cx) / self.fx, (grid[:, 1] - self.cy) / self.fy])
            lost = ~np.isfinite(self.undistort(xd)[:, 0])
            if lost.any():
                u, r = grid[np.argmax(lost)]
                raise CameraModelError(
                    f"pinhole camera: the distortion folds back inside the image: pixel ({u:g}, {r:g}) "
                    "has no viewing ray; check the distortion coefficients"
                )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_sensor(
        cls,
        focal_mm: float,
        sensor_width_mm: float,
        width: int,
        height: int,
        *,
        sensor_height_mm: float | None = None,
        **kwargs: object,
    ) -> PinholeCamera:
        """A distortion-free camera from its focal length and sensor size.

        Pixels are square (pitch = ``sensor_width_mm / width``) unless ``sensor_height_mm`` is
        given; the principal point is the image centre ``((width − 1)/2, (height − 1)/2)``.

        Examples
        --------
        >>> cam = PinholeCamera.from_sensor(3.61, 6.17, 2400, 1800)  # DJI Phantom 3 FC350
        >>> round(cam.fx, 1), round(cam.fy, 1)
        (1404.2, 1404.2)
        """
        fx = focal_mm / sensor_width_mm * width
        fy = fx if sensor_height_mm is None else focal_mm / sensor_height_mm * height
        return cls(width, height, fx, fy, (width - 1) / 2.0, (height - 1) / 2.0, **kwargs)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ properties
    @property
    def K(self) -> Array:
        """Intrinsic matrix ``(3, 3)``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> Array:
        """Distortion in OpenCV order ``(k1, k2, p1, p2, k3)``, shape ``(5,)``."""
        return np.array([self.k1, self.k2, self.p1, self.p2, self.k3])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist_coeffs != 0))

    @property
    def max_radius2(self) -> float:
        """Largest r² = (x/z)² + (y/z)² before the radial distortion folds back (inf if never).

        Points beyond it are outside the lens's valid field: :meth:`project` gives NaN there.
        """
        return v.first_fold_r2([1.0, 3.0 * self.k1, 5.0 * self.k2, 7.0 * self.k3])

    @property
    def center(self) -> Array:
        """Projection centre in the model's reference (camera) frame: the origin, ``(3,)``."""
        return np.zeros(3)

    @property
    def fov_deg(self) -> tuple[float, float]:
        """Horizontal and vertical field of view across the pixel edges (distortion ignored)."""
        return (
            math.degrees(2 * math.atan(self.width / 2 / self.fx)),
            math.degrees(2 * math.atan(self.height / 2 / self.fy)),
        )

    # ------------------------------------------------------------------ distortion
    def distort(self, xy: ArrayLike) -> Array:
        """Undistorted normalised coordinates ``(N, 2)`` (x/z, y/z) to distorted ones."""
        p = np.asarray(xy, dtype=float)
        x, y = p[..., 0], p[..., 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x)
        yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def distortion_jacobian(self, xy: ArrayLike) -> Array:
        """d(distorted)/d(undistorted) at normalised points ``(N, 2)``: ``(N, 2, 2)``."""
        p = np.asarray(xy, dtype=float)
        x, y = p[..., 0], p[..., 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
        g = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2)  # d radial / d r²
        dxx = radial + 2.0 * x * x * g + 2.0 * self.p1 * y + 6.0 * self.p2 * x
        dxy = 2.0 * x * y * g + 2.0 * self.p1 * x + 2.0 * self.p2 * y
        dyy = radial + 2.0 * y * y * g + 6.0 * self.p1 * y + 2.0 * self.p2 * x
        return np.stack([np.stack([dxx, dxy], -1), np.stack([dxy, dyy], -1)], -2)

    def undistort(self, xy_distorted: ArrayLike) -> Array:
        """Invert :meth:`distort` by Newton's method with the analytic Jacobian.

        Written by hand rather than with ``cv2.undistortPoints``: OpenCV's fixed-point iteration
        stops after a few steps (errors ~1e-3 px with strong distortion), while round trips here
        must close to ~1e-9 px. Points where Newton does not converge come back as NaN.
        """
        xd = np.asarray(xy_distorted, dtype=float)
        if not self.has_distortion:
            return xd.copy()
        x = xd.copy()
        residual = self.distort(x) - xd
        for _ in range(settings.undistort_max_iterations):
            norm = np.linalg.norm(residual, axis=-1)
            if np.nanmax(norm, initial=0.0) < settings.undistort_tolerance:
                break
            J = self.distortion_jacobian(x)
            det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                dx = (J[..., 1, 1] * residual[..., 0] - J[..., 0, 1] * residual[..., 1]) / det
                dy = (J[..., 0, 0] * residual[..., 1] - J[..., 1, 0] * residual[..., 0]) / det
            step = np.stack([dx, dy], axis=-1)
            # Backtracking: halve the step where it would not reduce the residual (near the
            # edge of strong barrel distortion a full Newton step can jump past the fold).
            scale = np.ones(norm.shape)
            for _ in range(30):
                trial = x - scale[..., None] * step
                trial_res = self.distort(trial) - xd
                worse = ~(np.linalg.norm(trial_res, axis=-1) < norm) & (norm >= settings.undistort_tolerance)
                if not worse.any():
                    break
                scale = np.where(worse, scale / 2, scale)
            x, residual = trial, trial_res
        bad = np.any(np.abs(self.distort(x) - xd) > 1e3 * settings.undistort_tolerance, axis=-1)
        # A solution on a folded sheet of the distortion (Jacobian determinant ≤ 0, or beyond
        # the radial fold) is not the ray the lens saw: refuse it too.
        J = self.distortion_jacobian(x)
        bad |= (J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]) <= 0
        bad |= np.einsum("...i,...i", x, x) >= self.max_radius2
        x[bad] = np.nan
        return x

    # ------------------------------------------------------------------ projection
    def project(self, points: ArrayLike) -> Array:
        """Camera-frame points ``(N, 3)`` (metres) to pixels ``(N, 2)`` (col, row).

        Points with z ≤ 0 (behind the camera) give NaN.
        """
        p = _points3(points)
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = p[..., :2] / z[..., None]
        xy[z <= 0] = np.nan
        xy[np.einsum("...i,...i", xy, xy) >= self.max_radius2] = np.nan
        d = self.distort(xy)
        return np.stack([self.fx * d[..., 0] + self.cx, self.fy * d[..., 1] + self.cy], axis=-1)

    def project_jacobian(self, points: ArrayLike) -> Array:
        """d(pixel)/d(point) for camera-frame points ``(N, 3)``: ``(N, 2, 3)`` in px / m."""
        p = _points3(points)
        z = p[..., 2]
        x, y = p[..., 0] / z, p[..., 1] / z
        Jd = self.distortion_jacobian(np.stack([x, y], axis=-1))
        zero = np.zeros_like(z)
        Jn = np.stack([np.stack([1 / z, zero, -x / z], -1), np.stack([zero, 1 / z, -y / z], -1)], -2)
        F = np.array([[self.fx, 0.0], [0.0, self.fy]])
        out: Array = F @ Jd @ Jn
        return out

    def unproject(self, pixels: ArrayLike) -> Array:
        """Pixels ``(N, 2)`` (col, row) to unit viewing rays ``(N, 3)`` in the camera frame."""
        uv = _pixels2(pixels)
        xd = np.stack([(uv[..., 0] - self.cx) / self.fx, (uv[..., 1] - self.cy) / self.fy], axis=-1)
        xy = self.undistort(xd)
        rays = np.concatenate([xy, np.ones((*xy.shape[:-1], 1))], axis=-1)
        out: Array = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
        return out
