"""The vectorised branch fits equal a per-branch SVD line fit, and intersections follow them."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from tan_gis._errors import ValidationError
from tan_gis.features.roads import (
    branch_directions,
    centreline_splines,
    intersections_from_graph,
    road_graph_from_mask,
)
from tan_gis.features.skeleton import SkeletonGraph


def _reference_fit(sg: SkeletonGraph, n: int, fit_px: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The textbook version, one branch at a time: the selected stretch, its centroid and the
    first right singular vector of the centred points, pointing from its first point to its last."""
    G = sg.graph
    xy = np.asarray(G.nodes[n]["xy"])
    out = []
    for _, _, d in G.edges(n, data=True):
        p = d["path"]
        if np.hypot(*(p[-1] - xy)) < np.hypot(*(p[0] - xy)):
            p = p[::-1]
        cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        sel = p[(cum >= min(0.25 * fit_px, 0.5 * cum[-1])) & (cum <= fit_px)]
        if len(sel) < 2:
            sel = p
        c = sel.mean(axis=0)
        v = np.linalg.svd(sel - c)[2][0]
        out.append((c, v if np.dot(v, sel[-1] - sel[0]) >= 0 else -v))
    return out


def _network() -> np.ndarray:
    m = np.zeros((300, 400), np.uint8)
    cv2.line(m, (0, 150), (399, 170), 1, 9)
    cv2.line(m, (200, 0), (180, 299), 1, 7)
    cv2.line(m, (60, 152), (120, 20), 1, 6)
    cv2.ellipse(m, (300, 160), (80, 80), 0, 180, 270, 1, 6)
    return m.astype(bool)


def test_branch_fits_equal_a_per_branch_svd_fit() -> None:
    sg = road_graph_from_mask(_network(), 1.0)
    nodes = list(sg.graph.nodes)
    assert sum(sg.graph.degree(n) >= 3 for n in nodes) >= 3
    for n in nodes:
        got, want = branch_directions(sg, n, 12.0), _reference_fit(sg, n, 12.0)
        assert len(got) == len(want) == len({e for e in sg.graph.edges(n, keys=True)})
        for (c, d), (c0, d0) in zip(got, want, strict=True):
            np.testing.assert_allclose(c, c0, atol=1e-9)
            np.testing.assert_allclose(d, d0, atol=1e-9)


def test_intersections_carry_the_fitted_azimuths() -> None:
    sg = road_graph_from_mask(_network(), 1.0)

    def to_xy(cols: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return 1000.0 + cols, 5000.0 - rows  # north-up, 1 m pixels

    inter = intersections_from_graph(sg, to_xy, 1.0)
    assert inter and len(inter) == sum(sg.graph.degree(n) >= 3 for n in sg.graph.nodes)
    for i in inter:
        lines = _reference_fit(sg, i.node, 12.0)
        az = sorted(math.degrees(math.atan2(d[0], -d[1])) % 360.0 for _, d in lines)
        np.testing.assert_allclose(i.branch_azimuths_deg, az, atol=1e-6)
        assert i.n_branches == len(lines)
        assert sum(i.branch_angles_deg) == pytest.approx(360.0)
        x, y = sg.graph.nodes[i.node]["xy"]
        assert (i.x, i.y) == pytest.approx((1000.0 + x, 5000.0 - y))
        # sigma: RMS distance of the branch lines from the junction, plus half a pixel
        r = [abs((x - c[0]) * d[1] - (y - c[1]) * d[0]) for c, d in lines]
        assert i.sigma_m == pytest.approx(math.sqrt(np.mean(np.square(r))) + 0.5)


@pytest.mark.parametrize(
    "kwargs",
    [{"gsd_m": 0.0}, {"gap_side_m": float("nan")}, {"gap_m": -3.0}, {"spur_m": float("inf")}],
)
def test_road_graph_refuses_impossible_lengths(kwargs: dict[str, float]) -> None:
    mask = np.zeros((40, 40), bool)
    mask[20, 5:35] = True
    args = {"gsd_m": 1.0, **kwargs}
    with pytest.raises(ValidationError, match=next(iter(kwargs))):
        road_graph_from_mask(mask, args.pop("gsd_m"), **args)


def test_centreline_splines_refuses_non_finite_paths() -> None:
    good = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 1.0]])
    bad = np.array([[0.0, 0.0], [5.0, np.nan], [10.0, 1.0]])
    with pytest.raises(ValidationError, match="path 1"):
        centreline_splines([good, bad])
