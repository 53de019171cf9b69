"""Registration of frames rendered over real imagery under ../shared/data (skipped when absent):
the SpaceNet Vegas tile against its labelled centrelines (a vector-only DB) and against a DB
built from the tile itself, and the Bali orthophoto against a DB built from it."""

from __future__ import annotations

from dataclasses import dataclass

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from affine import Affine

from tan_gis.camera import PinholeCamera
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.imagery import ArraySource, GeoImage, read_image
from tan_gis.matching import register_frame
from tan_gis.matching.register import RegistrationParams
from tan_gis.refdb import ReferenceDB, build_reference_db
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.query import Region
from tan_gis.sim.render import render_frame
from tests.conftest import shared_file

pytestmark = pytest.mark.realdata

# Two of the benchmark's Vegas frames (benchmarks/bench_register.py, rng 3): the truth and a
# prior 20–40 m and 2–5° off, σ_h 20 m, σ_yaw 5°.
FRAMES = [
    (
        Pose(36.140214358725686, -115.23183627212953, 150.0, 0.0, 0.0, 0.5364300631810215),
        Pose(36.14055335579352, -115.23195913010582, 150.0, 0.0, 0.0, -1.3237099164756105),
    ),
    (
        Pose(36.13999407888271, -115.2316642608594, 150.0, 0.0, 0.0, 347.1687795219407),
        Pose(36.13983678343607, -115.23191757782807, 150.0, 0.0, 0.0, 351.8743671532669),
    ),
]


@dataclass(frozen=True)
class _Scene:
    """A real orthophoto as a frame source, an imagery DB built from it, and the DB's region."""

    src: ArraySource
    crs: object
    transform: Affine
    counts: dict[str, int]
    region: Region


@pytest.fixture(scope="module")
def vegas_db(tmp_path_factory: pytest.TempPathFactory) -> _Scene:
    """The SpaceNet Vegas tile (grey, as 8-bit RGB frames see it) and a DB built from it."""
    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    img = read_image(tif)
    out = tmp_path_factory.mktemp("vegas") / "vegas.gpkg"
    built = build_reference_db(out, imagery=[tif], epoch="1", crs=img.crs)
    grey = np.clip(img.grey * 255, 0, 255).astype(np.uint8)
    src = ArraySource(np.stack([grey] * 3), img.transform, img.crs, valid=img.valid)
    return _Scene(src, img.crs, img.transform, built.counts, ReferenceDB.open(built.path).load_region())


@pytest.fixture(scope="module")
def bali_db(tmp_path_factory: pytest.TempPathFactory) -> _Scene:
    """The Bali orthophoto (RGBA, nodata corners) and a DB built from it."""
    tif = shared_file("orthophotos/bali_pix4d_0p35m.tif")
    with rasterio.open(tif) as s:
        rgba, transform, crs = s.read(), s.transform, s.crs
    built = build_reference_db(
        tmp_path_factory.mktemp("bali") / "bali.gpkg", imagery=[tif], epoch="1", crs=crs
    )
    src = ArraySource(rgba[:3], transform, crs, valid=rgba[3] > 0)
    return _Scene(src, crs, transform, built.counts, ReferenceDB.open(built.path).load_region())


