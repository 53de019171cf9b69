"""Line features (road centrelines, shorelines, vegetation edges): coarse chamfer search and
fine robust alignment against the DB lines (pure functions, metres in the DB's projected CRS).

The DB stays vectors only: its lines are rasterised on demand around the prior into a distance
map (``cv2.distanceTransform``), which is what the frame's line evidence is aligned to — a
chamfer match, robust to missing and extra lines on either side.

- :func:`search_lines` (coarse): every yaw step within the prior's yaw uncertainty and every
  translation within its position uncertainty at once, as a template correlation
  (``cv2.matchTemplate``, FFT-based) of the frame's line samples against the DB's proximity map
  ``exp(-d² / 2s²)``; returns the best hypothesis and how distinct it is from the best one
  elsewhere (a self-similar grid gives several equal peaks and is refused upstream).
- :func:`line_evidence` (arbitration): how well a fitted motion explains the evidence in both
  directions — frame samples → DB lines *and* DB lines inside the moved footprint → frame lines,
  so that a shift which leaves DB roads in view without frame evidence is penalised.
- :func:`refine_lines` (fine): Levenberg–Marquardt with a Cauchy loss on the
  distance-map values at the moved samples, over (rotation, translation); the covariance comes
  from the Jacobian, and a degenerate geometry (all lines parallel) shows as one large axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np
import shapely
import shapely.affinity
from numpy.typing import NDArray
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

from tan_gis._errors import ValidationError
from tan_gis.matching.result import Rigid2D

__all__ = [
    "DistanceField",
    "DistanceMap",
    "LineEvidence",
    "LineFit",
    "LineHypothesis",
    "distance_field",
    "distance_map",
    "line_evidence",
    "polish_lines",
    "refine_lines",
    "sample_lines",
    "search_lines",
]


def _present(geoms: Iterable[shapely.Geometry | None]) -> NDArray[np.object_]:
    """The geometries that are neither None nor empty, in order, ``(K,)`` of object: the
    filter ``[g for g in geoms if g is not None and not g.is_empty]`` as one vectorised test
    (a Python-level ``is_empty`` per DB geometry cost ~1 µs each, several times per frame)."""
    seq = geoms if isinstance(geoms, list | tuple) else list(geoms)
    arr = np.empty(len(seq), dtype=object)
    arr[:] = seq
    if len(arr) == 0:
        return arr
    return arr[~(shapely.is_missing(arr) | shapely.is_empty(arr))]


def sample_lines(geoms: Iterable[shapely.Geometry], step_m: float) -> NDArray[np.float64]:
    """Points every ``step_m`` metres along (multi)line or polygon-boundary geometries, ``(N, 2)``."""
    arr = _present(geoms)
    if len(arr) == 0:
        return np.empty((0, 2))
    dense = shapely.segmentize(arr, step_m)
    return np.asarray(shapely.get_coordinates(dense), dtype=float)


@dataclass(frozen=True)
class DistanceMap:
    """Distance (metres) to the nearest DB line on a north-up grid.

    ``dist[row, col]`` is at easting ``x0 + (col + 0.5) res``, northing ``y1 - (row + 0.5) res``
    (pixel (0, 0) the centre of the top-left cell).
    """

    dist: NDArray[np.float32]
    x0: float
    y1: float
    res: float

    def to_px(self, xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(col, row) of points ``(N, 2)``."""
        return (xy[:, 0] - self.x0) / self.res - 0.5, (self.y1 - xy[:, 1]) / self.res - 0.5

    def sample(self, xy: NDArray[np.float64], *, outside_m: float) -> NDArray[np.float64]:
        """Bilinear distance at points ``(N, 2)``; ``outside_m`` beyond the grid."""
        c, r = self.to_px(xy)
        return np.asarray(
            map_coordinates(self.dist, [r, c], order=1, mode="constant", cval=outside_m), dtype=float
        )


def distance_map(
    geoms: Iterable[shapely.Geometry],
    bounds: tuple[float, float, float, float],
    res: float,
    *,
    max_m: float = 50.0,
    precise: bool = True,
) -> DistanceMap:
    """Rasterise lines (and polygon boundaries) over ``bounds`` at ``res`` metres and take the
    distance transform, clipped at ``max_m`` (``precise=False``: OpenCV's 5 × 5 chamfer mask)."""
    if not res > 0:
        raise ValidationError(f"distance map resolution must be > 0 m, got {res}")
    x0, y0, x1, y1 = bounds
    cols, rows = max(int(np.ceil((x1 - x0) / res)), 1), max(int(np.ceil((y1 - y0) / res)), 1)
    if cols * rows > 60e6:
        raise ValidationError(f"distance map {cols} × {rows} at {res} m is too large; search a smaller area")
    canvas = np.full((rows, cols), 255, np.uint8)
    dm = DistanceMap(np.zeros((1, 1), np.float32), x0, y1, res)
    arr = _present(geoms)
    if len(arr):
        # polygons by their outlines; only what reaches the grid (drawing clips the rest anyway)
        poly = np.isin(shapely.get_type_id(arr), (3, 6))
        arr[poly] = shapely.boundary(arr[poly])
        arr = arr[shapely.intersects(arr, shapely.box(x0, y0, x1, y1))]
        parts = shapely.get_parts(arr)
        xy, idx = shapely.get_coordinates(parts, return_index=True)
        c, r = dm.to_px(np.asarray(xy, dtype=float))
        pts = np.round(np.column_stack([c, r]) * 16).astype(np.int32)  # 4 fractional bits
        cuts = np.flatnonzero(np.diff(idx)) + 1
        runs = [q for q in np.split(pts, cuts) if len(q) >= 2]
        if runs:  # one call for all polylines
            cv2.polylines(canvas, runs, False, 0, 1, cv2.LINE_8, shift=4)
    if canvas.min() == 255:
        dist = np.full((rows, cols), max_m, np.float32)
    else:
        mask = cv2.DIST_MASK_PRECISE if precise else cv2.DIST_MASK_5
        # in place (float32 × res, then the clip): the same values as fresh copies, without
        # faulting in new pages for each of them (~1.5 MB a field)
        dist = cv2.distanceTransform(canvas, cv2.DIST_L2, mask).astype(np.float32, copy=False)
        dist *= np.float32(res)
        np.minimum(dist, np.float32(max_m), out=dist)
    return DistanceMap(dist, x0, y1, res)


