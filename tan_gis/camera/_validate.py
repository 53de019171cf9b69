"""Shared checks for camera parameters (private)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from tan_gis._errors import CameraModelError


def finite_number(model: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise CameraModelError(f"{model} camera: {name} must be a number, got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise CameraModelError(f"{model} camera: {name} must be finite, got {value!r}")
    return f


MAX_IMAGE_SIDE_PX = 1_000_000


def image_size(model: str, width: object, height: object) -> tuple[int, int]:
    out = []
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) <= 0:
            raise CameraModelError(
                f"{model} camera: {name} must be a positive whole number of pixels, got {value!r}"
            )
        if int(value) > MAX_IMAGE_SIDE_PX:
            raise CameraModelError(
                f"{model} camera: {name} = {value} px is not a plausible image size (max {MAX_IMAGE_SIDE_PX})"
            )
        out.append(int(value))
    return out[0], out[1]


def focal_length(model: str, name: str, value: float, size: int) -> None:
    """Refuse focal lengths that are non-positive or implausibly small for the image size."""
    if value <= 0:
        raise CameraModelError(f"{model} camera: focal length {name} must be > 0 pixels, got {value:g}")
    if value < 1e-3 * size:
        raise CameraModelError(
            f"{model} camera: focal length {name} = {value:g} px is implausibly small for a {size} px image "
            "(field of view ~180°); expected at least 0.001 × the image size"
        )


def vector3(model: str, name: str, value: Sequence[float]) -> tuple[float, float, float]:
    try:
        items = list(value)
    except TypeError:
        raise CameraModelError(f"{model} camera: {name} must be 3 numbers, got {value!r}") from None
    if len(items) != 3:
        raise CameraModelError(f"{model} camera: {name} must be 3 numbers, got {len(items)}: {value!r}")
    a, b, c = (finite_number(model, f"{name}[{i}]", v) for i, v in enumerate(items))
    return a, b, c


def principal_point(model: str, name: str, value: float, size: int, limit: float) -> None:
    centre = (size - 1) / 2.0
    if abs(value - centre) > limit * size:
        raise CameraModelError(
            f"{model} camera: principal point {name} = {value:g} px is far off the image "
            f"(size {size} px, centre {centre:g}); expected within {limit:g} image sizes of the centre"
        )


def first_fold_r2(coeffs_in_s: Sequence[float]) -> float:
    """Smallest positive s = r² where a derivative polynomial in s (lowest order first) vanishes.

    ``coeffs_in_s`` are the coefficients of d(r_d)/dr as a polynomial in s = r²; the radial
    distortion is monotonic for r² below the returned value (inf when it never folds).
    """
    c = np.trim_zeros(np.asarray(coeffs_in_s, dtype=float), "b")
    if c.size <= 1:
        return math.inf
    roots = np.roots(c[::-1])
    real = roots[np.abs(roots.imag) < 1e-12].real
    pos = real[real > 0]
    return float(pos.min()) if pos.size else math.inf


def radial_invertible(model: str, f: Callable[[np.ndarray], np.ndarray], rd_max: float) -> None:
    """Check that the radial map r → r_d = f(r) increases until it covers the image corners.

    ``f`` maps undistorted to distorted normalised radius; ``rd_max`` is the largest distorted
    radius inside the image. A map that folds back before ``rd_max`` would give two rays for one
    pixel, i.e. an impossible camera for unprojection.
    """
    r = np.linspace(0.0, max(20.0 * rd_max, 1e-6), 20001)
    rd = f(r)
    reached = np.nonzero(rd >= rd_max)[0]
    stop = int(reached[0]) + 1 if reached.size else r.size
    if not reached.size or np.any(np.diff(rd[:stop]) <= 0):
        raise CameraModelError(
            f"{model} camera: the radial distortion folds back (is not monotonic) inside the image, "
            f"so some pixels would have two viewing rays; check the distortion coefficients"
        )
