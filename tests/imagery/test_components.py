"""components_with_stats against OpenCV's default connected components, pixel for pixel."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis.imagery.morphology import components_with_stats


def _mask(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(1, 260)), int(rng.integers(1, 260)))
    noise = rng.random(shape).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), float(rng.uniform(0.3, 4.0)))
    return np.asarray(smooth > np.quantile(smooth, rng.uniform(0.2, 0.9)), dtype=bool)


@pytest.mark.parametrize("seed", range(40))
def test_labels_and_stats_are_opencvs_default(seed: int) -> None:
    mask = _mask(seed)
    n, lab, stats = components_with_stats(mask)
    n0, lab0, stats0, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    assert n == n0
    np.testing.assert_array_equal(lab, lab0)
    np.testing.assert_array_equal(stats, stats0)


def test_threads_and_dtypes_give_the_same_components() -> None:
    mask = _mask(7)
    ref = components_with_stats(mask)
    threads = cv2.getNumThreads()
    try:
        cv2.setNumThreads(2)
        other = components_with_stats(mask.astype(np.uint8) * 255)
    finally:
        cv2.setNumThreads(threads)
    assert ref[0] == other[0] > 2
    np.testing.assert_array_equal(ref[1], other[1])
    np.testing.assert_array_equal(ref[2], other[2])


def test_empty_and_full_masks() -> None:
    n, lab, stats = components_with_stats(np.zeros((5, 7), bool))
    assert n == 1 and not lab.any() and stats[0, 4] == 35
    n, lab, stats = components_with_stats(np.ones((5, 7), bool))
    assert n == 2 and (lab == 1).all() and stats[1].tolist() == [0, 0, 7, 5, 35]
