"""The Bali orthophoto's road, digitised by eye, and the known failures of the colour rules on it."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import pytest
from pyproj import CRS
from shapely.geometry import LineString

from tan_gis.features.extract import extract_features
from tan_gis.imagery import read_image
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


@pytest.mark.realdata
@pytest.mark.xfail(
    strict=True,
    reason="known (issue 4): the flooded fields are grey clusters that pass the road rule; a rule "
    "naming three or more such clusters ground fixed Bali but took every road out of street-lined "
    "0.3 m frames (their three grey clusters hold 40 % of the pixels, Bali's 41 %) and cost the "
    "registration benchmark 6 fixes, so it was withdrawn",
)
def test_bali_rice_fields_are_not_road() -> None:
    img = read_image(shared_file("orthophotos/bali_pix4d_0p35m.tif"))
    fs = extract_features(img)
    # 49 % of the valid pixels are road, all of them in the flooded fields, and the scene is
    # called urban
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
