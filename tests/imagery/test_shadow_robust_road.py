"""The strong-change frame's road and water: flat-field dark ridges gated by neutral colour."""

from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import OTHER, ROAD, WATER
from tan_gis.imagery.raster import GeoImage
from tan_gis.imagery.ridge_mask import (
    flat_field_tone,
    ridge_road_classification,
    shadow_robust_road_classification,
)

GSD = 0.3
N = 600  # 180 m square


def _scene(seed: int = 0) -> tuple[GeoImage, dict[str, np.ndarray]]:
    """A yellow field with a neutral grey road (8 m wide, along x) and a blue river (8 m, along
    y), a dark green wood's edge, and a cloud shadow (× 0.5) over the left half; RGB in 0–1."""
    rng = np.random.default_rng(seed)
    rgb = np.empty((N, N, 3), np.float32)
    rgb[:] = (0.62, 0.55, 0.30)  # field
    yy, xx = np.mgrid[0:N, 0:N]
    road = np.abs(yy - 300) * GSD < 4.0
    river = np.abs(xx - 420) * GSD < 4.0
    wood = (xx < 150) & (yy > 450)
    rgb[wood] = (0.18, 0.30, 0.12)
    rgb[road] = (0.30, 0.30, 0.31)
    rgb[river] = (0.20, 0.28, 0.45)
    rgb += 0.01 * rng.standard_normal(rgb.shape).astype(np.float32)
    shade = np.where(xx < N // 2, 0.5, 1.0).astype(np.float32)
    shade = np.convolve(np.ones(40) / 40, shade[0], mode="same")[None, :] * np.ones((N, 1))  # a soft edge
    rgb = np.clip(rgb * shade[..., None], 0, 1).astype(np.float32)
    img = GeoImage(
        rgb, np.ones((N, N), bool), Affine(GSD, 0, 500_000, 0, -GSD, 6_000_000), CRS.from_epsg(32633), GSD
    )
    return img, {"road": road, "river": river, "shadow_left": xx < N // 2}


def test_the_road_is_found_in_the_shadow_and_the_river_is_water() -> None:
    img, truth = _scene()
    cls = shadow_robust_road_classification(img)
    road = cls.labels == ROAD
    core = truth["road"] & (np.abs(np.mgrid[0:N, 0:N][0] - 300) * GSD < 2.0)  # the road's middle
    lit, shaded = core & ~truth["shadow_left"], core & truth["shadow_left"]
    assert road[lit].mean() > 0.8 and road[shaded].mean() > 0.8
    river = truth["river"] & (np.abs(np.mgrid[0:N, 0:N][0] - 300) * GSD > 6.0)  # off the crossing
    assert not (road & river).any()  # a dark bar, but blue: water, not road
    assert (cls.labels[river] == WATER).mean() > 0.8  # its banks blend with the field
    assert road[~truth["road"]].mean() < 0.01  # not the shadow's edge, not the wood's
    assert set(np.unique(cls.labels)) <= {ROAD, WATER, OTHER}
    m = cls.memberships
    assert np.allclose(m.sum(axis=2), 1.0) and (m[..., ROAD] == road).all()


def test_the_plain_tone_takes_the_river_for_road() -> None:
    # what the frame's fallback did before, on the same scene: the river is a dark bar of road
    # width, so the tone's dark ridges call most of it road (the new gate: none of it)
    img, truth = _scene()
    road = ridge_road_classification(img).labels == ROAD
    assert road[truth["river"]].mean() > 0.5


def test_the_flat_field_divides_the_shadow_out() -> None:
    img, truth = _scene()
    flat = flat_field_tone(img.grey, GSD)
    field = ~truth["road"] & ~truth["river"]
    lit = field & ~truth["shadow_left"]
    shaded = field & truth["shadow_left"] & (np.mgrid[0:N, 0:N][1] < 200)  # away from the soft edge
    shaded &= np.mgrid[0:N, 0:N][0] < 450  # and from the wood
    assert np.median(flat[lit]) == pytest.approx(np.median(flat[shaded]), abs=0.05)
    assert np.median(flat[truth["road"]]) < 0.8  # the road stays darker than its surroundings


def test_a_grey_frame_gets_the_plain_dark_ridges() -> None:
    img, _ = _scene()
    grey = GeoImage(img.grey, img.valid, img.transform, img.crs, GSD)
    a = shadow_robust_road_classification(grey)
    b = ridge_road_classification(grey)
    assert (a.labels == b.labels).all()


@pytest.mark.parametrize("field", ["flat_radius_m", "min_strength", "max_chroma", "smooth_m", "neutral_m"])
def test_bad_parameters_are_named(field: str) -> None:
    img, _ = _scene()
    with pytest.raises(ValidationError, match=field):
        shadow_robust_road_classification(img, **{field: -1.0})  # type: ignore[arg-type]
