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


@pytest.mark.parametrize("seed", range(8))
def test_bracketed_percentiles_are_numpys(seed: int) -> None:
    from tan_gis.imagery.raster import _order_statistics, _percentiles

    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(400_000, 1_500_000))
    kind = seed % 4
    if kind == 0:  # smooth, spatially ordered values (an image's rows)
        vals = np.sort(rng.random(n)).astype(np.float32)[np.argsort(rng.random(n) < 0.5, kind="stable")]
    elif kind == 1:  # many ties: 8-bit levels
        vals = (rng.integers(0, 256, n) / 255.0).astype(np.float32)
    elif kind == 2:  # heavy tails
        vals = rng.standard_cauchy(n).astype(np.float32)
    else:  # float64, a narrow spike
        vals = np.concatenate([np.full(n // 2, 0.5), rng.normal(0.5, 1e-6, n - n // 2)])
    q = [2.0, 98.0] if seed % 2 else sorted(float(v) for v in rng.uniform(0, 100, 2))
    if seed == 7:
        q = [0.0, 100.0]
    want = np.percentile(vals, q)
    # the bracket path, at the ranks these percentiles need
    prev = np.floor((n - 1) * np.true_divide(q, 100)).astype(np.intp)
    ranks = np.unique(np.clip(np.concatenate([prev, prev + 1]), 0, n - 1))
    assert _order_statistics(vals.copy(), ranks) is not None
    got = _percentiles(vals.copy(), q)
    assert got.dtype == want.dtype
    np.testing.assert_array_equal(got, want)


def test_percentiles_with_nan_fall_back_to_numpy() -> None:
    from tan_gis.imagery.raster import _order_statistics, _percentiles

    vals = np.random.default_rng(5).random(500_000).astype(np.float32)
    vals[1234] = np.nan
    assert _order_statistics(vals.copy(), np.array([10, 400_000])) is None
    np.testing.assert_array_equal(_percentiles(vals.copy(), [2.0, 98.0]), np.percentile(vals, [2.0, 98.0]))


@pytest.mark.parametrize("seed", range(3))
def test_stretch_of_a_large_frame_is_the_reference(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    data = (rng.integers(0, 256, (560, 520, 3)) / 255.0).astype(np.float32)
    data += rng.normal(0, 1e-3, data.shape).astype(np.float32)
    yy, xx = np.mgrid[:560, :520]
    valid = (xx - 260) ** 2 + (yy - 280) ** 2 < 260**2  # a disk: ~70 % valid, > 400 000 values
    np.testing.assert_array_equal(percentile_stretch(data, valid), _reference(data, valid))


def test_bracketed_percentile_interpolates_from_the_upper_value_past_half() -> None:
    """NumPy's interpolation for γ ≥ 0.5 starts from the upper value: percentiles between two
    far-apart values (a tie boundary) where that differs in the last bit from starting at the
    lower one, matched."""
    from tan_gis.imagery.raster import _percentiles

    rng = np.random.default_rng(9)
    n1, n = 300_000, 450_000
    vals = np.concatenate([np.full(n1, 0.1), np.full(n - n1, 0.7)]).astype(np.float32)
    rng.shuffle(vals)
    a, b = np.float32(0.1), np.float32(0.7)
    found = []
    for g in rng.uniform(0.5, 1.0, 200):
        q = 100.0 * (n1 - 1 + g) / (n - 1)
        v = (n - 1) * (q / 100)
        gamma = v - np.floor(v)
        if np.floor(v) == n1 - 1 and gamma >= 0.5:
            lower_first = np.float64(a) + np.float64(b - a) * gamma
            if lower_first != np.percentile(vals, [q])[0]:
                found.append(float(q))
    assert len(found) >= 3
    np.testing.assert_array_equal(_percentiles(vals.copy(), found[:3]), np.percentile(vals, found[:3]))
