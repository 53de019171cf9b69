"""The width-tested dark-ridge road mask (imagery/ridge_mask.py) and its opt-in hook in
``extract_features(ridge_road=True)``."""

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
from tan_gis.imagery.ridge_mask import keep_wide_components, width_tested_ridge
from tan_gis.metrics import score_roads
from tests.conftest import shared_file

GSD_M = 0.3


def road_and_kerb() -> tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_]]:
    """A 120 m grey scene at 0.3 m (seeded): a 7 m dark road (tone 0.3) running east–west and,
    40 m north of it, a 1.5 m dark kerb line of the same tone and length on a textured
    ground of 0.6. Returns the tone and the centre bands (±1 m) of the road and the kerb."""
    rng = np.random.default_rng(7)
    n = 400
    tone = np.full((n, n), 0.6, np.float32)
    tone += cv2.GaussianBlur(rng.normal(0, 0.04, (n, n)).astype(np.float32), (0, 0), 1.5)
    road_row, kerb_row = 260, 126
    tone[road_row - 12 : road_row + 12, 20:380] = 0.3  # 24 px = 7.2 m
    tone[kerb_row - 2 : kerb_row + 3, 20:380] = 0.3  # 5 px = 1.5 m
    tone += rng.normal(0, 0.01, (n, n)).astype(np.float32)
    road = np.zeros((n, n), bool)
    road[road_row - 3 : road_row + 4, 60:340] = True
    kerb = np.zeros((n, n), bool)
    kerb[kerb_row - 3 : kerb_row + 4, 60:340] = True
    return np.clip(tone, 0, 1), road, kerb


def test_width_test_keeps_the_road_and_drops_the_kerb() -> None:
    tone, road, kerb = road_and_kerb()
    ridge = width_tested_ridge(tone, GSD_M)
    assert ridge.mask.shape == tone.shape and ridge.ratio.shape == tone.shape
    assert ridge.mask[road].mean() > 0.9
    # pixel by pixel, the kerb's flanks (where the coarse ridge still responds and the fine
    # one does not) pass; its centre does not
    assert ridge.mask[kerb].mean() < 0.3
    # the ratio itself: several times larger on the road than on the line
    assert np.median(ridge.ratio[road]) > 2.0 > 1.0 > np.median(ridge.ratio[kerb])
    # against the fine response's local maximum, the flanks fail too
    windowed = width_tested_ridge(tone, GSD_M, fine_window_m=1.5)
    assert windowed.mask[road].mean() > 0.9
    assert not windowed.mask[kerb].any()


def test_without_the_width_test_the_kerb_is_a_ridge_too() -> None:
    """The test can fail: a ratio threshold that every ridge passes keeps the kerb."""
    tone, _, kerb = road_and_kerb()
    ridge = width_tested_ridge(tone, GSD_M, min_ratio=0.1, grow_ratio=0.1, min_strength=0.005)
    assert ridge.mask[kerb].mean() > 0.5


def test_growth_reaches_weaker_ratio_next_to_seeds_only() -> None:
    tone, _, _ = road_and_kerb()
    strict = width_tested_ridge(tone, GSD_M, grow_m=0.0, min_ratio=3.0, grow_ratio=1.0)
    grown = width_tested_ridge(tone, GSD_M, grow_m=3.0, min_ratio=3.0, grow_ratio=1.0)
    assert (strict.mask <= grown.mask).all()  # growth only adds
    assert grown.mask.sum() > strict.mask.sum()
    # what it adds is next to the seeds (within the 3 m growth plus a grid cell)
    dist = cv2.distanceTransform((~strict.mask).view(np.uint8), cv2.DIST_L2, 5) * GSD_M
    assert dist[grown.mask & ~strict.mask].max() <= 3.0 + 2 * 0.9


def test_invalid_pixels_are_never_ridge() -> None:
    tone, road, _ = road_and_kerb()
    valid = np.ones(tone.shape, bool)
    valid[:, 200:] = False
    ridge = width_tested_ridge(tone, GSD_M, valid=valid)
    assert not ridge.mask[~valid].any()
    assert ridge.mask[road & valid].mean() > 0.9


def test_keep_wide_components_by_median_ratio() -> None:
    ratio = np.zeros((50, 50), np.float32)
    mask = np.zeros((50, 50), bool)
    mask[5:10, 5:45] = True
    ratio[5:10, 5:45] = 3.0
    mask[30:35, 5:45] = True
    ratio[30:35, 5:45] = 0.5
    ratio[30:35, 5:15] = 4.0  # a quarter of it wide: the median stays low
    kept = keep_wide_components(mask, ratio, min_median_ratio=2.0)
    assert kept[5:10, 5:45].all()
    assert not kept[30:35].any()
    assert not keep_wide_components(np.zeros((4, 4), bool), np.zeros((4, 4))).any()


