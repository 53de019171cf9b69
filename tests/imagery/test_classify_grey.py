"""Grey-image cluster rules: at most one road cluster, and the Vegas tile over FCM seeds."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import pytest

from tan_gis.features.extract import extract_features
from tan_gis.imagery import read_image
from tan_gis.imagery.classify import FEATURES_GREY, ROAD, URBAN, label_clusters
from tan_gis.metrics import score_roads
from tests.conftest import shared_file


def test_only_the_smoothest_road_like_grey_cluster_is_road() -> None:
    # columns L, texture, context (FEATURES_GREY); clusters 2 and 4 both pass the tone,
    # smoothness and context tests of the road rule; 4 is the smoother (asphalt), 2 pavement
    centres = np.array(
        [
            [10.0, 5.0, 14.0],  # deep shadow
            [21.0, 16.0, 18.0],  # tree crowns
            [38.0, 3.7, -1.0],  # pavement / flat roofs of a road's tone
            [42.0, 9.9, -1.0],  # textured yards
            [27.0, 3.3, 3.0],  # asphalt
            [61.0, 3.0, -5.0],  # bright smooth ground
            [63.0, 7.0, -14.0],  # roofs
            [77.0, 19.0, -30.0],  # bright roofs
        ]
    )
    classes = label_clusters(centres, FEATURES_GREY)
    assert list(np.flatnonzero(classes == ROAD)) == [4]
    assert classes[2] == URBAN


@pytest.mark.realdata
def test_vegas_quality_is_not_one_lucky_seed() -> None:
    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    truth = gpd.read_file(shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")).to_crs(img.crs)
    q = [
        score_roads(extract_features(img, seed=s).layers["road_centrelines"], truth, buffer_m=2.0).quality
        for s in range(5)
    ]
    # seeds 0–4 scored 0.57 / 0.22 / 0.19 / 0.50 / 0.17 when every road-like cluster was road,
    # 0.57 / 0.20 / 0.52 / 0.50 / 0.51 with the smoothest one only
    assert q[0] > 0.5
    assert float(np.median(q)) > 0.45
