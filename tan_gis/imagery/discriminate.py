"""Frequency-based class discrimination of ambiguous road components (scene-relative).

Tone alone does not tell asphalt from roofs, paving or kerb lines of the same tone, so the
road mask can hold components that are another class's. What does tell them apart is texture:
asphalt is smooth at fine scale (periods of a metre or two) and varies at the road's width,
while roofs, yards, rice furrows and the thin dark lines a ridge cue follows carry much of
their tone variance at fine scale. :func:`discriminate_road_components` measures, for each
connected component of a road mask, the share of its difference-of-Gaussians energy in the
fine band, and compares it with the same share on the scene's confidently labelled road
components and on the pixels of the component's rival class — both from the same image, so
the rule holds across sensors and radiometry — and hands a component that fits the rival
better to it. ``tan_gis.features.extract.extract_features(discriminate=True)`` runs it on the
road mask of urban scenes (by default; rural scenes lost by it: see ``docs/extraction.md``,
"Where it stands").
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import CLASSES, ROAD, Classification
from tan_gis.imagery.raster import GeoImage

__all__ = ["ComponentDiscrimination", "DiscriminationParams", "discriminate_road_components", "fine_share"]


@dataclass(frozen=True)
class DiscriminationParams:
    """Parameters of :func:`discriminate_road_components` (metres and unitless shares).

    Attributes
    ----------
    fine_sigma_m : float
        Gaussian σ (m) splitting the fine band (periods below ≈ 2.5 σ: car roofs, roof
        texture, furrows, a kerb line's edges) from the road-width band. The statistics run
        on a grid of ``round(fine_sigma_m / gsd_m)`` (at least 1) image pixels with the
        pyramid's 5-tap Gaussian (σ = 1 grid pixel), so the σ used is that grid's pixel:
        0.6 m at 0.3 m, the image's pixel when it is coarser than ``fine_sigma_m / 1.5``.
    band_sigma_m : float
        Gaussian σ (m) of the road-width band's upper edge (≈ a road's half width).
    ambiguity_margin : float
        A component is ambiguous when its mean road membership leads its rival class's by
        less than this; only ambiguous components can be handed over, and the others are the
        scene's confident road reference.
    min_class_fraction : float
        A class is a rival only when at least this fraction of the valid pixels carries it
        (its texture statistic needs pixels).
    """

    fine_sigma_m: float = 0.6
    band_sigma_m: float = 2.5
    ambiguity_margin: float = 0.3
    min_class_fraction: float = 0.005

    def __post_init__(self) -> None:
        for name in ("fine_sigma_m", "band_sigma_m", "ambiguity_margin", "min_class_fraction"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValidationError(f"DiscriminationParams.{name} must be a finite number > 0, got {v!r}")
        if self.band_sigma_m <= self.fine_sigma_m:
            raise ValidationError(
                f"DiscriminationParams.band_sigma_m ({self.band_sigma_m}) must exceed fine_sigma_m "
                f"({self.fine_sigma_m})"
            )


@dataclass(frozen=True, eq=False)
class ComponentDiscrimination:
    """What :func:`discriminate_road_components` decided, per 8-connected mask component.

    Attributes
    ----------
    mask : (rows, cols) ndarray of bool
        The road mask without the components handed to another class.
    labels : (rows, cols) ndarray of int32
        Component label of each pixel of the input mask (0 = background).
    fine_share : (n,) ndarray of float64
        Fine-band share of each component's DoG energy (index 0: background, unused).
    rival : (n,) ndarray of int64
        Each component's rival class (index into :data:`~tan_gis.imagery.classify.CLASSES`).
    margin : (n,) ndarray of float64
        Mean road membership minus mean rival membership over the component.
    assigned : (n,) ndarray of int64
        The class each component ends in (``ROAD`` when kept).
    road_reference : float
        The fine share of the confident road components (NaN when there was none to decide).
    """

    mask: NDArray[np.bool_]
    labels: NDArray[np.int32]
    fine_share: NDArray[np.float64]
    rival: NDArray[np.int64]
    margin: NDArray[np.float64]
    assigned: NDArray[np.int64]
    road_reference: float

    @property
    def n_reassigned(self) -> int:
        """Number of components handed to another class."""
        return int(np.count_nonzero(self.assigned[1:] != ROAD))


def fine_share(
    tone: NDArray[np.floating], gsd_m: float, params: DiscriminationParams | None = None
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Per-pixel energies of the fine and road-width difference-of-Gaussians bands.

    Parameters
    ----------
    tone : (rows, cols) ndarray of float
        Grey tone (any scale: only ratios are used).
    gsd_m : float
        Ground sample distance, metres per pixel.
    params : DiscriminationParams, optional
        Band edges (defaults when omitted).

    Returns
    -------
    fine, band : (rows, cols) ndarray of float32
        ``(t − G_f * t)²`` and ``(G_f * t − G_b * t)²``, G the Gaussians of ``fine_sigma_m`` and
        ``band_sigma_m``; a region's fine share is ``Σ fine / (Σ fine + Σ band)``.
    """
    p = params or DiscriminationParams()
    if not np.isfinite(gsd_m) or gsd_m <= 0:
        raise ValidationError(f"gsd_m must be a finite number > 0 (metres per pixel), got {gsd_m!r}")
    t = np.asarray(tone, dtype=np.float32)
    if t.ndim != 2:
        raise ValidationError(f"tone must be a (rows, cols) array, got shape {t.shape}")
    b1 = cv2.GaussianBlur(t, (0, 0), p.fine_sigma_m / gsd_m)
    b2 = cv2.GaussianBlur(
        b1, (0, 0), float(np.sqrt(max((p.band_sigma_m**2 - p.fine_sigma_m**2), 1e-12))) / gsd_m
    )
    fine = cv2.subtract(t, b1)
    band = cv2.subtract(b1, b2)
    return (
        np.asarray(cv2.multiply(fine, fine), dtype=np.float32),
        np.asarray(cv2.multiply(band, band), dtype=np.float32),
    )


