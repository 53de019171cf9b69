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
from tan_gis.imagery.classify import CLASSES, OTHER, ROAD, Classification, pixel_features
from tan_gis.imagery.raster import GeoImage

__all__ = ["SupervisedRoadClassifier", "load_model", "save_model", "training_features"]

MODEL_VERSION = 1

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


def training_features(image: GeoImage) -> tuple[NDArray[np.float32], tuple[str, ...]]:
    """Features for the supervised model: :func:`pixel_features` plus multi-scale context
    (texture and local mean at 4 m and 10 m), ``(rows, cols, F)``."""
    base, names = pixel_features(image)
    L = image.grey * 100.0
    extra, extra_names = [], []
    for metres in (4.0, 10.0):
        k = max(3, int(round(metres / image.gsd_m)) | 1)
        mean = cv2.blur(L, (k, k))
        sq = cv2.blur(L * L, (k, k))
        extra += [mean - L, np.sqrt(np.clip(sq - mean * mean, 0, None))]
        extra_names += [f"context_{metres:g}m", f"texture_{metres:g}m"]
    return np.dstack([base, *extra]).astype(np.float32), (*names, *extra_names)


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
