"""Soft component decisions (issue 4): a component at a threshold must not flip under a
one-pixel perturbation when ``RoadMaskParams.component_margin`` > 0; with the hard rule it
does (checked too, so the test can fail)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tan_gis._errors import ValidationError
from tan_gis.imagery.morphology import RoadMaskParams, filter_components, soft_keep

GSD = 1.0
HARD = RoadMaskParams(min_area_m2=100.0, min_elongation=3.0, max_fill=0.55, max_width_m=30.0)
SOFT = dataclasses.replace(HARD, component_margin=0.25, component_near_m=6.0)


def _scene(stub_px: int, *, with_road: bool) -> np.ndarray:
    """A 120 × 200 mask: optionally a long 4-px-wide road (rows 20–23), and a 4-px-wide,
    elongated stub of ``stub_px`` pixels (area at the 100 m² threshold ± a pixel) whose end
    is 3 px below the road."""
    m = np.zeros((120, 200), dtype=bool)
    if with_road:
        m[20:24, 10:190] = True
    full, extra = divmod(stub_px, 4)
    m[27 : 27 + full, 100:104] = True  # vertical stub, 4 px wide
    m[27 + full, 100 : 100 + extra] = True
    return m


def _stub_kept(mask: np.ndarray, params: RoadMaskParams) -> bool:
    return bool(filter_components(mask, GSD, params)[40, 101])


@pytest.mark.parametrize("with_road", [True, False])
def test_hard_rule_flips_at_the_area_threshold(with_road: bool) -> None:
    assert not _stub_kept(_scene(99, with_road=with_road), HARD)
    assert _stub_kept(_scene(101, with_road=with_road), HARD)


def test_soft_rule_keeps_a_threshold_component_next_to_a_road_both_ways() -> None:
    assert _stub_kept(_scene(99, with_road=True), SOFT)
    assert _stub_kept(_scene(101, with_road=True), SOFT)
    assert filter_components(_scene(99, with_road=True), GSD, SOFT)[21, 50]  # the road itself


def test_soft_rule_drops_an_isolated_threshold_component_both_ways() -> None:
    assert not _stub_kept(_scene(99, with_road=False), SOFT)
    assert not _stub_kept(_scene(101, with_road=False), SOFT)


def test_soft_rule_keeps_clear_components_far_from_others() -> None:
    # an isolated stub well above the margin (160 m² > 125 m²) is kept, one well below dropped
    assert _stub_kept(_scene(160, with_road=False), SOFT)
    assert not _stub_kept(_scene(60, with_road=True), SOFT)


def test_zero_margin_is_the_hard_rule() -> None:
    rng = np.random.default_rng(3)
    m = rng.random((90, 90)) > 0.55
    m[40:44, :] = True
    zero = dataclasses.replace(HARD, component_margin=0.0)
    assert np.array_equal(filter_components(m, GSD, zero), filter_components(m, GSD, HARD))


def test_soft_keep_between_needs_a_sure_neighbour() -> None:
    labels = np.zeros((20, 40), dtype=np.int32)
    labels[2:5, 2:30] = 1  # sure
    labels[7:9, 2:6] = 2  # between, 2 px below component 1
    labels[15:18, 30:38] = 3  # between, far
    stats = np.array(
        [[0, 0, 40, 20, 0], [2, 2, 28, 3, 84], [2, 7, 4, 2, 8], [30, 15, 8, 3, 24]], dtype=np.int32
    )
    score = np.array([0.0, 1.0, 0.0, 0.0])
    assert soft_keep(labels, stats, score, 0.25, 3).tolist() == [False, True, True, False]
    assert soft_keep(labels, stats, score, 0.0, 3).tolist() == [False, True, True, True]
    with pytest.raises(ValidationError, match="margin"):
        soft_keep(labels, stats, score, -0.1, 3)


@pytest.mark.parametrize(
    "kw",
    [
        {"component_margin": float("nan")},
        {"component_margin": -0.1},
        {"component_near_m": -3.0},
        {"min_area_m2": float("inf")},
        {"max_fill": 1.5},
    ],
)
def test_road_mask_params_refuse_values_that_would_switch_a_test_off(kw: dict[str, float]) -> None:
    name = next(iter(kw))
    with pytest.raises(ValidationError, match=f"RoadMaskParams.{name}"):
        RoadMaskParams(**kw)
