"""Land-cover classification: per-pixel features, Fuzzy C-Means, rule-based cluster labels.

Classes (:data:`CLASSES`): road, water, vegetation, urban, bare, other. The unsupervised default
needs no training data: pixels are clustered with Fuzzy C-Means (vectorised numpy, k-means++
initialisation, seeded) on colour and texture, and each cluster is named by explicit rules on
its centre (:func:`label_clusters`). The result keeps per-pixel class *memberships*, not only
hard labels, so later stages can threshold adaptively.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.imagery.morphology import valid_boxes
from tan_gis.imagery.raster import GeoImage
from tan_gis.imagery.road_cue import road_ridge_cue

if TYPE_CHECKING:
    from tan_gis.imagery.model import ClassifierModel

__all__ = [
    "CLASSES",
    "Classification",
    "FuzzyCMeans",
    "classify_unsupervised",
    "classify_with_model",
    "fit_classifier",
    "label_clusters",
    "pixel_features",
]

CLASSES: tuple[str, ...] = ("road", "water", "vegetation", "urban", "bare", "other")
ROAD, WATER, VEGETATION, URBAN, BARE, OTHER = range(6)

#: Names of the columns of :func:`pixel_features`, colour case and grey case.
FEATURES_RGB = ("L", "a", "b", "exg", "texture")
FEATURES_GREY = ("L", "texture", "context")
#: The grey features with the road cue of :func:`tan_gis.imagery.road_cue.road_ridge_cue`, the
#: columns :func:`classify_unsupervised` clusters grey images on with ``road_cue=True``.
FEATURES_GREY_CUE = (*FEATURES_GREY, "ridge")


def pixel_features(image: GeoImage) -> tuple[NDArray[np.float32], tuple[str, ...]]:
    """Per-pixel features ``(rows, cols, F)`` in physical units, and their names.

    - ``L, a, b``: CIE Lab of the stretched RGB (L in 0–100);
    - ``exg``: excess green ``2g − r − b`` of chromaticities (vegetation index, −1…2);
    - ``texture``: local standard deviation of L over a 1.5 m window;
    - ``context`` (grey images): local mean of L over 6 m minus L (dark-on-bright structure).

    The array is a view of a band-sequential ``(F, rows, cols)`` block (each feature one
    contiguous plane); ``np.moveaxis(feats, -1, 0)`` gives that block back without a copy.
    """
    planes, names = _feature_planes(image)
    return planes.transpose(1, 2, 0), names


#: The fixed cost of one band of valid pixels (its OpenCV calls), in pixels, for
#: :func:`~tan_gis.imagery.morphology.valid_boxes` (a few µs per call against ~10 ns a pixel).
_BOX_PX = 2048


def _feature_planes(
    image: GeoImage, *, valid_only: bool = False
) -> tuple[NDArray[np.float32], tuple[str, ...]]:
    """:func:`pixel_features` as a C-contiguous ``(F, rows, cols)`` float32 block.

    Band-sequential because every later step works per feature (standardising, the distance
    products of FCM): contiguous planes make those long vector operations instead of strided
    ones over 3–5 interleaved values (3–5× faster here). Each feature is written into its
    plane of one preallocated block by OpenCV (channel mixes as ``cv2.transform``, the Lab
    channels split straight into their planes), without temporaries or a final stack: 33 →
    19 ms CPU on a 1024 × 768 colour frame.

    With ``valid_only``, the per-pixel colour planes (Lab, excess green) are computed on bands
    of rows around the valid pixels only (:func:`~tan_gis.imagery.morphology.valid_boxes`)
    and are 0 elsewhere, where nothing reads them (the classification's memberships and
    labels of invalid pixels are cleared); the texture, whose window reads the invalid
    pixels' tone too, stays whole. The same values at every valid pixel (OpenCV's colour
    conversion and transforms are per pixel: a pixel's value does not depend on the
    rectangle it is converted in, checked in ``tests/imagery/test_valid_boxes.py``); a
    rectified frame, half outside its footprint: 44 → ~34 ms CPU.
    """
    win = max(3, int(round(1.5 / image.gsd_m)) | 1)
    data = np.asarray(image.data)
    if not (
        data.dtype == np.float32
        and data.strides[2] == 4
        and data.strides[1] == 4 * data.shape[2]
        and data.strides[0] > 0
    ):
        data = np.ascontiguousarray(data, dtype=np.float32)
    # else contiguous rows, e.g. a window of a larger image: OpenCV reads it in place (no copy)
    rows, cols, bands = data.shape
    colour = bands == 3
    boxes = valid_boxes(np.asarray(image.valid), box_px=_BOX_PX) if valid_only and colour else None
    # (zeros where the bands leave pixels out: calloc's pages, no pass)
    out = (np.empty if boxes is None else np.zeros)((5 if colour else 3, rows, cols), dtype=np.float32)
    tmp = np.empty((rows, cols), dtype=np.float32)
    if colour and boxes is not None:
        L = cv2.transform(data, np.array([[29.9, 58.7, 11.4]], dtype=np.float32))
        for r0, r1, c0, c1, *_ in boxes:  # the per-pixel planes as below, band by band
            d = data[r0:r1, c0:c1]
            num = cv2.transform(d, np.array([[-1, 2, -1, 0]], dtype=np.float32))
            den = tmp[r0:r1, c0:c1]
            np.add(d[..., 0], np.float32(1e-6), out=den)
            den += d[..., 1]
            den += d[..., 2]
            cv2.divide(num, den, dst=out[3, r0:r1, c0:c1])
            cv2.split(
                cv2.cvtColor(d, cv2.COLOR_RGB2Lab),
                [out[0, r0:r1, c0:c1], out[1, r0:r1, c0:c1], out[2, r0:r1, c0:c1]],
            )
        texture = out[4]
    elif colour:
        # grey tone in 0–100 (= image.grey · 100) and the excess green's numerator and
        # denominator (2g − r − b, r + g + b + 1e-6), each one pass of cv2.transform
        L = cv2.transform(data, np.array([[29.9, 58.7, 11.4]], dtype=np.float32))
        # the numerator by a one-output transform (OpenCV's 3 → 1 path: a quarter of the
        # 3 → 2 one's cost plus its split), the denominator summed as the 3 → 2 transform
        # sums it, offset first: ((1e-6 + r) + g) + b in float32 (checked bit for bit in
        # tests/imagery/test_feature_planes.py): 7 → 4 ms on a 1024 × 768 colour frame
        num = cv2.transform(data, np.array([[-1, 2, -1, 0]], dtype=np.float32))
        den = tmp
        np.add(data[..., 0], np.float32(1e-6), out=den)
        den += data[..., 1]
        den += data[..., 2]
        cv2.divide(num, den, dst=out[3])
        cv2.split(cv2.cvtColor(data, cv2.COLOR_RGB2Lab), [out[0], out[1], out[2]])
        texture = out[4]
    else:
        L = out[0]
        np.multiply(data[..., 0], np.float32(100.0), out=L)
        texture = out[1]
    # local standard deviation: sqrt(E[L²] − E[L]²) over the window
    mean = cv2.blur(L, (win, win))
    cv2.multiply(L, L, dst=tmp)
    cv2.blur(tmp, (win, win), dst=tmp)
    cv2.multiply(mean, mean, dst=mean)
    cv2.subtract(tmp, mean, dst=tmp)
    np.maximum(tmp, 0.0, out=tmp)
    cv2.sqrt(tmp, dst=texture)
    if colour:
        return out, FEATURES_RGB
    big = max(3, int(round(6.0 / image.gsd_m)) | 1)
    cv2.blur(L, (big, big), dst=out[2])
    cv2.subtract(out[2], L, dst=out[2])
    return out, FEATURES_GREY


def _sq_dist(Z: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared distances ``(n,)`` of the columns of ``Z`` ``(F, n)`` to the point ``c``
    ``(F,)``, summed plane by plane in feature order (the same float64 values as
    ``((Z.T - c) ** 2).sum(-1)``, over contiguous planes)."""
    out = np.square(Z[0] - c[0])
    for f in range(1, Z.shape[0]):
        out += np.square(Z[f] - c[f])
    return out