def _block_mean(img: NDArray[np.float32], f: int) -> NDArray[np.float32]:
    """Mean over ``f × f`` blocks of ``img`` ``(H, W)``, ``(H // f, W // f)`` (the trailing
    rows and columns that do not fill a block dropped), bit for bit numpy's
    ``img.reshape(h, f, w, f).mean(axis=(1, 3))``: for f = 2 (the coarse level of
    :func:`search_lines`) the same sums in the same order, ``((a + b) + (c + d)) / 4``, on
    strided views, without the strided reduction (about 2 ms a frame)."""
    hc, wc = img.shape[0] // f, img.shape[1] // f
    if f != 2:
        return np.asarray(img[: hc * f, : wc * f].reshape(hc, f, wc, f).mean(axis=(1, 3)), dtype=img.dtype)
    h2, w2 = hc * 2, wc * 2
    s = (img[0:h2:2, 0:w2:2] + img[0:h2:2, 1:w2:2]) + (img[1:h2:2, 0:w2:2] + img[1:h2:2, 1:w2:2])
    return np.asarray(s / np.float32(4), dtype=img.dtype)


@dataclass(frozen=True)
class LineHypothesis:
    """Best coarse alignment of the frame's lines.

    ``score`` is the mean DB-line proximity at the moved frame samples (0–1); ``second`` the
    score of the best other peak (a separate local maximum at least ``exclusion_m`` away);
    ``background`` the median over the search; ``distinctiveness`` =
    (score − background) / (second − background); ``candidates`` the ``top_k`` peaks, best first,
    as (score, correction) — for the fine stage to arbitrate.
    """

    correction: Rigid2D
    score: float
    second: float
    background: float
    n_samples: int
    candidates: tuple[tuple[float, Rigid2D], ...] = ()

    @property
    def distinctiveness(self) -> float:
        return float((self.score - self.background) / max(self.second - self.background, 1e-6))


