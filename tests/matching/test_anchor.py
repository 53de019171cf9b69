"""Anchored extraction: a frame registered against an imagery DB is classified with the model of
the DB tile under its prior footprint (and that tile's scene context)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from affine import Affine

import tan_gis.matching.register as reg
from tan_gis._errors import ValidationError
from tan_gis.camera import PinholeCamera
from tan_gis.camera.ground import footprint
from tan_gis.frames import Pose
from tan_gis.imagery import ArraySource, GeoImage, read_image
from tan_gis.imagery.classify import ROAD, classify_unsupervised, classify_with_model
from tan_gis.imagery.model import work_image
from tan_gis.imagery.onboard import rectify_frame
from tan_gis.imagery.raster import percentile_stretch
from tan_gis.refdb import ReferenceDB, build_reference_db
from tan_gis.refdb.query import Region, TileModel
from tests.matching.test_matching import _curvy_roads, _region

CAM = PinholeCamera(64, 48, 50.0, 50.0, 31.5, 23.5, name="tiny")
PRIOR = Pose(-34.9, 141.0, 300.0, 0.0, 0.0, 0.0)


def _frame() -> GeoImage:
    rng = np.random.default_rng(0)
    data = rng.random((48, 64, 1), dtype=np.float32)
    return GeoImage(data, np.ones((48, 64), bool), Affine.identity(), None, 1.0, "f")


def _model() -> Any:
    from pyproj import CRS

    from tan_gis.imagery.classify import fit_classifier
    from tan_gis.imagery.morphology import Context

    rng = np.random.default_rng(1)
    img = GeoImage(
        rng.random((64, 64, 1), dtype=np.float32),
        np.ones((64, 64), bool),
        Affine(1, 0, 0, 0, -1, 0),
        CRS.from_epsg(32633),
        1.0,
    )
    return fit_classifier(img)[1].with_context(Context("water", {"water": 0.5}))


def _capture(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    seen: list[dict[str, Any]] = []

    class Stop(Exception):
        pass

    def fake_extract(image: GeoImage, **kw: Any) -> None:
        seen.append(kw)
        raise Stop

    monkeypatch.setattr(reg, "extract_features", fake_extract)
    seen.append({"stop": Stop})
    return seen


def test_anchor_modes_are_checked() -> None:
    with pytest.raises(ValidationError, match="anchor must be"):
        reg.register_frame(_frame(), CAM, PRIOR, _region(_curvy_roads()), height_m=0.0, anchor="tile")


def test_frame_is_classified_with_the_tile_under_its_footprint(monkeypatch: pytest.MonkeyPatch) -> None:
    base = _region(_curvy_roads())
    view = footprint(CAM, PRIOR, height_m=0.0, crs=base.crs)
    model = _model()
    far = TileModel(shapely.box(0, 0, 10, 10), _model(), "9,9")
    region = Region.from_layers(base.layers, base.area, (far, TileModel(view.buffer(50.0), model, "0,0")))
    seen = _capture(monkeypatch)
    stop = seen.pop()["stop"]
    for anchor in ("fixed", "warm", "standardised", "fallback", "off"):
        with pytest.raises(stop):
            reg.register_frame(_frame(), CAM, PRIOR, region, height_m=0.0, anchor=anchor)
    with pytest.raises(stop):  # a vector DB: no models, the frame's own classifier
        reg.register_frame(_frame(), CAM, PRIOR, base, height_m=0.0)
    anchored, off, vector = seen[:4], seen[4], seen[5]
    for kw in anchored:
        cls, ctx = kw["classification"], kw["context"]
        assert cls is not None and np.array_equal(cls.cluster_classes, model.classes)
        assert ctx is not None and ctx.kind == "water"  # the tile's context, not the frame's
    assert off["classification"] is None and "context" not in off
    assert vector["classification"] is None and "context" not in vector


def test_anchored_registration_reports_the_tile_and_stays_a_clear_failure(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    base = _region(_curvy_roads())
    view = footprint(CAM, PRIOR, height_m=0.0, crs=base.crs)
    region = Region.from_layers(
        base.layers, base.area, (TileModel(view.buffer(50.0), _model(), "0,0", "imagery:x"),)
    )
    res = reg.register_frame(_frame(), CAM, PRIOR, region, height_m=0.0, anchor="fixed")
    assert not res and res.reason  # noise: no fix, and it says why
    assert res.details["anchor"] == {"tile": "0,0", "source": "imagery:x", "mode": "fixed"}
    assert reg.register_frame(_frame(), CAM, PRIOR, base, height_m=0.0).details["anchor"] is None
    # "fallback" (the default): no fix from the anchored features, so the frame's own
    # classifier is tried too; each extraction made to last ≥ 250 ms of wall time
    real_extract = reg.extract_features

    def slow_extract(*args: object, **kw: object) -> object:
        time.sleep(0.25)
        return real_extract(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(reg, "extract_features", slow_extract)
    res = reg.register_frame(_frame(), CAM, PRIOR, region, height_m=0.0)
    assert not res and res.details["anchor"] == {
        "tile": "0,0",
        "source": "imagery:x",
        "mode": "fallback",
        "fell_back": True,
    }
    # both extractions count as feature time, both associations as association time
    t = res.details["timing"]
    # the two extractions are feature time; the associations of a noise frame take far less
    # than one extraction (counted as association time before, they pushed it past 250 ms)
    assert t["features_ms"] >= 500.0 and 0 <= t["association_ms"] < 250.0
    assert t["features_ms"] + t["association_ms"] == pytest.approx(res.time_ms, rel=1e-6)


@pytest.mark.realdata
def test_vegas_frames_name_the_tile_s_road_pixels_road(tmp_path: Path) -> None:
    from tan_gis.frames.crs import from_projected
    from tan_gis.imagery.io import write_rgb8
    from tan_gis.sim.render import render_frame
    from tests.conftest import shared_file

    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    rgb = img.to_rgb8()
    ortho = write_rgb8(rgb, img.valid, img.transform, img.crs, tmp_path / "vegas.tif")
    db = build_reference_db(tmp_path / "vegas.gpkg", imagery=[ortho], epoch="1", crs=img.crs)
    region = ReferenceDB.open(db.path).load_region()
    (tile,) = region.models
    # the tile's own classification, as the builder made it
    tile_img = work_image(read_image(ortho))
    tile_labels = classify_with_model(tile_img, tile.model).labels
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
    src = ArraySource(rgb, img.transform, img.crs, valid=img.valid)
    b = img.bounds_box().bounds
    rng = np.random.default_rng(3)
    anchored, own = [], []
    while len(anchored) < 6:
        x, y = rng.uniform(b[0] + 110, b[2] - 110), rng.uniform(b[1] + 100, b[3] - 100)
        lat, lon = from_projected(x, y, img.crs)
        truth = Pose(float(lat), float(lon), 150.0, 0.0, 0.0, float(rng.uniform(0, 360)))
        fr = render_frame(src, cam, truth, height_m=0.0)
        if fr.valid.mean() < 0.98:
            continue
        frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
        rect = rectify_frame(frame, cam, truth, height_m=0.0, crs=img.crs)
        # as register_frame prepares an anchored frame: its own stretch, the working grid
        stretched = percentile_stretch(rect.data, rect.valid)
        work = work_image(GeoImage(stretched, rect.valid, rect.transform, rect.crs, rect.gsd_m))
        rows, cols = np.nonzero(work.valid)
        fx, fy = work.pixel_to_xy(cols, rows)
        tc, tr = ~tile_img.transform @ (np.asarray(fx), np.asarray(fy))
        tc, tr = np.floor(tc).astype(int), np.floor(tr).astype(int)
        inside = (tc >= 0) & (tr >= 0) & (tc < tile_img.shape[1]) & (tr < tile_img.shape[0])
        ref = tile_labels[tr[inside], tc[inside]] == ROAD

        def iou(
            labels: np.ndarray, ref: np.ndarray = ref, r: Any = rows, c: Any = cols, k: Any = inside
        ) -> float:
            road = labels[r[k], c[k]] == ROAD
            return float((road & ref).sum() / max((road | ref).sum(), 1))

        anchored.append(iou(classify_with_model(work, tile.model).labels))
        own.append(iou(classify_unsupervised(work_image(rect)).labels))
    # road IoU against the tile's labels on the same ground; measured when written: anchored
    # mean 0.68, the frames' own FCM 0.59 (8 benchmark frames; 0.37–0.70 per frame)
    assert np.mean(anchored) > 0.6, anchored
    assert np.mean(anchored) > np.mean(own) + 0.05, (anchored, own)


def test_ridge_road_reaches_every_extraction(monkeypatch: pytest.MonkeyPatch) -> None:
    """``register_frame(ridge_road=…)`` is passed to the extraction, anchored or not (off by default)."""
    base = _region(_curvy_roads())
    view = footprint(CAM, PRIOR, height_m=0.0, crs=base.crs)
    region = Region.from_layers(base.layers, base.area, (TileModel(view.buffer(50.0), _model(), "0,0"),))
    seen = _capture(monkeypatch)
    stop = seen.pop()["stop"]
    for reg_region, ridge in ((region, True), (base, True), (base, False)):
        with pytest.raises(stop):
            reg.register_frame(_frame(), CAM, PRIOR, reg_region, height_m=0.0, ridge_road=ridge)
    with pytest.raises(stop):
        reg.register_frame(_frame(), CAM, PRIOR, base, height_m=0.0)
    assert [kw["ridge_road"] for kw in seen] == [True, True, False, False]
    assert seen[0]["classification"] is not None  # the anchored extraction
