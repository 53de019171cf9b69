from __future__ import annotations

import geopandas as gpd
import pytest
from shapely.geometry import LineString

from tan_gis._errors import CRSError, ValidationError
from tan_gis.metrics import score_roads


def lines(*coords: list[tuple[float, float]], crs: str = "EPSG:32633") -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame(geometry=[LineString(c) for c in coords], crs=crs)


def test_perfect_and_partial() -> None:
    truth = lines([(0, 0), (100, 0)], [(50, -50), (50, 50)])
    s = score_roads(truth, truth)
    assert s.completeness == s.correctness == s.quality == 1.0 and s.apls == pytest.approx(1.0)
    half = lines([(0, 1), (50, 1)])  # half of one road, 1 m off (inside the 2 m buffer)
    s = score_roads(half, truth)
    # 50 m of the E-W road, plus the 2 m buffer's caps and the 4 m of the N-S road it touches
    assert s.correctness == pytest.approx(1.0) and s.completeness == pytest.approx(55.7 / 200, abs=0.01)
    assert s.quality == pytest.approx(
        s.completeness * s.correctness / (s.completeness + s.correctness - s.completeness * s.correctness)
    )
    wrong = lines([(0, 30), (100, 30)])
    assert score_roads(wrong, truth).correctness == pytest.approx(0.04, abs=0.02)  # crosses the N-S road only


def test_apls_penalises_a_gap() -> None:
    truth = lines([(0, 0), (200, 0)])
    gap = lines([(0, 0), (90, 0)], [(110, 0), (200, 0)])
    s = score_roads(gap, truth)
    assert s.completeness > 0.85 and s.apls < 0.8  # length nearly all there, the route is cut


def test_bad_inputs() -> None:
    with pytest.raises(CRSError, match="geographic"):
        score_roads(lines([(0, 0), (1, 1)], crs="EPSG:4326"), lines([(0, 0), (1, 1)], crs="EPSG:4326"))
    for bad in (0.0, -1.0, float("nan"), float("inf")):  # nan scored 0 and inf 1 before
        with pytest.raises(ValidationError, match=r"buffer_m .* finite distance > 0"):
            score_roads(lines([(0, 0), (1, 1)]), lines([(0, 0), (1, 1)]), buffer_m=bad)
    with pytest.raises(ValidationError, match="do not overlap"):  # it scored 0 before
        score_roads(lines([(5000, 5000), (5100, 5000)]), lines([(0, 0), (100, 0)]))
    with pytest.raises(ValidationError, match="no line length"):
        score_roads(lines([(0, 0), (1, 1)]), gpd.GeoDataFrame(geometry=[], crs="EPSG:32633"))
