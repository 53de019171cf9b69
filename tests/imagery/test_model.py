"""The stored classifier model: JSON round trip, validation, and classification with a given model."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import (
    FEATURES_GREY,
    ROAD,
    classify_unsupervised,
    classify_with_model,
    fit_classifier,
)
from tan_gis.imagery.model import ClassifierModel, work_image
from tan_gis.imagery.morphology import Context
from tan_gis.imagery.raster import GeoImage

N, GSD = 240, 0.5


def _scene(tones: list[float], seed: int, road_tone: float = 0.45) -> tuple[GeoImage, NDArray[np.bool_]]:
    """A grey 120 × 120 m scene at 0.5 m: blocks of ``tones`` on a ``tones[0]`` ground and a
    cross of 6 m roads of ``road_tone``; returns the image and the road pixels."""
    rng = np.random.default_rng(seed)
    g = np.full((N, N), tones[0], np.float32)
    for _ in range(60):
        x, y = rng.integers(0, N, 2)
        w, h = rng.integers(10, 40, 2)
        g[y : y + h, x : x + w] = tones[rng.integers(len(tones))]
    road = np.zeros((N, N), np.uint8)
    cv2.line(road, (0, N // 3), (N - 1, N // 3), 1, 12)
    cv2.line(road, (N // 2, 0), (N // 2, N - 1), 1, 12)
    on = road > 0
    g[on] = road_tone
    g += 0.01 * rng.standard_normal(g.shape).astype(np.float32)
    t = Affine(GSD, 0, 500000.0, 0, -GSD, 4000000.0)
    img = GeoImage(np.clip(g, 0, 1)[..., None], np.ones((N, N), bool), t, CRS.from_epsg(32633), GSD, "syn")
    return img, on


def _road_tone(img: GeoImage, labels: NDArray[np.int8]) -> float:
    return float(np.median(img.data[..., 0][labels == ROAD]))


@pytest.fixture(scope="module")
def fitted() -> tuple[GeoImage, ClassifierModel]:
    tile, _ = _scene([0.55, 0.1, 0.8, 0.7], 0)
    _, model = fit_classifier(tile)
    return tile, model


def test_fit_classifier_is_classify_unsupervised_bit_for_bit() -> None:
    img, _ = _scene([0.55, 0.1, 0.8, 0.7], 3)
    ref = classify_unsupervised(img, seed=2)
    cls, model = fit_classifier(img, seed=2)
    assert np.array_equal(ref.memberships, cls.memberships)
    assert np.array_equal(ref.labels, cls.labels)
    assert np.array_equal(model.classes, ref.cluster_classes)
    # the same pixels classified by the model it returned: the same labels
    again = classify_with_model(img, model)
    assert np.array_equal(again.labels, ref.labels)
    np.testing.assert_allclose(again.memberships, ref.memberships, atol=1e-6)


def test_json_round_trip(fitted: tuple[GeoImage, ClassifierModel]) -> None:
    _, model = fitted
    model = model.with_context(Context("rural", {"road": 0.1, "urban": 0.2}))
    text = json.dumps(model.to_json())
    back = ClassifierModel.from_json(json.loads(text))
    for name in ("mean", "scale", "centres", "classes"):
        assert np.array_equal(getattr(back, name), getattr(model, name)), name
    assert back.names == model.names == FEATURES_GREY
    assert (back.m, back.context, back.fractions) == (2.0, "rural", {"road": 0.1, "urban": 0.2})
    ctx = back.scene_context()
    assert ctx is not None and ctx.kind == "rural"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"format": 99}, "format 99"),
        ({"centres": [[0.0, 1.0]] * 8}, r"centres of shape \(8, 2\)"),
        ({"mean": [0.0, float("nan"), 1.0]}, "mean has non-finite"),
        ({"scale": [1.0, 0.0, 1.0]}, "scale must be > 0"),
        ({"classes": ["road"] * 7 + ["asphalt"]}, "unknown classes"),
        ({"names": ["L", "texture"]}, "feature names"),
        ({"m": 1.0}, "fuzzifier"),
        ({"context": "suburb"}, "context 'suburb'"),
        ({"centres": "many"}, "field .centres. is not an array"),
        ({"classes": 3}, "field .classes. must be a list"),
    ],
)
def test_corrupt_model_is_refused_naming_where(
    fitted: tuple[GeoImage, ClassifierModel], change: dict[str, object], match: str
) -> None:
    value = {**fitted[1].to_json(), **change}
    with pytest.raises(ValidationError, match=match) as e:
        ClassifierModel.from_json(value, where="reference DB x.gpkg, tile '0,1'")
    assert "x.gpkg, tile '0,1'" in str(e.value)


def test_frame_is_classified_with_the_tile_model_not_its_own_rules(
    fitted: tuple[GeoImage, ClassifierModel],
) -> None:
    tile, model = fitted
    tile_tone = _road_tone(tile, classify_with_model(tile, model).labels)
    # a frame of other content: its own FCM and rank rules name a different grey level road
    frame, _ = _scene([0.5, 0.25], 1)
    own = classify_unsupervised(frame)
    anchored = classify_with_model(frame, model)
    assert abs(_road_tone(frame, own.labels) - tile_tone) > 0.2  # the premise
    assert abs(_road_tone(frame, anchored.labels) - tile_tone) < 0.06
    assert np.array_equal(anchored.cluster_classes, model.classes)


def test_warm_start_follows_a_brightness_change(fitted: tuple[GeoImage, ClassifierModel]) -> None:
    tile, model = fitted
    ref = classify_with_model(tile, model).labels
    # the same scene 0.08 brighter: the stored centres sit off the new tones, a few FCM
    # iterations from them move back onto them (the class table kept)
    bright = GeoImage(np.clip(tile.data + 0.08, 0, 1), tile.valid, tile.transform, tile.crs, tile.gsd_m, "b")
    fixed = classify_with_model(bright, model).labels
    warm = classify_with_model(bright, model, warm_iter=5).labels
    assert (warm == ref).mean() > (fixed == ref).mean()
    assert (warm == ref).mean() > 0.95


def test_grey_model_reads_a_colour_frame_as_luminance(fitted: tuple[GeoImage, ClassifierModel]) -> None:
    tile, model = fitted
    rgb = GeoImage(np.repeat(tile.data, 3, axis=2), tile.valid, tile.transform, tile.crs, tile.gsd_m, "rgb")
    assert np.array_equal(classify_with_model(rgb, model).labels, classify_with_model(tile, model).labels)


def test_grey_frame_with_colour_model_and_bad_arguments_are_refused(
    fitted: tuple[GeoImage, ClassifierModel],
) -> None:
    tile, model = fitted
    rng = np.random.default_rng(0)
    rgb = GeoImage(
        rng.random((64, 64, 3), dtype=np.float32), np.ones((64, 64), bool), tile.transform, tile.crs, GSD
    )
    _, colour = fit_classifier(rgb)
    with pytest.raises(ValidationError, match="fitted on"):
        classify_with_model(tile, colour)
    with pytest.raises(ValidationError, match="warm_iter"):
        classify_with_model(tile, model, warm_iter=-1)


def test_work_image_makes_grey_rgb_one_band_and_resamples() -> None:
    img, _ = _scene([0.5, 0.7], 0)
    rgb = GeoImage(np.repeat(img.data, 3, axis=2), img.valid, img.transform, img.crs, img.gsd_m, "rgb")
    w = work_image(rgb, 1.0)
    assert w.data.shape == (N // 2, N // 2, 1)
    assert w.gsd_m == pytest.approx(1.0)
