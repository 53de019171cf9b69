"""A width-tested dark-ridge road mask for grey imagery, to add to the tone cluster's road.

On a grey tile the tone cluster's road (Fuzzy C-Means, :mod:`tan_gis.imagery.classify`) and a
dark ridge at road half-widths see different things: the cluster finds the asphalt of the
road's tone, and misses it where the asphalt is darker or lighter than the cluster (one FCM
seed on SpaceNet Vegas cuts the asphalt's tone band in half); a ridge finds any long dark bar,
including kerb, fence and wall-shadow lines. What tells a road from such a line is its width:
the ridge response of a 6–8 m bar at σ = 3 m is several times that at σ = 1.5 m (3.8 × for a
7 m bar), that of a 1.5 m line about half. :func:`width_tested_ridge` gives the ridge mask
with that test and the ratio itself; :func:`keep_wide_components` applies the same test once
more to whole components of the road mask made from it. ``extract_features(ridge_road=True)``
(opt-in, grey images only) makes a road mask from the ridge mask by the chain's own road-mask
stage, keeps its wide components and adds them to the default road mask before the graph; see
``docs/extraction.md``, "Where it stands", for what it measured.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import OTHER, ROAD, WATER, Classification
from tan_gis.imagery.raster import GeoImage
from tan_gis.imagery.road_cue import _coarse_tone, _dark_ridge

__all__ = [
    "RidgeMask",
    "flat_field_tone",
    "keep_wide_components",
    "ridge_road_classification",
    "shadow_robust_road_classification",
    "width_tested_ridge",
]

#: Road-scale and line-scale Gaussians of :func:`ridge_road_classification`, metres: about
#: half the width of the 8–14 m roads of the benchmark worlds (their residential and primary
#: roads) and half that again for the width test.
RIDGE_EVIDENCE_SIGMA_M = 4.0
RIDGE_EVIDENCE_FINE_SIGMA_M = 2.0


@dataclass(frozen=True, eq=False)
class RidgeMask:
    """A width-tested dark-ridge mask and its width ratio, on the image's pixels.

    Attributes
    ----------
    mask : (rows, cols) ndarray of bool
        Pixels on a dark ridge of road width (False where the image is invalid).
    ratio : (rows, cols) ndarray of float32
        Ridge strength at ``sigma_m`` over that at ``fine_sigma_m`` (≥ 0; large on wide bars,
        below 1 on thin lines; 0 where there is no ridge at ``sigma_m``).
    """

    mask: NDArray[np.bool_]
    ratio: NDArray[np.float32]


def width_tested_ridge(
    tone: NDArray[np.floating],
    gsd_m: float,
    *,
    valid: NDArray[np.bool_] | None = None,
    sigma_m: float = 3.0,
    fine_sigma_m: float = 1.5,
    min_strength: float = 0.03,
    min_ratio: float = 1.25,
    grow_ratio: float = 1.0,
    grow_m: float = 3.0,
    fine_window_m: float = 0.0,
    cell_m: float = 0.9,
) -> RidgeMask:
    """Dark ridges of road width in ``tone``: strong enough, and wider than a line.

    The scale-normalised dark-ridge strength ``r(σ) = σ² · max(λ1 − |λ2|, 0)`` (Hessian
    eigenvalues of the tone smoothed by a Gaussian of σ) at ``sigma_m`` and ``fine_sigma_m``,
    on a grid of ``cell_m``. Seeds: ``r(sigma_m) > min_strength`` and
    ``r(sigma_m) ≥ min_ratio · r(fine_sigma_m)`` (the width test); they grow, by a geodesic
    dilation of ``grow_m`` (3 × 3 steps on the grid), into pixels where the strength test holds
    and the ratio reaches only ``grow_ratio``, so that a road stretch whose fine-scale ridges
    (cars, markings, a tree crown's edge) fail the strict test stays joined to the road it
    continues, while a kerb line (ratio about 0.5) is not reached. The mask is then
    nearest-neighbour upsampled to the image's pixels, the ratio bilinearly.

    Parameters
    ----------
    tone : (rows, cols) ndarray of float
        Grey tone in 0–1 (e.g. ``GeoImage.grey``); ``min_strength`` is in these units.
    gsd_m : float
        Ground sample distance, m/px (> 0).
    valid : (rows, cols) ndarray of bool, optional
        Valid pixels; invalid ones are filled with the mean valid tone first (a nodata border
        is no ridge) and are never in the mask.
    sigma_m : float
        Road-scale Gaussian, m (about half a road's width: 3 m for 6–8 m streets).
    fine_sigma_m : float
        Line-scale Gaussian of the width test, m (< ``sigma_m``).
    min_strength : float
        Least ridge strength at ``sigma_m``, tone units (0–1): 0.03 is about the 25th
        percentile of the strength within 1.5 m of the labelled Vegas centrelines.
    min_ratio : float
        Width test of the seeds: ``r(sigma_m) / r(fine_sigma_m)`` at least this.
    grow_ratio : float
        Width test of the pixels the seeds grow into (≤ ``min_ratio``).
    grow_m : float
        How far the seeds grow, m (0: no growth).
    fine_window_m : float
        Radius over which the fine-scale strength's maximum is taken before the ratio, m (0:
        pixel by pixel). On the flanks of a thin line the coarse ridge still responds and the
        fine one does not, so a pixel-wise ratio is large there; the local maximum of the fine
        response compares the flank with the line's own peak.
    cell_m : float
        Grid spacing the ridges are computed on, m (no coarser than ``fine_sigma_m / 1.5``).

    Returns
    -------
    RidgeMask
        The mask and the width ratio on ``tone``'s pixels.

    Raises
    ------
    ValidationError
        ``tone`` not 2-D, ``valid`` of another shape, a non-positive length or strength,
        ``fine_sigma_m ≥ sigma_m`` or ``grow_ratio > min_ratio``.
    """
    tone = np.asarray(tone)
    if tone.ndim != 2 or min(tone.shape) < 1:
        raise ValidationError(f"width_tested_ridge needs a (rows, cols) tone image, got shape {tone.shape}")
    for name, value in (
        ("gsd_m", gsd_m),
        ("sigma_m", sigma_m),
        ("fine_sigma_m", fine_sigma_m),
        ("cell_m", cell_m),
        ("min_strength", min_strength),
        ("min_ratio", min_ratio),
    ):
        if not (np.isfinite(value) and value > 0):
            raise ValidationError(f"width_tested_ridge: {name} must be finite and > 0, got {value}")
    if not fine_sigma_m < sigma_m:
        raise ValidationError(
            f"width_tested_ridge: fine_sigma_m ({fine_sigma_m} m) must be below sigma_m ({sigma_m} m)"
        )
    if not (np.isfinite(grow_ratio) and 0 <= grow_ratio <= min_ratio):
        raise ValidationError(
            f"width_tested_ridge: grow_ratio must be in [0, min_ratio = {min_ratio}], got {grow_ratio}"
        )
    for name, value in (("grow_m", grow_m), ("fine_window_m", fine_window_m)):
        if not (np.isfinite(value) and value >= 0):
            raise ValidationError(f"width_tested_ridge: {name} must be a finite length ≥ 0 m, got {value}")
    small, cell = _coarse_tone(tone, gsd_m, valid, cell_m, "width_tested_ridge")
    r, *_ = _dark_ridge(small, sigma_m / cell)
    r_fine, *_ = _dark_ridge(small, fine_sigma_m / cell)
    if fine_window_m > 0:
        rad = max(1, int(round(fine_window_m / cell)))
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rad + 1, 2 * rad + 1))
        r_fine = np.asarray(cv2.dilate(r_fine, disk), np.float32)
    ratio: NDArray[np.float32] = np.asarray(r / np.maximum(r_fine, np.float32(1e-6)), np.float32)
    strong_enough = r > np.float32(min_strength)
    grown: NDArray[np.uint8] = (strong_enough & (ratio >= np.float32(min_ratio))).view(np.uint8)
    if grow_m > 0:
        weak = (strong_enough & (ratio >= np.float32(grow_ratio))).view(np.uint8)
        k = np.ones((3, 3), np.uint8)
        # a geodesic dilation of a few steps; each step is one vectorised OpenCV call
        for _ in range(int(round(grow_m / cell))):
            grown = np.asarray(cv2.dilate(grown, k), np.uint8) & weak
    rows, cols = tone.shape
    if small.shape != tone.shape:
        grown = np.asarray(cv2.resize(grown, (cols, rows), interpolation=cv2.INTER_NEAREST), np.uint8)
        ratio = np.asarray(cv2.resize(ratio, (cols, rows), interpolation=cv2.INTER_LINEAR), np.float32)
    mask = grown.astype(bool)
    if valid is not None:
        mask &= np.asarray(valid, dtype=bool)
    return RidgeMask(mask, np.asarray(ratio, dtype=np.float32))


def keep_wide_components(
    mask: NDArray[np.bool_], ratio: NDArray[np.floating], *, min_median_ratio: float = 2.0
) -> NDArray[np.bool_]:
    """The 8-connected components of ``mask`` whose median width ratio is at least
    ``min_median_ratio``: the width test once more, on a whole road-mask component (a
    component that follows a kerb or fence line for part of its length has a lower median
    than one on a street).

    Parameters
    ----------
    mask : (rows, cols) ndarray of bool
        A road mask (e.g. the chain's road-mask stage run on :attr:`RidgeMask.mask`).
    ratio : (rows, cols) ndarray of float
        :attr:`RidgeMask.ratio` on the same pixels.
    min_median_ratio : float
        Least median ratio of a kept component (> 0).

    Returns
    -------
    (rows, cols) ndarray of bool
        The kept components.

    Raises
    ------
    ValidationError
        Shapes that differ, or a non-positive ``min_median_ratio``.
    """
    mask = np.asarray(mask, dtype=bool)
    ratio = np.asarray(ratio)
    if mask.ndim != 2 or mask.shape != ratio.shape:
        raise ValidationError(
            f"keep_wide_components: mask {mask.shape} and ratio {ratio.shape} must be the same (rows, cols)"
        )
    if not (np.isfinite(min_median_ratio) and min_median_ratio > 0):
        raise ValidationError(f"keep_wide_components: min_median_ratio must be > 0, got {min_median_ratio}")
    if not mask.any():
        return mask
    n, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=8)
    # per-component medians from one sort of the mask's pixels by (component, ratio), as
    # np.median takes them (the mean of the two middle values of an even count); over the
    # mask's pixels only: scipy.ndimage.median over the whole label image costs 170 ms on the
    # 1.4 Mpx Vegas tile
    lab, val = labels[mask], np.asarray(ratio[mask], dtype=np.float64)
    order = np.lexsort((val, lab))
    val = val[order]
    counts = np.bincount(lab, minlength=n)[1:]
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    median = 0.5 * (val[start + (counts - 1) // 2] + val[start + counts // 2])
    keep = np.zeros(n, dtype=bool)
    keep[1:] = median >= min_median_ratio
    return np.asarray(keep[labels], dtype=bool)


def ridge_road_classification(
    image: GeoImage,
    *,
    sigma_m: float = RIDGE_EVIDENCE_SIGMA_M,
    fine_sigma_m: float = RIDGE_EVIDENCE_FINE_SIGMA_M,
) -> Classification:
    """A road-only classification from the image's tone alone: the :func:`width_tested_ridge`
    mask of its grey tone as the road class, everything else valid "other".

    Colour tells roads from their surroundings until the light changes: under the benchmark's
    strong change (dry season, gamma 1.5, contrast 0.7, cloud shadows over half the frame,
    blur) no Fuzzy C-Means cluster of a world frame holds more than 13 % road pixels, and
    asphalt shares its cluster with shadowed grass. A dark bar of road width survives such
    changes: its tone is darker than both its sides whatever the gains, and the width test
    turns down shadow edges and thin lines. The result feeds
    :func:`~tan_gis.features.extract.extract_features` (``classification=``) unchanged, and
    :func:`~tan_gis.matching.register.register_frame` uses it when the colour classes give no
    fix (``ridge_fallback``).

    Parameters
    ----------
    image : GeoImage
        A ground image on its working grid (e.g. :func:`tan_gis.imagery.model.work_image` of a
        rectified frame), any band count; its ``grey`` tone (0–1) is used.
    sigma_m, fine_sigma_m : float
        Road-scale and line-scale Gaussians of :func:`width_tested_ridge`, metres.

    Returns
    -------
    Classification
        Memberships 1 for the road class on the ridge mask, 1 for "other" on the rest of the
        valid pixels; labels −1 where the image is invalid.
    """
    ridge = width_tested_ridge(
        image.grey, image.gsd_m, valid=image.valid, sigma_m=sigma_m, fine_sigma_m=fine_sigma_m
    )
    return Classification.from_mask(ridge.mask, image.valid)


def flat_field_tone(
    tone: NDArray[np.floating],
    gsd_m: float,
    *,
    valid: NDArray[np.bool_] | None = None,
    radius_m: float = 12.0,
    cell_m: float = 1.8,
) -> NDArray[np.float32]:
    """``tone`` divided by its grey closing with a disk of ``radius_m`` metres (on a ``cell_m``
    grid, bilinearly back): a multiplicative illumination that varies over more than the disk —
    a cloud shadow, a low sun's ramp — is divided out, while a dark bar narrower than the disk
    (a road) keeps its contrast *ratio* to its surroundings. Shape and pixels of ``tone``; about
    1 on lit and shaded ground alike, below 1 on dark bars. Invalid pixels are filled with the
    mean valid tone first (a nodata border is no illumination); their output is meaningless."""
    g = np.ascontiguousarray(tone, dtype=np.float32)
    small, cell = _coarse_tone(g, gsd_m, valid, cell_m, "flat_field_tone")  # filled, area-averaged
    r = max(1, int(round(radius_m / cell)))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    env = cv2.morphologyEx(small, cv2.MORPH_CLOSE, disk, borderType=cv2.BORDER_REPLICATE)
    env = cv2.resize(env, (g.shape[1], g.shape[0]), interpolation=cv2.INTER_LINEAR)
    return np.asarray(g / np.maximum(env, np.float32(0.02)), np.float32)


def _blue_chromaticity(data: NDArray[np.floating], gsd_m: float, smooth_m: float) -> NDArray[np.float32]:
    """``(b − r) / (r + g + b)`` of the bands smoothed by a Gaussian of ``smooth_m`` metres: a
    ratio of bands, which a multiplicative shadow leaves unchanged (the Gaussian is linear, so
    ``b − r`` and ``r + g + b`` are smoothed as two planes instead of three bands)."""
    d = np.asarray(data[..., :3], dtype=np.float32)
    # the band sum written out, (r + g) + b: the same float32 values as d.sum(axis=2), whose
    # reduction over a 3-long axis costs 4× (27 → 6 ms with the stacking, 1273 × 1261 px)
    planes = np.dstack([d[..., 2] - d[..., 0], (d[..., 0] + d[..., 1]) + d[..., 2]])
    s = cv2.GaussianBlur(planes, (0, 0), smooth_m / gsd_m)
    return np.asarray(s[..., 0] / (s[..., 1] + np.float32(3 / 255)), np.float32)


def shadow_robust_road_classification(
    image: GeoImage,
    *,
    sigma_m: float = RIDGE_EVIDENCE_SIGMA_M,
    fine_sigma_m: float = RIDGE_EVIDENCE_FINE_SIGMA_M,
    flat_radius_m: float = 12.0,
    min_strength: float = 0.06,
    max_chroma: float = 0.09,
    min_water_blue: float = 0.08,
    smooth_m: float = 0.9,
    neutral_m: float = 1.0,
) -> Classification:
    """Road and water of a colour frame whose light changed: the dark ridges of its
    :func:`flat_field_tone`, kept where the colour is neutral, and water where it is blue.

    Under the benchmark's strong change (dry season, gamma, contrast, cloud shadows over half the
    frame, blur) the colour classes take the forest's shadow edges for road, and the tone's dark
    ridges (:func:`ridge_road_classification`) lose the roads inside the shadows (their strength
    halves) and add the shadow edges, forest borders and river banks. Three things survive the
    change: a road stays a dark bar *relative to its surroundings* (the flat-field tone divides the
    shadow out), asphalt stays neutral grey (``|b − r| / (r + g + b)``, a band ratio, which the
    shadow does not change: 0.02–0.03 on the world's roads, lit or shaded, 0.16–0.22 on fields,
    forest and water), and water stays blue (``(b − r) / (r + g + b)`` +0.15 against −0.19 for
    everything else). So: road = width-tested dark ridge of the flat-field tone (strength
    ``min_strength``, in ratio units) where the chromaticity is below ``max_chroma``; water =
    valid non-road pixels whose blue chromaticity exceeds ``min_water_blue``; the rest "other".
    Grey images (one band) get :func:`ridge_road_classification` unchanged.

    The thresholds were set on world seed 7's strong-change frames and are absolute colour
    ratios: imagery with a colour cast (a blue haze, a white balance off) moves them. Used by
    :func:`~tan_gis.matching.register.register_frame`'s dark-ridge fallback on frames only; the
    imagery DB's ridge layers keep :func:`ridge_road_classification` (``docs/registration.md``).

    Parameters
    ----------
    image : GeoImage
        A ground image on its working grid (a rectified frame, e.g.
        :func:`tan_gis.imagery.model.work_image`), 3 bands in 0–1 (or 1 band: see above).
    sigma_m, fine_sigma_m : float
        Road-scale and line-scale Gaussians of :func:`width_tested_ridge`, metres.
    flat_radius_m : float
        Radius of the flat field's closing, metres (wider than the roads' half-width).
    min_strength : float
        Least ridge strength of the flat-field tone (its units are ratios, about 1 off the roads).
    max_chroma : float
        Largest ``|b − r| / (r + g + b)`` of a road pixel.
    min_water_blue : float
        Least ``(b − r) / (r + g + b)`` of a water pixel.
    smooth_m : float
        Gaussian of the chromaticity, metres.
    neutral_m : float
        A road pixel's colour must be neutral over a disk of this radius, metres (a road is
        wider than the one-or-two-pixel neutral strip between two complementary colours).

    Returns
    -------
    Classification
        Memberships 1 for road, water or "other" on the valid pixels; labels −1 where invalid.
    """
    valid = np.asarray(image.valid, dtype=bool)
    if image.data.shape[2] < 3:
        return ridge_road_classification(image, sigma_m=sigma_m, fine_sigma_m=fine_sigma_m)
    for name, value in (("flat_radius_m", flat_radius_m), ("min_strength", min_strength),
                        ("max_chroma", max_chroma), ("smooth_m", smooth_m), ("neutral_m", neutral_m)):  # fmt: skip
        if not (np.isfinite(value) and value > 0):
            raise ValidationError(
                f"shadow_robust_road_classification: {name} must be finite and > 0, got {value}"
            )
    blue = _blue_chromaticity(image.data, image.gsd_m, smooth_m)
    tone = flat_field_tone(image.grey, image.gsd_m, valid=valid, radius_m=flat_radius_m)
    road = width_tested_ridge(
        tone, image.gsd_m, valid=valid, sigma_m=sigma_m, fine_sigma_m=fine_sigma_m, min_strength=min_strength
    ).mask
    # asphalt is neutral; shadow and forest edges are not. Neutral over a disk of neutral_m: where
    # blue water meets a yellow field the chromaticity passes through 0 on a strip of a pixel
    # or two, which the river's own dark ridge would otherwise keep as two thin "roads"
    neutral = (np.abs(blue) < np.float32(max_chroma)).view(np.uint8)
    r = max(1, int(round(neutral_m / image.gsd_m)))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    road &= np.asarray(cv2.erode(neutral, disk), np.uint8).astype(bool)
    water = (blue > np.float32(min_water_blue)) & valid & ~road
    labels = np.where(valid, np.where(road, ROAD, np.where(water, WATER, OTHER)), -1).astype(np.int8)
    return Classification.from_labels(labels, np.array([ROAD, WATER, OTHER], dtype=np.int64))