def test_component_medians_match_scipy() -> None:
    """The sorted per-component medians agree with scipy.ndimage.median on random blobs
    (even and odd pixel counts)."""
    import scipy.ndimage as ndi

    rng = np.random.default_rng(0)
    mask = cv2.dilate((rng.random((300, 300)) > 0.995).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    ratio = (rng.random((300, 300)) * 4).astype(np.float32)
    n, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=8)
    assert n > 100
    median = np.asarray(ndi.median(ratio, labels, np.arange(1, n)))
    for threshold in (1.5, 2.0, 2.5):
        expected = np.concatenate([[False], median >= threshold])[labels]
        assert np.array_equal(keep_wide_components(mask, ratio, min_median_ratio=threshold), expected)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gsd_m": 0.0},
        {"sigma_m": -1.0},
        {"fine_sigma_m": 3.0},
        {"min_strength": 0.0},
        {"grow_ratio": 2.0},
        {"grow_m": float("nan")},
        {"fine_window_m": -1.0},
    ],
)
def test_bad_arguments_are_named(kwargs: dict[str, float]) -> None:
    tone, _, _ = road_and_kerb()
    args: dict[str, float] = {"gsd_m": GSD_M, **kwargs}
    gsd = args.pop("gsd_m")
    with pytest.raises(ValidationError, match=next(iter(kwargs))):
        width_tested_ridge(tone, gsd, **args)  # type: ignore[arg-type]


def test_bad_shapes_are_named() -> None:
    with pytest.raises(ValidationError, match="tone image"):
        width_tested_ridge(np.zeros((3, 3, 3)), GSD_M)
    with pytest.raises(ValidationError, match="valid mask"):
        width_tested_ridge(np.zeros((30, 30)), GSD_M, valid=np.ones((3, 3), bool))
    with pytest.raises(ValidationError, match="same"):
        keep_wide_components(np.zeros((3, 3), bool), np.zeros((4, 4)))


def _image(tone: NDArray[np.float32]) -> GeoImage:
    n = tone.shape[0]
    return GeoImage(
        tone[..., None],
        np.ones(tone.shape, bool),
        Affine(GSD_M, 0, 500000, 0, -GSD_M, 6000000),
        CRS.from_epsg(32633),
        GSD_M,
        f"synthetic {n} px",
    )


def test_hook_is_off_by_default_and_leaves_colour_images_alone() -> None:
    tone, _, _ = road_and_kerb()
    grey = _image(tone)
    off = extract_features(grey)
    assert off.road_mask.sum() == extract_features(grey, ridge_road=False).road_mask.sum()
    # colour (a tinted copy): ridge_road changes nothing
    rgb = np.stack([tone, tone * 0.9, tone * 0.8], axis=-1).astype(np.float32)
    colour = GeoImage(rgb, grey.valid, grey.transform, grey.crs, GSD_M, "colour")
    a, b = extract_features(colour), extract_features(colour, ridge_road=True)
    assert np.array_equal(a.road_mask, b.road_mask)


def test_hook_adds_the_wide_ridge_to_a_grey_road_mask() -> None:
    """With the road's tone given to no cluster (a classification with no road), only the
    ridge can bring the road in, and the kerb stays out."""
    from tan_gis.imagery.classify import Classification

    tone, road, kerb = road_and_kerb()
    image = _image(tone)
    none = Classification.from_mask(np.zeros(tone.shape, bool), image.valid)
    off = extract_features(image, classification=none)
    on = extract_features(image, classification=none, ridge_road=True)
    assert not off.road_mask.any()
    assert on.road_mask[road].mean() > 0.9
    assert not on.road_mask[kerb].any()
    assert len(on.layers["road_centrelines"]) >= 1


@pytest.mark.realdata
def test_vegas_ridge_road_beats_the_default_at_seed_0_and_1() -> None:
    """SpaceNet Vegas (real, 0.3 m): the ridge road adds completeness without losing
    correctness (measured 0.566 → 0.593 at seed 0, 0.296 → 0.536 at seed 1)."""
    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    truth = gpd.read_file(shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")).to_crs(img.crs)
    for seed in (0, 1):
        off = score_roads(extract_features(img, seed=seed).layers["road_centrelines"], truth, buffer_m=2.0)
        on = score_roads(
            extract_features(img, seed=seed, ridge_road=True).layers["road_centrelines"], truth, buffer_m=2.0
        )
        assert on.completeness > off.completeness
        assert on.correctness >= off.correctness - 0.01
        assert on.quality > off.quality + 0.02
