"""The direct FITPACK path of the centreline splines against splprep/splev, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import splev, splprep

from tan_gis.features.roads import _parametric_fit


def _reference(p: np.ndarray, s: float, n: int) -> list[np.ndarray]:
    tck, _ = splprep([p[:, 0], p[:, 1]], k=3, s=s)
    u = np.linspace(0, 1, n)
    return [*splev(u, tck), *splev(u, tck, der=1), *splev(u, tck, der=2)]


@pytest.mark.parametrize("m", [4, 5, 9, 40, 333])
@pytest.mark.parametrize("s_per_point", [0.0, 0.3, 1.0])
def test_parametric_fit_equals_splprep_splev(m: int, s_per_point: float) -> None:
    rng = np.random.default_rng(m)
    # a wandering path of pixel-sized steps, in metres at 0.3 m per pixel
    steps = rng.integers(-1, 2, size=(m, 2)) + np.array([2, 0])  # x always advances: no repeats
    p = np.cumsum(steps, axis=0).astype(float) * 0.3 + rng.uniform(0, 500, 2)
    n = max(int(m * 0.3), 8)
    got = _parametric_fit(p, m * s_per_point, n)
    want = _reference(p, m * s_per_point, n)
    assert len(got) == 6
    for g, w in zip(got, want, strict=True):
        assert g.shape == (n,)
        np.testing.assert_array_equal(g, w)


def test_parametric_fit_differs_with_smoothing() -> None:
    """The smoothing reaches the fit (the comparison above could not tell a fit that ignores it)."""
    rng = np.random.default_rng(3)
    p = np.column_stack([np.arange(60.0), rng.normal(0, 1.0, 60)])
    a = _parametric_fit(p, 0.0, 30)
    b = _parametric_fit(p, 60.0, 30)
    assert not np.array_equal(a[1], b[1])
