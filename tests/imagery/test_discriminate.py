"""Frequency-based discrimination of ambiguous road components (imagery/discriminate.py)."""

from __future__ import annotations

import cv2
import geopandas as gpd
import numpy as np
import pytest
from affine import Affine
from numpy.typing import NDArray
from pyproj import CRS

from tan_gis._errors import ValidationError
from tan_gis.features.extract import extract_features
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.classify import CLASSES, ROAD, URBAN, Classification, classify_unsupervised
from tan_gis.imagery.discriminate import DiscriminationParams, discriminate_road_components, fine_share
from tan_gis.metrics import score_roads
from tests.conftest import shared_file

GSD_M = 0.3


def scene() -> tuple[GeoImage, Classification, NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
    """A 120 m grey scene at 0.3 m (seeded): a smooth 7 m dark road bar, a noisy roof patch of
    the bar's mean tone (fine-scale texture, σ 0.08), and textured bright urban blocks. The
    classification is ambiguous over the patch (road 0.5, urban 0.4) and confident on the bar
    (0.8 / 0.1); the mask holds bar and patch. Returns the image, classification, mask, bar
    and patch."""
    rng = np.random.default_rng(7)
    n = 400
    img = np.full((n, n), 0.6, np.float32)
    img += rng.normal(0, 0.08, (n, n)).astype(np.float32)  # urban ground: fine texture
    bar = np.zeros((n, n), bool)
    bar[190:213, 10:390] = True
    patch = np.zeros((n, n), bool)
    patch[40:120, 60:300] = True
    img[bar] = 0.3 + cv2.GaussianBlur(rng.normal(0, 0.02, (n, n)).astype(np.float32), (0, 0), 4.0)[bar]
    img[patch] = 0.3 + rng.normal(0, 0.08, int(patch.sum())).astype(np.float32)
    m = np.zeros((n, n, len(CLASSES)), np.float32)
    m[..., URBAN] = 0.9
    m[..., ROAD] = 0.1
    m[bar, ROAD], m[bar, URBAN] = 0.8, 0.1
    m[patch, ROAD], m[patch, URBAN] = 0.5, 0.4
    rest = 1.0 - m.sum(axis=2)
    m[..., CLASSES.index("other")] += rest
    labels = np.argmax(m, axis=2).astype(np.int8)
    cls = Classification(m, labels, np.array([ROAD, URBAN], dtype=np.int64))
    geo = GeoImage(img[..., None], np.ones((n, n), bool), Affine(GSD_M, 0, 0, 0, -GSD_M, 0), None, GSD_M, "s")
    return geo, cls, bar | patch, bar, patch


def test_textured_patch_goes_to_urban_and_bar_stays_road() -> None:
    img, cls, mask, bar, patch = scene()
    r = discriminate_road_components(img, cls, mask)
    assert r.mask[bar].all()  # the smooth bar stays road
    assert not r.mask[patch].any()  # the noisy roof patch of the same tone does not
    patch_label = int(np.bincount(r.labels[patch]).argmax())
    assert r.assigned[patch_label] == URBAN
    assert r.n_reassigned == 1
    # the statistic itself: the patch's fine share far above the bar's
    bar_label = int(np.bincount(r.labels[bar]).argmax())
    assert r.fine_share[patch_label] > 2 * r.fine_share[bar_label]


def test_without_the_step_the_patch_is_road_and_a_confident_patch_is_kept() -> None:
    img, cls, mask, _, patch = scene()
    # the input mask holds the patch (what the step removes)
    assert mask[patch].all()
    # a patch that is not ambiguous (road leads urban by 0.3 or more) is not handed over
    m = cls.memberships.copy()
    m[patch, ROAD], m[patch, URBAN] = 0.75, 0.1
    sure = Classification(m, cls.labels, cls.cluster_classes)
    assert discriminate_road_components(img, sure, mask).mask[patch].all()
    # nor when the margin asked for is smaller than the patch's 0.1
    p = DiscriminationParams(ambiguity_margin=0.05)
    assert discriminate_road_components(img, cls, mask, params=p).mask[patch].all()


def test_empty_mask_and_smooth_scene_keep_everything() -> None:
    img, cls, mask, bar, _ = scene()
    r = discriminate_road_components(img, cls, np.zeros_like(mask))
    assert not r.mask.any() and r.n_reassigned == 0
    assert discriminate_road_components(img, cls, bar).mask[bar].all()


def test_fine_share_separates_noise_from_a_smooth_ramp() -> None:
    rng = np.random.default_rng(1)
    noise = rng.normal(0, 1, (200, 200)).astype(np.float32)
    ramp = np.tile(np.sin(np.linspace(0, 4 * np.pi, 200, dtype=np.float32)), (200, 1))
    for tone, low in ((noise, False), (ramp, True)):
        f, b = fine_share(tone, GSD_M)
        s = f[20:-20, 20:-20].sum() / (f[20:-20, 20:-20].sum() + b[20:-20, 20:-20].sum())
        assert (s < 0.05) if low else (s > 0.5)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"fine_sigma_m": 0.0},
        {"band_sigma_m": float("nan")},
        {"fine_sigma_m": 3.0, "band_sigma_m": 2.0},
        {"ambiguity_margin": -0.1},
        {"min_class_fraction": 0.0},
    ],
)
def test_bad_params(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValidationError, match="DiscriminationParams"):
        DiscriminationParams(**kwargs)


def test_bad_arguments() -> None:
    img, cls, mask, _, _ = scene()
    with pytest.raises(ValidationError, match="mask has shape"):
        discriminate_road_components(img, cls, mask[:10])
    with pytest.raises(ValidationError, match="bool"):
        discriminate_road_components(img, cls, mask.astype(np.uint8))
    with pytest.raises(ValidationError, match="gsd_m"):
        fine_share(np.zeros((5, 5)), 0.0)
    with pytest.raises(ValidationError, match="tone must be"):
        fine_share(np.zeros((5, 5, 2)), 0.3)


@pytest.mark.realdata
def test_vegas_seed1_roof_components_handed_to_urban() -> None:
    """SpaceNet Vegas, FCM seed 1 (the seed whose road cluster holds roofs and paving): the
    step removes the textured components and raises correctness and quality."""
    base = shared_file("spacenet_vegas_gray")
    img = read_image(base / "road_mask_input.tif").resampled(GSD_M)  # the chain's working grid
    truth = gpd.read_file(base / "sample_roads_for_masking.geojson").to_crs(img.crs)
    cls = classify_unsupervised(img, seed=1)
    off = extract_features(img, classification=cls, discriminate=False)
    on = extract_features(img, classification=cls, discriminate=True)
    assert on.road_mask.sum() < off.road_mask.sum()
    assert not (on.road_mask & ~off.road_mask).any()  # only removes
    s_off = score_roads(off.layers["road_centrelines"], truth, buffer_m=2.0)
    s_on = score_roads(on.layers["road_centrelines"], truth, buffer_m=2.0)
    assert s_on.correctness > s_off.correctness + 0.3
    assert s_on.quality > s_off.quality + 0.05
    assert s_on.completeness > s_off.completeness - 0.02


def test_real_crs_unused() -> None:
    # a CRS on the image changes nothing (the rule is in pixels and metres)
    img, cls, mask, bar, _ = scene()
    geo = GeoImage(img.data, img.valid, img.transform, CRS.from_epsg(32633), img.gsd_m, "s")
    assert np.array_equal(discriminate_road_components(geo, cls, mask).mask, bar)
