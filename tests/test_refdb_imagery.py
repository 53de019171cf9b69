"""The imagery builder on a synthetic scene whose roads cross many tile seams."""

from __future__ import annotations

from pathlib import Path

import cv2
import geopandas as gpd
import numpy as np
import pytest
import rasterio
import shapely
from affine import Affine

from tan_gis._errors import ValidationError
from tan_gis.features.extract import extract_features
from tan_gis.imagery.io import read_image
from tan_gis.refdb import ImageryParams, ReferenceDB, build_reference_db
from tan_gis.refdb.schema import FEATURE_LAYERS, RIDGE_LAYERS

N, GSD, X0, Y0 = 800, 0.5, 500000.0, 4000000.0
#: The drawn roads, pixel (col, row) end points: two near-straight crossing roads and a diagonal.
ROADS_PX = (((0, 300), (N - 1, 340)), ((420, 0), (380, N - 1)), ((0, 700), (N - 1, 60)))


def _roads_m() -> list[shapely.LineString]:
    return [
        shapely.LineString([(X0 + (c + 0.5) * GSD, Y0 - (r + 0.5) * GSD) for c, r in line])
        for line in ROADS_PX
    ]


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 400 × 400 m RGB field scene at 0.5 m (UTM 33N) with three grey 6–7 m roads."""
    rng = np.random.default_rng(0)
    g = 0.5 + 0.03 * rng.standard_normal((N, N))
    g = cv2.GaussianBlur(g, (0, 0), 2.0)
    for _ in range(30):  # fields of different brightness
        x, y = rng.integers(0, N, 2)
        w, h = rng.integers(20, 80, 2)
        g[y : y + h, x : x + w] += rng.uniform(-0.05, 0.1)
    road = np.zeros((N, N), np.uint8)
    for (a, b), width in zip(ROADS_PX, (14, 14, 12), strict=True):
        cv2.line(road, a, b, 1, width)
    on = road > 0
    g[on] = 0.18 + 0.02 * rng.standard_normal(int(on.sum()))
    g = np.clip(g, 0.0, 1.0)
    rgb = np.stack([0.6 * g, 0.9 * g, 0.4 * g])  # green fields
    rgb[:, on] = g[on] * 1.6  # grey asphalt
    path = tmp_path_factory.mktemp("scene") / "scene.tif"
    with rasterio.open(
        path, "w", driver="GTiff", width=N, height=N, count=3, dtype="uint8",
        crs="EPSG:32633", transform=Affine(GSD, 0, X0, 0, -GSD, Y0),
    ) as dst:  # fmt: skip
        dst.write(np.clip(rgb * 255, 1, 255).astype(np.uint8))
    return path


def _near(lines: gpd.GeoDataFrame, road: shapely.LineString, tol_m: float) -> gpd.GeoDataFrame:
    """DB lines lying along ``road``: at least 90 % of their length within ``tol_m`` of it."""
    geoms = np.asarray(lines.geometry.array, dtype=object)
    inside = shapely.length(shapely.intersection(geoms, road.buffer(tol_m)))
    return lines[inside >= 0.9 * shapely.length(geoms)]


def test_roads_crossing_tile_seams_come_out_whole(scene: Path, tmp_path: Path) -> None:
    direct = extract_features(read_image(scene)).layers["road_centrelines"]
    # 120 m cores: every road crosses 3-4 seams; the two long roads are cut by the other two
    r = build_reference_db(tmp_path / "db.gpkg", imagery=[scene], params=ImageryParams(tile_size_m=120.0))
    assert r.metadata["build_parameters"]["imagery_tiles"]["scene.tif"]["tiles"] == 16
    built = gpd.read_file(r.path, layer="road_centrelines")
    assert built.length.sum() >= 0.95 * direct.length.sum()
    for road in _roads_m():
        along = _near(built, road, 4.0)
        # the road's own length, less the junction gaps; in at most 4 pieces (3 crossings)
        assert along.length.sum() >= 0.85 * road.length, (road, along.length.tolist())
        assert len(along) <= 4, (road, along.length.round(1).tolist())


def test_the_dark_ridge_roads_are_stored_whole_across_the_seams(scene: Path, tmp_path: Path) -> None:
    # the asphalt is darker than the fields: the tone-only chain finds the same three roads,
    # stored apart from the colour chain's (the layers a frame's dark-ridge fallback matches)
    r = build_reference_db(tmp_path / "db.gpkg", imagery=[scene], params=ImageryParams(tile_size_m=120.0))
    assert r.counts["ridge_centrelines"] > 0 and r.counts["ridge_intersections"] > 0
    db = ReferenceDB.open(r.path)
    assert set(db.info()["layers"]) == {*FEATURE_LAYERS, *RIDGE_LAYERS}
    ridge = gpd.read_file(r.path, layer="ridge_centrelines")
    for road in _roads_m():
        along = _near(ridge, road, 4.0)
        assert along.length.sum() >= 0.8 * road.length, (road, along.length.tolist())
        assert len(along) <= 5, (road, along.length.round(1).tolist())
    # every stored ridge line lies along a drawn road: nothing of the fields' texture
    near = shapely.union_all([road.buffer(6.0) for road in _roads_m()])
    geoms = np.asarray(ridge.geometry.array, dtype=object)
    inside = shapely.length(shapely.intersection(geoms, near)).sum()
    assert inside >= 0.95 * shapely.length(geoms).sum()
    region = db.load_region(bbox=(X0, Y0 - 200.0, X0 + 200.0, Y0))
    assert region.ridge is not None
    assert len(region.ridge.layers["road_centrelines"]) > 0 and len(region.ridge.layers["water_bodies"]) == 0


def test_a_build_without_the_ridge_layers_has_none(scene: Path, tmp_path: Path) -> None:
    r = build_reference_db(
        tmp_path / "db.gpkg", imagery=[scene], params=ImageryParams(tile_size_m=200.0, ridge_layers=False)
    )
    assert not set(RIDGE_LAYERS) & set(r.counts) and r.counts["road_centrelines"] > 0
    db = ReferenceDB.open(r.path)
    assert db.layer_names() == FEATURE_LAYERS and db.load_region().ridge is None


def test_mosaic_and_tile_classifiers_both_keep_the_scene(scene: Path, tmp_path: Path) -> None:
    lengths = {}
    for mode in ("mosaic", "tile"):
        r = build_reference_db(
            tmp_path / f"{mode}.gpkg",
            imagery=[scene],
            params=ImageryParams(tile_size_m=200.0, classifier=mode),
        )
        lengths[mode] = gpd.read_file(r.path, layer="road_centrelines").length.sum()
    total = sum(road.length for road in _roads_m())
    assert all(v >= 0.8 * total for v in lengths.values()), (lengths, total)


def test_imagery_params_refuse_unknown_classifier() -> None:
    with pytest.raises(ValidationError, match="classifier"):
        ImageryParams(classifier="global")
