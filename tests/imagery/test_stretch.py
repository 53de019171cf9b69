"""percentile_stretch's fewer-pass form against the reference formula, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from tan_gis.imagery.raster import percentile_stretch


def _reference(data: np.ndarray, valid: np.ndarray, low: float = 2.0, high: float = 98.0) -> np.ndarray:
    """The previous implementation, verbatim."""
    vals = data[valid].astype(np.float32)
    if vals.size == 0:
        return np.zeros(data.shape, dtype=np.float32)
    lo, hi = np.percentile(vals, [low, high])
    return np.clip((data.astype(np.float32) - lo) / max(float(hi - lo), 1e-9), 0.0, 1.0)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.uint8, np.uint16])
def test_stretch_is_the_reference(seed: int, dtype: type) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = (int(v) for v in rng.integers(1, 90, 2))
    bands = int(rng.choice([1, 3]))
    hi = 2047 if dtype == np.uint16 else 255
    data = rng.integers(0, hi + 1, (rows, cols, bands)).astype(dtype)
    if np.issubdtype(dtype, np.floating):
        data = (data / hi + rng.normal(0, 1e-3, data.shape)).astype(dtype)
    valid = rng.random((rows, cols)) < [0.0, 0.3, 1.0, 0.9][seed % 4]
    low, high = (2.0, 98.0) if seed % 2 else (float(rng.uniform(0, 20)), float(rng.uniform(80, 100)))
    got = percentile_stretch(data, valid, low=low, high=high)
    want = _reference(data, valid, low, high)
    assert got.dtype == want.dtype and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_stretch_leaves_its_input_alone() -> None:
    rng = np.random.default_rng(3)
    data = rng.random((40, 30, 3)).astype(np.float32)
    valid = rng.random((40, 30)) < 0.7
    before = data.copy()
    percentile_stretch(data, valid)
    np.testing.assert_array_equal(data, before)
    percentile_stretch(data, np.ones((40, 30), bool))
    np.testing.assert_array_equal(data, before)


def test_stretch_of_a_window_view() -> None:
    rng = np.random.default_rng(4)
    big = rng.random((60, 50, 3)).astype(np.float32)
    data, valid = big[5:45, 7:37], rng.random((40, 30)) < 0.8
    np.testing.assert_array_equal(percentile_stretch(data, valid), _reference(data, valid))
