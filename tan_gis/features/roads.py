"""Road features from a road mask: graph, revised junctions, intersections, centreline splines."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import splev, splprep
from skimage.morphology import skeletonize

from tan_gis.features.skeleton import SkeletonGraph, prune_spurs, skeleton_graph

__all__ = [
    "Intersection",
    "RoadCentreline",
    "branch_directions",
    "centreline_spline",
    "intersections_from_graph",
    "join_gaps",
    "road_graph_from_mask",
]


def road_graph_from_mask(
    mask: NDArray[np.bool_],
    gsd_m: float,
    *,
    spur_m: float = 12.0,
    merge_m: float = 14.0,
    gap_m: float = 30.0,
    gap_cone_deg: float = 20.0,
    skeleton: NDArray[np.bool_] | None = None,
) -> SkeletonGraph:
    """Skeletonise a road mask, build its graph, prune spurs shorter than ``spur_m`` metres,
    merge junction pairs closer than ``merge_m`` (an X-junction split into two T's by the
    skeleton), join gaps up to ``gap_m`` (see :func:`join_gaps`; 0 disables), then re-place
    junctions at the least-squares intersection of their branch lines.

    ``skeleton`` (rows, cols) bool: the mask's skeleton when already computed (e.g. by
    :func:`tan_gis.imagery.morphology.filter_components_with_skeleton`)."""
    sg = skeleton_graph(skeletonize(mask) if skeleton is None else skeleton)
    prune_spurs(sg, spur_m / gsd_m)
    _merge_close_junctions(sg, merge_m / gsd_m)
    if gap_m > 0:
        join_gaps(sg, gap_m / gsd_m, cone_deg=gap_cone_deg, fit_px=12.0 / gsd_m)
    _refine_junctions(sg, fit_px=12.0 / gsd_m)
    return sg


def join_gaps(sg: SkeletonGraph, max_px: float, *, cone_deg: float = 20.0, fit_px: float = 24.0) -> int:
    """Connect dangling road ends across gaps (a tree over the road, a car, a shadow).

    Each end looks along its own direction — extrapolated from a line fitted to its last
    ``fit_px`` pixels — within a cone of ``cone_deg`` and ``max_px`` pixels for another dangling
    end that faces back (both see each other inside their cones, and their directions are within
    45° of opposite). The nearest such pairs are joined first with a straight edge; each end is
    joined at most once, and ends already connected through the network are left alone.
    Returns the number of joins.
    """
    G = sg.graph
    ends = [n for n in G.nodes if G.degree(n) == 1]
    if len(ends) < 2:
        return 0
    pos = {n: np.asarray(G.nodes[n]["xy"], dtype=float) for n in ends}
    out = {}
    for n in ends:
        lines = branch_directions(sg, n, fit_px)
        if lines:
            out[n] = -lines[0][1]  # away from the road, into the gap
    cos_cone, cos_face = math.cos(math.radians(cone_deg)), math.cos(math.radians(45.0))
    candidates = []
    keys = sorted(out)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            v = pos[b] - pos[a]
            dist = float(np.hypot(*v))
            if dist == 0 or dist > max_px:
                continue
            u = v / dist
            if (
                np.dot(out[a], u) >= cos_cone
                and np.dot(out[b], -u) >= cos_cone
                and np.dot(out[a], -out[b]) >= cos_face
            ):
                candidates.append((dist, a, b))
    joined: set[int] = set()
    n_joins = 0
    for _, a, b in sorted(candidates):
        if a in joined or b in joined or nx.has_path(G, a, b):
            continue
        G.add_edge(a, b, path=np.vstack([pos[a], pos[b]]))
        joined.update((a, b))
        n_joins += 1
    return n_joins


def _merge_close_junctions(sg: SkeletonGraph, max_px: float) -> None:
    """Contract edges shorter than ``max_px`` between two junctions (one pass over the
    candidates, each checked again when its turn comes, as earlier merges change the graph)."""
    G = sg.graph
    candidates = [
        (u, v)
        for u, v, d in G.edges(data=True)
        if u != v
        and G.degree(u) >= 3
        and G.degree(v) >= 3
        and float(np.sum(np.hypot(*np.diff(d["path"], axis=0).T))) <= max_px
    ]
    for u, v in candidates:
        if u not in G or v not in G or not G.has_edge(u, v) or G.degree(u) < 3 or G.degree(v) < 3:
            continue
        k, d = next((k, d) for k, d in G.get_edge_data(u, v).items())
        if float(np.sum(np.hypot(*np.diff(d["path"], axis=0).T))) > max_px:
            continue
        mid = 0.5 * (np.asarray(G.nodes[u]["xy"]) + np.asarray(G.nodes[v]["xy"]))
        G.remove_edge(u, v, k)
        for _, w, dd in list(G.edges(v, data=True)):
            path = dd["path"] if np.allclose(dd["path"][0], G.nodes[v]["xy"]) else dd["path"][::-1]
            G.add_edge(u, u if w == v else w, path=np.vstack([mid, path[1:]]))
        G.remove_node(v)
        G.nodes[u]["xy"] = (float(mid[0]), float(mid[1]))
        for _, _, dd in G.edges(u, data=True):
            p = dd["path"]
            if np.hypot(*(p[0] - mid)) < np.hypot(*(p[-1] - mid)):
                p[0] = mid
            else:
                p[-1] = mid


def branch_directions(
    sg: SkeletonGraph, n: int, fit_px: float
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """(point, unit direction away from the node) of a line fitted to the first ``fit_px``
    pixels of each branch of node ``n`` (pixel coordinates)."""
    G = sg.graph
    xy = np.asarray(G.nodes[n]["xy"])
    out = []
    for _, _, d in G.edges(n, data=True):
        p = d["path"]
        if np.hypot(*(p[-1] - xy)) < np.hypot(*(p[0] - xy)):
            p = p[::-1]
        seg = np.hypot(*np.diff(p, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        # skip the first pixels (the skeleton bends into the junction), fit the next stretch
        sel = p[(cum >= min(0.25 * fit_px, 0.5 * cum[-1])) & (cum <= fit_px)]
        if len(sel) < 2:
            sel = p[: max(2, len(p))]
        c = sel.mean(axis=0)
        out.append((c, _principal_direction(sel - c, sel[-1] - sel[0])))
    return out


def _principal_direction(centred: NDArray[np.float64], towards: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit major axis of centred 2-D points ``(K, 2)``, pointing along ``towards``.

    The first right singular vector of the points, in closed form from their 2 × 2 scatter
    matrix (the angle ½ atan2(2 Sxy, Sxx − Syy)): a 2 × 2 eigenproblem, where ``np.linalg.svd``
    costs ~50 µs per call in overhead. Degenerate sets (all points equal) give (1, 0), as the
    SVD does.
    """
    sxx, sxy, syy = (
        float(np.dot(centred[:, 0], centred[:, 0])),
        float(np.dot(centred[:, 0], centred[:, 1])),
        float(np.dot(centred[:, 1], centred[:, 1])),
    )
    phi = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    direction = np.array([math.cos(phi), math.sin(phi)])
    if direction[0] * towards[0] + direction[1] * towards[1] < 0:
        direction = -direction
    return direction