@dataclass
class FuzzyCMeans:
    """Fuzzy C-Means clustering (Bezdek), vectorised over pixels.

    Attributes
    ----------
    n_clusters : int
    m : float
        Fuzzifier (> 1; 2 is the usual choice).
    max_iter : int
    tol : float
        Stop when no centre moves more than this (in standardised feature units).
    seed : int
        Seed of the k-means++ initialisation and of the fitting subsample.
    sample : int
        Pixels used to fit the centres (memberships are then computed for all pixels).
    n_iter_ : int
        Iterations the last :meth:`fit` ran (≤ ``max_iter``).
    init_sampling : {"inverse_cdf", "race"}
        How k-means++ draws each next centre with probability ∝ d² (squared distance to the
        nearest centre so far). ``"inverse_cdf"`` (default): ``rng.choice(p=d²/Σd²)``.
        ``"race"``: an exponential race, the sample with the smallest ``E_i / d²_i`` with
        ``E_i ~ Exp(1)`` drawn once per pick — the same distribution, but continuous in the
        data: inverse-CDF sampling over the randomly ordered subsample jumps to an unrelated
        sample when the cumulative sum shifts by one sample's share (~1/n), which a 1-level
        change of an 8-bit stretch does (SpaceNet Vegas 8-bit ortho, seeds 0, 1, 3, 4: centre
        tones 13–20 apart after one iteration, 0.2–0.3 with the race). Opt-in: over FCM
        seeds 0–9 the chain's Vegas quality at 2 m fell from a mean of 0.47 to 0.30 with it
        (other draws; see ``docs/extraction.md``).
    """

    n_clusters: int = 8
    m: float = 2.0
    max_iter: int = 60
    tol: float = 1e-4
    seed: int = 0
    sample: int = 20_000
    centres_: NDArray[np.float64] | None = None
    n_iter_: int = 0
    scale_: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    init_sampling: str = "inverse_cdf"

    def _z(self, X: NDArray[np.floating]) -> NDArray[np.float64]:
        assert self.scale_ is not None
        mu, sd = self.scale_
        return (np.asarray(X, dtype=np.float64) - mu) / sd

    def fit(self, X: NDArray[np.floating], *, valid: NDArray[np.bool_] | None = None) -> FuzzyCMeans:
        """Fit centres to samples ``X`` ``(N, F)`` (only the rows where ``valid`` ``(N,)`` is
        True, when given: the same as ``fit(X[valid])`` without copying every valid row)."""
        if self.init_sampling not in ("inverse_cdf", "race"):
            raise ValidationError(
                f"FCM init_sampling must be 'inverse_cdf' or 'race', got {self.init_sampling!r}"
            )
        if self.m <= 1:
            raise ValidationError(f"FCM fuzzifier m must be > 1, got {self.m}")
        if not (np.isfinite(self.tol) and self.tol >= 0):
            raise ValidationError(f"FCM stopping tolerance tol must be a finite number ≥ 0, got {self.tol}")
        if np.ndim(X) != 2:
            raise ValidationError(f"FCM needs samples of shape (N, F), got {np.shape(X)}")
        rows = np.arange(X.shape[0]) if valid is None else np.flatnonzero(valid)
        if rows.size < self.n_clusters:
            raise ValidationError(
                f"FCM needs at least {self.n_clusters} samples of shape (N, F), got {rows.size} "
                f"of {np.shape(X)}"
            )
        rng = np.random.default_rng(self.seed)
        if rows.size > self.sample:
            rows = rows[rng.choice(rows.size, self.sample, replace=False)]
        # the subsample as feature planes (F, n): a column gather of the band-sequential block
        # when X is its transposed view (as classify_unsupervised passes it), a row gather else
        Xt = np.asarray(X).T
        # (np.take along the columns: the same values as Xt[:, rows] at under half its cost)
        Zt = (np.take(Xt, rows, axis=1) if Xt.flags.c_contiguous else Xt.T[rows].T).astype(np.float64)
        mu, sd = Zt.mean(axis=1), Zt.std(axis=1)
        self.scale_ = (mu, np.where(sd > 1e-9, sd, 1.0))
        Zt -= self.scale_[0][:, None]
        Zt /= self.scale_[1][:, None]
        n = Zt.shape[1]
        # k-means++ initialisation; the squared distance to the nearest centre so far is kept
        # and lowered by each new centre (the same values as recomputing it against all of
        # them, in k instead of k²/2 passes), summed plane by plane over contiguous planes
        first = int(rng.integers(n))
        picks = [first]
        d2 = _sq_dist(Zt, Zt[:, first])
        if self.init_sampling == "race":
            # each pick ∝ d² as an exponential race (see the class docstring): the sample with
            # the smallest E_i / d²_i, E_i ~ Exp(1) drawn once per pick and sample
            race = rng.exponential(size=(self.n_clusters - 1, n))
            with np.errstate(divide="ignore"):
                for j in range(1, self.n_clusters):
                    key = race[j - 1] / d2  # +inf where d² = 0 (a sample already picked)
                    picks.append(int(np.argmin(key)) if np.isfinite(key).any() else int(rng.integers(n)))
                    np.minimum(d2, _sq_dist(Zt, Zt[:, picks[-1]]), out=d2)
        else:
            for _ in range(1, self.n_clusters):
                total = d2.sum()
                picks.append(int(rng.choice(n, p=d2 / total)) if total > 0 else int(rng.integers(n)))
                np.minimum(d2, _sq_dist(Zt, Zt[:, picks[-1]]), out=d2)
        # The iterations run in float32 on reformulated products, samples as columns (numpy's
        # reductions and broadcasts along a short axis are slow): squared distances
        # |z|² + |c|² − 2 z·c as ONE matrix product of the centres augmented with [|c|², 1] and
        # the samples with [1, |z|²]; column sums as vector-matrix products; for m = 2 the
        # weights u^m are a product, not a power. About 6× faster than float64 row-wise
        # broadcasts, with the same centres to ~1e-4 (standardised units). Every (k, n) step
        # writes into one preallocated buffer (a fresh 640 kB array per step costs its page
        # faults each iteration).
        Z32 = Zt.astype(np.float32)  # (F, n)
        Za = np.vstack([Z32, np.ones((1, n), np.float32), (Z32 * Z32).sum(axis=0)[None, :]])
        ones_k = np.ones(self.n_clusters, np.float32)
        ones_n = np.ones(n, np.float32)
        colsum = np.empty(n, np.float32)
        U = np.empty((self.n_clusters, n), np.float32)
        C = np.ascontiguousarray(Z32[:, picks].T)
        power = np.float32(-1.0 / (self.m - 1.0))
        # the centres augmented with [|c|², 1], (k, F + 2), written in place each iteration
        # (np.hstack's allocations and copies: ~10 µs an iteration)
        F = Z32.shape[0]
        Ca = np.empty((self.n_clusters, F + 2), np.float32)
        Ca[:, F + 1] = ones_k
        for it in range(self.max_iter):
            self.n_iter_ = it + 1
            np.multiply(C, np.float32(-2.0), out=Ca[:, :F])
            Ca[:, F] = (C * C).sum(axis=1)
            np.matmul(Ca, Za, out=U)
            # the clamp (OpenCV's SIMD max: 7× numpy's NaN-aware np.maximum here) only when a
            # distance is below it, as in the first iteration, whose centres are samples: the
            # minimum is a read-only pass, half the max's cost (the fit ~1 ms faster), and
            # clamping values ≥ 1e-12 changes none (NaN fails the test: clamped as before)
            if not U.min() >= 1e-12:
                cv2.max(U, 1e-12, dst=U)
            if self.m == 2.0:
                np.reciprocal(U, out=U)
            else:
                np.power(U, power, out=U)
            np.matmul(ones_k, U, out=colsum)
            np.reciprocal(colsum, out=colsum)
            U *= colsum[None, :]
            if self.m == 2.0:
                np.multiply(U, U, out=U)
            else:
                np.power(U, np.float32(self.m), out=U)
            C_new = (Z32 @ U.T).T / (U @ ones_n)[:, None]  # (F, n)·(n, k): BLAS's faster layout
            moved = float(np.max(np.abs(C_new - C)))
            C = C_new
            if moved < self.tol:
                break
        self.centres_ = C.astype(np.float64)
        return self

    def memberships(
        self, X: NDArray[np.floating], *, groups: NDArray[np.floating] | None = None
    ) -> NDArray[np.float32]:
        """Membership of each sample in each cluster, ``(N, n_clusters)``, rows sum to 1.

        With ``groups`` ``(n_clusters, G)`` (e.g. a 0/1 cluster → class table whose rows sum to
        1), the memberships summed per group, ``(N, G)``, without materialising the
        per-cluster ones.
        """
        planes = np.ascontiguousarray(np.asarray(X, dtype=np.float32).T)
        return self._memberships_planar(planes, groups).T

    def _memberships_planar(
        self,
        P: NDArray[np.float32],
        groups: NDArray[np.floating] | None = None,
        *,
        boxes: Sequence[tuple[int, ...]] | None = None,
        shape: tuple[int, int] | None = None,
    ) -> NDArray[np.float32]:
        """:meth:`memberships` of band-sequential samples ``P`` ``(F, N)``, as ``(k or G, N)``.

        Squared distances to the centres in standardised units as ONE float32 matrix product
        per chunk (BLAS): with ``x̃ = x − μ``, ``d² = Σ_f x̃_f²/σ_f² − 2 Σ_f c_f x̃_f/σ_f + |c|²``,
        i.e. ``[x̃; x̃²; 1]`` times a fixed ``(k, 2F + 1)`` matrix. Planes and cluster rows are
        contiguous, so every step is a long vector operation; several times faster than an
        ``(N, k, F)`` broadcast, and well within float32 for centred features.

        With ``boxes`` (rectangles ``(r0, r1, c0, c1, ...)`` of :func:`valid_boxes` on the
        ``(rows, cols)`` grid ``shape`` of the N pixels), only the pixels in them are computed;
        the others are left unset (the caller clears them).
        """
        if self.centres_ is None or self.scale_ is None:
            raise ValidationError("FCM is not fitted: call fit() first")
        mu, sd = self.scale_
        C = self.centres_
        k, F = C.shape
        isd = 1.0 / sd
        A = np.hstack([-2.0 * C * isd[None, :], np.tile(isd**2, (k, 1)), (C * C).sum(axis=1)[:, None]])
        A = A.astype(np.float32)
        Gt = None if groups is None else np.ascontiguousarray(np.asarray(groups, dtype=np.float32).T)
        N = P.shape[1]
        G = k if Gt is None else Gt.shape[0]
        out = np.empty((G, N), dtype=np.float32)
        mu32 = mu.astype(np.float32)[:, None]
        power = np.float32(-1.0 / (self.m - 1.0))
        ones_k = np.ones(k, np.float32)
        # Chunks whose buffers stay in the core's L2 cache (2 MB here): 8192 pixels are ~0.9 MB
        # of (2F + 1, step) samples, distances and class sums; 32768 spilled it (memberships of
        # the 1024 × 768 benchmark crop 19 → 12 ms CPU, of the 0.3 m registration frame 44 →
        # 29 ms). The steps are per pixel, so the chunk size changes no value, with one
        # exception: OpenBLAS adds the sum over the clusters (the vector-matrix product below)
        # in another order on chunks wider than ~16k pixels when k > 8, so with 12 or 16
        # clusters (the retries) memberships move by an ulp or two against 32768-pixel chunks
        # (world epoch 1 of the benchmark, k = 12: labels, road mask and layers unchanged).
        step = 8_192
        # chunks: (first pixel, rows, row length, row stride) of P's pixels; a box's rows are
        # taken as many at a time as fit a chunk, read and written through strided views
        if boxes is None:
            chunks = [(i, 1, min(step, N - i), 0) for i in range(0, N, step)]
        else:
            assert shape is not None
            cols = shape[1]
            chunks = []
            for r0, r1, c0, c1, *_ in boxes:
                nr = max(1, step // (c1 - c0))
                chunks += [(r * cols + c0, min(nr, r1 - r), c1 - c0, cols) for r in range(r0, r1, nr)]
        n_max = max((h * w for _, h, w, _ in chunks), default=0)
        # one set of chunk buffers, reused (fresh ones each chunk cost their page faults); flat,
        # so that each chunk's (rows, n) views are contiguous (matmul's out must be)
        buf_f = np.empty((2 * F + 1) * n_max, dtype=np.float32)
        d2_f = np.empty(k * n_max, dtype=np.float32)
        g_f = None if Gt is None else np.empty(G * n_max, dtype=np.float32)
        norm_f = np.empty(n_max, dtype=np.float32)
        for i, h, w, stride in chunks:
            n = h * w
            buf = buf_f[: (2 * F + 1) * n].reshape(2 * F + 1, n)
            xc, xx = buf[:F], buf[F : 2 * F]
            if h == 1:
                np.subtract(P[:, i : i + n], mu32, out=xc)
            else:  # h rows of w pixels, `stride` apart
                rows_ = np.lib.stride_tricks.as_strided(
                    P[:, i:], (F, h, w), (P.strides[0], stride * P.strides[1], P.strides[1]), writeable=False
                )
                np.subtract(rows_, mu32[:, :, None], out=xc.reshape(F, h, w))
            np.multiply(xc, xc, out=xx)
            buf[2 * F] = 1.0
            d2 = d2_f[: k * n].reshape(k, n)
            np.matmul(A, buf, out=d2)
            if not d2.min() >= 1e-12:  # the clamp only when needed (see fit)
                cv2.max(d2, 1e-12, dst=d2)  # OpenCV's SIMD max: 7× numpy's NaN-aware np.maximum
            inv = np.reciprocal(d2, out=d2) if self.m == 2.0 else np.power(d2, power, out=d2)
            norm = norm_f[:n]
            np.matmul(ones_k, inv, out=norm)
            np.reciprocal(norm, out=norm)
            if Gt is not None and g_f is not None:
                inv = np.matmul(Gt, inv, out=g_f[: G * n].reshape(G, n))
            if h == 1:
                np.multiply(inv, norm[None, :], out=out[:, i : i + n])
            else:
                dst = np.lib.stride_tricks.as_strided(
                    out[:, i:], (G, h, w), (out.strides[0], stride * out.strides[1], out.strides[1])
                )
                np.multiply(inv.reshape(G, h, w), norm.reshape(1, h, w), out=dst)
        return out

    @property
    def centres(self) -> NDArray[np.float64]:
        """Cluster centres in the original feature units, ``(n_clusters, F)``."""
        if self.centres_ is None or self.scale_ is None:
            raise ValidationError("FCM is not fitted: call fit() first")
        mu, sd = self.scale_
        return self.centres_ * sd + mu


def label_clusters(centres: NDArray[np.float64], names: tuple[str, ...]) -> NDArray[np.int64]:
    """Name each cluster a class by explicit rules on its centre (feature units of
    :func:`pixel_features`). The rules, in order (first match wins):

    Colour images (L, a, b, exg, texture). Texture thresholds are relative to the clusters of
    the same image (their median, but at least 1.5 × the smoothest cluster's), so they hold
    across GSDs and sensors:

    1. **water**: blue (b* < −8), dark (L < 55) and smoother than the median cluster;
    2. **vegetation**: green (excess green > 0.04, or a* < −6) and not blue (b* > −8);
    3. **road**: grey (chroma √(a² + b²) < 16), 15 ≤ L ≤ 72, texture at most twice the median
       cluster's (asphalt wears and carries markings);
    4. **bare**: bright and yellowish (L > 55, b* > 8), smoother than the median cluster;
    5. **urban**: textured (above the median), a saturated roof colour (a* > 12) or very bright (L > 80);
    6. **other**: anything else.

    Grey images (L, texture, context): no colour, so water cannot be told apart.

    1. **road**: smooth (texture below the median cluster's) and of mid to dark tone (L between
       the 15th and 65th percentile of cluster tones), and not darker than its surroundings by
       more than 12 (which marks shadows and tree crowns) — and of the clusters that pass,
       only the smoothest: roads are a few per cent of a scene, one cluster already holds
       more pixels than them, and a second one admitted by the tone window is pavement, roofs
       or yards (SpaceNet Vegas, FCM seeds 0–5: the seeds with two road clusters scored 0.17–0.22,
       those with one 0.50–0.57);
    2. **vegetation**: dark (L below the 30th percentile) and textured;
    3. **urban**: bright (L above the 75th percentile);
    4. **bare**: the rest of the smooth clusters; **other**: the rest.

    Grey images with the road cue (L, texture, context, ridge — :data:`FEATURES_GREY_CUE`,
    what ``classify_unsupervised(road_cue=True)`` clusters grey images on), :func:`_label_grey_cue`:

    1. **road**: of the smooth clusters (texture below the median cluster's) of mid to dark
       tone (L at most the 65th percentile of cluster tones) not darker than their
       surroundings by more than 12, the one with the strongest road cue (oriented dark
       ridge, :func:`tan_gis.imagery.road_cue.road_ridge_cue`); no lower tone bound, since the
       cue, not the tone, now tells the road (on SpaceNet Vegas its cluster is the second
       darkest of eight, L ≈ 24, below the old 15th-percentile bound);
    2. the other clusters as for grey images without the cue (rule 1's other candidates urban).
    """
    if names == FEATURES_GREY_CUE:
        return _label_grey_cue(centres)
    n = centres.shape[0]
    out = np.full(n, OTHER, dtype=np.int64)
    c = dict(zip(names, centres.T, strict=True))
    if names == FEATURES_RGB:
        L, a, b, exg, tex = (
            c["L"],
            c["a"] - 128 * (c["a"].mean() > 60),
            c["b"] - 128 * (c["b"].mean() > 60),
            c["exg"],
            c["texture"],
        )
        chroma = np.hypot(a, b)
        # "Smooth" is relative to this image's clusters, but never finer than 1.5 × the smoothest
        # one (on a uniform scene the median would split alike clusters arbitrarily).
        t_med = max(float(np.median(tex)), 1.5 * float(tex.min()))
        for k in range(n):
            if b[k] < -8 and L[k] < 55 and tex[k] <= t_med:
                out[k] = WATER
            elif (exg[k] > 0.04 or a[k] < -6) and b[k] > -8:
                out[k] = VEGETATION
            elif chroma[k] < 16 and 15 <= L[k] <= 72 and tex[k] <= 2.0 * t_med:
                out[k] = ROAD
            elif L[k] > 55 and b[k] > 8 and tex[k] <= t_med:
                out[k] = BARE
            elif tex[k] > t_med or a[k] > 12 or L[k] > 80:
                out[k] = URBAN
        return out
    L, tex, ctx = c["L"], c["texture"], c["context"]
    t_med = max(float(np.median(tex)), 1.5 * float(tex.min()))
    l15, l30, l65, l75 = np.percentile(L, [15, 30, 65, 75])
    road_like = (tex <= t_med) & (l15 <= L) & (L <= l65) & (ctx < 12)
    road = int(np.argmin(np.where(road_like, tex, np.inf))) if road_like.any() else -1
    for k in range(n):
        if k == road:
            out[k] = ROAD
        elif road_like[k]:
            out[k] = URBAN  # smooth paved surfaces and roofs of a road's tone
        elif L[k] < l30 and tex[k] > t_med:
            out[k] = VEGETATION
        elif L[k] > l75:
            out[k] = URBAN
        elif tex[k] <= t_med:
            out[k] = BARE
    return out


def _label_grey_cue(centres: NDArray[np.float64]) -> NDArray[np.int64]:
    """:func:`label_clusters` of grey clusters with the road cue, ``centres`` ``(k, 4)`` in
    the columns of :data:`FEATURES_GREY_CUE`: the road is the road-like cluster with the
    strongest cue; every other cluster is named by the grey rules without the cue."""
    out = label_clusters(centres[:, :3], FEATURES_GREY)
    L, tex, ctx, cue = centres.T
    t_med = max(float(np.median(tex)), 1.5 * float(tex.min()))
    road_like = (tex <= t_med) & (L <= np.percentile(L, 65)) & (ctx < 12)
    out[out == ROAD] = URBAN  # the tone rule's pick is a smooth surface of a road's tone
    if road_like.any():
        out[int(np.argmax(np.where(road_like, cue, -np.inf)))] = ROAD
    return out


def _with_road_cue(planes: NDArray[np.float32], image: GeoImage) -> NDArray[np.float32]:
    """The grey feature planes ``(3, rows, cols)`` of :func:`_feature_planes` with the road cue
    (:func:`tan_gis.imagery.road_cue.road_ridge_cue` of the tone) as a fourth plane,
    ``(4, rows, cols)`` C-contiguous float32 (columns :data:`FEATURES_GREY_CUE`)."""
    out = np.empty((4, *planes.shape[1:]), dtype=np.float32)
    out[:3] = planes
    out[3] = road_ridge_cue(planes[0], image.gsd_m, valid=image.valid)
    return out


@dataclass(frozen=True, eq=False)
class Classification:
    """Per-pixel class memberships and labels.

    Attributes
    ----------
    memberships : (rows, cols, 6) ndarray of float32
        Membership of each pixel in each of :data:`CLASSES` (sums to 1; 0 where invalid).
    labels : (rows, cols) ndarray of int8
        Most likely class, −1 where the image is invalid.
    cluster_classes : (n_clusters,) ndarray of int
        The class given to each cluster (unsupervised) — for inspection.
    """

    memberships: NDArray[np.float32]
    labels: NDArray[np.int8]
    cluster_classes: NDArray[np.int64]

    @staticmethod
    def from_mask(road: NDArray[np.bool_], valid: NDArray[np.bool_]) -> Classification:
        """A given road mask (e.g. a CNN's output or a labelled mask) as a classification:
        road membership 1 on the mask, ``other`` elsewhere, −1 labels where invalid."""
        road = np.asarray(road, dtype=bool)
        if road.shape != valid.shape:
            raise ValidationError(f"road mask {road.shape} does not match the image {valid.shape}")
        labels = np.where(valid, np.where(road, ROAD, OTHER), -1).astype(np.int8)
        return Classification.from_labels(labels, np.array([ROAD, OTHER], dtype=np.int64))

    @staticmethod
    def from_labels(labels: NDArray[np.int8], cluster_classes: NDArray[np.int64]) -> Classification:
        """Hard ``labels`` ``(rows, cols)`` (class indices of :data:`CLASSES`, −1 invalid) as a
        classification: membership 1 in each pixel's class, 0 elsewhere and where invalid."""
        labels = np.asarray(labels)
        if labels.dtype.kind not in "iu" or (
            labels.size and not (-1 <= int(labels.min()) and int(labels.max()) < len(CLASSES))
        ):
            raise ValidationError(
                f"classification labels must be whole class indices 0–{len(CLASSES) - 1} or −1 "
                f"(invalid), got dtype {labels.dtype}"
                + (
                    f", values {int(labels.min())}–{int(labels.max())}"
                    if labels.dtype.kind in "iu" and labels.size
                    else ""
                )
            )
        # one row of a table per pixel (the −1 row is all zeros): the same values as six
        # strided plane writes into the (rows, cols, 6) array, at about 0.6 of their time
        table = np.vstack([np.eye(len(CLASSES), dtype=np.float32), np.zeros((1, len(CLASSES)), np.float32)])
        return Classification(np.take(table, labels, axis=0), labels, cluster_classes)

    def fraction(self, cls: int) -> float:
        """Fraction of the valid pixels labelled ``cls``."""
        valid = self.labels >= 0
        return float((self.labels[valid] == cls).mean()) if valid.any() else 0.0


def classify_unsupervised(
    image: GeoImage,
    *,
    n_clusters: int = 8,
    seed: int = 0,
    retries: int = 2,
    tol: float = 1e-4,
    road_cue: bool = False,
) -> Classification:
    """Fuzzy C-Means on :func:`pixel_features`, clusters named by :func:`label_clusters`.

    ``tol`` is the fit's stopping rule (:attr:`FuzzyCMeans.tol`, in standard deviations of
    the features). Measured with 1e-2 instead of 1e-4 (``benchmarks/bench_extract.py``, one
    core): classification of the 1024 × 768 world crop 114 → 94 ms CPU, whole chain 604 →
    577 ms; Wiedemann quality unchanged on the seed-11 world (0.332 → 0.331, 0.405 → 0.404)
    but APLS 0.29 → 0.24 and 0.21 → 0.17, and SpaceNet Vegas 0.57 → 0.53 (median over FCM
    seeds 0–4 0.51 → 0.53): 0.1 % of the labels change, and the road network's connections
    notice. So the default stays 1e-4.

    With ``road_cue=True``, grey images are clustered on :data:`FEATURES_GREY_CUE`:
    :func:`pixel_features` plus the road cue of :func:`tan_gis.imagery.road_cue.road_ridge_cue`
    (oriented dark-ridge strength at road half-widths), in which asphalt is a mode of its own,
    and the road is the road-like cluster with the strongest cue (:func:`label_clusters`);
    colour images are unaffected. Measured on SpaceNet Vegas through the whole chain
    (``benchmarks/bench_extract.py``), quality at 2 m over FCM seeds 0–4: without the cue
    0.57 / 0.20 / 0.52 / 0.50 / 0.51, with it 0.45 / 0.45 / 0.47 / 0.46 / 0.48 (seeds 5–9
    0.46–0.47): the road cluster is the same one at every seed, but the best seed's figure
    falls — the cue also follows dark edge lines (a kerb line 15 m off the middle street's
    labelled centreline) and finds a dark street the truth does not hold (correctness 0.84 →
    0.64–0.71). So it is off by default. It costs 9 ms of CPU (79 → 88 ms) in the
    classification of a 1024 × 768 grey image at 0.3 m (one core).

    Roads cover a few per cent of most scenes, so with few clusters asphalt can end up inside a
    mixed cluster and no cluster is named road. Then the clustering is repeated with 1.5× and
    2× as many clusters (``retries`` times at most) until one is.
    """
    return _fit_and_classify(
        image, n_clusters=n_clusters, seed=seed, retries=retries, tol=tol, road_cue=road_cue
    )[0]


def fit_classifier(
    image: GeoImage,
    *,
    n_clusters: int = 8,
    seed: int = 0,
    retries: int = 2,
    tol: float = 1e-4,
    road_cue: bool = False,
) -> tuple[Classification, ClassifierModel]:
    """:func:`classify_unsupervised` (the same classification, bit for bit) and its fitted model.

    Returns
    -------
    Classification
        As :func:`classify_unsupervised` gives it.
    ClassifierModel
        The fitted clustering, its feature names and cluster → class table
        (:class:`tan_gis.imagery.model.ClassifierModel`; no scene context yet: the caller adds
        it with ``with_context``), for :func:`classify_with_model` on other pixels.
    """
    from tan_gis.imagery.model import ClassifierModel

    cls, fcm, names = _fit_and_classify(
        image, n_clusters=n_clusters, seed=seed, retries=retries, tol=tol, road_cue=road_cue
    )
    return cls, ClassifierModel.from_fcm(fcm, cls.cluster_classes, names)


def _fit_and_classify(
    image: GeoImage, *, n_clusters: int, seed: int, retries: int, tol: float, road_cue: bool
) -> tuple[Classification, FuzzyCMeans, tuple[str, ...]]:
    """The body of :func:`classify_unsupervised`, also returning the fitted FCM and the
    feature names."""
    planes, names = _feature_planes(image, valid_only=True)  # invalid pixels are cleared
    if road_cue and names == FEATURES_GREY:  # grey: the cue as a 4th channel (_with_road_cue)
        planes, names = _with_road_cue(planes, image), FEATURES_GREY_CUE
    F, rows, cols = planes.shape
    P = planes.reshape(F, -1)
    X = P.T  # (N, F) view: FCM fits on a subsample of its valid rows
    valid = image.valid.reshape(-1)
    for attempt in range(retries + 1):
        k = int(round(n_clusters * (1.0 + 0.5 * attempt)))
        fcm = FuzzyCMeans(n_clusters=k, seed=seed, tol=tol).fit(X, valid=valid)
        classes = label_clusters(fcm.centres, names)
        if ROAD in classes:
            break
    return _classification(fcm, classes, P, valid, rows, cols), fcm, names


def _classification(
    fcm: FuzzyCMeans,
    classes: NDArray[np.int64],
    P: NDArray[np.float32],
    valid: NDArray[np.bool_],
    rows: int,
    cols: int,
) -> Classification:
    """The :class:`Classification` of feature planes ``P`` ``(F, rows · cols)`` by a fitted FCM
    and its cluster → class table ``classes`` ``(k,)``; ``valid`` ``(rows · cols,)``."""
    to_class = np.zeros((len(classes), len(CLASSES)), dtype=np.float32)
    to_class[np.arange(len(classes)), classes] = 1.0
    all_valid = bool(valid.all())
    # Invalid pixels get memberships 0 and label −1 whatever their argmax, so a rectified
    # frame (half outside its footprint) clears and labels on bands of rows around its valid
    # pixels (valid_boxes): the rows and ends of rows outside them are cleared by slices, the
    # argmax and masked clearing run inside them only. The same per-pixel operations, so the
    # same values (11.5 → 7 ms and 4.8 → ~2.5 ms on a 1280 × 1238 frame).
    boxes = None if all_valid else valid_boxes(valid.reshape(rows, cols), box_px=_BOX_PX)
    # cluster memberships summed per class, (6, N), computed inside the boxes only (a frame's
    # invalid half is cleared below without being computed: 0.3 m frame 29 → ~19 ms CPU)
    M = fcm._memberships_planar(P, to_class, boxes=boxes, shape=(rows, cols))
    N = M.shape[1]
    # the argmax over the 6 class planes (first maximum wins, as np.argmax): _first_argmax
    if boxes is None:
        if not all_valid:
            invalid = ~valid
            # a broadcast masked copy: a third of the cost of boolean indexing of the (6, N) block
            np.copyto(M, np.float32(0.0), where=invalid[None, :])
        labels = _first_argmax(M.reshape(M.shape[0], 1, N)).reshape(N).view(np.int8)
        if not all_valid:
            np.copyto(labels, np.int8(-1), where=invalid)
    else:
        M3 = M.reshape(-1, rows, cols)
        invalid2 = ~valid.reshape(rows, cols)
        labels = np.full(N, -1, dtype=np.int8)
        lab2 = labels.reshape(rows, cols)
        done = 0  # rows cleared or labelled so far (the bands are disjoint, in row order)
        for r0, r1, c0, c1, *_ in boxes:
            M3[:, done:r0] = 0.0
            M3[:, r0:r1, :c0] = 0.0
            M3[:, r0:r1, c1:] = 0.0
            sub, inv = M3[:, r0:r1, c0:c1], invalid2[r0:r1, c0:c1]
            np.copyto(sub, np.float32(0.0), where=inv[None])
            arg = _first_argmax(sub).view(np.int8)
            np.copyto(arg, np.int8(-1), where=inv)
            lab2[r0:r1, c0:c1] = arg
            done = r1
        M3[:, done:] = 0.0
    memberships = M.reshape(-1, rows, cols).transpose(1, 2, 0)  # (rows, cols, 6), class planes contiguous
    return Classification(memberships, labels.reshape(rows, cols), classes)


def _first_argmax(M: NDArray[np.float32]) -> NDArray[np.uint8]:
    """``np.argmax(M, axis=0)`` of class planes ``M`` ``(C, h, w)`` float32 (each plane rows
    of contiguous values, e.g. a window of larger planes), as ``(h, w)`` uint8: the first
    maximum wins.

    As whole-plane comparisons: numpy's argmax along a short axis is a slow per-pixel loop.
    In OpenCV: a 0/255 mask of "better" by ``cv2.compare`` and the class written through it
    by ``cv2.copyTo`` (numpy's masked copy branches per pixel: 5.7 → ~3 ms on the benchmark
    crop, 5× on noisy memberships); the same labels, ``tests/imagery/test_feature_planes.py``.
    """
    best = M[0].copy()
    arg = np.zeros(best.shape, dtype=np.uint8)
    fill = np.empty(best.shape, dtype=np.uint8)
    for c in range(1, M.shape[0]):
        better = cv2.compare(M[c], best, cv2.CMP_GT)
        cv2.max(best, M[c], dst=best)  # OpenCV's SIMD max (numpy's NaN-aware one is slower)
        fill[...] = c
        cv2.copyTo(fill, better, dst=arg)
    return arg


def classify_with_model(
    image: GeoImage,
    model: ClassifierModel,
    *,
    warm_iter: int = 0,
    restandardise: bool = False,
    seed: int = 0,
    sample: int = 20_000,
) -> Classification:
    """Classify ``image`` with a stored model: no random start, no rank rules.

    Memberships come from the model's centres, classes from its cluster → class table
    (``model.classes``), so pixels that the model's image called road are called road here
    whatever this image's own clustering would have named them.

    Parameters
    ----------
    image : GeoImage
        Pixels to classify, at the working resolution. A colour image classified by a grey
        model is reduced to its luminance (:attr:`GeoImage.grey`) first.
    model : ClassifierModel
        The fitted model (:func:`fit_classifier`, or one stored in a reference DB).
    warm_iter : int
        Fuzzy C-Means iterations on this image's valid pixels (a seeded subsample of
        ``sample``) starting from the model's centres, the class table kept (0: the centres
        as stored). Lets the centres follow a change of illumination or season.
    restandardise : bool
        Standardise the features by this image's own mean and standard deviation instead of
        the model's (the centres then stay where they are relative to the image's spread: a
        per-feature affine change of radiometry cancels).
    seed, sample : int
        Seed and size of the subsample for ``restandardise`` and ``warm_iter``.

    Returns
    -------
    Classification
        ``(rows, cols, 6)`` memberships and ``(rows, cols)`` labels on ``image``'s pixels;
        ``cluster_classes`` is ``model.classes``.

    Raises
    ------
    ValidationError
        A grey image with a colour model, a negative ``warm_iter``, or an image without
        enough valid pixels to adapt on.
    """
    if warm_iter < 0:
        raise ValidationError(f"classify_with_model: warm_iter must be ≥ 0, got {warm_iter}")
    if model.names != FEATURES_RGB and image.data.shape[2] == 3:
        image = GeoImage(
            image.grey[..., None], image.valid, image.transform, image.crs, image.gsd_m, image.name
        )
    planes, names = _feature_planes(image, valid_only=True)  # invalid pixels are cleared
    if model.names == FEATURES_GREY_CUE and names == FEATURES_GREY:
        planes, names = _with_road_cue(planes, image), FEATURES_GREY_CUE
    if names != model.names:
        raise ValidationError(
            f"classify_with_model: image {image.name!r} has features {list(names)}, the model "
            f"was fitted on {list(model.names)}"
        )
    F, rows, cols = planes.shape
    P = planes.reshape(F, -1)
    valid = image.valid.reshape(-1)
    fcm = model.fcm()
    if warm_iter or restandardise:
        idx = np.flatnonzero(valid)
        if idx.size < fcm.n_clusters:
            raise ValidationError(
                f"classify_with_model: image {image.name!r} has {idx.size} valid pixels, "
                f"fewer than the model's {fcm.n_clusters} clusters"
            )
        rng = np.random.default_rng(seed)
        if idx.size > sample:
            idx = np.sort(rng.choice(idx.size, sample, replace=False))
            idx = np.flatnonzero(valid)[idx]
        S = np.ascontiguousarray(P[:, idx])  # (F, n)
        if restandardise:
            mu, sd = S.astype(np.float64).mean(axis=1), S.astype(np.float64).std(axis=1)
            fcm.scale_ = (mu, np.where(sd > 1e-9, sd, 1.0))
        assert fcm.scale_ is not None and fcm.centres_ is not None
        mu, sd = fcm.scale_
        S64 = S.astype(np.float64)
        for _ in range(warm_iter):
            # one Bezdek update: memberships from the current centres, centres the u^m-weighted
            # means (FuzzyCMeans.fit cannot start from given centres; its memberships can)
            U = fcm._memberships_planar(S).astype(np.float64)  # (k, n)
            W = U * U if fcm.m == 2.0 else U**fcm.m
            wsum = W.sum(axis=1)
            C = (W @ S64.T) / np.maximum(wsum, 1e-12)[:, None]  # (k, F), feature units
            moved = wsum > 1e-6 * S.shape[1]  # an emptied cluster keeps its centre
            fcm.centres_ = np.where(moved[:, None], (C - mu) / sd, fcm.centres_)
    return _classification(fcm, model.classes.copy(), P, valid, rows, cols)
