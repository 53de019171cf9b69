"""Supervised road classification: a random forest on per-pixel features, trained on image +
mask pairs, stored in skops' safe format (never unpickled).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from sklearn.ensemble import RandomForestClassifier

from tan_gis._errors import FileFormatError, ValidationError
from tan_gis.imagery.classify import CLASSES, FEATURES_RGB, OTHER, ROAD, Classification, pixel_features
from tan_gis.imagery.raster import GeoImage

__all__ = ["SupervisedRoadClassifier", "load_model", "save_model", "training_features"]

MODEL_VERSION = 2  # 2: ridge, coherence and relative-colour features

#: Types a model file may contain; anything else in a file is refused before it is loaded.
_ALLOWED_TYPES = {
    "sklearn.ensemble._forest.RandomForestClassifier",
    "sklearn.tree._classes.DecisionTreeClassifier",
    "sklearn.tree._tree.Tree",
    "numpy.ndarray",
    "numpy.dtype",
    "numpy.float64",
    "numpy.int64",
    "builtins.dict",
    "builtins.list",
    "builtins.tuple",
    "builtins.str",
    "builtins.int",
    "builtins.float",
}


def _hessian_eigenvalues(L: NDArray[np.float32], sigma_px: float) -> tuple[NDArray[np.float32], ...]:
    """Eigenvalues ``(larger, smaller)`` of the Hessian of ``L`` ``(rows, cols)`` smoothed by a
    Gaussian of ``sigma_px``, scale-normalised (× σ²): a bright ridge (a dirt track on dark
    fields) has a strongly negative smaller one, a dark ridge a strongly positive larger one.

    Hand-written with OpenCV (Gaussian, then 3 × 3 Sobel second derivatives) rather than
    ``skimage.feature.hessian_matrix``: the same quantity in float32, several times faster.
    """
    g = cv2.GaussianBlur(L, (0, 0), sigma_px)
    dxx = cv2.Sobel(g, cv2.CV_32F, 2, 0, ksize=3)
    dyy = cv2.Sobel(g, cv2.CV_32F, 0, 2, ksize=3)
    dxy = cv2.Sobel(g, cv2.CV_32F, 1, 1, ksize=3)
    half_trace = 0.5 * (dxx + dyy)
    root = 0.5 * np.sqrt((dxx - dyy) ** 2 + 4.0 * dxy * dxy)
    s2 = np.float32(sigma_px * sigma_px)
    return (
        np.asarray((half_trace + root) * s2, dtype=np.float32),
        np.asarray((half_trace - root) * s2, dtype=np.float32),
    )


def _coherence(L: NDArray[np.float32], sigma_px: float) -> NDArray[np.float32]:
    """Gradient-orientation coherence ``(λ1 − λ2) / (λ1 + λ2)`` of the structure tensor of
    ``L`` integrated over a Gaussian of ``sigma_px``, in [0, 1]: 1 where all gradients are
    parallel (the two edges of a road), near 0 on isotropic texture (crops, scrub, roofs).

    Hand-written with OpenCV for the same reason as :func:`_hessian_eigenvalues`.
    """
    gx = cv2.Sobel(L, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(L, cv2.CV_32F, 0, 1, ksize=3)
    jxx = cv2.GaussianBlur(gx * gx, (0, 0), sigma_px)
    jyy = cv2.GaussianBlur(gy * gy, (0, 0), sigma_px)
    jxy = cv2.GaussianBlur(gx * gy, (0, 0), sigma_px)
    return np.asarray(np.sqrt((jxx - jyy) ** 2 + 4.0 * jxy * jxy) / (jxx + jyy + 1e-3), dtype=np.float32)


#: Scales (metres) of the ridge (Hessian) and orientation-coherence features.
RIDGE_SCALES_M = (1.0, 2.0, 3.5)
COHERENCE_SCALES_M = (2.0, 5.0)


def training_features(image: GeoImage) -> tuple[NDArray[np.float32], tuple[str, ...]]:
    """Features for the supervised model, ``(rows, cols, F)`` float32, and their names.

    - :func:`pixel_features` (colour or grey tone, texture), the tone and colour (L, a, b, or
      the grey tone) *relative to the scene*: minus their median over the image's valid
      pixels. Absolute tone and colour are left out: a model trained on an ochre desert
      village then sees a green field scene's track as brighter than its surroundings, as it
      is, rather than as a colour it never saw (a forest splits on absolute values first);
    - multi-scale context: local mean minus tone and texture at 4 m and 10 m;
    - ridge strength: the two scale-normalised Hessian eigenvalues of the tone at 1, 2 and
      3.5 m (roads are bright or dark ridges of their width);
    - gradient-orientation coherence at 2 m and 5 m (a road's two edges are parallel, the
      texture of fields and villages is not).

    Measured (``benchmarks/bench_extract.py``, DeepGlobe leave-one-out, images 104 / 113 /
    343): the ridge, coherence and relative-colour features raise the per-pixel ROC AUC on the
    left-out image from 0.82 / 0.75 / 0.64 to 0.86 / 0.87 / 0.88, and the mean quality of the
    road mask's centrelines from 0.038 to 0.090 (Otsu baseline 0.002).
    """
    base, names = pixel_features(image)
    L = np.ascontiguousarray(image.grey, dtype=np.float32) * np.float32(100.0)
    extra: list[NDArray[np.float32]] = []
    extra_names: list[str] = []
    for metres in (4.0, 10.0):
        k = max(3, int(round(metres / image.gsd_m)) | 1)
        mean = cv2.blur(L, (k, k))
        sq = cv2.blur(L * L, (k, k))
        extra += [mean - L, np.sqrt(np.clip(sq - mean * mean, 0, None))]
        extra_names += [f"context_{metres:g}m", f"texture_{metres:g}m"]
    for metres in RIDGE_SCALES_M:
        hi, lo = _hessian_eigenvalues(L, metres / image.gsd_m)
        extra += [hi, lo]
        extra_names += [f"ridge_hi_{metres:g}m", f"ridge_lo_{metres:g}m"]
    for metres in COHERENCE_SCALES_M:
        extra.append(_coherence(L, metres / image.gsd_m))
        extra_names.append(f"coherence_{metres:g}m")
    n_rel = 3 if names == FEATURES_RGB else 1  # L, a, b or the grey tone
    med = np.median(base[image.valid][:, :n_rel], axis=0) if image.valid.any() else np.zeros(n_rel)
    relative = [base[..., i] - np.float32(med[i]) for i in range(n_rel)]
    rel_names = [f"{names[i]}_relative" for i in range(n_rel)]
    planes = [*relative, *np.moveaxis(base[..., n_rel:], -1, 0), *extra]
    return np.dstack(planes).astype(np.float32, copy=False), (*rel_names, *names[n_rel:], *extra_names)


@dataclass
class SupervisedRoadClassifier:
    """Road / not-road random forest on :func:`training_features`.

    Attributes
    ----------
    n_estimators, max_depth : int
        Forest size (defaults keep prediction fast on one core).
    samples_per_image : int
        Pixels drawn per training image, half road and half not (balanced).
    seed : int
    """

    n_estimators: int = 40
    max_depth: int = 14
    samples_per_image: int = 40_000
    seed: int = 0
    model_: RandomForestClassifier | None = None
    feature_names_: tuple[str, ...] = ()

    def fit(self, images: Sequence[GeoImage], masks: Sequence[NDArray[np.bool_]]) -> SupervisedRoadClassifier:
        """Train on images and their road masks (same shapes; True = road)."""
        if not images or len(images) != len(masks):
            raise ValidationError(
                f"need as many masks as images (≥ 1), got {len(images)} images and {len(masks)} masks"
            )
        rng = np.random.default_rng(self.seed)
        X, y = [], []
        for img, m in zip(images, masks, strict=True):
            if m.shape != img.shape:
                raise ValidationError(f"mask {m.shape} does not match image {img.name} {img.shape}")
            f, names = training_features(img)
            if self.feature_names_ and names != self.feature_names_:
                raise ValidationError(
                    f"image {img.name} has other bands than the first training image (grey vs colour)"
                )
            self.feature_names_ = names
            flat, lab, valid = f.reshape(-1, f.shape[2]), m.reshape(-1), img.valid.reshape(-1)
            for cls in (True, False):
                idx = np.nonzero(valid & (lab == cls))[0]
                if idx.size:
                    take = rng.choice(idx, size=min(idx.size, self.samples_per_image // 2), replace=False)
                    X.append(flat[take])
                    y.append(np.full(take.size, cls))
        Xa, ya = np.vstack(X), np.concatenate(y)
        if ya.all() or not ya.any():
            raise ValidationError("training masks must contain both road and non-road pixels")
        self.model_ = RandomForestClassifier(
            n_estimators=self.n_estimators,
            max_depth=self.max_depth,
            n_jobs=1,
            random_state=self.seed,
            min_samples_leaf=5,
        ).fit(Xa, ya)
        return self

    def classify(self, image: GeoImage) -> Classification:
        """Per-pixel road probability as a :class:`Classification` (road vs other)."""
        if self.model_ is None:
            raise ValidationError("the classifier is not trained: call fit() or load_model()")
        f, names = training_features(image)
        if names != self.feature_names_:
            raise ValidationError(
                f"image {image.name} has features {names}, the model was trained on {self.feature_names_} (grey vs colour imagery)"
            )
        flat = f.reshape(-1, f.shape[2])
        p = np.zeros(flat.shape[0], dtype=np.float32)
        valid = image.valid.reshape(-1)
        p[valid] = self.model_.predict_proba(flat[valid])[:, list(self.model_.classes_).index(True)]
        M = np.zeros((flat.shape[0], len(CLASSES)), dtype=np.float32)
        M[:, ROAD] = p
        M[:, OTHER] = np.where(valid, 1.0 - p, 0.0)
        labels = np.where(valid, np.where(p >= 0.5, ROAD, OTHER), -1).astype(np.int8)
        rows, cols = image.shape
        return Classification(M.reshape(rows, cols, -1), labels.reshape(rows, cols), np.array([ROAD, OTHER]))


def save_model(clf: SupervisedRoadClassifier, path: str | Path) -> Path:
    """Write a trained classifier with skops (a safe, inspectable format), atomically."""
    import skops.io as sio

    from tan_gis._atomic import atomic_path

    if clf.model_ is None:
        raise ValidationError("cannot save an untrained classifier")
    payload = {"version": MODEL_VERSION, "features": list(clf.feature_names_), "model": clf.model_}
    with atomic_path(path) as tmp:
        sio.dump(payload, tmp)
    return Path(path)


def load_model(path: str | Path) -> SupervisedRoadClassifier:
    """Read a classifier written by :func:`save_model`.

    Types that skops does not already trust are checked against an allow-list before anything
    is built (so nothing outside scikit-learn's and numpy's plain data types is ever created),
    and the loaded object must be a random forest with its feature names.
    """
    import skops.io as sio

    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"model file {path} does not exist")
    try:
        untrusted = set(sio.get_untrusted_types(file=path))
    except Exception as e:  # skops raises several kinds for a file that is not one of its own
        raise FileFormatError(f"model file {path} is not a skops model file ({e})") from e
    bad = untrusted - _ALLOWED_TYPES
    if bad:
        raise FileFormatError(f"model file {path} contains types that are not allowed: {sorted(bad)}")
    payload = sio.load(path, trusted=sorted(untrusted))
    if (
        not isinstance(payload, dict)
        or payload.get("version") != MODEL_VERSION
        or not isinstance(payload.get("model"), RandomForestClassifier)
        or not isinstance(payload.get("features"), list)
    ):
        raise FileFormatError(
            f"model file {path}: not a tan_gis road model of version {MODEL_VERSION} (a random forest with its feature names)"
        )
    clf = SupervisedRoadClassifier()
    clf.model_ = payload["model"]
    clf.feature_names_ = tuple(payload["features"])
    return clf
