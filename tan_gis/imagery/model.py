"""A fitted unsupervised classifier as a value: what a reference-DB tile stores so that frames
are classified with the tile's own model ("anchored" extraction).

:class:`ClassifierModel` holds everything :func:`tan_gis.imagery.classify.classify_with_model`
needs to classify other pixels as the tile was classified: the pixel feature names, the
standardisation of the features, the Fuzzy C-Means centres (standardised units), the fuzzifier,
the cluster → class table (the tile's rule-based labels) and the tile's scene context. It
round-trips through plain JSON-able values (:meth:`ClassifierModel.to_json` /
:meth:`ClassifierModel.from_json`); it is never pickled, and a loaded model is validated with
errors that name where it came from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tan_gis import settings
from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import CLASSES, FEATURES_GREY, FEATURES_GREY_CUE, FEATURES_RGB, FuzzyCMeans
from tan_gis.imagery.morphology import Context
from tan_gis.imagery.raster import GeoImage

__all__ = ["CONTEXT_KINDS", "MODEL_FORMAT", "ClassifierModel", "work_image"]

#: Version of the JSON layout of :meth:`ClassifierModel.to_json` (bump when a field changes).
MODEL_FORMAT: int = 1
#: Scene contexts a model may carry (:func:`tan_gis.imagery.morphology.content_context`).
CONTEXT_KINDS: tuple[str, ...] = ("urban", "rural", "water")
_FEATURE_SETS = (FEATURES_RGB, FEATURES_GREY, FEATURES_GREY_CUE)


@dataclass(frozen=True, eq=False)
class ClassifierModel:
    """A fitted Fuzzy C-Means classifier with its class table and scene context.

    Attributes
    ----------
    names : tuple of str
        Pixel feature names the model was fitted on (:data:`~tan_gis.imagery.classify.FEATURES_RGB`,
        :data:`~tan_gis.imagery.classify.FEATURES_GREY` or
        :data:`~tan_gis.imagery.classify.FEATURES_GREY_CUE`), F of them.
    mean, scale : (F,) ndarray of float64
        Feature standardisation ``z = (x − mean) / scale``, in the features' physical units
        (:func:`~tan_gis.imagery.classify.pixel_features`); ``scale`` > 0.
    centres : (k, F) ndarray of float64
        Cluster centres in standardised units.
    classes : (k,) ndarray of int64
        Class index (into :data:`~tan_gis.imagery.classify.CLASSES`) of each cluster.
    m : float
        Fuzzifier (> 1).
    context : str or None
        Scene context of the image the model was fitted on (``"urban"``, ``"rural"``,
        ``"water"``), None when unknown.
    fractions : dict of str to float
        Class fractions behind ``context`` (fraction of valid pixels per class name).
    """

    names: tuple[str, ...]
    mean: NDArray[np.float64]
    scale: NDArray[np.float64]
    centres: NDArray[np.float64]
    classes: NDArray[np.int64]
    m: float = 2.0
    context: str | None = None
    fractions: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check(self, "classifier model")

    @property
    def n_clusters(self) -> int:
        """Number of clusters k."""
        return int(self.centres.shape[0])

    @classmethod
    def from_fcm(
        cls, fcm: FuzzyCMeans, classes: NDArray[np.integer], names: tuple[str, ...]
    ) -> ClassifierModel:
        """The model of a fitted :class:`~tan_gis.imagery.classify.FuzzyCMeans` and its class table."""
        if fcm.centres_ is None or fcm.scale_ is None:
            raise ValidationError("ClassifierModel.from_fcm: the FCM is not fitted")
        mu, sd = fcm.scale_
        return cls(
            tuple(names),
            np.array(mu, dtype=np.float64),
            np.array(sd, dtype=np.float64),
            np.array(fcm.centres_, dtype=np.float64),
            np.asarray(classes, dtype=np.int64).copy(),
            float(fcm.m),
        )

    def fcm(self) -> FuzzyCMeans:
        """A fitted :class:`~tan_gis.imagery.classify.FuzzyCMeans` with this model's centres and
        standardisation (a fresh object: callers may move its centres)."""
        return FuzzyCMeans(
            n_clusters=self.n_clusters,
            m=self.m,
            centres_=self.centres.copy(),
            scale_=(self.mean.copy(), self.scale.copy()),
        )

    def scene_context(self) -> Context | None:
        """The stored scene context as a :class:`~tan_gis.imagery.morphology.Context`, or None."""
        return None if self.context is None else Context(self.context, dict(self.fractions))

    def with_context(self, context: Context) -> ClassifierModel:
        """A copy carrying ``context`` (kind and class fractions)."""
        return ClassifierModel(
            self.names,
            self.mean,
            self.scale,
            self.centres,
            self.classes,
            self.m,
            context.kind,
            {str(k): float(v) for k, v in context.fractions.items()},
        )

    def to_json(self) -> dict[str, Any]:
        """Plain JSON-able values (lists, floats, strings): the stored form.

        >>> import numpy as np
        >>> mdl = ClassifierModel(("L", "texture", "context"), np.zeros(3), np.ones(3),
        ...                       np.eye(3), np.array([0, 3, 5]))
        >>> ClassifierModel.from_json(mdl.to_json()).classes.tolist()
        [0, 3, 5]
        """
        return {
            "format": MODEL_FORMAT,
            "kind": "fcm",
            "names": list(self.names),
            "mean": [float(v) for v in self.mean],
            "scale": [float(v) for v in self.scale],
            "centres": [[float(v) for v in r] for r in self.centres],
            "classes": [CLASSES[int(c)] for c in self.classes],
            "m": float(self.m),
            "context": self.context,
            "fractions": {str(k): float(v) for k, v in self.fractions.items()},
        }

    @classmethod
    def from_json(cls, value: Mapping[str, Any], *, where: str = "classifier model") -> ClassifierModel:
        """Rebuild a model from :meth:`to_json`'s values, validated.

        Parameters
        ----------
        value : mapping
            The decoded JSON object.
        where : str
            Named in every error (e.g. ``"reference DB ref.gpkg, tile (0, 1)"``).

        Raises
        ------
        ValidationError
            Another format, a missing or mistyped field, shapes that disagree, non-finite
            numbers, a non-positive scale, an unknown class, feature set or context.
        """
        if not isinstance(value, Mapping):
            raise ValidationError(f"{where}: expected a JSON object, got {type(value).__name__}")
        fmt = value.get("format")
        if fmt != MODEL_FORMAT or value.get("kind") != "fcm":
            raise ValidationError(
                f"{where}: model format {fmt!r} kind {value.get('kind')!r}; this tan_gis reads "
                f"format {MODEL_FORMAT} kind 'fcm' (rebuild the DB)"
            )
        missing = [k for k in ("names", "mean", "scale", "centres", "classes", "m") if k not in value]
        if missing:
            raise ValidationError(f"{where}: model fields {missing} missing")
        arrays: dict[str, NDArray[np.float64]] = {}
        for key in ("mean", "scale", "centres", "m"):
            try:
                arrays[key] = np.asarray(value[key], dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValidationError(
                    f"{where}: model field {key!r} is not an array of numbers of one shape ({e})"
                ) from e
        if arrays["m"].shape != ():
            raise ValidationError(
                f"{where}: model field 'm' must be one number, got shape {arrays['m'].shape}"
            )
        for key in ("names", "classes"):
            if not isinstance(value[key], list | tuple):
                raise ValidationError(f"{where}: model field {key!r} must be a list, got {value[key]!r}")
        names = tuple(str(n) for n in value["names"])
        mean, scale, centres, m = arrays["mean"], arrays["scale"], arrays["centres"], float(arrays["m"])
        labels = list(value["classes"])
        unknown = [c for c in labels if c not in CLASSES]
        if unknown:
            raise ValidationError(f"{where}: unknown classes {unknown}; expected names from {list(CLASSES)}")
        classes = np.array([CLASSES.index(c) for c in labels], dtype=np.int64)
        context = value.get("context")
        fractions_in = value.get("fractions") or {}
        try:
            fractions = {str(k): float(v) for k, v in dict(fractions_in).items()}
        except (TypeError, ValueError) as e:
            raise ValidationError(f"{where}: model fractions are not numbers ({e})") from e
        model = object.__new__(cls)
        for k, v in {
            "names": names,
            "mean": mean,
            "scale": scale,
            "centres": centres,
            "classes": classes,
            "m": m,
            "context": None if context is None else str(context),
            "fractions": fractions,
        }.items():
            object.__setattr__(model, k, v)
        _check(model, where)
        return model


def _check(model: ClassifierModel, where: str) -> None:
    """Validate a model's fields; errors name ``where``."""
    if model.names not in _FEATURE_SETS:
        raise ValidationError(
            f"{where}: feature names {list(model.names)}; expected one of {[list(s) for s in _FEATURE_SETS]}"
        )
    F = len(model.names)
    c = model.centres
    if c.ndim != 2 or c.shape[1] != F or c.shape[0] < 2:
        raise ValidationError(f"{where}: centres of shape {c.shape}; expected (k ≥ 2, {F})")
    for name, arr, shape in (
        ("mean", model.mean, (F,)),
        ("scale", model.scale, (F,)),
        ("classes", model.classes, (c.shape[0],)),
    ):
        if arr.shape != shape:
            raise ValidationError(f"{where}: {name} of shape {arr.shape}; expected {shape}")
    for name, arr in (("mean", model.mean), ("scale", model.scale), ("centres", c)):
        if not np.isfinite(arr).all():
            raise ValidationError(f"{where}: {name} has non-finite values")
    if not (model.scale > 0).all():
        raise ValidationError(f"{where}: scale must be > 0, got {model.scale.tolist()}")
    if ((model.classes < 0) | (model.classes >= len(CLASSES))).any():
        raise ValidationError(f"{where}: classes {model.classes.tolist()} outside 0..{len(CLASSES) - 1}")
    if not (math.isfinite(model.m) and model.m > 1):
        raise ValidationError(f"{where}: fuzzifier m must be > 1, got {model.m}")
    if model.context is not None and model.context not in CONTEXT_KINDS:
        raise ValidationError(
            f"{where}: context {model.context!r}; expected one of {list(CONTEXT_KINDS)} or null"
        )


def work_image(image: GeoImage, work_gsd_m: float | None = None) -> GeoImage:
    """``image`` as :func:`tan_gis.features.extract.extract_features` works on it when it runs
    its own classifier: area-averaged to ``work_gsd_m`` (default
    :data:`tan_gis.settings.extract_work_gsd_m`), and a grey image stored as three equal bands
    made one band (the same rules; a classification given to ``extract_features`` must be on
    these pixels)."""
    image = image.resampled(settings.extract_work_gsd_m if work_gsd_m is None else work_gsd_m)
    d = image.data
    if (
        d.shape[2] == 3
        # a strided sample first: a colour image is told in a fraction of the full test
        and np.abs(d[::7, ::7, 0] - d[::7, ::7, 1]).max() < 1e-3
        and np.abs(d[..., 0] - d[..., 1]).max() < 1e-3
        and np.abs(d[..., 0] - d[..., 2]).max() < 1e-3
    ):
        # a grey image stored as RGB (e.g. a panchromatic frame saved as JPEG): the colour
        # rules (vegetation index, chroma) would see no colour; use the grey-image features
        image = GeoImage(d[..., :1], image.valid, image.transform, image.crs, image.gsd_m, image.name)
    return image