def test_vegas_frames_register_to_the_labelled_centrelines() -> None:
    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    labels = shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")
    img = read_image(tif)
    grey = np.clip(img.grey * 255, 0, 255).astype(np.uint8)
    src = ArraySource(np.stack([grey] * 3), img.transform, img.crs, valid=img.valid)
    roads = gpd.read_file(labels).to_crs(img.crs)
    region = Region.from_layers(layers_from_vectors(crs=img.crs, source="labels", roads=roads[["geometry"]]))
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
    errors = []
    for truth, prior in FRAMES:
        fr = render_frame(src, cam, truth, height_m=0.0)
        frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
        res = register_frame(frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
        assert {"features_ms", "association_ms", "features_cpu_ms", "association_cpu_ms"} <= set(
            res.details["timing"]
        )
        if not res:
            assert res.reason  # a refusal says why
            continue
        tx, ty = to_projected(truth.lat_deg, truth.lon_deg, img.crs)
        fx, fy = to_projected(res.lat_deg, res.lon_deg, img.crs)
        err = float(np.hypot(fx - tx, fy - ty))
        # never a false fix, and the claimed σ is not wildly optimistic
        assert err <= 5.0, (err, res.details.get("refine"))
        assert err <= 6.0 * max(res.sigma_h_m, 0.3) + 1.0, (err, res.sigma_h_m)
        errors.append(err)
    assert errors, "neither frame registered (both did when the test was written)"


def _error_m(res: object, truth: Pose, crs: object) -> float:
    tx, ty = to_projected(truth.lat_deg, truth.lon_deg, crs)
    fx, fy = to_projected(res.lat_deg, res.lon_deg, crs)  # type: ignore[attr-defined]
    return float(np.hypot(fx - tx, fy - ty))


def test_vegas_frames_against_a_db_built_from_the_tile_give_no_false_fix(vegas_db: _Scene) -> None:
    assert vegas_db.counts["road_centrelines"] > 0  # the builder reads the real tile
    src, region, crs = vegas_db.src, vegas_db.region, vegas_db.crs
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
    for truth, prior in FRAMES:
        fr = render_frame(src, cam, truth, height_m=0.0)
        frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
        res = register_frame(frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
        if res:
            assert _error_m(res, truth, crs) <= 5.0, res.details.get("refine")
        else:
            assert res.reason


def test_a_vegas_frame_the_colour_classes_miss_is_fixed_from_the_dbs_ridge_roads(vegas_db: _Scene) -> None:
    # the first frame looks down a dark asphalt street that no road cluster of the tile or the
    # frame holds: the DB's dark-ridge roads (built from the same tile) fix it, its colour
    # layers alone do not
    assert vegas_db.counts["ridge_centrelines"] > vegas_db.counts["road_centrelines"]
    src, region, crs = vegas_db.src, vegas_db.region, vegas_db.crs
    assert region.ridge is not None and len(region.ridge.layers["road_centrelines"]) > 0
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
    truth, prior = FRAMES[0]
    fr = render_frame(src, cam, truth, height_m=0.0)
    frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
    res = register_frame(frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
    assert res, res.reason
    assert "ridge" in res.modules and res.details["ridge_against"] == "ridge roads"
    assert _error_m(res, truth, crs) <= 1.0
    without = Region(region.layers, region.crs, region.area, region.models)  # no ridge layers
    res = register_frame(frame, cam, prior, without, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
    assert not res and "dark-ridge roads" not in res.reason, res


def test_bali_frames_against_a_db_built_from_the_ortho_give_no_false_fix(bali_db: _Scene) -> None:
    # the single-curved-road case: one road through rice fields, 0.35 m, RGBA with nodata corners
    src, region, crs, transform = bali_db.src, bali_db.region, bali_db.crs, bali_db.transform
    assert len(region.layers["vegetation_edges"]) > 0  # rice-field edges drawn from the imagery
    cam = PinholeCamera(320, 240, 500.0, 500.0, 159.5, 119.5, name="uav_tiny")
    x0, y1 = transform.c, transform.f
    rng = np.random.default_rng(4)
    n = 0
    for _ in range(40):
        if n == 3:
            break
        x, y = x0 + rng.uniform(100, 140), y1 - rng.uniform(100, 160)
        yaw = float(rng.uniform(0, 360))
        lat, lon = from_projected(x, y, crs)
        truth = Pose(float(lat), float(lon), 175.0, 0.0, 0.0, yaw)
        fr = render_frame(src, cam, truth, height_m=0.0)
        if fr.valid.mean() < 0.95:
            continue
        n += 1
        plat, plon = from_projected(x + 15.0, y - 10.0, crs)
        prior = Pose(float(plat), float(plon), 175.0, 0.0, 0.0, yaw + 3.0)
        frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
        res = register_frame(frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
        if res:
            assert _error_m(res, truth, crs) <= 5.0, res.details.get("refine")
        else:
            assert res.reason  # a refusal says why
    assert n == 3, "three frames inside the orthophoto's valid area"


# A Bali frame of the benchmark (benchmarks/bench_register.py, rng 4): truth, and a prior 20 m and
# 0.2° off (σ_h 20 m).
BALI_FRAME = (
    Pose(-8.585435905320491, 115.16110195857927, 175.0, 0.0, 0.0, 313.7886987075563),
    Pose(-8.585545457187845, 115.16125639850556, 175.0, 0.0, 0.0, 313.56023394594837),
)


def test_a_bali_frame_with_too_little_road_is_fixed_with_its_field_edges(bali_db: _Scene) -> None:
    # one road through rice fields in a 112 x 84 m frame: too few road samples for a 60 m search,
    # but the field edges (vegetation edges of frame and imagery DB) are evidence of their own
    src, region, crs = bali_db.src, bali_db.region, bali_db.crs
    cam = PinholeCamera(320, 240, 500.0, 500.0, 159.5, 119.5, name="uav_tiny")
    truth, prior = BALI_FRAME
    fr = render_frame(src, cam, truth, height_m=0.0)
    frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
    res = register_frame(frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0)
    assert res, res.reason
    assert "vegetation" in res.modules and "lines_refusal" in res.details["vegetation_evidence"]
    assert _error_m(res, truth, crs) <= 1.0
    off = RegistrationParams(vegetation_evidence=False)
    res = register_frame(
        frame, cam, prior, region, sigma_h_m=20.0, sigma_yaw_deg=5.0, height_m=0.0, params=off
    )
    assert not res and "vegetation edges" not in res.reason, res
