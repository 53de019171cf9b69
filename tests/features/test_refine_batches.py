"""Junction re-placement (batched solves) against the one-by-one loop it stands for."""

from __future__ import annotations

import copy

import cv2
import numpy as np
import pytest
from skimage.morphology import skeletonize

from tan_gis.features import roads as R
from tan_gis.features.skeleton import prune_spurs, skeleton_graph


def _grid_graph(seed: int) -> R.SkeletonGraph:
    """A street grid with jittered, crossing and short links: many junctions next to each
    other, so that moved neighbours force solves again."""
    rng = np.random.default_rng(seed)
    m = np.zeros((260, 300), np.uint8)
    for x in range(20, 300, int(rng.integers(18, 40))):
        cv2.line(
            m,
            (x + int(rng.integers(-6, 7)), 0),
            (x + int(rng.integers(-6, 7)), 259),
            1,
            int(rng.integers(2, 5)),
        )
    for y in range(15, 260, int(rng.integers(15, 35))):
        cv2.line(
            m,
            (0, y + int(rng.integers(-6, 7))),
            (299, y + int(rng.integers(-6, 7))),
            1,
            int(rng.integers(2, 5)),
        )
    for _ in range(6):
        p = rng.integers(0, (300, 260), size=(2, 2))
        cv2.line(m, tuple(int(v) for v in p[0]), tuple(int(v) for v in p[1]), 1, 2)
    sg = skeleton_graph(skeletonize(m.astype(bool)))
    prune_spurs(sg, 4.0)
    return sg


def _one_by_one(sg: R.SkeletonGraph, fit_px: float) -> None:
    G = sg.graph
    for n in [n for n in G.nodes if G.degree(n) >= 3]:
        fix, ok = R._junction_fixes(sg, [n], fit_px)
        if ok[0]:
            R._move_node(sg, n, fix[0])


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("fit_px", [6.0, 12.0, 24.0])
def test_batched_refinement_is_the_one_by_one_loop(seed: int, fit_px: float) -> None:
    sg = _grid_graph(seed)
    ref = copy.deepcopy(sg)
    before = {n: d["xy"] for n, d in sg.graph.nodes(data=True)}
    R._refine_junctions(sg, fit_px)
    _one_by_one(ref, fit_px)
    assert [(n, d["xy"]) for n, d in sg.graph.nodes(data=True)] == [
        (n, d["xy"]) for n, d in ref.graph.nodes(data=True)
    ]
    for (_, _, a), (_, _, b) in zip(sg.graph.edges(data=True), ref.graph.edges(data=True), strict=True):
        np.testing.assert_array_equal(a["path"], b["path"])
    assert sum(before[n] != d["xy"] for n, d in sg.graph.nodes(data=True)) > 5  # junctions moved
