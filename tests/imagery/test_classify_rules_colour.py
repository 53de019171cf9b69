"""Colour cluster rules: grey that covers the scene is its ground, not its roads (Bali)."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import pytest
from affine import Affine
from pyproj import CRS
from shapely.geometry import LineString

from tan_gis.features.extract import extract_features
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.classify import (
    FEATURES_RGB,
    ROAD,
    VEGETATION,
    WATER,
    classify_unsupervised,
    label_clusters,
)
from tan_gis.metrics import score_roads
from tests.conftest import shared_file

#: FCM centres (L, a, b, exg, texture; a and b centred on 0) of the Bali orthophoto at seed 0,
#: rounded: three dark grey clusters (flooded rice fields) pass the road tests, 41 % of the pixels.
BALI_CENTRES = np.array(
    [
        [23.4, 12.1, -9.9, -0.24, 7.5],  # dark, blue: water in the fields
        [26.7, 8.8, -3.2, -0.15, 11.4],  # flooded field
        [33.9, 5.8, 2.4, -0.06, 9.3],  # flooded field
        [40.7, -4.4, 15.8, 0.11, 12.4],  # young rice
        [40.8, 5.5, 3.2, -0.06, 14.9],  # flooded field, furrows
        [54.8, -21.5, 38.2, 0.36, 13.2],  # rice
        [63.5, -6.1, 24.1, 0.11, 20.2],  # dry field
        [67.0, -3.9, 26.9, 0.10, 13.3],  # dry field
    ]
)

#: The Bali road's centreline, digitised by eye on the orthophoto (EPSG:32750, metres; x east,
#: y north), from its north-east end at the village to the south-west edge.
BALI_ROAD_XY = [
    (297603.9, 9050662.8),
    (297589.8, 9050641.6),
    (297566.8, 9050606.3),
    (297543.9, 9050571.1),
    (297521.7, 9050535.8),
    (297509.3, 9050518.2),
    (297499.8, 9050500.5),
    (297493.5, 9050465.3),
    (297488.9, 9050433.5),
]


def test_three_grey_clusters_of_eight_are_ground_not_road() -> None:
    classes = label_clusters(BALI_CENTRES, FEATURES_RGB)
    assert ROAD not in classes
    assert classes[0] == WATER and classes[5] == VEGETATION  # the other rules still apply


def test_one_or_two_grey_clusters_stay_road() -> None:
    # the same scene with two of the three field clusters turned green: the remaining grey
    # cluster is road, and so are two grey clusters (asphalt in two tones)
    one = BALI_CENTRES.copy()
    one[[1, 4], 3] = 0.2
    assert list(np.flatnonzero(label_clusters(one, FEATURES_RGB) == ROAD)) == [2]
    two = BALI_CENTRES.copy()
    two[1, 3] = 0.2
    assert list(np.flatnonzero(label_clusters(two, FEATURES_RGB) == ROAD)) == [2, 4]


def test_more_clusters_need_more_grey_ones_to_be_ground() -> None:
    # 3 of 16 road-like clusters can still be asphalt in three tones; 4 of 16 are the ground
    grey = np.array([[30.0, 2.0, 1.0, -0.02, 4.0], [38.0, 1.0, 2.0, -0.01, 4.5], [46.0, 0.0, 3.0, 0.0, 5.0]])
    green = np.column_stack(
        [np.linspace(30, 70, 13), np.full(13, -15.0), np.full(13, 25.0), np.full(13, 0.3), np.full(13, 6.0)]
    )
    centres = np.vstack([grey, green])
    assert (label_clusters(centres, FEATURES_RGB) == ROAD).sum() == 3
    centres[3] = [54.0, 1.0, 2.0, 0.0, 5.0]
    assert (label_clusters(centres, FEATURES_RGB) == ROAD).sum() == 0


def _flooded_fields() -> GeoImage:
    """256 × 256 px at 0.5 m: 60 % dark grey fields in four tones with furrow texture, the rest
    green crops in two tones; no road (seeded noise)."""
    rng = np.random.default_rng(3)
    h = w = 256
    img = np.empty((h, w, 3), np.float32)
    tones = (0.16, 0.22, 0.28, 0.34)
    for i, t in enumerate(tones):
        img[:, i * 38 : (i + 1) * 38] = (t, t, t * 1.02)
    img[:, 152:204] = (0.30, 0.50, 0.20)
    img[:, 204:] = (0.45, 0.62, 0.30)
    furrows = 0.03 * np.sin(np.arange(h) * 2 * np.pi / 5.0)[:, None]
    img += furrows[..., None].astype(np.float32)
    img += rng.normal(0, 0.02, img.shape).astype(np.float32)
    return GeoImage(
        np.clip(img, 0, 1),
        np.ones((h, w), bool),
        Affine(0.5, 0, 500000, 0, -0.5, 6000000),
        CRS.from_epsg(32633),
        0.5,
    )


def test_grey_ground_is_not_labelled_road_by_the_classifier() -> None:
    cls = classify_unsupervised(_flooded_fields())
    assert cls.fraction(ROAD) < 0.1


@pytest.mark.realdata
def test_bali_rice_fields_are_not_road() -> None:
    img = read_image(shared_file("orthophotos/bali_pix4d_0p35m.tif"))
    fs = extract_features(img)
    # before the rule: 49 % of the valid pixels road, all of them in the flooded fields, and
    # the scene called urban
    assert fs.info["fractions"]["road"] < 0.05
    assert fs.info["context"] != "urban"
    truth = gpd.GeoDataFrame(geometry=[LineString(BALI_ROAD_XY)], crs=CRS.from_epsg(32750)).to_crs(img.crs)
    lines = fs.layers["road_centrelines"]
    if len(lines):  # whatever is extracted lies mostly on the road
        assert score_roads(lines, truth, buffer_m=3.0).correctness > 0.5


@pytest.mark.realdata
@pytest.mark.xfail(strict=True, reason="known: the Bali road is in no FCM cluster of its own (issue 4)")
def test_bali_road_is_found() -> None:
    img = read_image(shared_file("orthophotos/bali_pix4d_0p35m.tif"))
    truth = gpd.GeoDataFrame(geometry=[LineString(BALI_ROAD_XY)], crs=CRS.from_epsg(32750)).to_crs(img.crs)
    s = score_roads(extract_features(img).layers["road_centrelines"], truth, buffer_m=3.0)
    assert s.completeness > 0.5
