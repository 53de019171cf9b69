"""Land-cover classification: per-pixel features, Fuzzy C-Means, rule-based cluster labels.

Classes (:data:`CLASSES`): road, water, vegetation, urban, bare, other. The unsupervised default
needs no training data: pixels are clustered with Fuzzy C-Means (vectorised numpy, k-means++
initialisation, seeded) on colour and texture, and each cluster is named by explicit rules on
its centre (:func:`label_clusters`). The result keeps per-pixel class *memberships*, not only
hard labels, so later stages can threshold adaptively.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.imagery.raster import GeoImage

__all__ = [
    "CLASSES",
    "Classification",
    "FuzzyCMeans",
    "classify_unsupervised",
    "label_clusters",
    "pixel_features",
]

CLASSES: tuple[str, ...] = ("road", "water", "vegetation", "urban", "bare", "other")
ROAD, WATER, VEGETATION, URBAN, BARE, OTHER = range(6)

#: Names of the columns of :func:`pixel_features`, colour case and grey case.
FEATURES_RGB = ("L", "a", "b", "exg", "texture")
FEATURES_GREY = ("L", "texture", "context")


def pixel_features(image: GeoImage) -> tuple[NDArray[np.float32], tuple[str, ...]]:
    """Per-pixel features ``(rows, cols, F)`` in physical units, and their names.

    - ``L, a, b``: CIE Lab of the stretched RGB (L in 0–100);
    - ``exg``: excess green ``2g − r − b`` of chromaticities (vegetation index, −1…2);
    - ``texture``: local standard deviation of L over a 1.5 m window;
    - ``context`` (grey images): local mean of L over 6 m minus L (dark-on-bright structure).
    """
    win = max(3, int(round(1.5 / image.gsd_m)) | 1)
    L = image.grey * 100.0
    mean = cv2.blur(L, (win, win))
    sq = cv2.blur(L * L, (win, win))
    texture = np.sqrt(np.clip(sq - mean * mean, 0, None))
    if image.data.shape[2] == 3:
        lab = cv2.cvtColor(np.ascontiguousarray(image.data), cv2.COLOR_RGB2Lab)
        rgb = image.data
        s = rgb.sum(axis=2) + 1e-6
        exg = (2 * rgb[..., 1] - rgb[..., 0] - rgb[..., 2]) / s
        feats = np.dstack([lab[..., 0], lab[..., 1], lab[..., 2], exg, texture])
        return feats.astype(np.float32), FEATURES_RGB
    big = max(3, int(round(6.0 / image.gsd_m)) | 1)
    context = cv2.blur(L, (big, big)) - L
    return np.dstack([L, texture, context]).astype(np.float32), FEATURES_GREY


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
    """

    n_clusters: int = 8
    m: float = 2.0
    max_iter: int = 60
    tol: float = 1e-4
    seed: int = 0
    sample: int = 20_000
    centres_: NDArray[np.float64] | None = None
    scale_: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None

    def _z(self, X: NDArray[np.floating]) -> NDArray[np.float64]:
        assert self.scale_ is not None
        mu, sd = self.scale_
        return (np.asarray(X, dtype=np.float64) - mu) / sd

    def fit(self, X: NDArray[np.floating]) -> FuzzyCMeans:
        """Fit centres to samples ``X`` ``(N, F)``."""
        if self.m <= 1:
            raise ValidationError(f"FCM fuzzifier m must be > 1, got {self.m}")
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] < self.n_clusters:
            raise ValidationError(
                f"FCM needs at least {self.n_clusters} samples of shape (N, F), got {X.shape}"
            )
        rng = np.random.default_rng(self.seed)
        if X.shape[0] > self.sample:
            X = X[rng.choice(X.shape[0], self.sample, replace=False)]
        mu, sd = X.mean(axis=0), X.std(axis=0)
        self.scale_ = (mu, np.where(sd > 1e-9, sd, 1.0))
        Z = self._z(X)
        # k-means++ initialisation
        centres = [Z[rng.integers(Z.shape[0])]]
        for _ in range(1, self.n_clusters):
            d2 = np.min(((Z[:, None, :] - np.asarray(centres)[None]) ** 2).sum(-1), axis=1)
            centres.append(
                Z[rng.choice(Z.shape[0], p=d2 / d2.sum())] if d2.sum() > 0 else Z[rng.integers(Z.shape[0])]
            )
        C = np.asarray(centres)
        for _ in range(self.max_iter):
            U = self._memberships_z(Z, C)
            W = U**self.m
            C_new = (W.T @ Z) / W.sum(axis=0)[:, None]
            moved = float(np.max(np.abs(C_new - C)))
            C = C_new
            if moved < self.tol:
                break
        self.centres_ = C
        return self

    def _memberships_z(self, Z: NDArray[np.float64], C: NDArray[np.float64]) -> NDArray[np.float64]:
        d2 = (
            np.maximum((Z * Z).sum(axis=1)[:, None] + (C * C).sum(axis=1)[None, :] - 2.0 * (Z @ C.T), 0.0)
            + 1e-12
        )
        inv = 1.0 / d2 if self.m == 2.0 else d2 ** (-1.0 / (self.m - 1.0))  # m = 2: no pow
        return inv / inv.sum(axis=1, keepdims=True)

    def memberships(self, X: NDArray[np.floating]) -> NDArray[np.float32]:
        """Membership of each sample in each cluster, ``(N, n_clusters)``, rows sum to 1.

        Squared distances as ``|z|² + |c|² − 2 z·c`` with one float32 matrix product per chunk
        (BLAS) rather than an ``(N, k, F)`` broadcast: several times faster on large images, and
        well within float32 for standardised features.
        """
        if self.centres_ is None or self.scale_ is None:
            raise ValidationError("FCM is not fitted: call fit() first")
        mu, sd = (v.astype(np.float32) for v in self.scale_)
        C = self.centres_.astype(np.float32)
        c2 = (C * C).sum(axis=1)
        power = np.float32(-1.0 / (self.m - 1.0))
        out = np.empty((X.shape[0], self.n_clusters), dtype=np.float32)
        step = 262_144
        for i in range(0, X.shape[0], step):
            Z = (np.asarray(X[i : i + step], dtype=np.float32) - mu) / sd
            d2 = (Z * Z).sum(axis=1)[:, None] + c2[None, :] - 2.0 * (Z @ C.T)
            np.maximum(d2, 1e-12, out=d2)
            inv = np.reciprocal(d2) if self.m == 2.0 else d2**power
            out[i : i + step] = inv / inv.sum(axis=1, keepdims=True)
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
       more than 12 (which marks shadows and tree crowns);
    2. **vegetation**: dark (L below the 30th percentile) and textured;
    3. **urban**: bright (L above the 75th percentile);
    4. **bare**: the rest of the smooth clusters; **other**: the rest.
    """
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
    for k in range(n):
        if tex[k] <= t_med and l15 <= L[k] <= l65 and ctx[k] < 12:
            out[k] = ROAD
        elif L[k] < l30 and tex[k] > t_med:
            out[k] = VEGETATION
        elif L[k] > l75:
            out[k] = URBAN
        elif tex[k] <= t_med:
            out[k] = BARE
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
        m = np.zeros((*road.shape, len(CLASSES)), dtype=np.float32)
        m[..., ROAD] = road & valid
        m[..., OTHER] = ~road & valid
        labels = np.where(valid, np.where(road, ROAD, OTHER), -1).astype(np.int8)
        return Classification(m, labels, np.array([ROAD, OTHER], dtype=np.int64))

    def fraction(self, cls: int) -> float:
        """Fraction of the valid pixels labelled ``cls``."""
        valid = self.labels >= 0
        return float((self.labels[valid] == cls).mean()) if valid.any() else 0.0


def classify_unsupervised(
    image: GeoImage, *, n_clusters: int = 8, seed: int = 0, retries: int = 2
) -> Classification:
    """Fuzzy C-Means on :func:`pixel_features`, clusters named by :func:`label_clusters`.

    Roads cover a few per cent of most scenes, so with few clusters asphalt can end up inside a
    mixed cluster and no cluster is named road. Then the clustering is repeated with 1.5× and
    2× as many clusters (``retries`` times at most) until one is.
    """
    feats, names = pixel_features(image)
    rows, cols, F = feats.shape
    X = feats.reshape(-1, F)
    valid = image.valid.reshape(-1)
    for attempt in range(retries + 1):
        k = int(round(n_clusters * (1.0 + 0.5 * attempt)))
        fcm = FuzzyCMeans(n_clusters=k, seed=seed).fit(X[valid])
        classes = label_clusters(fcm.centres, names)
        if ROAD in classes:
            break
    U = fcm.memberships(X)  # (N, k)
    to_class = np.zeros((len(classes), len(CLASSES)), dtype=np.float32)
    to_class[np.arange(len(classes)), classes] = 1.0
    M = U @ to_class  # cluster memberships summed per class, one BLAS product
    M[~valid] = 0.0
    labels = np.where(valid, M.argmax(axis=1), -1).astype(np.int8)
    return Classification(M.reshape(rows, cols, -1), labels.reshape(rows, cols), classes)
