"""The road cue of grey clustering: an oriented dark ridge at road widths (imagery/road_cue.py)."""

from __future__ import annotations

import cv2
import geopandas as gpd
import numpy as np
import pytest
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import ValidationError
from tan_gis.features.extract import extract_features
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.classify import (
    FEATURES_GREY_CUE,
    ROAD,
    URBAN,
    classify_unsupervised,
    label_clusters,
)
from tan_gis.imagery.road_cue import road_ridge_cue
from tan_gis.metrics import score_roads
from tests.conftest import shared_file

GSD_M = 0.3


def bar_and_blobs(angle_deg: float = 0.0) -> tuple[GeoImage, NDArray[np.bool_], NDArray[np.bool_]]:
    """A 120 m grey scene at 0.3 m (seeded): a 7 m dark road bar through the middle at
    ``angle_deg`` from the x axis, and eleven 8–12 m dark blocks (roofs, yards) of exactly the
    bar's tone on a textured bright ground. Returns the image and the cores (3 px in from the
    edges) of the bar and of the blocks."""
    rng = np.random.default_rng(3)
    n = 400
    img = np.full((n, n), 0.6, np.float32)
    img += cv2.GaussianBlur(rng.normal(0, 0.04, (n, n)).astype(np.float32), (0, 0), 1.5)
    bar = np.zeros((n, n), np.uint8)
    c, d = n / 2, np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))]) * n
    cv2.line(bar, (int(c - d[0]), int(c - d[1])), (int(c + d[0]), int(c + d[1])), 1, 23)
    blobs = np.zeros((n, n), np.uint8)
    for y0 in (20, 300):
        for x0 in (30, 130, 230, 330):
            blobs[y0 : y0 + 33, x0 : x0 + 33] = 1
    for y0, x0 in ((90, 60), (90, 260), (260, 160)):
        blobs[y0 : y0 + 26, x0 : x0 + 40] = 1
    blobs[bar > 0] = 0
    img[(bar > 0) | (blobs > 0)] = 0.3
    img += rng.normal(0, 0.01, (n, n)).astype(np.float32)
    image = GeoImage(
        np.clip(img, 0, 1)[..., None],
        np.ones((n, n), bool),
        Affine(GSD_M, 0, 500000, 0, -GSD_M, 6000000),
        CRS.from_epsg(32633),
        GSD_M,
    )
    k = np.ones((7, 7), np.uint8)
    return image, cv2.erode(bar, k) > 0, cv2.erode(blobs, k) > 0


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0])
def test_cue_is_strong_on_a_bar_and_weak_on_blocks_of_its_tone(angle_deg: float) -> None:
    image, bar, blobs = bar_and_blobs(angle_deg)
    tone = image.data[..., 0] * 100
    # the two are the same tone: only their shape tells them apart
    assert abs(float(np.median(tone[bar])) - float(np.median(tone[blobs]))) < 1.0
    cue = road_ridge_cue(tone, GSD_M)
    assert cue.shape == tone.shape and cue.dtype == np.float32 and (cue >= 0).all()
    # (the fourth root compresses ratios: 2× in the cue is 16× in ridge × coherence)
    assert np.median(cue[bar]) > 2 * np.median(cue[blobs])
    # flat bright ground has no dark ridge
    ground = ~(cv2.dilate((bar | blobs).astype(np.uint8), np.ones((41, 41), np.uint8)) > 0)
    assert np.median(cue[ground]) < 0.2 * np.median(cue[bar])


def test_the_bar_is_road_and_the_blocks_of_its_tone_are_not() -> None:
    image, bar, blobs = bar_and_blobs()
    for seed in range(3):
        road = classify_unsupervised(image, seed=seed, road_cue=True).labels == ROAD
        assert road[bar].mean() > 0.5, seed
        assert road[blobs].mean() < 0.05, seed
    # without the cue (tone, texture, context only) the blocks are named road with the bar:
    # the fixture does need the cue
    blob_road = [
        float((classify_unsupervised(image, seed=seed).labels == ROAD)[blobs].mean()) for seed in range(3)
    ]
    assert min(blob_road) > 0.2


