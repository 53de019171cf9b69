from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

from tan_gis._errors import RasterError, ValidationError
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.classify import CLASSES, ROAD, VEGETATION, WATER, FuzzyCMeans, classify_unsupervised
from tan_gis.imagery.morphology import (
    RoadMaskParams,
    content_context,
    directional_opening,
    disk,
    filter_components,
)
from tests.conftest import shared_file


def _tif(path: Path, data: np.ndarray, **kw: object) -> Path:
    profile = {
        "driver": "GTiff",
        "width": data.shape[2],
        "height": data.shape[1],
        "count": data.shape[0],
        "dtype": str(data.dtype),
        "crs": "EPSG:32633",
        "transform": Affine(0.5, 0, 500000, 0, -0.5, 6000000),
    }
    profile.update(kw)
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(data)
    return path


def test_bit_depths_are_stretched_alike(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    base = rng.uniform(0, 1, (1, 64, 64))
    a = read_image(_tif(tmp_path / "u8.tif", (base * 255).astype("uint8")))
    b = read_image(_tif(tmp_path / "u16.tif", (base * 2047).astype("uint16")))  # 11-bit in uint16
    assert np.abs(a.data - b.data).mean() < 0.01 and a.gsd_m == 0.5 and a.crs.to_epsg() == 32633


def test_alpha_and_nodata_masked(tmp_path: Path) -> None:
    rgba = np.full((4, 40, 40), 120, np.uint8)
    rgba[3, :10] = 0  # transparent strip
    img = read_image(_tif(tmp_path / "rgba.tif", rgba, photometric="RGB", alpha="YES"))
    assert img.data.shape[2] == 3 and not img.valid[:10].any() and img.valid[10:].all()
    nd = np.full((1, 40, 40), 50, np.uint8)
    nd[0, :, :5] = 0
    img = read_image(_tif(tmp_path / "nd.tif", nd, nodata=0))
    assert not img.valid[:, :5].any()


def test_bad_rasters(tmp_path: Path) -> None:
    with pytest.raises(RasterError, match="does not exist"):
        read_image(tmp_path / "missing.tif")
    (tmp_path / "junk.tif").write_bytes(b"not a tiff")
    with pytest.raises(RasterError, match=r"junk\.tif"):
        read_image(tmp_path / "junk.tif")
    with pytest.raises(RasterError, match="every pixel is nodata"):
        read_image(_tif(tmp_path / "empty.tif", np.zeros((1, 20, 20), np.uint8), nodata=0))


@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_plain_image_refused(tmp_path: Path) -> None:
    with pytest.raises(RasterError, match="no CRS or geotransform"):
        read_image(
            _tif(
                tmp_path / "plain.tif", np.zeros((1, 20, 20), np.uint8), crs=None, transform=Affine.identity()
            )
        )


@pytest.mark.realdata
def test_geographic_raster_goes_to_utm() -> None:
    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    assert img.crs.to_epsg() == 32611 and 0.2 < img.gsd_m < 0.35 and img.data.shape[2] == 1


def test_fcm_recovers_clusters() -> None:
    rng = np.random.default_rng(1)
    X = np.vstack([rng.normal(c, 0.3, (500, 2)) for c in ((0, 0), (5, 5), (0, 6))])
    fcm = FuzzyCMeans(n_clusters=3, seed=0).fit(X)
    centres = sorted(map(tuple, np.round(fcm.centres, 0)))
    assert centres == [(0.0, 0.0), (0.0, 6.0), (5.0, 5.0)]
    U = fcm.memberships(X)
    np.testing.assert_allclose(U.sum(axis=1), 1.0, atol=1e-5)
    assert np.array_equal(FuzzyCMeans(n_clusters=3, seed=0).fit(X).centres, fcm.centres)
    with pytest.raises(ValidationError, match="fuzzifier"):
        FuzzyCMeans(m=1.0).fit(X)
    with pytest.raises(ValidationError, match="tol"):  # NaN would never stop the fit early
        FuzzyCMeans(tol=float("nan")).fit(X)


def _synthetic_scene() -> GeoImage:
    """Green field, a grey road cross, a blue pond, at 0.5 m."""
    rng = np.random.default_rng(3)
    h, w = 240, 320
    img = np.empty((h, w, 3), np.float32)
    img[:] = (0.35, 0.55, 0.25)
    img[100:116, :] = (0.45, 0.45, 0.46)
    img[:, 150:164] = (0.45, 0.45, 0.46)
    yy, xx = np.mgrid[0:h, 0:w]
    img[(yy - 50) ** 2 + (xx - 60) ** 2 < 30**2] = (0.12, 0.2, 0.35)
    img += rng.normal(0, 0.02, img.shape).astype(np.float32)
    return GeoImage(
        np.clip(img, 0, 1),
        np.ones((h, w), bool),
        Affine(0.5, 0, 500000, 0, -0.5, 6000000),
        __import__("pyproj").CRS.from_epsg(32633),
        0.5,
    )


def test_unsupervised_classification_on_a_synthetic_scene() -> None:
    img = _synthetic_scene()
    cls = classify_unsupervised(img)
    assert cls.memberships.shape == (240, 320, len(CLASSES))
    np.testing.assert_allclose(cls.memberships.sum(axis=2), 1.0, atol=1e-4)
    assert (cls.labels[105:112, 10:140] == ROAD).mean() > 0.8
    assert (cls.labels[40:60, 50:70] == WATER).mean() > 0.8
    assert (cls.labels[180:230, 200:300] == VEGETATION).mean() > 0.8


def test_morphology_in_metres() -> None:
    assert disk(1.0, 0.5).shape == (5, 5) and disk(1.0, 0.25).shape == (9, 9)
    m = np.zeros((200, 200), bool)
    m[95:105, 10:190] = True  # a 90 m road at 0.5 m
    m[20:40, 20:40] = True  # a 10 m roof
    kept = directional_opening(m, 20.0, 0.5)
    assert kept[100, 100] and not kept[30, 30]
    p = RoadMaskParams.for_context(content_context({"urban": 0.1}))
    f = filter_components(kept, 0.5, p)
    assert f[100, 100] and f.sum() > 0.9 * kept[95:105].sum()
    assert content_context({"water": 0.5}).kind == "water" and content_context({"urban": 0.3}).kind == "urban"


def test_linear_support_cuts_blobs_off_roads() -> None:
    from tan_gis.imagery.morphology import linear_support

    gsd = 0.5
    m = np.zeros((400, 400), bool)
    m[195:205, :] = True  # a 5 m wide road across the image
    m[205:229, 100:140] = True  # a 20 × 12 m tree clump fused to it
    m[20:100, 250:330] = True  # a 40 m lawn on its own
    out = linear_support(m, gsd, length_m=30.0, width_m=40.0, min_along=0.9, max_across=0.5)
    assert out[198:202, 20:380].mean() > 0.95  # the road stays, beside the clump too
    assert out[214:229, 100:140].mean() < 0.05  # the clump goes (beyond the 1 m support cells)
    assert not out[20:100, 250:330].any()  # the lawn goes
    assert not (out & ~m).any()
    with pytest.raises(ValidationError, match="min_along"):
        linear_support(m, gsd, length_m=30.0, width_m=40.0, min_along=1.5, max_across=0.5)


def test_linear_support_hysteresis_continues_a_broken_road_only() -> None:
    from tan_gis.imagery.morphology import linear_support_with_seeds

    gsd = 0.5
    m = np.zeros((400, 400), bool)
    m[195:205, :200] = True  # a 5 m road, solid over its first 100 m ...
    for x0 in range(200, 400, 20):  # ... then broken: 7 m of pavement, 3 m gap (along 0.7)
        m[195:205, x0 : x0 + 14] = True
    for x0 in range(0, 400, 20):  # a broken line on its own, alike, 150 m away
        m[45:55, x0 : x0 + 14] = True
    kw = dict(length_m=30.0, width_m=40.0, min_along=0.9, max_across=0.5)
    plain, seeds = linear_support_with_seeds(m, gsd, **kw)  # type: ignore[arg-type]
    assert plain is seeds and not plain[195:205, 260:400].any()  # too broken for full support
    grown, seeds = linear_support_with_seeds(m, gsd, **kw, grow_min_along=0.6)  # type: ignore[arg-type]
    assert np.array_equal(seeds, plain)  # the seeds are the full support
    # the broken part continues (its centre rows: the support trims a 5 m road's edges anyway)
    assert grown[198:202, 260:390].sum() > 0.9 * m[198:202, 260:390].sum()
    assert not grown[45:55].any()  # the same pattern unconnected to a seed is still dropped
    assert not (grown & ~m).any()
    with pytest.raises(ValidationError, match="grow_min_along"):
        linear_support_with_seeds(m, gsd, **kw, grow_min_along=0.95)  # type: ignore[arg-type]


def test_resampled_keeps_extent_and_validity() -> None:
    data = np.random.default_rng(0).random((300, 200, 1)).astype(np.float32)
    valid = np.ones((300, 200), bool)
    valid[:10, :10] = False
    img = GeoImage(data, valid, Affine(0.1, 0, 500_000.0, 0, -0.1, 6_000_000.0), None, 0.1)
    low = img.resampled(0.3)
    assert low.shape == (100, 67)
    assert low.gsd_m == pytest.approx(0.3, rel=0.01)
    assert (low.transform @ (67, 100)) == pytest.approx(img.transform @ (200, 300))
    assert not low.valid[:3, :3].any() and low.valid[4:, 4:].all()
    assert img.resampled(0.05) is img  # never upsampled
    with pytest.raises(ValidationError, match="gsd_m"):
        img.resampled(0.0)