def search_lines(
    frame_xy: NDArray[np.float64],
    db_lines: Iterable[shapely.Geometry],
    centre: tuple[float, float],
    *,
    radius_m: float,
    yaw_range_deg: float,
    yaw_step_deg: float = 1.0,
    res: float = 2.0,
    sigma_m: float = 3.0,
    exclusion_m: float = 15.0,
    top_k: int = 5,
    refine_yaw: bool = True,
    coarse_res: float = 4.0,
) -> LineHypothesis | None:
    """Coarse search of rotation (± ``yaw_range_deg`` about ``centre``) and translation
    (within ``radius_m``) aligning frame line samples ``(N, 2)`` to DB lines.

    The score of a motion is the mean DB-line proximity ``exp(-d² / 2 sigma_m²)`` (``d`` the
    distance on a ``res`` grid) at the moved samples. With ``refine_yaw`` (default) the search
    is a two-level pyramid: at every other heading step, the whole translation range on the
    proximity averaged over ``coarse_res`` cells (a template correlation, ``cv2.matchTemplate``;
    a quarter of the cells at 4 m); then, around the best ``top_k + 1`` places, the exact ``res``
    scores at that heading and the two next to it, over the shifts within ``coarse_res`` of the
    coarse place (± 2 cells at 2 m; gathered at the samples' cells, no correlation). ``background`` is the median
    of the coarse level. ``refine_yaw=False`` correlates every heading at ``res`` over the whole
    range (the exhaustive reference, about 8 times slower).

    Returns None when there is nothing to match (no samples, or no DB line near).
    """
    pts = np.asarray(frame_xy, dtype=float)
    db = _present(db_lines)
    if len(pts) < 10 or not len(db):
        return None
    fx0, fy0 = pts.min(axis=0)
    fx1, fy1 = pts.max(axis=0)
    reach = float(np.hypot(fx1 - fx0, fy1 - fy0)) / 2 + radius_m + 3 * sigma_m
    cx, cy = centre
    bounds = (cx - reach, cy - reach, cx + reach, cy + reach)
    dm = distance_map(db, bounds, res, max_m=6 * sigma_m)
    prox = np.exp(-(dm.dist**2) / (2 * sigma_m**2)).astype(np.float32, copy=False)
    n_yaw = max(int(np.floor(yaw_range_deg / yaw_step_deg)), 0)
    r2 = radius_m**2
    f = max(int(round(coarse_res / res)), 1) if refine_yaw else 1
    level = _block_mean(prox, f) if f > 1 else prox  # the coarse level
    lres = res * f

    d0, d1 = pts[:, 0] - cx, pts[:, 1] - cy

    def cells(k: int, cell: float) -> tuple[NDArray[np.intp], NDArray[np.intp], float, float]:
        """Cells (col, row) of the samples rotated by heading step ``k`` relative to their
        bounding box's top-left, and the grid cell (u0, v0) of that corner at zero shift."""
        # Rigid2D(θ, 0, 0, cx, cy).apply(pts) written out, the same operations in its order
        th = np.radians(k * yaw_step_deg)
        c, s = np.cos(th), np.sin(th)
        qx = c * d0 - s * d1 + cx + 0.0
        qy = s * d0 + c * d1 + cy + 0.0
        qx0, qy1 = qx.min(), qy.max()
        tc = np.floor((qx - qx0) / cell).astype(np.intp)
        tr = np.floor((qy1 - qy) / cell).astype(np.intp)
        return tc, tr, (qx0 - dm.x0) / cell, (dm.y1 - qy1) / cell

    peaks: list[tuple[float, Rigid2D]] = []
    background: list[float] = []
    win = max(3, int(round(exclusion_m / lres)) | 1)
    step = 2 if refine_yaw else 1
    for k in range(-n_yaw, n_yaw + 1):
        if k % step:
            continue
        tc, tr, u0, v0 = cells(k, lres)
        shape = (int(tr.max()) + 1, int(tc.max()) + 1)
        tpl = np.bincount(tr * shape[1] + tc, minlength=shape[0] * shape[1]).astype(np.float32).reshape(shape)
        if tpl.shape[0] >= level.shape[0] or tpl.shape[1] >= level.shape[1]:
            continue
        resp = cv2.matchTemplate(level, tpl, cv2.TM_CCORR) / len(pts)
        # Template placed at grid cell (u, v): shift of the template's origin from where it is.
        sx = (np.arange(resp.shape[1]) - u0) * lres  # per column
        sy = -(np.arange(resp.shape[0]) - v0) * lres  # per row
        inside = sx[None, :] ** 2 + sy[:, None] ** 2 <= r2
        if not inside.any():
            continue
        resp = resp.astype(np.float32, copy=False)
        resp[~inside] = 0.0
        background.append(float(np.median(resp[inside])))
        # local maxima (separate peaks, not points on the flanks of one) of this heading
        is_peak = (resp == cv2.dilate(resp, np.ones((win, win), np.uint8))) & inside & (resp > 0)
        rr, cc = np.nonzero(is_peak)
        top = np.argsort(resp[rr, cc])[::-1][: top_k * 2]
        for i in top:
            r, c = rr[i], cc[i]
            peaks.append(
                (float(resp[r, c]), Rigid2D(np.radians(k * yaw_step_deg), float(sx[c]), float(sy[r]), cx, cy))
            )
    if refine_yaw and peaks:
        # The fine level, around the best coarse places: exact scores at ``res`` over the
        # shifts within one coarse cell, at the coarse heading and the two
        # next to it (a 1° error moves the frame's edge by 2.6 m at 150 m, within the 3 m
        # proximity scale, so the coarse headings do not miss a place).
        peaks.sort(key=lambda p: -p[0])
        places: list[tuple[float, Rigid2D]] = []
        for sc, rig in peaks:
            if all(np.hypot(rig.tx - o.tx, rig.ty - o.ty) > exclusion_m for _, o in places):
                places.append((sc, rig))
                if len(places) == top_k + 1:
                    break
        off = np.arange(-f, f + 1)
        grid_u, grid_v = np.meshgrid(off, off)
        du, dv = grid_u.ravel(), grid_v.ravel()
        cache: dict[int, tuple[NDArray[np.intp], NDArray[np.intp], float, float]] = {}
        peaks = []
        rows, cols = prox.shape
        flat = prox.ravel()
        for _, rig in places:
            k0 = int(round(np.degrees(rig.theta_rad) / yaw_step_deg))
            for k in (k0 - 1, k0, k0 + 1):
                if abs(k) > n_yaw:
                    continue
                if k not in cache:
                    cache[k] = cells(k, res)
                tc, tr, u0, v0 = cache[k]
                u = int(round(u0 + rig.tx / res)) + du  # (S,) candidate placements
                v = int(round(v0 - rig.ty / res)) + dv
                sx, sy = (u - u0) * res, -(v - v0) * res
                ok = (sx**2 + sy**2 <= r2) & (u >= 0) & (v >= 0)
                ok &= (u + tc.max() < cols) & (v + tr.max() < rows)
                if not ok.any():
                    continue
                u, v, sx, sy = u[ok], v[ok], sx[ok], sy[ok]
                score = np.take(flat, (v * cols + u)[:, None] + (tr * cols + tc)[None, :]).mean(axis=1)
                j = int(np.argmax(score))
                peaks.append(
                    (
                        float(score[j]),
                        Rigid2D(np.radians(k * yaw_step_deg), float(sx[j]), float(sy[j]), cx, cy),
                    )
                )
    if not peaks:
        return None
    # one hypothesis per place: non-maximum suppression across headings by translation
    peaks.sort(key=lambda p: -p[0])
    kept: list[tuple[float, Rigid2D]] = []
    for s, rig in peaks:
        if all(np.hypot(rig.tx - o.tx, rig.ty - o.ty) > exclusion_m for _, o in kept):
            kept.append((s, rig))
            if len(kept) == top_k:
                break
    second = kept[1][0] if len(kept) > 1 else float(np.median(background))
    return LineHypothesis(kept[0][1], kept[0][0], second, float(np.median(background)), len(pts), tuple(kept))


