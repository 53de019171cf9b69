"""The skeleton graph's chain ordering by one depth-first traversal against the pixel walk."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.morphology import skeletonize

from tan_gis.features import skeleton as S


def _random_skeleton(seed: int, shape: tuple[int, int] = (160, 200)) -> np.ndarray:
    """Thinned random road-like strokes and blobs: junctions, ends, loops, touching clusters."""
    rng = np.random.default_rng(seed)
    m = np.zeros(shape, np.uint8)
    for _ in range(rng.integers(3, 12)):
        p = rng.integers(0, (shape[1], shape[0]), size=(rng.integers(2, 6), 2)).astype(np.int32)
        cv2.polylines(m, [p], bool(rng.integers(2)), 1, int(rng.integers(1, 6)))
    for _ in range(rng.integers(0, 4)):
        c = rng.integers(0, (shape[1], shape[0]))
        cv2.circle(m, (int(c[0]), int(c[1])), int(rng.integers(3, 15)), 1, int(rng.integers(1, 3)))
    return np.asarray(skeletonize(m.astype(bool)), dtype=bool)


def _edges(sg: S.SkeletonGraph) -> list[tuple[int, int, int, bytes]]:
    return [(u, v, k, d["path"].tobytes()) for u, v, k, d in sg.graph.edges(keys=True, data=True)]


@pytest.mark.parametrize("seed", range(12))
def test_traversal_gives_the_walks_graph(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    sk = _random_skeleton(seed)
    fast = S.skeleton_graph(sk)
    monkeypatch.setattr(S, "_chains_from_ends", lambda *a, **k: None)  # force the walk
    walk = S.skeleton_graph(sk)
    assert fast.graph.number_of_edges() > 0
    assert list(fast.graph.nodes(data=True)) == list(walk.graph.nodes(data=True))
    assert _edges(fast) == _edges(walk)


def test_walk_orders_a_chain_from_its_start() -> None:
    # a chain 0 – 1 – 2 – 3 (neighbour lists) walked from 3, and a lone pixel 4
    nbr = np.array([[1, -1], [0, 2], [1, 3], [2, -1], [-1, -1]])
    order, bounds = S._walk(nbr, [3, 4])
    assert order.tolist() == [3, 2, 1, 0, 4]
    assert bounds == [0, 4, 5]
    order, bounds = S._chains_from_ends(
        np.array([0, 1, 2]), np.array([1, 2, 3]), [3, 4], np.array([1, 1, 1, 1, 2]), [1, 2]
    )
    assert order.tolist() == [3, 2, 1, 0, 4]
    assert bounds == [0, 4, 5]


def test_path_lengths_are_each_paths_own_sum() -> None:
    rng = np.random.default_rng(5)
    paths = [np.cumsum(rng.normal(size=(int(n), 2)), axis=0) for n in rng.integers(1, 300, 40)]
    paths.insert(3, np.zeros((1, 2)))
    got = S._path_lengths(paths)
    assert got == [S._path_length(p) for p in paths]
    assert S._path_lengths([]) == []
    assert got[3] == 0.0 and min(got[:3]) > 0.0