def discriminate_road_components(
    image: GeoImage,
    cls: Classification,
    mask: NDArray[np.bool_],
    *,
    params: DiscriminationParams | None = None,
) -> ComponentDiscrimination:
    """Hand ambiguous road-mask components whose texture fits a rival class to that class.

    The rule, per 8-connected component of ``mask``:

    1. its rival is the non-road class with the highest mean membership over the component
       (among classes holding at least ``min_class_fraction`` of the valid pixels), its
       margin the mean road membership minus the rival's;
    2. its fine share ``s`` is ``Σ fine / (Σ fine + Σ band)`` over its pixels
       (:func:`fine_share`: difference-of-Gaussians energies below and above
       ``fine_sigma_m``, up to ``band_sigma_m``);
    3. the road reference ``s_road`` is the pixel-weighted fine share of the confident
       components (margin ≥ ``ambiguity_margin``), or of all components when none is
       confident; a class reference ``s_k`` is the fine share over all pixels labelled ``k``;
    4. an ambiguous component (margin < ``ambiguity_margin``) goes to its rival when it is
       nearer the rival in log share, ``|log s − log s_k| < |log s − log s_road|`` — i.e.
       when ``s`` lies beyond the geometric mean ``√(s_road s_k)`` on the rival's side —
       and stays road otherwise. Nothing is handed over when the component is the only
       road reference there is and it is not confident (no scene-relative road texture).

    Measured on SpaceNet Vegas (0.3 m): the streets have ``s`` ≈ 0.03–0.09, the roof and
    paving components of FCM seed 1 0.27 and 0.40 (rival: urban) and the kerb line the opt-in
    road cue follows 0.21, and all three are handed to urban; the dark street the labels do not
    hold (0.03) stays road. The statistics are summed on every second pixel of a grid of
    about ``fine_sigma_m`` per pixel (the tone area-averaged to it; the fine Gaussian the
    5-tap kernel of ``cv2.pyrDown``, the road-width one on that pyramid level). CPU (one
    core): 2.8 ms on a 1024 × 768 grey image at 0.3 m, 8.2 ms on a 1024 × 768 RGB image at
    1 m, 5.5 ms on the 1.3 Mpx Vegas tile.

    Parameters
    ----------
    image : GeoImage
        The image the classification and mask are on (its :attr:`~GeoImage.grey` is used).
    cls : Classification
        Its memberships and labels.
    mask : (rows, cols) ndarray of bool
        The road mask (e.g. from ``tan_gis.features.extract.road_mask``).
    params : DiscriminationParams, optional
        The rule's scales and thresholds (defaults when omitted).

    Returns
    -------
    ComponentDiscrimination
        The mask without the handed-over components, and the per-component statistics.
    """
    p = params or DiscriminationParams()
    mask = np.asarray(mask)
    if mask.shape != image.shape:
        raise ValidationError(f"mask has shape {mask.shape}, expected the image's {image.shape}")
    if mask.dtype != np.bool_:
        raise ValidationError(f"mask must be a bool array, got dtype {mask.dtype}")
    if cls.labels.shape != image.shape:
        raise ValidationError(
            f"classification has shape {cls.labels.shape}, expected the image's {image.shape}"
        )
    # (the labels alone: with OpenCV's statistics the labelling costs 5.4 instead of 0.8 ms)
    n, lab_cv = cv2.connectedComponents(mask.view(np.uint8), connectivity=8)
    lab: NDArray[np.int32] = np.asarray(lab_cv, dtype=np.int32)
    empty = np.zeros(n, dtype=np.int64)
    if n <= 1:
        return ComponentDiscrimination(
            mask.copy(), lab, np.zeros(n), empty, np.zeros(n), empty + ROAD, float("nan")
        )
    # The statistics on a grid of about fine_sigma_m per pixel (the tone area-averaged to it),
    # summed over every second row and column of that grid (a share is a ratio of sums over
    # many pixels); the band's wide Gaussian then runs on the half-resolution pyramid level
    # (cv2.pyrDown: a 5-tap Gaussian of variance 1 px², then decimation), whose pixels are the
    # sampled ones, and the fine Gaussian is that 5-tap kernel. Full-resolution Gaussians
    # cost 40 ms on the 1.3 Mpx Vegas tile, this 5.5 ms.
    step = max(1, int(round(p.fine_sigma_m / image.gsd_m)))
    rows, cols = image.shape[0] // step, image.shape[1] // step
    grey = _grey(image)
    if step > 1:
        grey = np.asarray(
            cv2.resize(grey[: rows * step, : cols * step], (cols, rows), interpolation=cv2.INTER_AREA),
            dtype=np.float32,
        )
    k = 2
    fine, band = _sampled_energies(grey, image.gsd_m * step, p, k)
    lab_s = lab[: rows * step : step * k, : cols * step : step * k][: fine.shape[0], : fine.shape[1]]
    sr, sc = np.nonzero(lab_s)  # the components' sampled pixels (a few per cent of the image)
    lr = lab_s[sr, sc]
    cnt = np.bincount(lr, minlength=n).astype(np.float64)
    sum_f = np.bincount(lr, weights=fine[sr, sc], minlength=n)
    sum_b = np.bincount(lr, weights=band[sr, sc], minlength=n)
    share = sum_f / np.maximum(sum_f + sum_b, 1e-30)
    memberships = cls.memberships[: rows * step : step * k, : cols * step : step * k]
    labels = cls.labels[: rows * step : step * k, : cols * step : step * k][: fine.shape[0], : fine.shape[1]]
    # mean membership of each class per component: one bincount per class over its pixels
    mem_px = memberships[sr, sc]
    mem = (
        np.stack([np.bincount(lr, weights=mem_px[:, c], minlength=n) for c in range(len(CLASSES))], axis=1)
        / np.maximum(cnt, 1.0)[:, None]
    )
    # the class references on every second sample again (a class's share is a mean over at
    # least min_class_fraction of the image: thousands of samples on a frame)
    lab_flat = labels[::2, ::2].reshape(-1).astype(np.intp) + 1  # −1 (invalid) → 0
    nk = np.bincount(lab_flat, minlength=len(CLASSES) + 1)[1:]
    class_f = np.bincount(lab_flat, weights=fine[::2, ::2].reshape(-1), minlength=len(CLASSES) + 1)[1:]
    class_b = np.bincount(lab_flat, weights=band[::2, ::2].reshape(-1), minlength=len(CLASSES) + 1)[1:]
    present = nk >= p.min_class_fraction * max(int(nk.sum()), 1)
    present[ROAD] = False
    rival_mem = np.where(present[None, :], mem, -np.inf)
    rival = np.argmax(rival_mem, axis=1).astype(np.int64)
    margin = mem[:, ROAD] - rival_mem[np.arange(n), rival]
    assigned = np.full(n, ROAD, dtype=np.int64)
    if not present.any():
        return ComponentDiscrimination(mask.copy(), lab, share, rival, margin, assigned, float("nan"))
    cnt[0] = 0.0
    comp = (np.arange(n) > 0) & (cnt > 0)  # a component missed by the grid stays road
    confident = comp & (margin >= p.ambiguity_margin)
    ref = confident if confident.any() else comp
    ambiguous = comp & (margin < p.ambiguity_margin)
    if not confident.any() and int(np.count_nonzero(comp)) < 2:
        return ComponentDiscrimination(mask.copy(), lab, share, rival, margin, assigned, float("nan"))
    road_ref = float(sum_f[ref].sum() / max(sum_f[ref].sum() + sum_b[ref].sum(), 1e-30))
    class_ref = class_f / np.maximum(class_f + class_b, 1e-30)
    ls = np.log(np.maximum(share, 1e-9))
    d_road = np.abs(ls - np.log(max(road_ref, 1e-9)))
    d_rival = np.abs(ls - np.log(np.maximum(class_ref[rival], 1e-9)))
    handed = ambiguous & (d_rival < d_road)
    assigned[handed] = rival[handed]
    if not handed.any():
        return ComponentDiscrimination(mask.copy(), lab, share, rival, margin, assigned, road_ref)
    out = mask.copy()
    g = step * k  # sample spacing, image pixels
    for i in np.flatnonzero(handed):  # a few components: each cleared in its bounding box
        on = lr == i  # its samples bound it to within a sample spacing
        y0, y1 = max(int(sr[on].min()) * g - g, 0), int(sr[on].max()) * g + 2 * g
        x0, x1 = max(int(sc[on].min()) * g - g, 0), int(sc[on].max()) * g + 2 * g
        box = out[y0:y1, x0:x1]
        box[lab[y0:y1, x0:x1] == i] = False
    return ComponentDiscrimination(out, lab, share, rival, margin, assigned, road_ref)


