"""Morphology with structuring elements sized in metres, and shape filters for road masks."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import cv2
import numpy as np
from numpy.typing import NDArray
from skimage.morphology import skeletonize

from tan_gis._errors import ValidationError

__all__ = [
    "Context",
    "RoadMaskParams",
    "adaptive_threshold",
    "binary_morphology",
    "components_with_stats",
    "content_context",
    "directional_opening",
    "disk",
    "filter_components",
    "filter_components_with_skeleton",
    "line_kernel",
    "linear_support",
    "linear_support_with_seeds",
    "soft_keep",
    "valid_boxes",
]


def disk(radius_m: float, gsd_m: float) -> NDArray[np.uint8]:
    """Disk structuring element of ``radius_m`` metres at ``gsd_m`` metres per pixel."""
    if radius_m < 0 or gsd_m <= 0:
        raise ValidationError(f"disk needs radius_m ≥ 0 and gsd_m > 0, got {radius_m}, {gsd_m}")
    r = max(int(round(radius_m / gsd_m)), 0)
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)), dtype=np.uint8)


#: Band heights (rows) tried by :func:`valid_boxes`; the one of the least total crop area wins.
_BAND_ROWS = (16, 32, 64, 128, 256)  # multiples of _FINE_ROWS

#: :func:`valid_boxes` gives up (None: compute on the whole raster) when its crops would cover
#: more than this fraction of the raster (the crops' copies and calls then cost what they save).
_BOX_MAX_FRACTION = 0.8


def valid_boxes(
    valid: NDArray[np.bool_], *, grow: int = 0, margin: tuple[int, int] = (0, 0), box_px: int = 0
) -> list[tuple[int, int, int, int, int, int, int, int]] | None:
    """Rectangles that cover the ``valid`` pixels grown by ``grow``, with their crops.

    Operations whose results matter at (or only can be non-zero at) the valid pixels, and
    whose value at a pixel reads a neighbourhood of at most ``margin`` = (rows, cols) pixels,
    can run on the crops and keep the cores: every core pixel then sees its whole
    neighbourhood (or the raster's own edge, where a crop reaches it), so the same values as
    on the whole raster. A rectified frame is its footprint's north-up bounding box, about
    half of it outside the footprint, so the valid pixels' bounding box is the whole raster:
    the rectangles are bands of rows, each as wide as the valid pixels' column span on the
    band's rows (grown by ``grow``); the band height (of :data:`_BAND_ROWS`) with the least
    total crop area plus ``box_px`` per rectangle is used.

    Parameters
    ----------
    valid : (rows, cols) ndarray of bool
    grow : int
        Pixels (rows and columns, a square's half side) by which the valid pixels are grown
        before they are covered: the cores cover every pixel within ``grow`` of a valid one.
    margin : (int, int)
        Rows and columns by which each core is grown into its crop (clipped to the raster).
    box_px : int
        The fixed cost of one rectangle (its calls), in pixels of crop: more of it, fewer and
        taller bands.

    Returns
    -------
    list of (r0, r1, c0, c1, y0, y1, x0, x1), or None
        Cores ``[r0:r1, c0:c1]`` and their crops ``[y0:y1, x0:x1]`` (pixel rows and
        columns, ends exclusive), in row order, disjoint cores; ``[]`` without a valid pixel;
        None when the crops would cover more than :data:`_BOX_MAX_FRACTION` of the raster
        (then compute on the whole raster).
    """
    if valid.ndim != 2 or grow < 0 or min(margin) < 0 or box_px < 0:
        raise ValidationError(
            f"valid_boxes needs a (rows, cols) mask, grow ≥ 0, margins ≥ 0 and box_px ≥ 0, got "
            f"{valid.shape}, {grow}, {margin}, {box_px}"
        )
    return _boxes(*_band_spans(valid), (valid.shape[0], valid.shape[1]), grow, margin, box_px)


#: Rows of the finest bands whose column spans :func:`valid_boxes` measures.
_FINE_ROWS = 8


def _band_spans(mask: NDArray[np.bool_ | np.uint8]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The column span ``[start, end)`` of the non-zero pixels of each band of
    :data:`_FINE_ROWS` rows of a ``(rows, cols)`` mask, both ``(bands,)``; ``(cols, 0)`` for a
    band without one. By OpenCV's bounding rectangle per band (a SIMD scan; numpy's argmax
    of each row's first and last pixel costs ten times as much)."""
    m = mask.view(np.uint8) if mask.dtype == bool else np.asarray(mask != 0, dtype=np.uint8)
    rows, cols = m.shape
    n = -(-rows // _FINE_ROWS)
    start = np.full(n, cols, dtype=np.int64)
    end = np.zeros(n, dtype=np.int64)
    for i in range(n):
        x, _, w, h = cv2.boundingRect(m[i * _FINE_ROWS : (i + 1) * _FINE_ROWS])
        if w > 0 and h > 0:
            start[i], end[i] = x, x + w
    return start, end


def _boxes(
    start: NDArray[np.int64],
    end: NDArray[np.int64],
    shape: tuple[int, int],
    grow: int,
    margin: tuple[int, int],
    box_px: int = 0,
) -> list[tuple[int, int, int, int, int, int, int, int]] | None:
    """:func:`valid_boxes` from the fine bands' spans (:func:`_band_spans`)."""
    rows, cols = shape
    if not (end > start).any():
        return []
    f = _FINE_ROWS
    if grow:
        # the fine bands within grow rows of a band (a running min / max of the spans over
        # 2 g + 1 bands, g = ceil(grow / f)), widened by grow columns
        g = -(-grow // f)
        pad_s = np.concatenate([np.full(g, cols), start, np.full(g, cols)])
        pad_e = np.concatenate([np.zeros(g, np.int64), end, np.zeros(g, np.int64)])
        win_s = np.lib.stride_tricks.sliding_window_view(pad_s, 2 * g + 1).min(axis=1)
        win_e = np.lib.stride_tricks.sliding_window_view(pad_e, 2 * g + 1).max(axis=1)
        start = np.where(win_e > 0, np.maximum(win_s - grow, 0), cols)
        end = np.where(win_e > 0, np.minimum(win_e + grow, cols), 0)
    my, mx = margin
    best: list[tuple[int, int, int, int, int, int, int, int]] | None = None
    best_area = _BOX_MAX_FRACTION * rows * cols
    best_cost = np.inf
    for band in _BAND_ROWS:
        k = band // f  # fine bands per band
        i0 = np.arange(0, start.size, k)
        s = np.minimum.reduceat(start, i0)
        e = np.maximum.reduceat(end, i0)
        keep = e > s
        r0 = i0[keep] * f
        r1 = np.minimum(r0 + band, rows)
        s, e = s[keep], e[keep]
        y0, y1 = np.maximum(r0 - my, 0), np.minimum(r1 + my, rows)
        x0, x1 = np.maximum(s - mx, 0), np.minimum(e + mx, cols)
        area = float(((y1 - y0) * (x1 - x0)).sum())
        if area <= best_area and area + box_px * r0.size < best_cost:
            best_cost = area + box_px * r0.size
            best = [
                (int(a), int(b), int(c), int(d), int(p), int(q), int(u), int(v))
                for a, b, c, d, p, q, u, v in zip(r0, r1, s, e, y0, y1, x0, x1, strict=True)
            ]
    return best


def line_kernel(length_m: float, angle_deg: float, gsd_m: float) -> NDArray[np.uint8]:
    """Line structuring element ``length_m`` long at ``angle_deg`` (from the image x axis)."""
    n = max(int(round(length_m / gsd_m)), 3) | 1
    k = np.zeros((n, n), np.uint8)
    c = n // 2
    a = math.radians(angle_deg)
    dx, dy = math.cos(a) * c, math.sin(a) * c
    cv2.line(k, (int(round(c - dx)), int(round(c - dy))), (int(round(c + dx)), int(round(c + dy))), 1, 1)
    return k


def directional_opening(
    mask: NDArray[np.bool_], length_m: float, gsd_m: float, *, n_angles: int = 12
) -> NDArray[np.bool_]:
    """Union of openings by lines of ``length_m`` in ``n_angles`` directions.

    Keeps the pixels that belong to a straight run of at least ``length_m`` of the mask in some
    direction (roads), and drops compact blobs smaller than that in every direction (roofs,
    shadows, lawns). Curved roads survive while their radius is well above ``length_m``.
    The openings are :func:`binary_morphology`'s (the same pixels as OpenCV's, in a fraction
    of the passes for long lines), and each opening's dilation runs on the bounding box of its
    erosion only, grown by the line's half length (the dilation is zero elsewhere): a line
    direction that no road follows costs its erosion alone.
    """
    m = mask.astype(np.uint8)
    rows, cols = m.shape
    out = np.zeros_like(m)
    for i in range(n_angles):
        kernel = line_kernel(length_m, 180.0 * i / n_angles, gsd_m)
        eroded = binary_morphology(m, cv2.MORPH_ERODE, kernel)
        x, y, bw, bh = cv2.boundingRect(eroded)
        if bw == 0 or bh == 0:
            continue
        ry, rx = kernel.shape[0] // 2, kernel.shape[1] // 2
        y0, y1, x0, x1 = max(y - ry, 0), min(y + bh + ry, rows), max(x - rx, 0), min(x + bw + rx, cols)
        roi = np.ascontiguousarray(eroded[y0:y1, x0:x1])
        cv2.bitwise_or(
            out[y0:y1, x0:x1], binary_morphology(roi, cv2.MORPH_DILATE, kernel), dst=out[y0:y1, x0:x1]
        )
    return out.astype(bool)


# A flat structuring element K (offsets from its anchor) as K = (A ⊕ {0, w}) ∪ R, recursively:
# the erosion by K is then the erosion by A, min'ed with itself shifted by w, min'ed with the
# erosion by the few remaining points R (dilation alike with max). A digital line of n pixels
# becomes about log2(n) shifts instead of n passes (a Bresenham line is nearly periodic, so
# its halves nearly coincide), a disk about its diameter's log plus its rim. Hand-written:
# OpenCV decomposes rectangles only, scikit-image's decompositions are for its own footprints
# and approximate others.
_Plan = tuple[tuple[tuple[int, int], ...], "tuple[_Plan, tuple[int, int]] | None"]

#: Modelled cost of one shifted min/max of a whole image, in kernel points of an OpenCV pass
#: (measured on 1280 × 1238 uint8: 0.1–0.2 ms, against 0.035 ms per kernel point).
_SHIFT_COST = 6

#: Kernels with fewer points are not decomposed (a plan pays its copies from a ratio of
#: modelled passes of about 0.75 — the 0.3 m chain's 7 × 7 and 11 × 11 disks, 0.70 and 0.65,
#: are 12–13 % faster decomposed —; below ~24 points none reaches it: the 1 m chain's kernels).
_MIN_POINTS = 24


@functools.lru_cache(maxsize=64)
def _plan(points: tuple[tuple[int, int], ...]) -> tuple[_Plan, int]:
    """A decomposition of the kernel ``points`` ((dy, dx) offsets) and its modelled cost:
    ``((rest, (sub, w)), cost)`` meaning K = (sub ⊕ {0, w}) ∪ rest, or ``((K, None), |K|)``.
    Cached per kernel (~2 ms each; a 0.3 m frame uses ~16 kernels)."""
    return _plan_search(points, {})


def _plan_search(
    points: tuple[tuple[int, int], ...], memo: dict[tuple[tuple[int, int], ...], tuple[_Plan, int]]
) -> tuple[_Plan, int]:
    """:func:`_plan`'s search, greedy: at each level the shift of the best score |A| + 2|R|
    (trying the second best as well gave the same costs on the chain's kernels at 3× the
    search time); ``memo``: the sub-kernels already planned."""
    if points in memo:
        return memo[points]
    P = np.asarray(points, dtype=np.int64).reshape(-1, 2)
    n = len(P)
    base: tuple[_Plan, int] = ((points, None), n)
    if n <= 3:
        memo[points] = base
        return base
    lo = P.min(axis=0)
    span = P.max(axis=0) - lo + 1
    grid = np.zeros(3 * span, dtype=bool)  # K on a grid with a margin of one span each side
    grid[tuple((P - lo + span).T)] = True
    # candidate shifts: from the first and to the last point (a line's halves are among them)
    # and the unit steps (a disk's rows and columns)
    steps = np.array([[0, 1], [1, 0], [1, 1], [1, -1]], dtype=np.int64)
    W = np.unique(np.vstack([P - P[0], P[-1] - P, steps, -steps]), axis=0)
    W = W[(W != 0).any(axis=1)]

    def member(Q: NDArray[np.int64]) -> NDArray[np.bool_]:
        """K ∋ Q for points Q (..., 2), all within one span of K's bounding box."""
        Q = Q - lo + span
        return np.asarray(grid[Q[..., 0], Q[..., 1]], dtype=bool)

    in_a = member(P[None] + W[:, None])  # (|W|, n): k + w ∈ K, i.e. k ∈ A
    in_3 = in_a & member(P[None] - W[:, None])  # k − w, k, k + w ∈ K
    n_a = in_a.sum(axis=1)
    n_r = n - 2 * n_a + in_3.sum(axis=1)  # |K \ (A ∪ (A + w))|
    score = n_a + 2 * n_r
    best = np.argsort(score, kind="stable")[:1]  # the best-scored shift (greedy)
    out = base
    for j in best:
        if n_a[j] == 0:
            continue
        a_pts = tuple(map(tuple, P[in_a[j]].tolist()))
        covered = {*a_pts, *map(tuple, (P[in_a[j]] + W[j]).tolist())}
        rest = tuple(k for k in points if k not in covered)
        sub, c_sub = _plan_search(a_pts, memo)
        cost = c_sub + _SHIFT_COST + (len(rest) + _SHIFT_COST if rest else 0)
        if cost < out[1]:
            out = ((rest, (sub, (int(W[j][0]), int(W[j][1])))), cost)
    memo[points] = out
    return out


def _chain(plan: _Plan) -> list[tuple[tuple[tuple[int, int], ...], tuple[int, int] | None]]:
    """The plan's levels from the innermost: (rest points, shift w or None)."""
    rest, tree = plan
    if tree is None:
        return [(rest, None)]
    sub, w = tree
    return [*_chain(sub), (rest, w)]


def _points_op(x: NDArray[np.uint8], pts: tuple[tuple[int, int], ...], dilate: bool) -> NDArray[np.uint8]:
    """OpenCV's erosion (or dilation) of ``x`` by the kernel of offsets ``pts`` (border: 1
    for erosion, 0 for dilation — OpenCV's defaults)."""
    if pts == ((0, 0),):
        return x
    k, anchor = _points_kernel(pts)
    return np.asarray((cv2.dilate if dilate else cv2.erode)(x, k, anchor=anchor), dtype=np.uint8)


@functools.lru_cache(maxsize=256)
def _points_kernel(pts: tuple[tuple[int, int], ...]) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """The kernel image (read-only) and anchor of the offsets ``pts`` for :func:`_points_op`,
    cached (a plan's levels recur on every call: ~0.1 ms of small numpy calls per opening)."""
    P = np.asarray(pts, dtype=np.int64).reshape(-1, 2)
    lo = np.minimum(P.min(axis=0), 0)  # the box holds the anchor (OpenCV's requirement)
    k = np.zeros(np.maximum(P.max(axis=0), 0) - lo + 1, dtype=np.uint8)
    k[tuple((P - lo).T)] = 1
    k.flags.writeable = False
    return k, (int(-lo[1]), int(-lo[0]))


def _run_plan(
    x: NDArray[np.uint8], plan: _Plan, dilate: bool, pad: tuple[int, int, int, int]
) -> NDArray[np.uint8]:
    """Erosion (or dilation) of the padded image ``x`` by the kernel that ``plan`` decomposes,
    on ``x``'s domain less ``pad`` = (top, bottom, left, right) pixels.

    Each level's shifted min/max is taken where both operands are known only, so its domain
    shrinks by the shift; the base erosions see the padded image, whose pad holds the border
    value, so every value kept is exact."""
    cmb = cv2.max if dilate else cv2.min
    y: NDArray[np.uint8] | None = None
    oy = ox = 0  # y's top-left corner on x
    for rest, w in _chain(plan):
        if w is not None and y is not None:
            dy, dx = w
            h, wd = y.shape
            y = np.asarray(
                cmb(
                    y[max(0, -dy) : h - max(0, dy), max(0, -dx) : wd - max(0, dx)],
                    y[max(0, dy) : h - max(0, -dy), max(0, dx) : wd - max(0, -dx)],
                ),
                dtype=np.uint8,
            )
            oy, ox = oy + max(0, -dy), ox + max(0, -dx)
        if rest:
            z = _points_op(x, rest, dilate)
            if y is None:
                y = z
            else:
                h, wd = y.shape
                y = np.asarray(cmb(y, z[oy : oy + h, ox : ox + wd]), dtype=np.uint8)
    assert y is not None
    top, bottom, left, right = pad
    return y[top - oy : x.shape[0] - bottom - oy, left - ox : x.shape[1] - right - ox]


def binary_morphology(mask: NDArray[np.uint8], op: int, kernel: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """``cv2.morphologyEx(mask, op, kernel)`` (op: ``cv2.MORPH_ERODE``, ``_DILATE``, ``_OPEN``
    or ``_CLOSE``; centred anchor, OpenCV's default borders) for a 0/1 ``(rows, cols)`` uint8
    mask: the same pixels, in fewer image passes for long lines and large disks.

    The kernel is decomposed once (cached) into shifts of halves plus a few single points
    (see ``_plan``); the mask is padded by the kernel's radius with the border value of each
    step (1 for erosion, 0 for dilation), so the shifted steps see OpenCV's borders.
    """
    if op not in (cv2.MORPH_ERODE, cv2.MORPH_DILATE, cv2.MORPH_OPEN, cv2.MORPH_CLOSE):
        raise ValidationError(f"binary_morphology supports erode, dilate, open and close, got op={op}")
    kernel = np.ascontiguousarray(kernel, dtype=np.uint8)
    if not kernel.any():
        raise ValidationError("binary_morphology needs a kernel with at least one non-zero element")
    x = np.asarray(mask, dtype=np.uint8)
    decomposed = _kernel_plan(kernel.shape, kernel.tobytes())
    if decomposed is None:  # short lines, small disks, little to gain: OpenCV's own passes
        return np.asarray(cv2.morphologyEx(x, op, kernel), dtype=np.uint8)
    plan, pad = decomposed
    steps = {
        cv2.MORPH_ERODE: (False,),
        cv2.MORPH_DILATE: (True,),
        cv2.MORPH_OPEN: (False, True),
        cv2.MORPH_CLOSE: (True, False),
    }[op]
    for dilate in steps:
        padded = np.asarray(
            cv2.copyMakeBorder(x, *pad, cv2.BORDER_CONSTANT, value=0 if dilate else 1), np.uint8
        )
        x = _run_plan(padded, plan, dilate, pad)
    return np.ascontiguousarray(x)


@functools.lru_cache(maxsize=64)
def _kernel_plan(shape: tuple[int, ...], data: bytes) -> tuple[_Plan, tuple[int, int, int, int]] | None:
    """:func:`binary_morphology`'s decomposition of the kernel image of ``shape`` and bytes
    ``data`` (0/1 uint8, centred anchor): its plan (:func:`_plan`) and the pad (top, bottom,
    left, right) that the shifts' shrinking domains need, or None where OpenCV's own passes are
    cheaper. Cached per kernel image: the kernels are made afresh per call (``disk``,
    ``line_kernel``), and listing a long line's points costs ~0.1 ms (0.3 m frame: ~1.5 ms)."""
    kernel = np.frombuffer(data, dtype=np.uint8).reshape(shape)
    kh, kw = kernel.shape
    ay, ax = kh // 2, kw // 2
    pts = tuple((int(r) - ay, int(c) - ax) for r, c in zip(*np.nonzero(kernel), strict=True))
    if len(pts) < _MIN_POINTS:  # short lines and small disks: OpenCV's own passes are cheaper
        return None
    plan, cost = _plan(pts)
    if plan[1] is None or cost > 0.75 * len(pts):  # little to gain
        return None
    ws = np.asarray([w for _, w in _chain(plan) if w is not None], dtype=np.int64).reshape(-1, 2)
    pad = (
        int(np.maximum(-ws[:, 0], 0).sum()),
        int(np.maximum(ws[:, 0], 0).sum()),
        int(np.maximum(-ws[:, 1], 0).sum()),
        int(np.maximum(ws[:, 1], 0).sum()),
    )
    return plan, pad


def linear_support(
    mask: NDArray[np.bool_],
    gsd_m: float,
    *,
    length_m: float,
    width_m: float,
    min_along: float,
    max_across: float,
    n_angles: int = 12,
    cell_m: float = 1.0,
    grow_min_along: float | None = None,
) -> NDArray[np.bool_]:
    """The kept pixels of :func:`linear_support_with_seeds` (same parameters), ``(rows, cols)``
    bool, a subset of ``mask``."""
    return linear_support_with_seeds(
        mask,
        gsd_m,
        length_m=length_m,
        width_m=width_m,
        min_along=min_along,
        max_across=max_across,
        n_angles=n_angles,
        cell_m=cell_m,
        grow_min_along=grow_min_along,
    )[0]


def linear_support_with_seeds(
    mask: NDArray[np.bool_],
    gsd_m: float,
    *,
    length_m: float,
    width_m: float,
    min_along: float,
    max_across: float,
    n_angles: int = 12,
    cell_m: float = 1.0,
    grow_min_along: float | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Pixels of ``mask`` that lie on a long, narrow run of the mask: a road, not a blob.

    For each of ``n_angles`` directions, the fraction of mask pixels along a line of
    ``length_m`` centred on a pixel ("along") and along the perpendicular line of ``width_m``
    ("across") are box-filtered; a pixel is kept when, in some direction, along ≥ ``min_along``
    and across ≤ ``max_across``. Unlike an opening (which needs *every* pixel of the line), a
    few gaps (cars, shadows, lane paint) are tolerated, and unlike component filtering a tree
    clump fused to a road is cut off the road rather than keeping (or dropping) both.

    The fractions are computed on a grid of ``cell_m`` (or the image's own pixels when coarser)
    — the support is a coarse measure — and the result is refined back to the mask's pixels.
    Without hysteresis, and when the cells under mask pixels are few (at most 15 % of the
    grid), the sums are taken at those cells only (integral images, the same integers and
    float32 tests): the same result at about 60 % of the cost on a rural 1024 × 768 frame.

    With ``grow_min_along`` (< ``min_along``), hysteresis: cells whose along fraction reaches
    only ``grow_min_along`` (same across test) are kept too when their 8-connected group of
    such cells holds a cell of full support. A street whose pavement is broken more often
    (tree crowns, cars, a grey tone half inside the road class) then continues the run it
    belongs to, while an isolated weakly supported patch (a garden path, a lot's edge) is
    still dropped.

    Parameters
    ----------
    mask : (rows, cols) ndarray of bool
    gsd_m : float
        Metres per pixel of ``mask``.
    length_m, width_m : float
        Lengths of the along and across lines, metres.
    min_along, max_across : float
        Fractions in [0, 1].
    grow_min_along : float, optional
        Weaker along fraction for the hysteresis (in [0, ``min_along``]); None: no hysteresis.

    Returns
    -------
    kept, strong : (rows, cols) ndarray of bool
        The supported pixels, a subset of ``mask``, and those of full support (the hysteresis
        seeds; ``strong is kept`` without ``grow_min_along``).
    """
    if not (0.0 <= min_along <= 1.0 and 0.0 <= max_across <= 1.0):
        raise ValidationError(f"min_along and max_across must be in [0, 1], got {min_along}, {max_across}")
    if grow_min_along is not None and not 0.0 <= grow_min_along <= min_along:
        raise ValidationError(f"grow_min_along must be in [0, min_along={min_along}], got {grow_min_along}")
    rows, cols = mask.shape
    step = max(cell_m, gsd_m)
    w, h = max(8, round(cols * gsd_m / step)), max(8, round(rows * gsd_m / step))
    # fractions as 8-bit (1/255 steps): the box sums of 8-bit images into 16 bits are about
    # twice as fast as float32 ones; the thresholds below compare sums, not ratios
    same = (w, h) == (cols, rows)  # the grid is the mask's pixels (OpenCV's resize: a copy)
    if same:
        f8 = np.asarray(mask, dtype=bool).view(np.uint8) * np.uint8(255)
    else:
        f = cv2.resize(mask.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
        f8 = np.asarray(np.rint(f * 255.0), dtype=np.uint8)
    la = max(3, int(round(length_m / step)) | 1)
    lc = max(3, int(round(width_m / step)) | 1)
    # Line averages at angle θ are box filters in an image rotated by θ (O(1) per pixel, where
    # filter2D with a rotated line kernel costs a DFT per direction); θ and θ + 90° share one
    # rotation. Fractions are of the in-image cells only (sums of the mask over sums of ones
    # warped alike), so roads keep their support where they leave the image. Each rotation
    # works on the bounding box of the rotated image only, with zero borders.
    keep = np.zeros((h, w), dtype=bool)
    weak = np.zeros((h, w), dtype=bool) if grow_min_along is not None else None
    d = int(np.ceil(np.hypot(w, h))) + 2
    # Without hysteresis only the cells under mask pixels decide anything (kept = up(keep) &
    # mask): when they are few, the sums are evaluated at those cells only — the mask's from an
    # integral image of its rotation (4 look-ups per box), the in-image weights' from their
    # cached box sums at every cell (one look-up, _rotated_ones_sums: the support 26 → 16 ms
    # CPU on the benchmark crop) — instead of box-filtering every canvas pixel: the same
    # integer sums and float32 tests, so the same result.
    needed = _needed_cells(mask, (h, w)) if weak is None else None
    if needed is not None and needed.size > _SPARSE_MAX_FRACTION * h * w:
        needed = None
    for i in range((n_angles + 1) // 2):
        theta = 180.0 * i / n_angles
        c, s_ = abs(math.cos(math.radians(theta))), abs(math.sin(math.radians(theta)))
        dw, dh = int(math.ceil(w * c + h * s_)) + 4, int(math.ceil(w * s_ + h * c)) + 4
        # the same parity as the square canvas of the diagonal keeps the sub-pixel phase of the
        # rotated grid (and so the interpolated values) independent of the image's aspect ratio
        dw, dh = dw + (d - dw) % 2, dh + (d - dh) % 2
        m = _rotation(h, w, theta, dw, dh)
        rf = np.asarray(
            cv2.warpAffine(f8, m, (dw, dh), flags=cv2.INTER_LINEAR, borderValue=0), dtype=np.uint8
        )
        rn = _rotated_ones(h, w, theta, dw, dh)
        if needed is not None:
            # a kept cell stays kept (an OR over angles); the cells through a flat view
            # (ndarray.flat's indexing is 6× slower: ~7 → 1 ms on the benchmark crop)
            keep_flat = keep.reshape(-1)
            needed = needed[~keep_flat[needed]]
            keep_flat[needed] |= _support_at(
                rf,
                rn,
                np.asarray(m, dtype=np.float64),
                (h, w),
                needed,
                (la, lc),
                min_along=min_along,
                max_across=max_across,
                sources=_rotated_sources(h, w, theta, dw, dh),
                ones_sums=_rotated_ones_sums(h, w, theta, dw, dh, (la, lc)),
            )
            continue
        rk = np.zeros((dh, dw), dtype=bool)
        rw = np.zeros((dh, dw), dtype=bool) if weak is not None else None
        for a, c_ in (((la, 1), (1, lc)), ((1, la), (lc, 1))):  # along x / across y, then swapped
            # along ≥ min_along ⇔ Σf − min_along Σ1 ≥ 0 (and some in-image cell: the 1e-3);
            # across ≤ max_across ⇔ Σf − max_across Σ1 ≤ 0 (sums and difference in OpenCV)
            # (the in-image weights' sums depend on the grid, angle and box only: cached)
            sf, sn = _sums(rf, rn, c_, _rotated_ones_box(h, w, theta, dw, dh, c_))
            narrow = _weighted(sf, sn, max_across) <= 0.0
            sf, sn = _sums(rf, rn, a, _rotated_ones_box(h, w, theta, dw, dh, a))
            rk |= (_weighted(sf, sn, min_along) >= 1e-3) & narrow
            if rw is not None and grow_min_along is not None:
                rw |= (_weighted(sf, sn, grow_min_along) >= 1e-3) & narrow
        # full and weak support back in one warp, as bits 0 and 1 of one 8-bit image
        code = rk.view(np.uint8) if rw is None else rk.view(np.uint8) | (rw.view(np.uint8) << 1)
        back = np.asarray(
            cv2.warpAffine(code, m, (w, h), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP, borderValue=0),
            dtype=np.uint8,
        )
        keep |= (back & 1).astype(bool)
        if weak is not None:
            weak |= back > 1
    strong = keep
    if weak is not None and keep.any():
        # hysteresis: the weakly supported groups of cells that hold a fully supported cell
        n, lab = cv2.connectedComponents((weak | keep).view(np.uint8), connectivity=8)
        hit = np.zeros(n, dtype=bool)
        hit[lab[keep]] = True
        hit[0] = False
        keep = hit[lab]

    def up(x: NDArray[np.bool_]) -> NDArray[np.bool_]:
        if same:
            return x
        return np.asarray(
            cv2.resize(x.view(np.uint8), (cols, rows), interpolation=cv2.INTER_NEAREST).view(bool)
        )

    kept = up(keep) & mask
    return kept, (up(strong) & mask if weak is not None else kept)


def _rotation(h: int, w: int, theta: float, dw: int, dh: int) -> NDArray[np.float64]:
    """The 2 × 3 affine of :func:`linear_support_with_seeds`' rotation by ``theta`` degrees of
    an ``(h, w)`` grid onto the centre of a ``(dh, dw)`` canvas."""
    m = np.asarray(cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), theta, 1.0), dtype=np.float64)
    m[:, 2] += ((dw - w) / 2, (dh - h) / 2)
    return m


@functools.lru_cache(maxsize=16)
def _rotated_ones(h: int, w: int, theta: float, dw: int, dh: int) -> NDArray[np.uint8]:
    """An ``(h, w)`` grid of 255 rotated like the mask (:func:`_rotation`, bilinear, zero
    border), ``(dh, dw)`` uint8, read-only: the in-image weights of the support's fractions.

    They depend on the grid's size and the angle only, so frames of one size (a camera's
    frames, a mosaic's tiles) share them: cached (1.6 MB per angle for a 1024 × 768 grid; 16
    entries hold the 6 angles of two or three frame sizes), which saves a sixth of the
    support's cost per frame.
    """
    ones = np.full((h, w), 255, np.uint8)
    m = _rotation(h, w, theta, dw, dh)
    out = np.asarray(cv2.warpAffine(ones, m, (dw, dh), flags=cv2.INTER_LINEAR, borderValue=0), dtype=np.uint8)
    out.flags.writeable = False
    return out


def _source_pixels(
    m: NDArray[np.float64], grid: tuple[int, int], canvas: tuple[int, int]
) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
    """Row and column, on a rotation's ``canvas`` (dh, dw), of the pixel each cell of ``grid``
    (h, w) reads when the canvas is warped back by ``m`` with nearest-neighbour sampling, as
    flat ``(h · w,)`` uint16 arrays (65535: outside the canvas). Index images warped by
    OpenCV itself, so the rounding is the dense path's."""
    (h, w), (dh, dw) = grid, canvas
    flags = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    # The indices are warped as their two bytes, single-channel 8-bit images like the dense
    # path's code image: OpenCV's nearest-neighbour warps of 8-bit and 16-bit images can round
    # a coordinate differently (seen with OpenCV 5.1 on an AVX-512 machine: other SIMD kernels
    # per depth), so 16-bit index images would not always read the pixel the dense path reads.
    out: list[NDArray[np.uint16]] = []
    for idx in (
        np.repeat(np.arange(dh, dtype=np.uint16)[:, None], dw, axis=1),
        np.repeat(np.arange(dw, dtype=np.uint16)[None, :], dh, axis=0),
    ):
        lo, hi = (
            np.asarray(cv2.warpAffine(b, m, (w, h), flags=flags, borderValue=255), dtype=np.uint8)
            for b in ((idx & 0xFF).astype(np.uint8), (idx >> 8).astype(np.uint8))
        )
        # 0xFFFF outside the canvas (canvas sides < 65535, so no index has both bytes 255)
        out.append(np.asarray((hi.astype(np.uint16) << 8) | lo, dtype=np.uint16).reshape(-1))
    return out[0], out[1]


@functools.lru_cache(maxsize=12)
def _rotated_sources(
    h: int, w: int, theta: float, dw: int, dh: int
) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
    """:func:`_source_pixels` of the rotation :func:`_rotation`, read-only and cached like
    :func:`_rotated_ones` (3 MB per angle for a 1024 × 768 grid; 12 entries: two frame sizes)."""
    r, c = _source_pixels(_rotation(h, w, theta, dw, dh), (h, w), (dh, dw))
    r.flags.writeable = False
    c.flags.writeable = False
    return r, c


#: The sparse evaluation of the support runs when the cells to decide are at most this fraction
#: of the grid (measured on the 1024 × 768 benchmark crop: ~7 % of cells, 3× cheaper; the
#: integral images and look-ups cost about the dense box filters at ~30 %).
_SPARSE_MAX_FRACTION = 0.15


def _needed_cells(mask: NDArray[np.bool_], grid: tuple[int, int]) -> NDArray[np.int64]:
    """Flat indices of the support-grid cells (of shape ``grid`` = (h, w)) that the mask's
    pixels read when the grid is resized back to the mask with nearest-neighbour sampling."""
    h, w = grid
    if mask.shape == grid:
        return np.flatnonzero(mask)
    rows, cols = mask.shape
    # the cell each pixel samples, from OpenCV itself (an index image resized alike: the same
    # rounding); two 16-bit images, as float32 would round indices beyond 2**24
    r_of = cv2.resize(
        np.repeat(np.arange(h, dtype=np.uint16)[:, None], w, axis=1),
        (cols, rows),
        interpolation=cv2.INTER_NEAREST,
    )
    c_of = cv2.resize(
        np.repeat(np.arange(w, dtype=np.uint16)[None, :], h, axis=0),
        (cols, rows),
        interpolation=cv2.INTER_NEAREST,
    )
    return np.unique(r_of[mask].astype(np.int64) * w + c_of[mask])


def _support_at(
    rf: NDArray[np.uint8],
    rn: NDArray[np.uint8],
    m: NDArray[np.float64],
    grid: tuple[int, int],
    cells: NDArray[np.int64],
    lengths: tuple[int, int],
    *,
    min_along: float,
    max_across: float,
    sources: tuple[NDArray[np.uint16], NDArray[np.uint16]] | None = None,
    ones_sums: tuple[NDArray[np.uint16], ...] | None = None,
) -> NDArray[np.bool_]:
    """Full support, at the grid ``cells`` (flat indices into ``grid`` = (h, w)), of one rotation
    ``m`` (rotated mask and ones ``rf``, ``rn``, 8-bit, on the rotation's canvas): what the dense
    path's box filters, tests and nearest-neighbour warp back give at those cells.

    The rotated pixel each cell reads is found by warping index images back with the very warp
    the dense path uses (so the rounding is OpenCV's); the box sums ``Σ rf`` over boxes of
    ``lengths`` = (along, across) pixels, zero outside, come from an integral image; the tests
    are the float32 arithmetic of ``cv2.addWeighted``. ``sources`` are those pixels for every
    grid cell (:func:`_source_pixels` of ``m``; computed when not given), ``ones_sums`` the box
    sums ``Σ rn`` at every grid cell's source pixel (:func:`_ones_sums`; computed when not
    given): they depend on the grid, the angle and the box sizes only.
    """
    dh, dw = rf.shape
    r_all, c_all = _source_pixels(m, grid, (dh, dw)) if sources is None else sources
    r_src, c_src = r_all[cells], c_all[cells]
    big = np.iinfo(np.uint16).max
    inside = (r_src != big) & (c_src != big)
    out = np.zeros(cells.size, dtype=bool)
    if not inside.any():
        return out
    r, c = r_src[inside].astype(np.int64), c_src[inside].astype(np.int64)
    at_cell = cells[inside]
    If = _integral(rf)
    Sn = _ones_sums(rn, (r_all, c_all), lengths) if ones_sums is None else ones_sums
    stride = dw + 1
    r *= stride  # each point's row offset into the flat integral image, once

    def box(kx: int, ky: int, at: NDArray[np.int64]) -> NDArray[np.float32]:
        """Σ rf over a kx × ky box centred on the points ``at`` (indices into r, c), as
        float32 (exact: integer sums below 2**24). The box is clipped to the canvas (a point
        lies on it, so a 1-wide side needs no clipping, a longer one one bound each)."""
        rr, cc_ = r[at], c[at]
        if ky == 1:
            r0, r1 = rr, rr + stride
        else:
            r0 = np.maximum(rr - (ky // 2) * stride, 0)
            r1 = np.minimum(rr + (ky // 2 + 1) * stride, dh * stride)
        if kx == 1:
            c0, c1 = cc_, cc_ + 1
        else:
            c0, c1 = np.maximum(cc_ - kx // 2, 0), np.minimum(cc_ + kx // 2 + 1, dw)
        return (If.take(r1 + c1) - If.take(r0 + c1) - If.take(r1 + c0) + If.take(r0 + c0)).astype(np.float32)

    la, lc = lengths
    f_along, f_across = np.float32(min_along), np.float32(max_across)
    hit = np.zeros(r.size, dtype=bool)
    boxes = (((la, 1), (1, lc)), ((1, la), (lc, 1)))  # as the dense path
    for b, (along, across) in enumerate(boxes):
        # only points not yet kept, and the across test only where the along test passes
        at = np.flatnonzero(~hit)
        sf, sn = box(*along, at), Sn[2 * b].take(at_cell[at]).astype(np.float32)
        at = at[sf - f_along * sn >= 1e-3]
        sf, sn = box(*across, at), Sn[2 * b + 1].take(at_cell[at]).astype(np.float32)
        hit[at[sf - f_across * sn <= 0.0]] = True
    out[inside] = hit
    return out


def _integral(x: NDArray[np.uint8]) -> NDArray[np.int32 | np.float64]:
    """The flat ``((rows + 1) · (cols + 1),)`` integral image of an 8-bit image: int32 while its
    sums fit, float64 (exact to 2**53) beyond."""
    depth = cv2.CV_32S if 255 * x.shape[0] * x.shape[1] < 2**31 else cv2.CV_64F
    out = np.asarray(cv2.integral(x, sdepth=depth)).reshape(-1)
    return out.astype(np.int32 if depth == cv2.CV_32S else np.float64, copy=False)


def _ones_sums(
    rn: NDArray[np.uint8], sources: tuple[NDArray[np.uint16], NDArray[np.uint16]], lengths: tuple[int, int]
) -> tuple[NDArray[np.uint16], ...]:
    """Box sums of the rotated ones ``rn`` (``(dh, dw)`` uint8) at the source pixel of every
    grid cell (``sources``, :func:`_source_pixels`), for the boxes :func:`_support_at` tests in
    its order — along x, across y, along y, across x, of ``lengths`` = (along, across) pixels —
    as four flat ``(h · w,)`` uint16 arrays (0 where a cell's source is off the canvas).

    The dense path's box filters (16-bit, zero outside; the sums fit: 255 · length < 2**16),
    so the same integers as an integral image's four look-ups, at one look-up per cell."""
    la, lc = lengths
    r, c = sources
    big = np.iinfo(np.uint16).max
    on = (r != big) & (c != big)
    dw = rn.shape[1]
    # flat canvas indices (0 off the canvas, cleared below): one take per box
    at = np.where(on, r.astype(np.intp) * dw + c, 0)
    out = []
    for ksize in ((la, 1), (1, lc), (1, la), (lc, 1)):
        s = np.asarray(
            cv2.boxFilter(rn, cv2.CV_16U, ksize, normalize=False, borderType=cv2.BORDER_CONSTANT),
            dtype=np.uint16,
        )
        v = s.reshape(-1).take(at)
        if not on.all():
            v[~on] = 0
        out.append(v)
    return tuple(out)


@functools.lru_cache(maxsize=12)
def _rotated_ones_sums(
    h: int, w: int, theta: float, dw: int, dh: int, lengths: tuple[int, int]
) -> tuple[NDArray[np.uint16], ...]:
    """:func:`_ones_sums` of :func:`_rotated_ones` at :func:`_rotated_sources`, read-only and
    cached like them (4 × 1.6 MB per angle and box lengths for a 1024 × 768 grid; 12 entries:
    two frame sizes): the ones' half of the support's look-ups, which depends on no image."""
    out = _ones_sums(_rotated_ones(h, w, theta, dw, dh), _rotated_sources(h, w, theta, dw, dh), lengths)
    for v in out:
        v.flags.writeable = False
    return out


def _sums(
    f: NDArray[np.uint8],
    n: NDArray[np.uint8],
    ksize: tuple[int, int],
    n_sum: NDArray[np.uint16] | None = None,
) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
    """Box sums ``Σ f`` and ``Σ n`` over a box of ``ksize`` (zero outside), 16-bit; ``n_sum``:
    ``Σ n`` when already known (:func:`_rotated_ones_box`)."""

    def box(x: NDArray[np.uint8]) -> NDArray[np.uint16]:
        return np.asarray(
            cv2.boxFilter(x, cv2.CV_16U, ksize, normalize=False, borderType=cv2.BORDER_CONSTANT),
            dtype=np.uint16,
        )

    return box(f), (box(n) if n_sum is None else n_sum)


@functools.lru_cache(maxsize=24)
def _rotated_ones_box(
    h: int, w: int, theta: float, dw: int, dh: int, ksize: tuple[int, int]
) -> NDArray[np.uint16]:
    """The box sums of :func:`_rotated_ones` over a box of ``ksize`` (:func:`_sums`' second),
    ``(dh, dw)`` uint16, read-only: the dense support's in-image weights for each of its boxes,
    which depend on the grid's size, the angle and the box only, so cached like the weights: half
    of the dense support's box filters (0.3 m benchmark frame: 48 → 24 a frame). 24 entries,
    the 4 boxes of the 6 angles of one grid size: 0.6 MB each for that frame's 1 m grid (383 ×
    377 cells, 14 MB in all), 3.4 MB for a 1024 × 768 one (82 MB)."""
    out = _sums(_rotated_ones(h, w, theta, dw, dh), _rotated_ones(h, w, theta, dw, dh), ksize)[1]
    out.flags.writeable = False
    return out


def _weighted(sf: NDArray[np.uint16], sn: NDArray[np.uint16], frac: float) -> NDArray[np.float32]:
    """``sf − frac · sn``, float32 (in OpenCV)."""
    return np.asarray(cv2.addWeighted(sf, 1.0, sn, -frac, 0.0, dtype=cv2.CV_32F), dtype=np.float32)


def adaptive_threshold(membership: NDArray[np.floating], valid: NDArray[np.bool_]) -> float:
    """Otsu threshold of a membership map over the valid pixels (clamped to [0.3, 0.7])."""
    # (every pixel valid: the raster-order values without the boolean gather's copy)
    picked = membership.reshape(-1) if valid.all() else membership[valid]
    vals = np.clip(picked * 255.0, 0, 255).astype(np.uint8)
    if vals.size == 0:
        return 0.5
    t, _ = cv2.threshold(vals.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(np.clip(t / 255.0, 0.3, 0.7))


@dataclass(frozen=True)
class Context:
    """What kind of scene an image (or tile) shows, from its class fractions."""

    kind: str  # "urban", "rural", "water"
    fractions: dict[str, float]


def content_context(fractions: dict[str, float]) -> Context:
    """Decide whether a scene is water-dominated, urban or rural.

    - **water**: more than 40 % water;
    - **urban**: more than 25 % urban (buildings), or more than 30 % built-up (buildings and
      paved, road-like surfaces together: a residential grid whose roofs are partly classed as
      road) — roads are then wide and regular and false positives (roofs, car parks, drives,
      tree shadows) abound, so filtering is strict;
    - **rural**: otherwise — roads are sparse and narrow, so filtering keeps more.
    """
    if fractions.get("water", 0.0) > 0.4:
        return Context("water", fractions)
    urban, road = fractions.get("urban", 0.0), fractions.get("road", 0.0)
    if urban > 0.25 or urban + road > 0.3:
        return Context("urban", fractions)
    return Context("rural", fractions)


@dataclass(frozen=True)
class RoadMaskParams:
    """Road-mask filtering parameters (metres), chosen per :class:`Context`."""

    close_m: float = 1.5  # closing radius: bridges cars and lane markings
    line_m: float = 22.0  # directional-opening length: the shortest straight road run kept
    min_area_m2: float = 150.0  # smaller components are dropped
    min_elongation: float = 3.0  # major/minor ellipse axis ratio of a road-like component
    max_fill: float = 0.55  # component area / bounding-box area for non-elongated, large ones
    max_width_m: float = 30.0  # a component wider than this everywhere is not a road
    # linear support (see linear_support): a road pixel lies on a run of at least
    # support_min_along of support_length_m, across which at most support_max_across of
    # support_width_m is road
    support_length_m: float = 20.0
    support_width_m: float = 30.0
    support_min_along: float = 0.8
    support_max_across: float = 0.6
    # the support's grid (see linear_support's cell_m): at least support_cell_m metres and
    # support_cell_px pixels. Measured (benchmarks/bench_extract.py rows, seed-11 world at
    # 1 m): 2 px makes the support 4× cheaper (~140 → ~35 ms on 1024 × 768) and raises
    # Wiedemann quality (0.33 → 0.36, 0.40 → 0.41) but breaks the network up (APLS 0.29 →
    # 0.13 on epoch 1, more, shorter centrelines), so the default stays at the image's pixels
    support_cell_m: float = 1.0
    support_cell_px: float = 1.0
    # hysteresis of the support (linear_support's grow_min_along): a run whose along fraction
    # reaches only support_min_along − support_grow_slack is kept where it continues a run of
    # full support, and a final component is kept only when it holds at least min_area_m2 of
    # full support (weak growth alone never makes a road); 0 = no hysteresis. Measured
    # (benchmarks/bench_extract.py), SpaceNet Vegas (urban): slack 0 / 0.05 / 0.1 / 0.15 / 0.2
    # → quality 0.51 / 0.54 / 0.57 / 0.50 / 0.47 (from 0.15 garden paths fused to the street
    # come in), so urban scenes use 0.1. Rural scenes (the urban parameters' 0.9 is already
    # 0.8 there) gain nothing measurable with 0.1 (seed-11 world, quality 0.332 → 0.333 and
    # 0.405 → 0.405) and lose a registration fix of 15 on the seed-7 world, so they keep 0
    support_grow_slack: float = 0.0
    # soft component decisions (issue 4, opt-in): the shape tests (area, elongation or fill,
    # width) and the hysteresis' strong-area test keep a component whose worst criterion
    # clears its threshold by a factor (1 + component_margin), drop one that misses it by
    # that factor, and decide the components in between by their neighbours: kept when
    # within component_near_m of a surely kept one. 0 = the hard thresholds (bitwise the
    # chain before). See docs/extraction.md, "Stability under a 1-level radiometric change"
    component_margin: float = 0.0
    component_near_m: float = 6.0

    def __post_init__(self) -> None:
        # a NaN or negative value would silently switch a test off (e.g. margin NaN > 0 is
        # False: the hard rule), so every field is checked once here
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValidationError(f"RoadMaskParams.{f.name} must be a finite number ≥ 0, got {v!r}")
        for name in ("max_fill", "support_min_along", "support_max_across", "support_grow_slack"):
            if getattr(self, name) > 1:
                raise ValidationError(
                    f"RoadMaskParams.{name} is a fraction in [0, 1], got {getattr(self, name)!r}"
                )

    @staticmethod
    def for_context(ctx: Context) -> RoadMaskParams:
        if ctx.kind == "urban":
            return RoadMaskParams(
                line_m=28.0,
                min_area_m2=250.0,
                min_elongation=3.5,
                support_length_m=30.0,
                support_width_m=40.0,
                support_min_along=0.9,
                support_max_across=0.5,
                support_grow_slack=0.1,
            )
        if ctx.kind == "water":
            return RoadMaskParams(line_m=25.0, min_area_m2=200.0, min_elongation=4.0)
        return RoadMaskParams(line_m=18.0, min_area_m2=100.0, min_elongation=2.5)


def filter_components(mask: NDArray[np.bool_], gsd_m: float, params: RoadMaskParams) -> NDArray[np.bool_]:
    """Keep road-like connected components (8-connectivity) by their bounding ellipse.

    A component is kept when its area is at least ``min_area_m2`` and it is elongated (ellipse
    axis ratio ≥ ``min_elongation``) or, for networks that branch (a grid, a junction), when
    it fills little of its bounding box (``area / bbox ≤ max_fill``); a component whose mean
    width (area / centreline length) exceeds ``max_width_m`` is dropped.
    """
    return filter_components_with_skeleton(mask, gsd_m, params)[0]


def filter_components_with_skeleton(
    mask: NDArray[np.bool_], gsd_m: float, params: RoadMaskParams
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """:func:`filter_components`, and the skeleton of the kept components.

    The filter thins the components to measure widths; thinning looks at 3 × 3
    neighbourhoods only, and separate 8-connected components never share one, so the
    skeleton of the kept components is that of the whole mask restricted to them — the road
    graph need not thin the mask again.
    """
    kept, skel, _ = _filter_components(mask, gsd_m, params)
    return kept, skel


def components_with_stats(
    mask: NDArray[np.bool_ | np.uint8],
) -> tuple[int, NDArray[np.int32], NDArray[np.int32]]:
    """8-connected components of a ``(rows, cols)`` mask (non-zero = set): their number
    (with the background, label 0), the int32 label image and OpenCV's ``(n, 5)`` stats
    (x, y, width, height, area; pixels).

    ``cv2.connectedComponentsWithStats(mask, connectivity=8)`` without its centroids, by
    Grana's block-based algorithm (``cv2.CCL_GRANA``) instead of the default's Spaghetti:
    the same labels and stats (``tests/imagery/test_components.py``) in a third of the time
    on the chain's masks (a 1276 × 1256 road mask at 0.3 m: 10.9 → 3.9 ms, one thread).
    """
    m = np.asarray(mask)
    m8 = np.ascontiguousarray(m.view(np.uint8) if m.dtype == bool else np.asarray(m != 0, dtype=np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(m8, 8, cv2.CV_32S, cv2.CCL_GRANA)
    return int(n), np.asarray(lab, dtype=np.int32), np.asarray(stats, dtype=np.int32)


@dataclass(frozen=True, eq=False)
class _Components:
    """The 8-connected components of a mask (OpenCV's labels and stats) and those kept."""

    labels: NDArray[np.int32]
    stats: NDArray[np.int32]
    kept: NDArray[np.int64]  # labels of the kept components


def _union(comps: _Components, ids: NDArray[np.int64], shape: tuple[int, int]) -> NDArray[np.bool_]:
    """The pixels of the components ``ids``: few of them, each label compared on its bounding
    box only (a label lookup over the whole image costs 3–6 ms on these frames)."""
    if ids.size > 16:
        lut = np.zeros(comps.stats.shape[0], dtype=bool)
        lut[ids] = True
        return np.asarray(lut[comps.labels], dtype=bool)
    out = np.zeros(shape, dtype=bool)
    for i in ids:
        x, y, w, h = (int(v) for v in comps.stats[i, :4])
        sl = (slice(y, y + h), slice(x, x + w))
        out[sl] |= comps.labels[sl] == i
    return out


def soft_keep(
    labels: NDArray[np.int32],
    stats: NDArray[np.int32],
    score: NDArray[np.float64],
    margin: float,
    near_px: int,
    candidates: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    """Keep/drop decision per component with a margin (hysteresis), decided by neighbours
    in between.

    Parameters
    ----------
    labels : (rows, cols) ndarray of int32
        8-connected component labels (0 = background), OpenCV's.
    stats : (n, 5) ndarray of int32
        OpenCV's component stats (bounding boxes x, y, w, h and area, pixels).
    score : (n,) ndarray of float64
        Log margin of each component's worst criterion over its threshold (dimensionless):
        ≥ 0 passes the hard rule.
    margin : float
        Relative margin m ≥ 0: surely kept when ``score ≥ log(1 + m)``, surely dropped when
        ``score < −log(1 + m)``; m = 0 is the hard rule ``score ≥ 0``.
    near_px : int
        A component in between is kept when one of its pixels lies within ``near_px`` pixels
        (a disk) of a surely kept component.
    candidates : (n,) ndarray of bool, optional
        Components eligible at all (others are dropped); label 0 never is.

    Returns
    -------
    (n,) ndarray of bool
        The kept components.
    """
    if margin < 0 or near_px < 0:
        raise ValidationError(f"soft_keep needs margin ≥ 0 and near_px ≥ 0, got {margin}, {near_px}")
    ok = np.ones(score.shape, dtype=bool) if candidates is None else candidates.copy()
    ok[0] = False
    if margin == 0:
        return ok & (score >= 0.0)
    t = math.log1p(margin)
    sure = ok & (score >= t)
    between = ok & ~sure & (score >= -t)
    if not between.any() or not sure.any():
        return sure
    comps = _Components(labels, stats, np.flatnonzero(sure))
    sure_px = _union(comps, comps.kept, (labels.shape[0], labels.shape[1]))
    near = binary_morphology(sure_px.view(np.uint8), cv2.MORPH_DILATE, disk(float(near_px), 1.0))
    touched = np.bincount(labels[near.astype(bool) & ~sure_px], minlength=score.size) > 0
    return sure | (between & touched)


def _log_ratio(num: float | NDArray[np.float64], den: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """``log(num / den)``, −inf where ``num`` is 0 (no division warnings)."""
    with np.errstate(divide="ignore"):
        return np.asarray(np.log(np.maximum(num, 0.0)) - np.log(den), dtype=np.float64)


def _filter_components(
    mask: NDArray[np.bool_], gsd_m: float, params: RoadMaskParams
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], _Components | None]:
    """:func:`filter_components_with_skeleton`, and the components (None when the mask is
    empty): the kept mask's components are the kept ones, so later steps need not label it
    again."""
    # Components and their bounding boxes from OpenCV, second moments from pixel sums per
    # component (bincount): the ellipse axes of skimage's regionprops (4 √λ of the inertia
    # tensor's eigenvalues) without its per-region Python loop.
    n, lab, stats = components_with_stats(mask)
    if n <= 1:
        return np.zeros_like(mask, dtype=bool), np.zeros_like(mask, dtype=bool), None
    # the mask's pixels in raster order (np.nonzero's), from flat indices: a tenth of the
    # cost of np.nonzero on a 2-D array
    flat = np.flatnonzero(mask)
    ri, ci = np.divmod(flat, mask.shape[1])
    lr = lab.reshape(-1)[flat]
    rr, cc = ri.astype(np.float64), ci.astype(np.float64)
    cnt = stats[:, cv2.CC_STAT_AREA].astype(np.float64)
    inv = 1.0 / np.maximum(cnt, 1.0)

    def total(w: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.bincount(lr, weights=w, minlength=n), dtype=np.float64)

    sr, sc = total(rr), total(cc)
    mu_rr = (total(rr * rr) - sr * sr * inv) * inv
    mu_cc = (total(cc * cc) - sc * sc * inv) * inv
    mu_rc = (total(rr * cc) - sr * sc * inv) * inv
    half, rad = 0.5 * (mu_rr + mu_cc), np.sqrt((0.5 * (mu_rr - mu_cc)) ** 2 + mu_rc**2)
    major = np.maximum(4.0 * np.sqrt(np.maximum(half + rad, 0.0)), 1e-6)
    minor = np.maximum(4.0 * np.sqrt(np.maximum(half - rad, 0.0)), 1e-6)
    area_m2 = cnt * gsd_m**2
    bbox_area = stats[:, cv2.CC_STAT_WIDTH] * stats[:, cv2.CC_STAT_HEIGHT]
    fill = cnt / np.maximum(bbox_area, 1)
    soft = params.component_margin > 0
    if soft:
        # the hard tests as log margins: score ≥ 0 ⇔ the hard rule passes
        shape_score = np.minimum(
            _log_ratio(area_m2, params.min_area_m2),
            np.maximum(_log_ratio(major / minor, params.min_elongation), _log_ratio(params.max_fill, fill)),
        )
        keep = shape_score >= -math.log1p(params.component_margin)  # candidates: not surely dropped
    else:
        keep = (area_m2 >= params.min_area_m2) & (
            (major / minor >= params.min_elongation) | (fill <= params.max_fill)
        )
    keep[0] = False
    # Mean width = area / centreline length (skeleton pixels of the component): right for
    # branching networks too, where the ellipse's major axis is far shorter than the roads.
    # Only the components that pass the other tests need it, and thinning looks at 3 × 3
    # neighbourhoods only (separate 8-connected components never share one), so each is
    # thinned alone on its bounding box: the same skeleton pixels as thinning the whole mask,
    # without the iterations over the rest of the image (0.3 m frames: 64 → ~25 ms).
    skel = np.zeros_like(mask, dtype=bool)
    for i in np.flatnonzero(keep):
        x, y, w, h = (int(v) for v in stats[i, :4])
        sl = (slice(y, y + h), slice(x, x + w))
        piece = skeletonize(np.pad(lab[sl] == i, 1))[1:-1, 1:-1]
        skel[sl] |= piece
    skel_len = np.bincount(lab[skel], minlength=n) * gsd_m
    width_m = area_m2 / np.maximum(skel_len, gsd_m)
    if soft:
        score = np.minimum(shape_score, _log_ratio(params.max_width_m, width_m))
        near_px = int(round(params.component_near_m / gsd_m))
        keep = soft_keep(
            np.asarray(lab, np.int32),
            np.asarray(stats, np.int32),
            score,
            params.component_margin,
            near_px,
            candidates=keep,
        )
    else:
        keep &= width_m <= params.max_width_m
    comps = _Components(np.asarray(lab, np.int32), np.asarray(stats, np.int32), np.flatnonzero(keep))
    kept = _union(comps, comps.kept, mask.shape)
    return kept, skel & kept, comps