@dataclass(frozen=True)
class LineFit:
    """Fine alignment: the correction, its covariance and the residuals.

    ``covariance`` is over (theta_rad, tx_m, ty_m); ``inliers`` counts samples within
    ``inlier_m`` of a DB line after the fit; ``cost_m2`` is the sum over all samples of their
    squared distance to the DB lines truncated at ``clip_m`` (metres²: a robust negative
    log-likelihood, comparable between fits of the same samples).
    """

    correction: Rigid2D
    covariance: NDArray[np.float64]
    rms_m: float
    inliers: int
    n_samples: int
    cost_m2: float = float("nan")


@dataclass(frozen=True)
class DistanceField:
    """Distance to the nearest DB line and its gradient on one north-up grid, shared by many
    refinements (one rasterisation and distance transform per frame instead of one per fit).

    Attributes
    ----------
    grid : DistanceMap
        The distance (metres, clipped at ``max_m``) and the grid's placement.
    layers : (rows, cols, 3) ndarray of float32
        Per cell: distance (m), its derivative along easting and along northing (m / m).
    max_m : float
        Clip of the distances, metres; distances beyond the grid read as ``max_m``.
    """

    grid: DistanceMap
    layers: NDArray[np.float32]
    max_m: float

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the cell centres, metres."""
        rows, cols = self.grid.dist.shape
        g = self.grid
        return (g.x0 + g.res / 2, g.y1 - (rows - 0.5) * g.res, g.x0 + (cols - 0.5) * g.res, g.y1 - g.res / 2)

    def covers(self, xy: NDArray[np.float64], margin_m: float) -> bool:
        """True when every point ``(N, 2)`` lies at least ``margin_m`` inside the grid."""
        x0, y0, x1, y1 = self.bounds()
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        return bool(
            lo[0] - margin_m >= x0
            and lo[1] - margin_m >= y0
            and hi[0] + margin_m <= x1
            and hi[1] + margin_m <= y1
        )

    def sample(
        self, xy: NDArray[np.float64], clip_m: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Bilinear distance and gradient at points ``(N, 2)``: ``(d, dd/dx, dd/dy)``, each ``(N,)``.

        Distances are clipped at ``min(clip_m, max_m)``, and the gradient is zero where clipped.
        """
        n = len(xy)
        g = self.grid
        xy = np.asarray(xy, dtype=float)
        # cv2.remap: one call for the three layers, with one interleaved (col, row) map; its maps
        # must stay below 32767 a side. (col, row) as in DistanceMap.to_px, folded into one
        # multiply-add per axis (this runs ~15 times per fit: fewer passes over the samples)
        w = 512
        rows = max((n + w - 1) // w, 1)
        m = np.full((rows * w, 2), -10.0, np.float32)
        inv = 1.0 / g.res
        m[:n, 0] = xy[:, 0] * inv + (-g.x0 * inv - 0.5)
        m[:n, 1] = xy[:, 1] * -inv + (g.y1 * inv - 0.5)
        v = cv2.remap(
            self.layers,
            m.reshape(rows, w, 2),
            None,
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(self.max_m, 0.0, 0.0, 0.0),
        ).reshape(-1, 3)[:n]
        clip = min(clip_m, self.max_m)
        out = v.T.astype(float)  # (3, N): distance, d/dx, d/dy, each row contiguous
        far = out[0] >= clip
        np.minimum(out[0], clip, out=out[0])
        out[1:, far] = 0.0  # no gradient where clipped
        return out[0], out[1], out[2]

    def sampler(
        self, n: int, clip_m: float
    ) -> Callable[[NDArray[np.float64], NDArray[np.float64]], tuple[NDArray[np.float64], ...]]:
        """:meth:`sample` for ``n`` points at a time, given as easting and northing arrays
        ``(n,)``, with its buffers allocated once (a fit samples ~15 times): the same values
        as :meth:`sample`, bit for bit."""
        g = self.grid
        w = 512
        rows = max((n + w - 1) // w, 1)
        m = np.full((rows * w, 2), -10.0, np.float32)
        m3 = m.reshape(rows, w, 2)
        inv = 1.0 / g.res
        k0, k1 = -g.x0 * inv - 0.5, g.y1 * inv - 0.5
        clip = min(clip_m, self.max_m)
        border = (self.max_m, 0.0, 0.0, 0.0)
        layers = self.layers
        tmp = np.empty(n)

        def at(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
            np.multiply(x, inv, out=tmp)
            np.add(tmp, k0, out=tmp)
            m[:n, 0] = tmp
            np.multiply(y, -inv, out=tmp)
            np.add(tmp, k1, out=tmp)
            m[:n, 1] = tmp
            v = cv2.remap(
                layers, m3, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=border
            ).reshape(-1, 3)[:n]
            out = v.T.astype(float)
            far = out[0] >= clip
            np.minimum(out[0], clip, out=out[0])
            out[1:, far] = 0.0
            return out[0], out[1], out[2]

        return at


def distance_field(
    geoms: Iterable[shapely.Geometry],
    bounds: tuple[float, float, float, float],
    res: float,
    *,
    max_m: float,
    precise: bool = True,
) -> DistanceField:
    """Distance map of lines over ``bounds`` (metres) at ``res`` metres with its gradient.

    ``precise=False`` uses OpenCV's 5 × 5 chamfer mask (about 3 times faster, distances within
    about 2 %), enough for a wide convergence basin.
    """
    dm = distance_map(geoms, bounds, res, max_m=max_m, precise=precise)
    k = np.array([[-0.5, 0.0, 0.5]], np.float32) / np.float32(res)
    gx = cv2.filter2D(dm.dist, cv2.CV_32F, k, borderType=cv2.BORDER_REPLICATE)
    # rows run south: the northing derivative with the kernel negated (bit for bit the negated
    # result, rounding being symmetric, without a negated copy)
    gy = cv2.filter2D(dm.dist, cv2.CV_32F, -k.T, borderType=cv2.BORDER_REPLICATE)
    return DistanceField(dm, np.asarray(cv2.merge([dm.dist, gx, gy]), dtype=np.float32), max_m)


def _solve3(
    a: list[list[float]], diag: list[float], lam: float, b: list[float]
) -> NDArray[np.float64] | None:
    """``(A + lam diag(diag)) x = b`` for one symmetric 3 × 3 system (Python floats; None when
    singular), by the adjugate (Cramer's rule) written out.

    ``np.linalg.solve`` spent ~20 µs of argument checking and LAPACK dispatch per call on a
    3 × 3 system, about 20 calls per fit; this takes ~2 µs and gives the same solution to
    rounding (relative differences below 1e-9 on the fits' systems, see the tests).
    """
    a00, a01, a02 = a[0][0] + lam * diag[0], a[0][1], a[0][2]
    a11, a12 = a[1][1] + lam * diag[1], a[1][2]
    a22 = a[2][2] + lam * diag[2]
    c00 = a11 * a22 - a12 * a12  # cofactors of the symmetric matrix
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    if not (det != 0.0 and math.isfinite(det)):
        return None
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    b0, b1, b2 = b
    return np.array(
        [
            (c00 * b0 + c01 * b1 + c02 * b2) / det,
            (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det,
        ]
    )


def _cauchy_lm(
    fun: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]],
    p0: NDArray[np.float64],
    f_scale: float,
    max_iter: int,
    tol_m: float = 1e-3,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Levenberg–Marquardt on a Cauchy-robust sum, by iteratively reweighted Gauss–Newton steps.

    Hand-written rather than ``scipy.optimize.least_squares``: the problem has three parameters
    and a residual that costs ~0.1 ms to evaluate, and scipy's trust-region machinery cost
    ~20 ms per fit (about 0.5 ms of bookkeeping per evaluation), most of the registration's
    time. The minimised cost is the same (``f² log(1 + (r/f)²)``); a step is accepted only when
    that cost falls; it stops when the next step would move the translation by less than
    ``tol_m`` and the rotation by less than ``tol_m`` / 200 m (rad: ``tol_m`` at 200 m from
    the centre), or no longer lowers the cost. Returns the parameters, the residuals and the
    raw Jacobian at the end.
    """

    def zed(r: NDArray[np.float64]) -> NDArray[np.float64]:
        z = r / f_scale
        z *= z  # (r / f)², computed once per evaluation for the cost and the weights
        return z

    p = np.asarray(p0, dtype=float).copy()
    r, J = fun(p)
    z = zed(r)
    cost = float(np.sum(np.log1p(z)))
    lam = 1e-3
    for _ in range(max_iter):
        w = 1.0 / (1.0 + z)
        Jw = J * w[:, None]
        A = Jw.T @ J
        g = Jw.T @ r
        a = A.tolist()
        diag = [max(a[0][0], 1e-12), max(a[1][1], 1e-12), max(a[2][2], 1e-12)]
        neg_g = (-g).tolist()
        accepted = converged = False
        for _ in range(8):
            step = _solve3(a, diag, lam, neg_g)
            if step is None:  # singular
                lam *= 10.0
                continue
            # a step below the tolerance is not worth an evaluation (damped steps that the
            # cost refuses at the bottom of the basin were half of all evaluations)
            converged = abs(step[0]) < tol_m / 200.0 and np.hypot(step[1], step[2]) < tol_m
            if converged:
                break
            pn = p + step
            rn, Jn = fun(pn)
            zn = zed(rn)
            cn = float(np.sum(np.log1p(zn)))
            if cn <= cost:
                accepted = True
                break
            lam *= 4.0
        if converged or not accepted:
            break
        small = cost - cn <= 1e-9 * max(cost, 1.0)
        p, r, J, z, cost = pn, rn, Jn, zn, cn
        lam = max(lam / 3.0, 1e-9)
        if small:
            break
    return p, r, J


def refine_lines(
    frame_xy: NDArray[np.float64],
    db_lines: Iterable[shapely.Geometry],
    start: Rigid2D,
    *,
    res: float = 0.5,
    margin_m: float = 40.0,
    f_scale_m: float = 1.0,
    inlier_m: float = 2.0,
    correlation_m: float = 6.0,
    step_m: float = 2.0,
    clip_m: float = 3.0,
    field: DistanceField | None = None,
    max_iter: int = 30,
    tol_m: float = 1e-3,
) -> LineFit | None:
    """Robust chamfer alignment of frame samples to DB lines from ``start``.

    Minimises the Cauchy-robust sum (scale ``f_scale_m``) of the samples' distances to the DB
    lines, truncated at ``clip_m``, over (rotation, translation), with the Jacobian from the
    distance map's gradient. ``field`` is a precomputed :func:`distance_field` of the DB lines
    (it must reach ``clip_m`` and cover the moved samples); default one over the moved samples'
    bounds grown by ``margin_m``, at ``res`` metres.

    The covariance is ``s² (JᵀJ)⁻¹`` with ``s²`` the inliers' mean squared residual, inflated by
    ``correlation_m / step_m`` because neighbouring samples along a line share their error; ``J``
    is the inliers' Jacobian scaled for the loss as ``scipy.optimize.least_squares`` scales it.
    At most ``max_iter`` Levenberg–Marquardt steps, stopping when a step moves less than
    ``tol_m`` metres. Returns None with fewer than 10 samples.
    """
    pts = np.asarray(frame_xy, dtype=float)
    if len(pts) < 10:
        return None
    if field is None:
        db = _present(db_lines)
        if not len(db):
            return None
        moved = start.apply(pts)
        x0, y0 = moved.min(axis=0) - margin_m
        x1, y1 = moved.max(axis=0) + margin_m
        field = distance_field(db, (x0, y0, x1, y1), res, max_m=clip_m)
    return _rigid_fit(
        pts,
        start,
        field.sampler(len(pts), clip_m),
        f_scale_m=f_scale_m,
        inlier_m=inlier_m,
        correlation_m=correlation_m,
        step_m=step_m,
        clip_m=clip_m,
        sigma_floor_m=res / 2,
        max_iter=max_iter,
        tol_m=tol_m,
    )


def _rigid_fit(
    pts: NDArray[np.float64],
    start: Rigid2D,
    residual: Callable[[NDArray[np.float64], NDArray[np.float64]], tuple[NDArray[np.float64], ...]],
    *,
    f_scale_m: float,
    inlier_m: float,
    correlation_m: float,
    step_m: float,
    clip_m: float,
    sigma_floor_m: float,
    max_iter: int,
    tol_m: float = 1e-3,
) -> LineFit:
    """The rigid fit shared by :func:`refine_lines` and :func:`polish_lines`.

    ``residual(qx, qy)`` gives, for the moved samples' eastings and northings ``(N,)``, the
    truncated distances ``r`` ``(N,)`` and their gradient ``(gx, gy)``; the chain rule through the
    rotation about ``(start.cx, start.cy)`` gives the Jacobian in (θ, tx, ty). Cauchy
    Levenberg–Marquardt from ``start``, then the covariance ``s² (JᵀJ)⁻¹`` (``s²`` the inliers'
    mean squared residual, floored at ``sigma_floor_m²``, inflated by ``correlation_m / step_m``).
    """
    cx, cy = start.cx, start.cy
    d = pts - (cx, cy)

    dx, dy = np.ascontiguousarray(d[:, 0]), np.ascontiguousarray(d[:, 1])
    n = len(pts)
    rx, ry, qx, qy, t = (np.empty(n) for _ in range(5))
    jac_out = np.empty((n, 3))

    def fun(p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        # the motion of Rigid2D.apply written out (this runs ~15 times per fit), into buffers
        # allocated once: the same operations, in the same order, as
        # rx, ry = c dx − s dy, s dx + c dy; q = (rx + cx + tx, ry + cy + ty)
        c, s = np.cos(p[0]), np.sin(p[0])
        np.multiply(c, dx, out=rx)
        np.multiply(s, dy, out=t)
        np.subtract(rx, t, out=rx)  # rotated offsets from the centre
        np.multiply(s, dx, out=ry)
        np.multiply(c, dy, out=t)
        np.add(ry, t, out=ry)
        np.add(rx, cx + p[1], out=qx)
        np.add(ry, cy + p[2], out=qy)
        r, gx, gy = residual(qx, qy)
        # d/dθ of the rotated point, dotted with the gradient: gy rx − gx ry
        np.multiply(gy, rx, out=t)
        jac_out[:, 0] = t
        np.multiply(gx, ry, out=t)
        jac_out[:, 0] -= t
        jac_out[:, 1] = gx
        jac_out[:, 2] = gy
        return r, jac_out.copy()

    p0 = np.array([start.theta_rad, start.tx, start.ty])
    x, r, jac = _cauchy_lm(fun, p0, f_scale_m, max_iter, tol_m)
    # scaled as scipy's least_squares scales it for its loss: rows beyond the Cauchy scale
    # carry (almost) no curvature into the covariance
    z = (r / f_scale_m) ** 2
    jac = jac * np.sqrt(np.maximum((1.0 - z) / (1.0 + z) ** 2, np.finfo(float).eps))[:, None]
    inl = r < inlier_m
    J = jac[inl]
    s2 = float(np.mean(r[inl] ** 2)) if inl.any() else float(np.mean(r**2))
    try:
        cov = np.asarray(
            np.linalg.inv(J.T @ J) * max(s2, sigma_floor_m**2) * max(correlation_m / step_m, 1.0), dtype=float
        )
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.inf)
    fit = Rigid2D(float(x[0]), float(x[1]), float(x[2]), cx, cy)
    cost = float(np.sum(np.minimum(r, clip_m) ** 2))
    return LineFit(fit, cov, float(np.sqrt(s2)), int(inl.sum()), len(pts), cost)


def polish_lines(
    frame_xy: NDArray[np.float64],
    db_lines: Iterable[shapely.Geometry],
    start: Rigid2D,
    *,
    spacing_m: float = 0.25,
    f_scale_m: float = 1.0,
    inlier_m: float = 2.0,
    correlation_m: float = 6.0,
    step_m: float = 2.0,
    clip_m: float = 3.0,
    max_iter: int = 30,
) -> LineFit | None:
    """The tight stage of :func:`refine_lines` on distances to the DB lines themselves, not to
    their rasterisation: no cell-size bias (a 0.5 m raster draws a line up to 0.25 m off, the
    same way for every line when the DB's vertices lie on the raster's lattice).

    The DB lines near the moved samples are resampled every ``spacing_m`` metres with their
    local direction; a sample's residual is its distance across the direction of the nearest
    such point (a KD-tree query, ``scipy.spatial.cKDTree``), truncated at ``clip_m``, and its
    gradient the normal there. Same cost, loss, inlier count and covariance as
    :func:`refine_lines`. Returns None with fewer than 10 samples or no DB line near.
    """
    pts = np.asarray(frame_xy, dtype=float)
    if len(pts) < 10:
        return None
    moved = start.apply(pts)
    lo, hi = moved.min(axis=0) - 4 * clip_m, moved.max(axis=0) + 4 * clip_m
    box = shapely.box(lo[0], lo[1], hi[0], hi[1])
    arr = _present(db_lines)
    if len(arr) == 0:
        return None
    poly = np.isin(shapely.get_type_id(arr), (3, 6))
    arr[poly] = shapely.boundary(arr[poly])
    arr = arr[shapely.intersects(arr, box)]
    parts = shapely.get_parts(shapely.segmentize(arr, spacing_m))
    xy, idx = shapely.get_coordinates(parts, return_index=True)
    if len(xy) < 2:
        return None
    # unit tangent at each vertex from its neighbours on the same part (central differences)
    same_next = np.r_[idx[1:] == idx[:-1], False]
    same_prev = np.r_[False, idx[1:] == idx[:-1]]
    nxt = np.where(same_next[:, None], np.roll(xy, -1, axis=0), xy)
    prv = np.where(same_prev[:, None], np.roll(xy, 1, axis=0), xy)
    tan = nxt - prv
    norm = np.hypot(tan[:, 0], tan[:, 1])
    keep = norm > 0
    xy, tan = xy[keep], tan[keep] / norm[keep, None]
    if len(xy) < 2:
        return None
    nrm = np.column_stack([-tan[:, 1], tan[:, 0]])
    tree = cKDTree(xy)

    def residual(qx: NDArray[np.float64], qy: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        q = np.column_stack([qx, qy])
        dist, k = tree.query(q, distance_upper_bound=clip_m + spacing_m)
        near = np.isfinite(dist)
        k = np.where(near, k, 0)
        e = np.einsum("ij,ij->i", q - xy[k], nrm[k])
        r = np.where(near, np.minimum(np.abs(e), clip_m), clip_m)
        g = np.where((near & (np.abs(e) < clip_m))[:, None], np.sign(e)[:, None] * nrm[k], 0.0)
        return r, g[:, 0], g[:, 1]

    return _rigid_fit(
        pts,
        start,
        residual,
        f_scale_m=f_scale_m,
        inlier_m=inlier_m,
        correlation_m=correlation_m,
        step_m=step_m,
        clip_m=clip_m,
        sigma_floor_m=spacing_m / 2,
        max_iter=max_iter,
    )


@dataclass(frozen=True)
class LineEvidence:
    """Two-way support of a motion by the line evidence (metres², truncated at ``clip_m``).

    Attributes
    ----------
    forward_m2 : float
        Sum over the frame's samples of ``min(d, clip)²``, ``d`` the distance of the moved sample
        to the nearest DB line.
    backward_m2 : float
        The same over DB line samples inside the moved footprint (shrunk by an edge margin), ``d``
        their distance to the nearest frame line.
    n_forward, n_backward : int
        Sample counts of the two directions.
    forward_inliers, backward_inliers : int
        Samples within ``inlier_m`` in each direction.
    clip_m : float
    """

    forward_m2: float
    backward_m2: float
    n_forward: int
    n_backward: int
    forward_inliers: int
    backward_inliers: int
    clip_m: float

    @property
    def cost(self) -> float:
        """Total truncated squared distance of both directions, metres²."""
        return self.forward_m2 + self.backward_m2

    @property
    def backward_fraction(self) -> float:
        """Fraction of the DB samples in view that the frame explains (1 when none in view)."""
        return self.backward_inliers / self.n_backward if self.n_backward else 1.0


def _dist_at(
    targets: list[shapely.Geometry], xy: NDArray[np.float64], res: float, clip_m: float
) -> NDArray[np.float64]:
    """Distance (clipped at ``clip_m``) of points ``(N, 2)`` to the nearest of ``targets``:
    to their vertices after densifying them every ``res`` metres (at most ``res`` / 2 too far
    on a line), by a ``scipy.spatial.cKDTree`` query — only the targets near the points are
    densified, and no raster is drawn (a distance map over the footprint cost ~5 ms)."""
    if len(xy) == 0:
        return np.empty(0)
    x0, y0 = xy.min(axis=0) - clip_m - res
    x1, y1 = xy.max(axis=0) + clip_m + res
    arr = _present(targets)
    if len(arr):
        poly = np.isin(shapely.get_type_id(arr), (3, 6))
        arr[poly] = shapely.boundary(arr[poly])
        arr = shapely.clip_by_rect(arr, x0, y0, x1, y1)
        arr = arr[~shapely.is_empty(arr)]
    if len(arr) == 0:
        return np.full(len(xy), clip_m)
    verts = shapely.get_coordinates(shapely.segmentize(arr, res))
    if len(verts) == 0:
        return np.full(len(xy), clip_m)
    dist, _ = cKDTree(verts).query(xy, distance_upper_bound=clip_m)
    return np.minimum(dist, clip_m)


def line_evidence(
    frame_xy: NDArray[np.float64],
    frame_lines: Iterable[shapely.Geometry],
    db_lines: Iterable[shapely.Geometry],
    motion: Rigid2D,
    footprint: shapely.Geometry,
    *,
    clip_m: float = 3.0,
    inlier_m: float = 2.0,
    step_m: float = 2.0,
    edge_m: float = 10.0,
    res: float = 0.5,
) -> LineEvidence:
    """Two-way truncated chamfer cost of ``motion`` (prior placement → DB).

    Parameters
    ----------
    frame_xy : (N, 2) ndarray
        Frame line samples under the prior, metres in the DB's projected CRS.
    frame_lines : iterable of shapely geometries
        The frame's lines under the prior (the targets of the backward direction).
    db_lines : iterable of shapely geometries
        DB lines around the prior.
    motion : Rigid2D
        The hypothesis, prior placement → DB.
    footprint : shapely Polygon
        The frame's ground footprint under the prior; DB lines inside its moved copy, shrunk by
        ``edge_m`` (the extraction loses lines at the image border), should be seen.
    clip_m, inlier_m, step_m, res : float
        Truncation of the distances, inlier distance, DB sample spacing and distance-map cell,
        metres.

    Returns
    -------
    LineEvidence
    """
    pts = np.asarray(frame_xy, dtype=float).reshape(-1, 2)
    db = list(_present(db_lines))
    fr = list(_present(frame_lines))
    fwd = _dist_at(db, motion.apply(pts), res, clip_m) if db else np.full(len(pts), clip_m)
    # DB samples in view: sample the DB lines clipped to the moved, shrunk footprint, then take
    # them back to the prior placement, where the frame lines are.
    view = shapely.buffer(footprint, -edge_m)
    if view.is_empty or not db:
        bwd = np.empty(0)
    else:
        c, s = np.cos(motion.theta_rad), np.sin(motion.theta_rad)
        m = shapely.affinity.affine_transform(
            view, [c, -s, s, c, motion.cx + motion.tx - c * motion.cx + s * motion.cy,
                   motion.cy + motion.ty - s * motion.cx - c * motion.cy]
        )  # fmt: skip
        clipped = shapely.intersection(np.asarray(db, dtype=object), m)
        dbs = sample_lines(clipped, step_m)  # (empty pieces dropped there)
        back = motion.inverse().apply(dbs) if len(dbs) else dbs
        bwd = _dist_at(fr, back, res, clip_m) if fr else np.full(len(back), clip_m)
    return LineEvidence(
        float(np.sum(fwd**2)),
        float(np.sum(bwd**2)),
        len(fwd),
        len(bwd),
        int(np.count_nonzero(fwd < inlier_m)),
        int(np.count_nonzero(bwd < inlier_m)),
        clip_m,
    )
