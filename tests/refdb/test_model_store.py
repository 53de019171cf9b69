"""Classifier models stored by the imagery builder: GeoPackage round trip, regions, clear errors."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import cv2
import geopandas as gpd
import numpy as np
import pytest
import rasterio
import shapely
from affine import Affine

from tan_gis._errors import ReferenceDBError
from tan_gis.imagery.classify import classify_with_model, fit_classifier
from tan_gis.imagery.io import read_image
from tan_gis.imagery.model import ClassifierModel, work_image
from tan_gis.refdb import ImageryParams, ReferenceDB, build_reference_db
from tan_gis.refdb.schema import CLASSIFIER_MODELS

N, GSD, X0, Y0 = 400, 0.5, 500000.0, 4000000.0


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 200 × 200 m RGB field scene at 0.5 m (UTM 33N) with two grey 6 m roads."""
    rng = np.random.default_rng(0)
    g = cv2.GaussianBlur(0.5 + 0.03 * rng.standard_normal((N, N)), (0, 0), 2.0)
    for _ in range(20):
        x, y = rng.integers(0, N, 2)
        w, h = rng.integers(20, 60, 2)
        g[y : y + h, x : x + w] += rng.uniform(-0.05, 0.1)
    road = np.zeros((N, N), np.uint8)
    cv2.line(road, (0, 150), (N - 1, 170), 1, 12)
    cv2.line(road, (220, 0), (190, N - 1), 1, 12)
    on = road > 0
    g[on] = 0.18 + 0.02 * rng.standard_normal(int(on.sum()))
    rgb = np.stack([0.6 * g, 0.9 * g, 0.4 * g])
    rgb[:, on] = g[on] * 1.6
    path = tmp_path_factory.mktemp("scene") / "scene.tif"
    with rasterio.open(
        path, "w", driver="GTiff", width=N, height=N, count=3, dtype="uint8",
        crs="EPSG:32633", transform=Affine(GSD, 0, X0, 0, -GSD, Y0),
    ) as dst:  # fmt: skip
        dst.write(np.clip(rgb * 255, 1, 255).astype(np.uint8))
    return path


@pytest.fixture(scope="module")
def db(scene: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("db") / "img.gpkg"
    build_reference_db(out, imagery=[scene], params=ImageryParams(tile_size_m=100.0))
    return out


def test_every_tile_model_round_trips_through_the_gpkg(scene: Path, db: Path) -> None:
    tiles = ReferenceDB.open(db).models()
    assert sorted(t.tile for t in tiles) == ["0,0", "0,1", "1,0", "1,1"]
    cores = shapely.union_all([t.core for t in tiles])
    assert cores.area == pytest.approx(200.0 * 200.0, rel=1e-6)  # the cores partition the mosaic
    assert all(t.model.context in ("urban", "rural", "water") for t in tiles)
    # the stored model of the one-tile build is the fit of the whole work image
    one = db.parent / "one.gpkg"
    build_reference_db(one, imagery=[scene], params=ImageryParams(tile_size_m=1000.0))
    (stored,) = ReferenceDB.open(one).models()
    image = work_image(read_image(scene))
    cls, fitted = fit_classifier(image)
    for name in ("mean", "scale", "centres", "classes"):
        assert np.array_equal(getattr(stored.model, name), getattr(fitted, name)), name
    assert np.array_equal(classify_with_model(image, stored.model).labels, cls.labels)


def test_region_carries_the_models_it_meets(db: Path) -> None:
    ref = ReferenceDB.open(db)
    # a small area inside the south-west core only
    region = ref.load_region(bbox=(X0 + 10, Y0 - 190, X0 + 40, Y0 - 160))
    assert [t.tile for t in region.models] == ["0,1"]
    everything = ref.load_region()
    assert len(everything.models) == 4
    foot = shapely.box(X0 + 80, Y0 - 60, X0 + 160, Y0 - 20)  # mostly over the north-east core
    chosen = everything.model_for(foot)
    assert chosen is not None and chosen.tile == "1,0"
    assert everything.model_for(shapely.box(0, 0, 1, 1)) is None


def test_vector_db_has_no_models(tmp_path: Path) -> None:
    roads = gpd.GeoDataFrame(
        geometry=[shapely.LineString([(X0, Y0 - 50), (X0 + 200, Y0 - 60)])], crs="EPSG:32633"
    )
    path = tmp_path / "roads.gpkg"
    roads.to_file(path)
    out = build_reference_db(tmp_path / "vec.gpkg", roads=[path])
    ref = ReferenceDB.open(out.path)
    assert ref.models() == ()
    assert ref.load_region().models == ()


def _corrupt(src: Path, dst: Path, model_json: str) -> Path:
    dst.write_bytes(src.read_bytes())
    con = sqlite3.connect(dst)
    con.execute(f"UPDATE {CLASSIFIER_MODELS} SET model = ? WHERE tile = '1,1'", (model_json,))
    con.commit()
    con.close()
    return dst


def test_corrupt_stored_model_gets_an_error_naming_db_and_tile(db: Path, tmp_path: Path) -> None:
    bad = _corrupt(db, tmp_path / "bad.gpkg", "{not json")
    ref = ReferenceDB.open(bad)  # the features stay readable
    with pytest.raises(ReferenceDBError, match=r"bad\.gpkg.*tile '1,1'.*not JSON"):
        ref.models()
    with pytest.raises(ReferenceDBError, match="tile '1,1'"):
        ref.load_region()
    # a region away from the bad tile's core does not read it
    assert [t.tile for t in ref.load_region(bbox=(X0 + 10, Y0 - 40, X0 + 40, Y0 - 10)).models] == ["0,0"]


def test_mismatched_stored_model_gets_an_error(db: Path, tmp_path: Path) -> None:
    good = ReferenceDB.open(db).models()[0].model.to_json()
    good["centres"] = [row[:2] for row in good["centres"]]  # 2 features for a colour model
    bad = _corrupt(db, tmp_path / "mismatch.gpkg", json.dumps(good))
    with pytest.raises(ReferenceDBError, match=r"mismatch\.gpkg.*tile '1,1'.*centres of shape"):
        ReferenceDB.open(bad).models()
    stale = ReferenceDB.open(db).models()[0].model.to_json() | {"format": 0}
    bad = _corrupt(db, tmp_path / "stale.gpkg", json.dumps(stale))
    with pytest.raises(ReferenceDBError, match="rebuild the DB"):
        ReferenceDB.open(bad).models()


def test_model_from_fcm_refuses_an_unfitted_clustering() -> None:
    from tan_gis._errors import ValidationError
    from tan_gis.imagery.classify import FuzzyCMeans

    with pytest.raises(ValidationError, match="not fitted"):
        ClassifierModel.from_fcm(FuzzyCMeans(), np.zeros(8, np.int64), ("L", "texture", "context"))
