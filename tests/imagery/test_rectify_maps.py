"""rectify_frame's map upsampling (warpAffine) against the cv2.remap it replaces, bit for bit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis.imagery.onboard import _MAP_STEP, _upsample_nodes


def _remap_reference(nodes: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """The previous implementation: remap of the nodes at every cell's k / step coordinates."""
    fc, fr = np.meshgrid(
        np.arange(cols, dtype=np.float32) / _MAP_STEP, np.arange(rows, dtype=np.float32) / _MAP_STEP
    )
    return np.asarray(cv2.remap(nodes, fc, fr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE))


@pytest.mark.parametrize("seed", range(12))
def test_upsampled_nodes_are_the_remaps_floats(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rows, cols = (int(v) for v in rng.integers(1, 700, 2))
    shape = (len(range(0, rows + _MAP_STEP, _MAP_STEP)), len(range(0, cols + _MAP_STEP, _MAP_STEP)))
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    # a smooth map of frame pixels plus noise, and every few seeds a wild one
    nodes = 400.0 + rng.normal(8.0, 0.5) * xx + rng.normal(1.0, 0.5) * yy + rng.normal(0, 2.0, shape)
    if seed % 3 == 0:
        nodes = rng.uniform(-1e7, 1e7, shape)
    nodes = nodes.astype(np.float32)
    got = _upsample_nodes(nodes, rows, cols)
    want = _remap_reference(nodes, rows, cols)
    assert got.shape == (rows, cols) and got.dtype == np.float32
    np.testing.assert_array_equal(got, want)


def test_non_finite_nodes_spread_as_in_the_remap() -> None:
    rng = np.random.default_rng(7)
    nodes = rng.uniform(0, 1000, (20, 30)).astype(np.float32)
    nodes[3, 4] = np.nan
    nodes[10, 20] = np.inf
    got = _upsample_nodes(nodes, 150, 230)
    want = _remap_reference(nodes, 150, 230)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    ok = np.isfinite(want)
    assert (~ok).any()
    np.testing.assert_array_equal(got[ok], want[ok])