def _grey(image: GeoImage) -> NDArray[np.float32]:
    """:attr:`GeoImage.grey` (the same weights), by OpenCV's SIMD conversion for RGB float32
    (a tenth of numpy's three products)."""
    d = image.data
    if d.ndim == 3 and d.shape[2] == 3 and d.dtype == np.float32:
        return np.asarray(cv2.cvtColor(d, cv2.COLOR_RGB2GRAY), dtype=np.float32)
    return image.grey


def _sampled_energies(
    tone: NDArray[np.float32], gsd_m: float, p: DiscriminationParams, k: int
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """:func:`fine_share`'s energies on every ``k``-th row and column (``k`` 1 or 2); when
    ``k`` is 2 the fine Gaussian is ``cv2.pyrDown``'s 5-tap kernel (σ = 1 px of ``tone``,
    ``gsd_m``) and the band's wide Gaussian runs on that pyramid level."""
    if k == 1:
        return fine_share(tone, gsd_m, p)
    # the fine Gaussian is the pyramid's own 5-tap kernel (σ = 1 px of ``tone``: the caller's
    # grid is ≈ fine_sigma_m per pixel), evaluated at the sampled pixels only
    half = np.asarray(cv2.pyrDown(tone), dtype=np.float32)  # (i, j) centred on tone's (2i, 2j)
    rest_px = float(np.sqrt(max(p.band_sigma_m**2 - gsd_m**2, 0.0))) / gsd_m
    sigma_half = rest_px / 2.0
    b2 = cv2.GaussianBlur(half, (0, 0), sigma_half) if sigma_half > 0.1 else half
    r, c = half.shape
    t1 = tone[: 2 * r : 2, : 2 * c : 2]
    r, c = min(r, t1.shape[0]), min(c, t1.shape[1])
    fine = np.subtract(t1[:r, :c], half[:r, :c], dtype=np.float32)
    band = np.subtract(half[:r, :c], b2[:r, :c], dtype=np.float32)
    return np.square(fine, out=fine), np.square(band, out=band)
