"""The linear support's cached in-image weights: the same as a fresh warp, per grid size and
angle, and safe from being written through."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis.imagery.morphology import (
    _rotated_ones,
    _rotated_ones_box,
    _rotated_ones_sums,
    _rotated_sources,
    _rotation,
    _source_pixels,
    linear_support,
)


@pytest.mark.parametrize(("h", "w", "theta"), [(40, 60, 0.0), (40, 60, 30.0), (61, 33, 75.0)])
def test_cached_weights_are_a_fresh_warp_of_the_grid(h: int, w: int, theta: float) -> None:
    dw, dh = 90, 90
    fresh = cv2.warpAffine(
        np.full((h, w), 255, np.uint8), _rotation(h, w, theta, dw, dh), (dw, dh), flags=cv2.INTER_LINEAR
    )
    got = _rotated_ones(h, w, theta, dw, dh)
    np.testing.assert_array_equal(got, fresh)
    assert got is _rotated_ones(h, w, theta, dw, dh)  # cached
    assert not got.flags.writeable
    assert 0 < int((got == 255).sum()) < got.size  # the rotated grid, with its zero border
    # the source pixel of each grid cell on the canvas: OpenCV's own nearest-neighbour warp
    r, c = _rotated_sources(h, w, theta, dw, dh)
    r0, c0 = _source_pixels(_rotation(h, w, theta, dw, dh), (h, w), (dh, dw))
    np.testing.assert_array_equal(r, r0)
    np.testing.assert_array_equal(c, c0)
    assert not r.flags.writeable and r.shape == (h * w,)
    # every cell lies on the canvas, and reads back a pixel of the rotated grid
    assert (r < dh).all() and (c < dw).all()
    assert (got[r.astype(int), c.astype(int)] > 0).all()


def test_support_is_the_same_on_frames_of_other_sizes_after_caching() -> None:
    # a road and a blob; the same support on the frame alone and after a frame of another size
    # filled the cache (a cache keyed on the angle only would mix the two grids)
    m = np.zeros((120, 160), bool)
    m[58:63, :] = True
    m[20:50, 20:50] = True
    args = {"length_m": 20.0, "width_m": 30.0, "min_along": 0.8, "max_across": 0.6}
    _rotated_ones.cache_clear()
    _rotated_sources.cache_clear()
    _rotated_ones_sums.cache_clear()
    _rotated_ones_box.cache_clear()
    alone = linear_support(m, 1.0, **args)
    linear_support(np.ones((90, 200), bool), 1.0, **args)
    again = linear_support(m, 1.0, **args)
    np.testing.assert_array_equal(alone, again)
    assert alone[60, 80] and not alone[35, 35]  # the road stays, the blob goes


def test_cached_ones_sums_are_box_sums_at_the_source_pixels() -> None:
    h, w, theta, la, lc = 40, 70, 30.0, 7, 11
    d = int(np.ceil(np.hypot(w, h))) + 2
    ones = _rotated_ones(h, w, theta, d, d).astype(np.int64)
    r, c = _rotated_sources(h, w, theta, d, d)
    got = _rotated_ones_sums(h, w, theta, d, d, (la, lc))
    assert got is _rotated_ones_sums(h, w, theta, d, d, (la, lc))  # cached
    assert len(got) == 4 and all(not g.flags.writeable and g.shape == (h * w,) for g in got)
    # Σ ones over each box (kx, ky) centred on each cell's source pixel, zero off the canvas,
    # in the support's order: along x, across y, along y, across x
    padded = np.pad(ones, lc)
    for g, (kx, ky) in zip(got, ((la, 1), (1, lc), (1, la), (lc, 1)), strict=True):
        want = np.array(
            [
                padded[
                    rr + lc - ky // 2 : rr + lc + ky // 2 + 1, cc + lc - kx // 2 : cc + lc + kx // 2 + 1
                ].sum()
                for rr, cc in zip(r.astype(int), c.astype(int), strict=True)
            ]
        )
        np.testing.assert_array_equal(g, want)


def test_cached_ones_box_sums_are_a_fresh_box_filter_of_the_cached_ones() -> None:
    h, w, theta = 40, 70, 60.0
    d = int(np.ceil(np.hypot(w, h))) + 2
    ones = _rotated_ones(h, w, theta, d, d)
    for ksize in ((9, 1), (1, 13)):
        got = _rotated_ones_box(h, w, theta, d, d, ksize)
        assert got is _rotated_ones_box(h, w, theta, d, d, ksize)  # cached
        assert not got.flags.writeable and got.dtype == np.uint16
        want = cv2.boxFilter(ones, cv2.CV_16U, ksize, normalize=False, borderType=cv2.BORDER_CONSTANT)
        np.testing.assert_array_equal(got, want)