def _refine_junctions(sg: SkeletonGraph, fit_px: float) -> None:
    G = sg.graph
    for n in list(G.nodes):
        if G.degree(n) < 3:
            continue
        lines = branch_directions(sg, n, fit_px)
        # least squares over the lines' distances P_i (x − c_i), P_i = I − d_i d_iᵀ:
        # Σ P_i = k I − Dᵀ D and Σ P_i c_i = Σ c_i − Dᵀ (d_i · c_i), as array sums
        Cs = np.array([c for c, _ in lines])
        Ds = np.array([d for _, d in lines])
        A = len(lines) * np.eye(2) - Ds.T @ Ds
        b = Cs.sum(axis=0) - Ds.T @ (Ds * Cs).sum(axis=1)
        if abs(np.linalg.det(A)) < 1e-6:
            continue
        new = np.linalg.solve(A, b)
        old = np.asarray(G.nodes[n]["xy"])
        if np.hypot(*(new - old)) > fit_px:  # parallel-ish branches: keep the skeleton's node
            continue
        G.nodes[n]["xy"] = (float(new[0]), float(new[1]))
        for _, _, d in G.edges(n, data=True):
            p = d["path"]
            if np.hypot(*(p[0] - old)) <= np.hypot(*(p[-1] - old)):
                p[0] = new
            else:
                p[-1] = new


@dataclass(frozen=True)
class Intersection:
    """A road junction (map CRS metres; azimuths in degrees from North, clockwise)."""

    node: int
    x: float
    y: float
    n_branches: int
    branch_azimuths_deg: tuple[float, ...]
    branch_angles_deg: tuple[float, ...]
    sigma_m: float


