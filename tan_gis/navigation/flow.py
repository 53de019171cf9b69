"""Frame-to-frame ground motion between two overlapping nadir frames (visual odometry).

Features (OpenCV SIFT) are matched between the frames (Lowe's ratio test) and a similarity
transform (rotation, uniform scale, translation) is fitted with RANSAC
(``cv2.estimateAffinePartial2D``). A nadir camera over flat ground sees the ground move by a
similarity; the pixel of frame A that frame B's principal point images is where B was above
the ground, so its offset from A's principal point, times ``alt_agl_m / f``, is the ground
displacement in A's camera axes. Frames are downscaled to ``max_side_px`` first: the features
stay well localised at a fraction of the cost (the Toledo benchmark shows no loss at 1200 px).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.camera.pinhole import PinholeCamera

__all__ = ["Motion", "MotionFailure", "frame_motion"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Motion:
    """Ground displacement from frame A to frame B.

    Attributes
    ----------
    displacement_m : float
        Horizontal ground distance, metres.
    d_right_m, d_forward_m : float
        The displacement in frame A's camera axes: right = camera +x, forward = camera −y
        (towards the top of the image), metres.
    rotation_deg : float
        Rotation of frame B relative to frame A about the optical axis, degrees (positive:
        B's content appears turned clockwise in A's image, i.e. the camera yawed anticlockwise).
    scale : float
        Image scale of B relative to A (> 1: B is closer to the ground).
    shift_px : tuple of float
        Pixel of A imaging B's principal point, minus A's principal point (col, row), in the
        full-resolution pixels of ``camera``.
    n_inliers : int
        RANSAC inlier matches.
    rms_px : float
        RMS residual of the inliers, full-resolution pixels.
    """

    displacement_m: float
    d_right_m: float
    d_forward_m: float
    rotation_deg: float
    scale: float
    shift_px: tuple[float, float]
    n_inliers: int
    rms_px: float

    def __bool__(self) -> bool:
        return True

    def as_dict(self) -> dict[str, object]:
        """JSON-ready ``{"ok": True, ...}``."""
        return {
            "ok": True,
            "displacement_m": self.displacement_m,
            "d_right_m": self.d_right_m,
            "d_forward_m": self.d_forward_m,
            "rotation_deg": self.rotation_deg,
            "scale": self.scale,
            "n_inliers": self.n_inliers,
            "rms_px": self.rms_px,
        }


@dataclass(frozen=True)
class MotionFailure:
    """No motion estimate; falsy, with the reason."""

    reason: str

    def __bool__(self) -> bool:
        return False

    def as_dict(self) -> dict[str, object]:
        """JSON-ready ``{"ok": False, "reason": ...}``."""
        return {"ok": False, "reason": self.reason}


def _gray(img: NDArray[np.generic], name: str) -> NDArray[np.uint8]:
    a = np.asarray(img)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = cv2.cvtColor(np.ascontiguousarray(a[..., :3]), cv2.COLOR_RGB2GRAY)
    if a.ndim != 2:
        raise ValidationError(f"{name} must be (H, W) or (H, W, 1|3|4), got shape {a.shape}")
    if a.dtype != np.uint8:
        lo, hi = np.percentile(a, [1, 99])
        a = np.clip((a - lo) * 255.0 / max(hi - lo, 1e-9), 0, 255)
    return np.ascontiguousarray(a, dtype=np.uint8)


def frame_motion(
    img_a: NDArray[np.generic],
    img_b: NDArray[np.generic],
    camera: PinholeCamera,
    alt_agl_m: float,
    *,
    max_side_px: int = 1200,
    n_features: int = 4000,
    ratio: float = 0.75,
    ransac_px: float = 2.0,
    min_inliers: int = 25,
) -> Motion | MotionFailure:
    """Estimate the ground displacement between two overlapping nadir frames.

    Parameters
    ----------
    img_a, img_b : (H, W) or (H, W, 3) ndarray
        The frames (RGB or grey; any dtype), of the size of ``camera``.
    camera : PinholeCamera
        Intrinsics of both frames; distortion is removed from the matched points.
    alt_agl_m : float
        Height of the camera above the (flat) ground at frame A, metres.
    max_side_px : int
        Downscale the frames so their longer side is at most this (0: full resolution).
    n_features : int
        SIFT features per frame.
    ratio : float
        Lowe's ratio-test threshold.
    ransac_px : float
        RANSAC reprojection threshold, full-resolution pixels.
    min_inliers : int
        Fewer inliers than this is a failure.

    Returns
    -------
    Motion or MotionFailure
        A failure (falsy) when the frames do not overlap enough or have no texture.
    """
    if not (math.isfinite(alt_agl_m) and alt_agl_m > 0):
        raise ValidationError(f"alt_agl_m must be a finite height > 0, got {alt_agl_m}")
    if not (
        isinstance(max_side_px, (int, np.integer))
        and not isinstance(max_side_px, bool)
        and (max_side_px == 0 or max_side_px >= 32)
    ):
        raise ValidationError(
            f"max_side_px (--max-side-px) must be 0 (full size) or a whole number >= 32 of pixels, got {max_side_px!r}"
        )
    ga, gb = _gray(img_a, "img_a"), _gray(img_b, "img_b")
    for name, g in (("img_a", ga), ("img_b", gb)):
        if g.shape != (camera.height, camera.width):
            raise ValidationError(
                f"{name} is {g.shape[1]}×{g.shape[0]} px but camera {camera.name!r} is {camera.width}×{camera.height}"
            )
    s = min(1.0, max_side_px / max(ga.shape)) if max_side_px else 1.0
    if s < 1.0:
        size = (round(ga.shape[1] * s), round(ga.shape[0] * s))
        ga = np.asarray(cv2.resize(ga, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
        gb = np.asarray(cv2.resize(gb, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    sift = cv2.SIFT_create(nfeatures=n_features)  # type: ignore[attr-defined]
    ka, da = sift.detectAndCompute(ga, None)
    kb, db = sift.detectAndCompute(gb, None)
    if da is None or db is None or len(ka) < min_inliers or len(kb) < min_inliers:
        return MotionFailure(f"too few features ({len(ka)} and {len(kb)}; need {min_inliers})")
    pairs = cv2.BFMatcher(cv2.NORM_L2).knnMatch(da, db, k=2)
    good = [m[0] for m in pairs if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    if len(good) < min_inliers:
        return MotionFailure(f"too few matches after the ratio test ({len(good)}; need {min_inliers})")
    # Back to full-resolution pixel centres (OpenCV convention on both sides), then undistort.
    pa = (np.array([ka[m.queryIdx].pt for m in good]) + 0.5) / s - 0.5
    pb = (np.array([kb[m.trainIdx].pt for m in good]) + 0.5) / s - 0.5
    if camera.has_distortion:
        pa = _undistort(camera, pa)
        pb = _undistort(camera, pb)
    M, inl = cv2.estimateAffinePartial2D(
        pb, pa, method=cv2.RANSAC, ransacReprojThreshold=ransac_px, maxIters=5000, confidence=0.999
    )
    if M is None or inl is None or int(inl.sum()) < min_inliers:
        n = 0 if inl is None else int(inl.sum())
        return MotionFailure(f"no consistent motion ({n} RANSAC inliers; need {min_inliers})")
    inl = inl.ravel().astype(bool)
    res = pa[inl] - (pb[inl] @ M[:, :2].T + M[:, 2])
    c = np.array([camera.cx, camera.cy])
    shift = M[:, :2] @ c + M[:, 2] - c  # where B's principal point lands in A, minus A's
    k = alt_agl_m / camera.fx
    ky = alt_agl_m / camera.fy
    d_right = float(shift[0] * k)
    d_forward = float(-shift[1] * ky)
    scale_ab = math.hypot(M[0, 0], M[1, 0])  # A pixels per B pixel
    return Motion(
        displacement_m=math.hypot(d_right, d_forward),
        d_right_m=d_right,
        d_forward_m=d_forward,
        rotation_deg=math.degrees(math.atan2(M[1, 0], M[0, 0])),
        scale=1.0 / scale_ab,
        shift_px=(float(shift[0]), float(shift[1])),
        n_inliers=int(inl.sum()),
        rms_px=float(np.sqrt(np.mean(np.sum(res * res, axis=1)))),
    )


def _undistort(camera: PinholeCamera, px: Array) -> Array:
    """Distorted pixels ``(N, 2)`` to the pixels an ideal pinhole with the same K would see."""
    rays = camera.unproject(px)
    out: Array = np.column_stack(
        [camera.fx * rays[:, 0] / rays[:, 2] + camera.cx, camera.fy * rays[:, 1] / rays[:, 2] + camera.cy]
    )
    return out
