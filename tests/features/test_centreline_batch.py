"""Centreline splines fitted in one batch: each path's result is what it gets alone (nothing
leaks across the concatenated samples), for short, duplicated and curved paths."""

from __future__ import annotations

import numpy as np

from tan_gis.features.roads import centreline_spline, centreline_splines


def _paths() -> list[np.ndarray]:
    rng = np.random.default_rng(5)
    t = np.linspace(0, np.pi / 2, 80)
    arc = np.column_stack([40 * np.cos(t), 40 * np.sin(t)]) + rng.normal(0, 0.2, (80, 2))
    line = np.column_stack([np.arange(60.0), 0.5 * np.arange(60.0)])
    dup = np.array([[0, 0], [0, 0], [1, 1], [1, 1], [2, 3], [4, 4], [5, 5.0], [9, 7]])
    walks = [rng.normal(0, 1, (n, 2)).cumsum(0) for n in (1, 2, 3, 5, 30)]
    return [arc, line, dup, *walks, arc[::-1].copy()]


def test_batch_equals_one_path_at_a_time() -> None:
    paths = _paths()
    batch = centreline_splines(paths)
    assert len(batch) == len(paths)
    for p, got in zip(paths, batch, strict=True):
        for a, b in zip(centreline_spline(p), got, strict=True):
            np.testing.assert_array_equal(a, b)
    # and in another order (a path's neighbours in the batch do not matter)
    rev = centreline_splines(paths[::-1])
    for a, b in zip(batch, rev[::-1], strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_batch_results_are_the_roads() -> None:
    arc, line, dup, one, *_ = _paths()
    (_, n_arc, k_arc), (s_line, n_line, k_line), (s_dup, _, _), (s_one, n_one, k_one) = centreline_splines(
        [arc, line, dup, one]
    )
    # the arc of radius 40 m: curvature ~1/40, nodes by turning angle (90° / 8° ≈ 11 nodes)
    assert abs(np.median(np.abs(k_arc)) - 1 / 40) < 0.005
    assert 9 <= len(n_arc) <= 14
    # the straight 67 m line: no curvature, its two ends and one node per 50 m at most
    assert np.abs(k_line).max() < 1e-6 and len(n_line) == 3
    np.testing.assert_allclose(s_line[[0, -1]], line[[0, -1]], atol=1e-6)
    # duplicates dropped before the fit: sampled every ~1 m of the unique points' polyline
    unique = dup[[0, 2, 4, 5, 6, 7]]
    assert len(s_dup) == max(int(np.hypot(*np.diff(unique, axis=0).T).sum()), 8)
    # one point stays one point
    assert s_one.shape == (1, 2) and n_one.shape == (2, 2) and k_one.shape == (1,)
    assert centreline_splines([]) == []
