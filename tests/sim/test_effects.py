from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis._errors import ValidationError
from tan_gis.sim.effects import apply_effects, parse_effects
from tan_gis.sim.ortho import render_ortho_tile
from tan_gis.sim.world import WorldLayout


@pytest.fixture(scope="module")
def image(small_layout: WorldLayout) -> np.ndarray:
    return render_ortho_tile(small_layout, 1, 200, 200, 512, 384)


def test_parse_errors() -> None:
    assert parse_effects("gamma=1.2, blur=0.5") == {"gamma": 1.2, "blur": 0.5}
    with pytest.raises(ValidationError, match="unknown effect 'fog'"):
        parse_effects("fog=1")
    with pytest.raises(ValidationError, match="not a valid value"):
        parse_effects("gamma=bright")
    with pytest.raises(ValidationError, match="needs a value"):
        parse_effects("blur")
    with pytest.raises(ValidationError, match="season='winterish'"):
        apply_effects(np.zeros((8, 8, 3), np.uint8), "season=winterish")
    with pytest.raises(ValidationError, match="three gains"):
        parse_effects("colour=1:1")


def test_deterministic_for_a_seed(image: np.ndarray) -> None:
    spec = "season=autumn,clouds=0.2,noise=3,jpeg=80"
    a, b = apply_effects(image, spec, seed=4), apply_effects(image, spec, seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, apply_effects(image, spec, seed=5))


@pytest.mark.parametrize("season", ["autumn", "dry", "snow"])
def test_season_changes_colour_but_keeps_edges(image: np.ndarray, season: str) -> None:
    out = apply_effects(image, f"season={season},blur=0.8", seed=1)
    assert np.abs(out.astype(float) - image).mean() > 8
    hsv_in = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    hsv_out = cv2.cvtColor(out, cv2.COLOR_RGB2HSV)
    green = (hsv_in[..., 0] > 35) & (hsv_in[..., 0] < 85) & (hsv_in[..., 1] > 60)
    assert green.mean() > 0.1
    assert ((hsv_out[..., 0] > 35) & (hsv_out[..., 0] < 85) & (hsv_out[..., 1] > 60))[green].mean() < 0.3
    # Geometry intact: strong edges of the original are still edges nearby.
    e_in = cv2.Canny(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), 60, 150) > 0
    e_out = (
        cv2.dilate(
            (cv2.Canny(cv2.cvtColor(out, cv2.COLOR_RGB2GRAY), 30, 90) > 0).astype(np.uint8),
            np.ones((5, 5), np.uint8),
        )
        > 0
    )
    assert e_out[e_in].mean() > 0.6


def test_simple_effects(image: np.ndarray) -> None:
    assert apply_effects(image, "gamma=2.0").mean() < image.mean()
    assert apply_effects(image, "brightness=1.2").mean() > image.mean()
    assert apply_effects(image, "contrast=0.5").std() < image.std()
    assert apply_effects(image, "blur=2").std() < image.std()
    cloudy = apply_effects(image, "clouds=0.3", seed=2)
    assert ((cloudy > 235).all(axis=2)).mean() > 0.1
    assert apply_effects(image, "colour=1.0:1.0:0.5")[..., 2].mean() < 0.6 * image[..., 2].mean()
    assert apply_effects(image, "").shape == image.shape


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("noise=nan", "expected finite numbers"),
        ("gamma=inf", "expected finite numbers"),
        ("colour=1:nan:1", "expected finite numbers"),
        ("noise=-2", "expected a value >= 0"),
        ("brightness=-0.5", "expected a value >= 0"),
    ],
)
def test_non_finite_or_negative_values_are_refused(spec: str, message: str) -> None:
    # NaN passed every range test before (comparisons with NaN are false): black frames
    with pytest.raises(ValidationError, match=message):
        parse_effects(spec)


def test_a_blur_past_any_detail_is_refused() -> None:
    # a 1e9 px sigma ran for minutes before
    with pytest.raises(ValidationError, match=r"blur=1000000000\.0: expected a sigma in 0\.\.100 pixels"):
        apply_effects(np.zeros((8, 8, 3), np.uint8), "blur=1e9")


def test_numpy_numbers_are_numbers() -> None:
    assert parse_effects({"gamma": np.float32(1.5), "blur": np.int64(2)}) == {"gamma": 1.5, "blur": 2}
