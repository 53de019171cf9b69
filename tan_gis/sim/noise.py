"""Seamless, seeded value noise on a global pixel lattice (vectorised numpy).

Noise values are a pure function of the *global* pixel position and the seed, so a raster
rendered tile by tile shows no seams and any window can be rendered alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["fractal_noise", "hash01", "value_noise"]

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xC2B2AE3D27D4EB4F)
_M3 = np.uint64(0x165667B19E3779F9)
_F1 = np.uint64(0xFF51AFD7ED558CCD)
_F2 = np.uint64(0xC4CEB9FE1A85EC53)


def hash01(ix: NDArray[np.int64], iy: NDArray[np.int64], seed: int) -> NDArray[np.float64]:
    """Uniform [0, 1) values from integer lattice coordinates (splitmix64-style finaliser)."""
    with np.errstate(over="ignore"):
        h = ix.astype(np.uint64) * _M1 + iy.astype(np.uint64) * _M2 + np.uint64(seed & 0xFFFFFFFF) * _M3
        h ^= h >> np.uint64(33)
        h *= _F1
        h ^= h >> np.uint64(33)
        h *= _F2
        h ^= h >> np.uint64(33)
    return (h >> np.uint64(11)).astype(np.float64) / float(2**53)


def value_noise(
    col0: int, row0: int, width: int, height: int, cell_px: float, seed: int
) -> NDArray[np.float32]:
    """Smooth value noise in [0, 1) over a window of the global pixel grid.

    Parameters
    ----------
    col0, row0 : int
        Global pixel offset of the window's top-left pixel.
    width, height : int
        Window size in pixels.
    cell_px : float
        Lattice spacing in pixels (the feature size of the noise).
    seed : int
        Seed; different seeds give independent fields.

    Returns
    -------
    (height, width) ndarray of float32
    """
    xs = (col0 + np.arange(width)) / cell_px
    ys = (row0 + np.arange(height)) / cell_px
    ix0, iy0 = int(np.floor(xs[0])), int(np.floor(ys[0]))
    ix = np.floor(xs).astype(np.int64) - ix0
    iy = np.floor(ys).astype(np.int64) - iy0
    fx = xs - np.floor(xs)
    fy = ys - np.floor(ys)
    fx = fx * fx * (3 - 2 * fx)
    fy = fy * fy * (3 - 2 * fy)
    gx = np.arange(ix0, ix0 + ix[-1] + 2, dtype=np.int64)
    gy = np.arange(iy0, iy0 + iy[-1] + 2, dtype=np.int64)
    lattice = hash01(gx[None, :], gy[:, None], seed).astype(np.float32)
    # Interpolate along x for the two lattice rows of every output row, then along y.
    top = lattice[:, ix] * (1 - fx[None, :]) + lattice[:, ix + 1] * fx[None, :]
    out = top[iy, :] * (1 - fy[:, None]) + top[iy + 1, :] * fy[:, None]
    return out.astype(np.float32)


def fractal_noise(
    col0: int,
    row0: int,
    width: int,
    height: int,
    cells_px: Sequence[float],
    seed: int,
    *,
    gain: float = 0.55,
) -> NDArray[np.float32]:
    """Sum of value-noise octaves (coarsest first, weights ``gain**k``), normalised to [0, 1]."""
    total = np.zeros((height, width), dtype=np.float32)
    norm = 0.0
    for k, cell in enumerate(cells_px):
        w = gain**k
        total += w * value_noise(col0, row0, width, height, max(float(cell), 1.0), seed + 7919 * k)
        norm += w
    return total / np.float32(norm)