def intersections_from_graph(
    sg: SkeletonGraph, to_xy: object, gsd_m: float, *, fit_m: float = 12.0
) -> list[Intersection]:
    """Junctions of three or more branches, with branch azimuths and the angles between them.

    ``to_xy(cols, rows) -> (x, y)`` maps pixels to map metres (x east, y north). The sigma is
    the RMS distance of the branch lines from the junction point plus half a pixel, in metres.
    """
    out = []
    for n in sg.graph.nodes:
        if sg.graph.degree(n) < 3:
            continue
        xy = np.asarray(sg.graph.nodes[n]["xy"])
        lines = branch_directions(sg, n, fit_m / gsd_m)
        # the node and a point 10 px along each branch, mapped in one call
        ex, ey = to_xy(  # type: ignore[operator]
            np.array([xy[0]] + [xy[0] + d[0] * 10 for _, d in lines]),
            np.array([xy[1]] + [xy[1] + d[1] * 10 for _, d in lines]),
        )
        X, Y = ex[:1], ey[:1]
        az = [math.degrees(math.atan2(ex[i] - ex[0], ey[i] - ey[0])) % 360.0 for i in range(1, len(ex))]
        az_sorted = sorted(az)
        angles = [((az_sorted[(i + 1) % len(az_sorted)] - a) % 360.0) for i, a in enumerate(az_sorted)]
        v = xy[None, :] - np.array([c for c, _ in lines])
        Ds = np.array([d for _, d in lines])
        resid = v - Ds * (Ds * v).sum(axis=1)[:, None]  # (I − d dᵀ)(xy − c) per branch
        sigma = float(np.sqrt(np.mean((resid * resid).sum(axis=1)))) * gsd_m + 0.5 * gsd_m
        out.append(
            Intersection(int(n), float(X[0]), float(Y[0]), len(lines), tuple(az_sorted), tuple(angles), sigma)
        )
    return out


@dataclass(frozen=True)
class RoadCentreline:
    """A road between two graph nodes, as a B-spline (map CRS metres)."""

    start_node: int
    end_node: int
    xy: NDArray[np.float64]  # (K, 2) sampled spline, metres
    nodes_xy: NDArray[np.float64]  # (M, 2) spline nodes placed by curvature
    length_m: float
    curvature_mean: float  # mean |curvature|, 1/m
    curvature_max: float

    def nodes_json(self) -> str:
        return json.dumps(np.round(self.nodes_xy, 3).tolist())


def centreline_spline(
    path_xy: NDArray[np.float64], *, turn_deg: float = 8.0, max_gap_m: float = 50.0, smooth_m: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Fit a smoothing cubic B-spline to a pixel-path centreline (metres) and place its nodes.

    Nodes go where the cumulative turning angle along the spline passes another ``turn_deg``
    (so curves get many nodes and straight roads few), with at most ``max_gap_m`` between
    nodes, plus both ends.

    Returns
    -------
    samples : (K, 2) the spline every ~1 m; nodes : (M, 2); curvature : (K,) signed, 1/m
    """
    p = np.asarray(path_xy, dtype=float)
    keep = np.concatenate([[True], np.hypot(*np.diff(p, axis=0).T) > 1e-9])
    p = p[keep]
    length = float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0
    if len(p) < 4 or length < 2.0:
        return p, p[[0, -1]] if len(p) else p, np.zeros(len(p))
    k = 3
    tck, _ = splprep([p[:, 0], p[:, 1]], k=k, s=len(p) * smooth_m**2)
    n = max(int(length), 8)
    u = np.linspace(0, 1, n)
    x, y = splev(u, tck)
    dx, dy = splev(u, tck, der=1)
    ddx, ddy = splev(u, tck, der=2)
    curv = (dx * ddy - dy * ddx) / np.maximum((dx * dx + dy * dy) ** 1.5, 1e-12)
    samples = np.column_stack([x, y])
    step = np.hypot(*np.diff(samples, axis=0).T)
    turn = np.concatenate([[0.0], np.cumsum(np.abs(curv[1:]) * step)])
    dist = np.concatenate([[0.0], np.cumsum(step)])
    idx = [0]
    thr = math.radians(turn_deg)
    while True:  # the next node: the first sample past another turn_deg or max_gap_m
        last = idx[-1]
        nxt = min(_first_reaching(turn, last, thr), _first_reaching(dist, last, max_gap_m))
        if nxt >= n - 1:
            break
        idx.append(nxt)
    idx.append(n - 1)
    return samples, samples[idx], curv


def _first_reaching(cum: NDArray[np.float64], last: int, step: float) -> int:
    """First ``i > last`` with ``cum[i] − cum[last] ≥ step`` (``len(cum)`` if none), for a
    non-decreasing ``cum``: a binary search, then the exact test (monotone in ``i``) settles
    rounding at the boundary. Replaces a per-sample Python loop."""
    n = len(cum)
    base = cum[last]
    i = max(int(np.searchsorted(cum, base + step, side="left")), last + 1)
    while i > last + 1 and cum[i - 1] - base >= step:
        i -= 1
    while i < n and cum[i] - base < step:
        i += 1
    return i
