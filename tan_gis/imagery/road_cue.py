"""A per-pixel road cue for clustering grey imagery: oriented dark-ridge strength in metres.

On a grey image tone alone does not tell asphalt from roofs, yards and paving of the same
tone, and Fuzzy C-Means then draws the road cluster's boundaries wherever its initialisation
puts them (SpaceNet Vegas: the asphalt is a narrow tone band, and one FCM seed cuts it in
half). This module gives the clustering a channel in which roads are a mode of their own:
the strength of a dark ridge at road half-widths (a Hessian eigenvalue across the road),
weighted by how consistently ridges around it keep one direction over a stretch of road
(a road is long and straight on the scale of a house; the ridges of roof edges, shadows and
yards turn and stop). :func:`road_ridge_cue` is what
``tan_gis.imagery.classify.classify_unsupervised(road_cue=True)`` adds to the grey features
(off by default: see ``docs/extraction.md``, "Where it stands").
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError

__all__ = ["road_ridge_cue"]


def road_ridge_cue(
    tone: NDArray[np.floating],
    gsd_m: float,
    *,
    valid: NDArray[np.bool_] | None = None,
    sigma_m: float = 3.0,
    window_m: float = 20.0,
    cell_m: float = 0.9,
) -> NDArray[np.float32]:
    """Oriented dark-ridge strength of ``tone``, ``(rows, cols)`` float32, ≥ 0.

    For each pixel: the scale-normalised Hessian eigenvalues ``λ1 ≥ λ2`` of the tone smoothed
    by a Gaussian of ``sigma_m``; the ridge strength ``r = σ² · max(λ1 − |λ2|, 0)`` (large
    across a dark bar, zero on a flat, a bright bar or a round blob); its direction as a
    double-angle vector ``r · (cos 2θ, sin 2θ)`` averaged over a Gaussian window of
    ``window_m / 2`` (a straight run of ridge keeps its length, a turning or short one
    cancels), and the cue ``(r · |mean vector|) ** (1/4)``. The fourth root makes the cue's
    heavy tail (a few per cent of pixels on roads) a compact mode that Fuzzy C-Means, which
    standardises every feature by its spread, sees as one (measured on SpaceNet Vegas: with
    the plain product the road mode drowns in the tail and the chain's quality varies from
    0.0 to 0.43 with the parameters; with the fourth root 0.45–0.50 over FCM seeds 0–9).

    Computed on a grid of ``cell_m`` (images finer than that are area-averaged first, and the
    cue bilinearly upsampled): the cue is smooth on the scale of ``sigma_m``, so the coarse
    grid loses nothing and costs a ninth at 0.3 m.

    Parameters
    ----------
    tone : (rows, cols) ndarray of float
        Grey tone (any units, e.g. L in 0–100; the cue is in the square root of those units).
    gsd_m : float
        Ground sample distance, m/px (> 0).
    valid : (rows, cols) ndarray of bool, optional
        Valid pixels; invalid ones are filled with the mean valid tone first, so that a
        nodata border is no ridge.
    sigma_m : float
        Smoothing scale of the Hessian, m (about half a road's width; default 3 m for 6–8 m
        residential streets).
    window_m : float
        Length over which the ridge direction must hold, m (twice the Gaussian's sigma).
    cell_m : float
        Grid spacing the cue is computed on, m (no coarser than ``sigma_m / 2``).

    Returns
    -------
    (rows, cols) ndarray of float32
        The cue, 0 where there is no dark ridge.

    Raises
    ------
    ValidationError
        ``tone`` not 2-D, ``valid`` of another shape, or a non-positive length.
    """
    tone = np.asarray(tone)
    if tone.ndim != 2 or min(tone.shape) < 1:
        raise ValidationError(f"road_ridge_cue needs a (rows, cols) tone image, got shape {tone.shape}")
    for name, value in (("gsd_m", gsd_m), ("sigma_m", sigma_m), ("window_m", window_m), ("cell_m", cell_m)):
        if not (np.isfinite(value) and value > 0):
            raise ValidationError(f"road_ridge_cue: {name} must be a finite length > 0 m, got {value}")
    small, cell = _coarse_tone(tone, gsd_m, valid, cell_m, "road_ridge_cue")
    rows, cols = tone.shape
    f = max(1, int(round(cell_m / gsd_m)))
    s = sigma_m / cell
    ridge, half_diff, dxy, radius = _dark_ridge(small, s)
    # double-angle direction of the principal curvature, weighted by the ridge strength
    w = np.asarray(ridge / np.maximum(radius, np.float32(1e-6)), np.float32)
    c2, s2 = _window_mean(w * half_diff, 0.5 * window_m / cell), _window_mean(w * dxy, 0.5 * window_m / cell)
    cue = np.sqrt(np.sqrt(ridge * cv2.magnitude(c2, s2)))
    if f == 1:
        return cue.astype(np.float32, copy=False)
    return cv2.resize(cue, (cols, rows), interpolation=cv2.INTER_LINEAR)


def _coarse_tone(
    tone: NDArray[np.floating],
    gsd_m: float,
    valid: NDArray[np.bool_] | None,
    cell_m: float,
    caller: str,
) -> tuple[NDArray[np.float32], float]:
    """``tone`` ``(rows, cols)`` as float32 with invalid pixels filled by the mean valid tone
    (a nodata border is then no ridge), area-averaged to a grid of about ``cell_m`` (by an
    integer factor ``round(cell_m / gsd_m)``; the image's own grid when that is 1). Returns
    the coarse tone and its spacing, m. ``valid`` of another shape raises a ValidationError
    naming ``caller``."""
    L = np.ascontiguousarray(tone, dtype=np.float32)
    if valid is not None:
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != L.shape:
            raise ValidationError(f"{caller}: valid mask {valid.shape} does not match the tone {L.shape}")
        if not valid.all():
            fill = float(L[valid].mean()) if valid.any() else 0.0
            L = np.where(valid, L, np.float32(fill))
    rows, cols = L.shape
    f = max(1, int(round(cell_m / gsd_m)))
    small = (
        L if f == 1 else cv2.resize(L, (max(1, cols // f), max(1, rows // f)), interpolation=cv2.INTER_AREA)
    )
    # the coarse grid and its spacing, m
    return np.asarray(small, np.float32), float(gsd_m * cols / small.shape[1])


def _dark_ridge(
    tone: NDArray[np.float32], sigma_px: float
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """Scale-normalised dark-ridge strength of ``tone`` ``(rows, cols)`` float32 at a Gaussian
    scale of ``sigma_px`` pixels: ``r = σ² · max(λ1 − |λ2|, 0)`` (λ1 ≥ λ2 the Hessian's
    eigenvalues, per px²; in the tone's units), with the Hessian's ``(dxx − dyy) / 2``,
    ``dxy`` and ``(λ1 − λ2) / 2`` (for the ridge's double-angle direction). Every array is
    ``(rows, cols)`` float32. Shared by :func:`road_ridge_cue` and
    :mod:`tan_gis.imagery.ridge_mask`."""
    g = cv2.GaussianBlur(tone, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT)
    # second derivatives per px² (Sobel's 3 × 3 second-derivative kernels carry a factor 4)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3, scale=0.25, borderType=cv2.BORDER_REFLECT)
    half_diff = (dxx - dyy) * np.float32(0.5)
    radius = cv2.magnitude(half_diff, dxy)  # (λ1 − λ2) / 2
    mean = (dxx + dyy) * np.float32(0.5)  # (λ1 + λ2) / 2
    # λ1 − |λ2| = mean + radius − |mean − radius|, scale-normalised by σ²
    ridge = np.maximum(mean + radius - np.abs(mean - radius), 0.0) * np.float32(sigma_px * sigma_px)
    f32 = np.float32
    return np.asarray(ridge, f32), np.asarray(half_diff, f32), np.asarray(dxy, f32), np.asarray(radius, f32)


def _window_mean(x: NDArray[np.float32], sigma_px: float) -> NDArray[np.float32]:
    """Gaussian mean of ``x`` ``(rows, cols)`` over ``sigma_px``, computed on a grid with
    about four cells per sigma and bilinearly upsampled: the mean is smooth on that scale,
    and a wide Gaussian on the full grid costs 25 ms on a 1024 × 768 image (one core)."""
    q = max(1, int(sigma_px / 4.0 + 0.5))
    if q == 1:
        return np.asarray(cv2.GaussianBlur(x, (0, 0), sigma_px, borderType=cv2.BORDER_REFLECT), np.float32)
    rows, cols = x.shape
    small = cv2.resize(x, (max(1, cols // q), max(1, rows // q)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigma_px * small.shape[1] / cols, borderType=cv2.BORDER_REFLECT)
    return np.asarray(cv2.resize(small, (cols, rows), interpolation=cv2.INTER_LINEAR), np.float32)