def test_a_nodata_border_is_no_ridge() -> None:
    image, bar, _ = bar_and_blobs()
    tone = image.data[..., 0] * 100
    valid = np.ones(tone.shape, bool)
    valid[:, 300:] = False
    tone = np.where(valid, tone, 100.0)  # nodata stored as white (e.g. a frame's outside)
    strip = np.zeros(tone.shape, bool)
    strip[:, 280:300] = True  # the valid side of the border, away from the bar
    strip &= ~(cv2.dilate(bar.astype(np.uint8), np.ones((61, 61), np.uint8)) > 0)
    with_mask = road_ridge_cue(tone, GSD_M, valid=valid)
    without = road_ridge_cue(tone, GSD_M)
    assert np.percentile(with_mask[strip], 90) < 0.2 * np.median(with_mask[bar])
    # without the mask the step down from the white fill is a dark ridge's flank
    assert np.percentile(without[strip], 90) > 0.5 * np.median(with_mask[bar])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gsd_m": 0.0}, "gsd_m"),
        ({"gsd_m": 0.3, "sigma_m": -1.0}, "sigma_m"),
        ({"gsd_m": 0.3, "window_m": float("nan")}, "window_m"),
        ({"gsd_m": 0.3, "valid": np.ones((3, 3), bool)}, "valid"),
    ],
)
def test_bad_arguments_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        road_ridge_cue(np.zeros((20, 20), np.float32), **kwargs)  # type: ignore[arg-type]


def test_road_cue_not_3d() -> None:
    with pytest.raises(ValidationError, match="rows, cols"):
        road_ridge_cue(np.zeros((20, 20, 3), np.float32), 0.3)


def test_the_road_like_cluster_with_the_strongest_cue_is_road() -> None:
    # columns L, texture, context, ridge (FEATURES_GREY_CUE), clusters like SpaceNet Vegas's
    centres = np.array(
        [
            [13.0, 6.4, 13.3, 1.3],  # shadows and tree crowns (dark, textured: not road-like)
            [24.0, 3.8, 3.6, 1.5],  # asphalt: darker than the old rule's tone window admitted
            [31.6, 5.0, 0.4, 1.0],  # yards
            [33.7, 12.4, 9.7, 0.3],  # textured yards
            [38.1, 3.2, 0.6, 0.1],  # smooth paving and roofs of a road's tone: the smoothest
            [59.8, 7.2, -10.5, 0.1],
            [60.5, 3.1, -5.1, 0.05],
            [73.8, 17.3, -24.5, 0.2],
        ]
    )
    classes = label_clusters(centres, FEATURES_GREY_CUE)
    assert list(np.flatnonzero(classes == ROAD)) == [1]
    assert classes[4] == URBAN
    # the same centres without the cue column: the old rule takes the smooth paving
    old = label_clusters(centres[:, :3], FEATURES_GREY_CUE[:3])
    assert list(np.flatnonzero(old == ROAD)) == [4]


@pytest.mark.realdata
def test_vegas_with_the_cue_is_the_same_at_every_seed() -> None:
    from tan_gis import settings

    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    truth = gpd.read_file(shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")).to_crs(img.crs)
    work = img.resampled(settings.extract_work_gsd_m)
    q = []
    for seed in range(5):
        cls = classify_unsupervised(work, seed=seed, road_cue=True)
        lines = extract_features(work, classification=cls).layers["road_centrelines"]
        q.append(score_roads(lines, truth, buffer_m=2.0).quality)
    # measured 0.502 / 0.497 / 0.522 / 0.531 / 0.526 with the default component discrimination
    # (0.449 / 0.445 / 0.465 / 0.458 / 0.482 without it; without the cue 0.57 / 0.30 / 0.52 /
    # 0.54 / 0.51: the FCM seed decides where the tone boundaries cut the asphalt's band)
    assert min(q) > 0.42
    assert max(q) - min(q) < 0.1
