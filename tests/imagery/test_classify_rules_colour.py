"""The Bali orthophoto's road, digitised by eye, and the known failures of the colour rules on it."""

from __future__ import annotations

from pathlib import Path

import geopandas as gpd
import pytest

from tan_gis.features.extract import extract_features
from tan_gis.imagery import read_image
from tan_gis.metrics import score_roads
from tests.conftest import shared_file

#: The Bali road's centreline, digitised by eye on the orthophoto (EPSG:32750); the benchmark
#: scores against the same file.
BALI_ROAD = Path(__file__).resolve().parents[1] / "data" / "bali_road_by_eye.geojson"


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
    truth = gpd.read_file(BALI_ROAD).to_crs(img.crs)
    lines = fs.layers["road_centrelines"]
    if len(lines):  # whatever is extracted lies mostly on the road
        assert score_roads(lines, truth, buffer_m=3.0).correctness > 0.5


@pytest.mark.realdata
@pytest.mark.xfail(strict=True, reason="known: the Bali road is in no FCM cluster of its own (issue 4)")
def test_bali_road_is_found() -> None:
    img = read_image(shared_file("orthophotos/bali_pix4d_0p35m.tif"))
    truth = gpd.read_file(BALI_ROAD).to_crs(img.crs)
    s = score_roads(extract_features(img).layers["road_centrelines"], truth, buffer_m=3.0)
    assert s.completeness > 0.5
