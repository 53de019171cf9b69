"""Road features from a road mask: graph, revised junctions, intersections, centreline splines."""

from __future__ import annotations

import bisect
import functools
import json
import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import splev, splprep

try:  # FITPACK's own wrappers, what splprep and splev call (see _parametric_fit)
    from scipy.interpolate import _dfitpack, _fitpack
except ImportError:  # pragma: no cover - a SciPy without them: the public calls
    _dfitpack = _fitpack = None
from scipy.spatial import cKDTree
from skimage.morphology import skeletonize

from tan_gis._errors import ValidationError
from tan_gis.features.skeleton import SkeletonGraph, _close, _path_lengths, prune_spurs, skeleton_graph

__all__ = [
    "Intersection",
    "RoadCentreline",
    "branch_directions",
    "centreline_spline",
    "centreline_splines",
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
    gap_to_side: bool = False,
    gap_side_m: float = 15.0,
    skeleton: NDArray[np.bool_] | None = None,
) -> SkeletonGraph:
    """Skeletonise a road mask, build its graph, prune spurs shorter than ``spur_m`` metres,
    merge junction pairs closer than ``merge_m`` (an X-junction split into two T's by the
    skeleton), join gaps up to ``gap_m`` from a dangling end to another end and, with
    ``gap_to_side``, up to ``gap_side_m`` onto the side of another road (see :func:`join_gaps`;
    ``gap_m`` 0 disables both), then re-place junctions at the least-squares intersection of
    their branch lines. Lengths in metres, ``gsd_m`` metres per pixel.

    The side joining is off by default. Measured (benchmark world seed 11 and SpaceNet Vegas,
    Wiedemann quality at 2 m and the APLS-style score averaged over 10 sampling seeds): at
    15 m it changes quality by +0.004 / 0 / +0.0003 (Vegas / world epoch 1 / epoch 2) and APLS
    by 0 / 0 / +0.003 — no measurable gain — while its new T-junctions, placed a little
    differently by overlapping reference-DB tiles, land in two tiles' cores (a duplicated
    intersection on the Bali orthophoto, ``tests/test_refdb_realdata.py``); at 18 m world
    epoch 1 loses 0.015 APLS; at 30 m epoch 2 gains 23 junctions, most of them false
    (fragments of a misclassified field joined to each other). Hence the shorter side search.

    ``skeleton`` (rows, cols) bool: the mask's skeleton when already computed (e.g. by
    :func:`tan_gis.imagery.morphology.filter_components_with_skeleton`)."""
    lengths = {"gsd_m": gsd_m, "spur_m": spur_m, "merge_m": merge_m, "gap_m": gap_m, "gap_side_m": gap_side_m}
    bad = {k: v for k, v in lengths.items() if not (math.isfinite(v) and v >= 0) or (k == "gsd_m" and v <= 0)}
    if bad:
        raise ValidationError(
            f"road_graph_from_mask: lengths must be finite metres ≥ 0 (gsd_m > 0), got {bad}"
        )
    sg = skeleton_graph(skeletonize(mask) if skeleton is None else skeleton)
    prune_spurs(sg, spur_m / gsd_m)
    _merge_close_junctions(sg, merge_m / gsd_m)
    if gap_m > 0:
        join_gaps(
            sg,
            gap_m / gsd_m,
            cone_deg=gap_cone_deg,
            fit_px=12.0 / gsd_m,
            to_side=gap_to_side,
            side_max_px=min(gap_side_m, gap_m) / gsd_m,
        )
    _refine_junctions(sg, fit_px=12.0 / gsd_m)
    return sg


def join_gaps(
    sg: SkeletonGraph,
    max_px: float,
    *,
    cone_deg: float = 20.0,
    fit_px: float = 24.0,
    to_side: bool = False,
    side_min_angle_deg: float = 30.0,
    side_min_detour: float = 4.0,
    side_max_px: float | None = None,
) -> int:
    """Connect dangling road ends across gaps (a tree over the road, a car, a shadow).

    Each end looks along its own direction — extrapolated from a line fitted to its last
    ``fit_px`` pixels — within a cone of ``cone_deg`` and ``max_px`` pixels.

    1. **End to end**: another dangling end that faces back (both see each other inside their
       cones, and their directions are within 45° of opposite). The nearest such pairs are
       joined first with a straight edge; each end is joined at most once, and ends already
       connected through the network are left alone.
    2. **End to side** (``to_side``): an end left over looks for the nearest pixel of another
       edge's centreline inside its cone (a KD-tree over the edges' interior pixels), hit at
       least ``side_min_angle_deg`` away from the edge's own direction there (across the road,
       not glancing along a parallel one). The edge is split at that pixel into a new
       T-junction and the end joined to it — unless the network already connects the two
       within ``side_min_detour`` times the gap (the end's own road curving back; its own
       edge is a candidate like any other, at the distance along it).

    Parameters
    ----------
    sg : SkeletonGraph
        Modified in place (pixel coordinates, col/row).
    max_px, fit_px : float
        Search distance and branch-fit length, pixels.
    cone_deg, side_min_angle_deg : float
        Half-angle of the search cone; smallest angle between an end's direction and the
        direction of the edge it joins onto, degrees.
    side_min_detour : float
        An end and a side hit connected through the network by less than this many times
        their distance are not joined.

    Returns
    -------
    int
        The number of joins (both kinds).
    """
    G = sg.graph
    ends = sorted(n for n in G.nodes if G.degree(n) == 1)
    if not ends:
        return 0
    owner, _, dirs = _branch_lines(sg, ends, fit_px)
    keys = [ends[i] for i in owner.tolist()]  # every end has one branch
    pos = np.array([G.nodes[n]["xy"] for n in keys], dtype=float).reshape(-1, 2)
    out = -dirs  # away from the road, into the gap
    cos_cone, cos_face = math.cos(math.radians(cone_deg)), math.cos(math.radians(45.0))
    joined: set[int] = set()
    n_joins = 0
    if len(keys) >= 2:
        # all pairs at once: (E, E) distances and cone tests, upper triangle only
        v = pos[None, :, :] - pos[:, None, :]  # v[i, j] = pos_j − pos_i
        dist = np.hypot(v[..., 0], v[..., 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            u = v / dist[..., None]
        ok = (
            np.triu(np.ones_like(dist, dtype=bool), 1)
            & (dist > 0)
            & (dist <= max_px)
            & (np.einsum("ik,ijk->ij", out, u) >= cos_cone)
            & (np.einsum("jk,ijk->ij", out, -u) >= cos_cone)
            & (out @ -out.T >= cos_face)
        )
        ii, jj = np.nonzero(ok)
        for k in np.lexsort((jj, ii, dist[ii, jj])).tolist():
            a, b = keys[int(ii[k])], keys[int(jj[k])]
            if a in joined or b in joined or nx.has_path(G, a, b):
                continue
            G.add_edge(a, b, path=np.vstack([pos[ii[k]], pos[jj[k]]]))
            joined.update((a, b))
            n_joins += 1
    if to_side:
        left = [i for i, n in enumerate(keys) if n not in joined]
        if left:
            n_joins += _join_to_sides(
                sg,
                [keys[i] for i in left],
                pos[left],
                out[left],
                max_px if side_max_px is None else min(side_max_px, max_px),
                cos_cone,
                math.cos(math.radians(side_min_angle_deg)),
                side_min_detour,
            )
    return n_joins


def _join_to_sides(
    sg: SkeletonGraph,
    ends: list[int],
    pos: NDArray[np.float64],
    out: NDArray[np.float64],
    max_px: float,
    cos_cone: float,
    cos_glance: float,
    min_detour: float,
) -> int:
    """The end-to-side step of :func:`join_gaps`: ``ends`` at ``pos`` ``(E, 2)`` looking along
    unit ``out`` ``(E, 2)``. Candidates are found in one KD-tree query over every edge's
    interior pixels and tested as arrays; only the accepted joins (a few) are applied one by
    one, as each splits an edge."""
    G = sg.graph
    edges = [(u, v, k, d["path"]) for u, v, k, d in G.edges(keys=True, data=True) if len(d["path"]) > 2]
    if not edges:
        return 0
    lens = np.array([len(p) for *_, p in edges])
    P = np.concatenate([p for *_, p in edges])
    eid = np.repeat(np.arange(len(edges)), lens)
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    idx = np.arange(len(P)) - first[eid]  # index along the edge's path
    inner = (idx > 0) & (idx < lens[eid] - 1)  # the end points are nodes
    # local direction of the edge at each pixel: central difference over ±2 pixels
    lo = first[eid] + np.maximum(idx - 2, 0)
    hi = first[eid] + np.minimum(idx + 2, lens[eid] - 1)
    tan = P[hi] - P[lo]
    tan /= np.maximum(np.hypot(tan[:, 0], tan[:, 1]), 1e-9)[:, None]
    cand = np.flatnonzero(inner)
    tree = cKDTree(P[cand])
    hits = tree.query_ball_point(pos, r=max_px)
    n_hit = np.array([len(h) for h in hits])
    if n_hit.sum() == 0:
        return 0
    e_of = np.repeat(np.arange(len(ends)), n_hit)
    q = cand[np.concatenate([np.asarray(h, dtype=np.int64) for h in hits])]
    v = P[q] - pos[e_of]
    dist = np.hypot(v[:, 0], v[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = (
            (dist > 0)
            & ((v * out[e_of]).sum(axis=1) >= cos_cone * dist)
            & (np.abs((tan[q] * out[e_of]).sum(axis=1)) <= cos_glance)
        )
    if not ok.any():
        return 0
    e_of, q, dist = e_of[ok], q[ok], dist[ok]
    # the nearest hit of each end (ties: lowest pixel index)
    order = np.lexsort((q, dist, e_of))
    e_of, q, dist = e_of[order], q[order], dist[order]
    firsts = np.concatenate([[True], e_of[1:] != e_of[:-1]])
    e_of, q, dist = e_of[firsts], q[firsts], dist[firsts]
    # the hit pixels, as coordinates: a split edge's pieces are found again by them
    pieces: dict[tuple[int, int, int], list[tuple[int, int, int]]] = {}
    next_node = max(G.nodes) + 1
    n_joins = 0
    for k in np.argsort(dist, kind="stable").tolist():
        a = ends[int(e_of[k])]
        if G.degree(a) != 1:
            continue
        hit = P[q[k]]
        found = _edge_holding(G, pieces, edges[int(eid[q[k]])][:3], hit)
        if found is None:
            continue
        (u, v_, key), i = found
        path = G.edges[u, v_, key]["path"]
        d_gap = float(dist[k])
        along = float(np.sum(np.hypot(*np.diff(path[: i + 1], axis=0).T)))
        total = along + float(np.sum(np.hypot(*np.diff(path[i:], axis=0).T)))
        if nx.has_path(G, a, u):
            cutoff = min_detour * d_gap
            reach = nx.single_source_dijkstra_path_length(G, a, cutoff=cutoff, weight=_edge_length)
            via = min(reach.get(u, np.inf) + along, reach.get(v_, np.inf) + total - along)
            if via < cutoff:
                continue
        m = next_node
        next_node += 1
        G.remove_edge(u, v_, key)
        G.add_node(m, xy=(float(hit[0]), float(hit[1])))
        k1 = G.add_edge(u, m, path=path[: i + 1].copy())
        k2 = G.add_edge(m, v_, path=path[i:].copy())
        G.add_edge(a, m, path=np.vstack([G.nodes[a]["xy"], hit]))
        pieces[(u, v_, key)] = [(u, m, k1), (m, v_, k2)]
        n_joins += 1
    return n_joins


def _edge_holding(
    G: nx.MultiGraph,
    pieces: dict[tuple[int, int, int], list[tuple[int, int, int]]],
    edge: tuple[int, int, int],
    xy: NDArray[np.float64],
) -> tuple[tuple[int, int, int], int] | None:
    """The current edge (possibly a piece of a split ``edge``) whose path holds ``xy`` as an
    interior point, and the point's index on it; None when it is now a node."""
    todo = [edge]
    while todo:
        e = todo.pop()
        if e in pieces:
            todo.extend(pieces[e])
            continue
        if not G.has_edge(*e):
            continue
        path = G.edges[e]["path"]
        at = np.flatnonzero((path[1:-1] == xy).all(axis=1))
        if at.size:
            return e, int(at[0]) + 1
    return None


def _edge_length(u: int, v: int, data: dict[int, dict[str, NDArray[np.float64]]]) -> float:
    """Dijkstra weight of a multigraph hop: the shortest parallel edge's path length, px."""
    return min(float(np.sum(np.hypot(*np.diff(d["path"], axis=0).T))) for d in data.values())


def _merge_close_junctions(sg: SkeletonGraph, max_px: float) -> None:
    """Contract edges shorter than ``max_px`` between two junctions (one pass over the
    candidates, each checked again when its turn comes, as earlier merges change the graph)."""
    G = sg.graph
    deg = dict(G.degree())
    between = [(u, v, d["path"]) for u, v, d in G.edges(data=True) if u != v and deg[u] >= 3 and deg[v] >= 3]
    lengths = _path_lengths([p for *_, p in between])
    candidates = [(u, v) for (u, v, _), n in zip(between, lengths, strict=True) if n <= max_px]
    for u, v in candidates:
        if u not in G or v not in G or not G.has_edge(u, v) or G.degree(u) < 3 or G.degree(v) < 3:
            continue
        k, d = next((k, d) for k, d in G.get_edge_data(u, v).items())
        if _length(d["path"]) > max_px:
            continue
        mid = 0.5 * (np.asarray(G.nodes[u]["xy"]) + np.asarray(G.nodes[v]["xy"]))
        G.remove_edge(u, v, k)
        for _, w, dd in list(G.edges(v, data=True)):
            path = dd["path"] if _close(dd["path"][0], G.nodes[v]["xy"]) else dd["path"][::-1]
            G.add_edge(u, u if w == v else w, path=np.vstack([mid, path[1:]]))
        G.remove_node(v)
        G.nodes[u]["xy"] = (float(mid[0]), float(mid[1]))
        for _, _, dd in G.edges(u, data=True):
            p = dd["path"]
            if math.hypot(p[0, 0] - mid[0], p[0, 1] - mid[1]) < math.hypot(
                p[-1, 0] - mid[0], p[-1, 1] - mid[1]
            ):
                p[0] = mid
            else:
                p[-1] = mid


def branch_directions(
    sg: SkeletonGraph, n: int, fit_px: float
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """(point, unit direction away from the node) of a line fitted to the first ``fit_px``
    pixels of each branch of node ``n`` (pixel coordinates, col/row; both ``(2,)`` float).

    The first pixels of a branch — a quarter of ``fit_px``, at most half the branch — are
    skipped (the skeleton bends into the junction); a branch too short for two points is fitted
    whole. One node at a time; :func:`intersections_from_graph` and the graph stage fit every
    node's branches in one vectorised pass (the same arithmetic)."""
    _, centres, dirs = _branch_lines(sg, [n], fit_px)
    return [(centres[i], dirs[i]) for i in range(len(centres))]


def _branch_lines(
    sg: SkeletonGraph,
    nodes: list[int],
    fit_px: float,
    reach: dict[str, NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`branch_directions` of many nodes at once, as arrays over their B branches.

    Returns ``owner`` (B,) int (the branch's node as an index into ``nodes``), ``centre``
    (B, 2) and unit ``direction`` (B, 2), pixels, in the order of ``nodes`` and of each node's
    edges in the graph. The branch paths are oriented
    away from their node and concatenated; the arc lengths, point selections and 2 × 2 scatter
    matrices are sums per branch (``np.bincount``), replacing a Python loop of small numpy
    calls per branch (about 150 µs each).

    ``reach``, when given, is filled with per-branch ``far`` (the node at the other end),
    ``total`` (path length, px) and ``inner`` (points fitted when the branch is long, not
    counting its far end): what decides whether the fit depends on the far end's position.
    """
    G = sg.graph
    owner: list[int] = []
    far: list[int] = []
    paths: list[NDArray[np.float64]] = []
    for j, n in enumerate(nodes):
        xy = G.nodes[n]["xy"]
        for _, m, d in G.edges(n, data=True):
            p = d["path"]
            if math.hypot(p[-1, 0] - xy[0], p[-1, 1] - xy[1]) < math.hypot(p[0, 0] - xy[0], p[0, 1] - xy[1]):
                p = p[::-1]
            owner.append(j)
            far.append(m)
            paths.append(p)
    B = len(paths)
    if B == 0:
        return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2))
    lens = np.array([len(p) for p in paths])
    P = np.concatenate(paths).astype(float, copy=False)
    bid = np.repeat(np.arange(B), lens)
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    cum = _branch_arc_lengths(P, bid, first, lens, fit_px)
    total = cum[first + lens - 1]
    lo = np.minimum(0.25 * fit_px, 0.5 * total)
    sel = (cum >= lo[bid]) & (cum <= fit_px)
    short = np.bincount(bid[sel], minlength=B) < 2
    sel |= short[bid]  # too few points: the whole branch
    if reach is not None:
        last = np.zeros(len(P), dtype=bool)
        last[first + lens - 1] = True
        inner = (cum >= 0.25 * fit_px) & (cum <= fit_px) & ~last
        reach["far"] = np.asarray(far, dtype=np.float64)
        reach["total"] = total
        reach["inner"] = np.bincount(bid[inner], minlength=B).astype(np.float64)
    idx = np.flatnonzero(sel)
    b = bid[idx]
    cnt = np.bincount(b, minlength=B).astype(float)
    c = np.column_stack([np.bincount(b, P[idx, j], minlength=B) for j in (0, 1)]) / cnt[:, None]
    z = P[idx] - c[b]
    sxx = np.bincount(b, z[:, 0] * z[:, 0], minlength=B)
    sxy = np.bincount(b, z[:, 0] * z[:, 1], minlength=B)
    syy = np.bincount(b, z[:, 1] * z[:, 1], minlength=B)
    # the major axis in closed form (½ atan2(2 Sxy, Sxx − Syy)), pointing from the branch's
    # first selected point to its last; degenerate sets give (1, 0), as the SVD does
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    direction = np.column_stack([np.cos(phi), np.sin(phi)])
    start = np.searchsorted(b, np.arange(B), side="left")
    stop = np.searchsorted(b, np.arange(B), side="right") - 1
    towards = P[idx[stop]] - P[idx[start]]
    direction[(direction * towards).sum(axis=1) < 0] *= -1.0
    return np.asarray(owner, dtype=np.int64), c, direction


def _branch_arc_lengths(
    P: NDArray[np.float64],
    bid: NDArray[np.int64],
    first: NDArray[np.int64],
    lens: NDArray[np.int64],
    fit_px: float,
) -> NDArray[np.float64]:
    """Arc length from each branch's start to each of its points ``(N,)``, px, summed exactly
    as ``np.cumsum`` on the branch alone does (left to right from 0): the point selections
    compare it with ``fit_px`` and a quarter of it, and skeleton paths of unit steps hit those
    values exactly, where a cumulative sum over all branches minus an offset would be off by
    rounding. The first ``2 fit_px + 8`` points of every branch are summed as the rows of one
    matrix; past them only branches still within ``fit_px`` need exact values (summed one by
    one; rare), and the others, far beyond ``fit_px``, keep the offset sums (compared with
    nothing: a branch's total only matters below ``fit_px / 2``)."""
    B, N = len(lens), len(P)
    step = np.zeros(N)
    step[1:] = np.hypot(*np.diff(P, axis=0).T)
    step[first] = 0.0
    cum = np.cumsum(step)
    cum -= cum[first][bid]  # rough: only for points far along long branches
    T = int(2 * math.ceil(fit_px) + 8)
    pos = np.arange(N) - first[bid]
    head = pos < T
    S = np.zeros((B, T))
    S[bid[head], pos[head]] = step[head]
    rows = np.cumsum(S, axis=1)
    cum[head] = rows[bid[head], pos[head]]
    for b in np.flatnonzero((lens > T) & (rows[:, -1] <= fit_px)).tolist():
        s = slice(int(first[b]), int(first[b] + lens[b]))
        cum[s] = np.cumsum(step[s])  # step[first] is 0: the same left-to-right sum
    return cum


def _refine_junctions(sg: SkeletonGraph, fit_px: float) -> None:
    """Re-place every junction (3+ branches), in node order, at the least-squares intersection
    of its branch lines, unless that moves it more than ``fit_px`` (parallel-ish branches) or
    the lines are degenerate.

    A junction's lines depend on the junctions re-placed before it only through a branch to
    one of them whose moved far end can enter the fitted stretch: all junctions are solved at
    once (2 × 2 systems in closed form) on the graph as it is, and only those with such a
    branch to a neighbour that has already moved are solved again, one at a time, on the graph
    as it then is — the result of the one-by-one loop, without its per-junction cost.
    """
    G = sg.graph
    nodes = [n for n in G.nodes if G.degree(n) >= 3]
    if not nodes:
        return
    reach: dict[str, NDArray[np.float64]] = {}
    new_xy, ok = _junction_fixes(sg, nodes, fit_px, reach)
    # A branch's fit depends on its far end only through the points it selects: not when the
    # branch stays longer than fit_px whatever the far end's move δ (length − δ > fit_px: the
    # far end is not selected and the skipped stretch is a quarter of fit_px) and the inner
    # points alone are enough (≥ 2, no fallback to the whole branch)
    far = reach["far"].astype(np.int64).tolist()
    total, inner = reach["total"].tolist(), reach["inner"].tolist()
    by_node: dict[int, list[int]] = {}
    for b, j in enumerate(reach["owner"].astype(np.int64).tolist()):
        by_node.setdefault(j, []).append(b)
    moved: dict[int, float] = {}  # node → how far it moved, px
    # The junctions to solve again are solved in batches, not one by one: a junction's fit
    # reads its own branches only, which only its neighbours' moves change, so a batch of
    # junctions no two of which are neighbours, none of whose neighbours has moved since it
    # joined, solved together on the graph as it is, gives each the result of its own solve
    # in turn (each node's sums in _branch_lines are its own). The batch is solved, and its
    # junctions moved, before the first junction next to one of them is decided or moved.
    pending: list[int] = []
    pending_set: set[int] = set()

    def flush() -> None:
        if pending:
            fix, fix_ok = _junction_fixes(sg, pending, fit_px)
            for i, p in enumerate(pending):
                if fix_ok[i]:
                    moved[p] = _move_node(sg, p, fix[i])
            pending.clear()
            pending_set.clear()

    for j, n in enumerate(nodes):
        branches = by_node.get(j, ())
        if pending_set and any(far[b] in pending_set for b in branches):
            flush()
        if any(
            far[b] != n and far[b] in moved and (total[b] - moved[far[b]] <= fit_px + 1e-6 or inner[b] < 2)
            for b in branches
        ):
            pending.append(n)
            pending_set.add(n)
        elif ok[j]:
            moved[n] = _move_node(sg, n, new_xy[j])
    flush()


def _length(path: NDArray[np.float64]) -> float:
    """Length of a ``(K, 2)`` polyline."""
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def _junction_fixes(
    sg: SkeletonGraph,
    nodes: list[int],
    fit_px: float,
    reach: dict[str, NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Least-squares intersection ``(J, 2)`` of each node's branch lines (pixels), and whether
    to use it (lines not degenerate, move ≤ ``fit_px``); ``reach`` as in :func:`_branch_lines`,
    plus ``owner``."""
    G = sg.graph
    owner, Cs, Ds = _branch_lines(sg, nodes, fit_px, reach)
    if reach is not None:
        reach["owner"] = owner.astype(np.float64)

    def per(w: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.bincount(owner, w, minlength=len(nodes)).astype(np.float64)

    # least squares over the lines' distances P_i (x − c_i), P_i = I − d_i d_iᵀ:
    # Σ P_i = k I − Dᵀ D and Σ P_i c_i = Σ c_i − Dᵀ (d_i · c_i), as sums per junction
    k = per(np.ones(len(owner)))
    a00 = k - per(Ds[:, 0] * Ds[:, 0])
    a01 = -per(Ds[:, 0] * Ds[:, 1])
    a11 = k - per(Ds[:, 1] * Ds[:, 1])
    dc = (Ds * Cs).sum(axis=1)
    b0 = per(Cs[:, 0]) - per(Ds[:, 0] * dc)
    b1 = per(Cs[:, 1]) - per(Ds[:, 1] * dc)
    det = a00 * a11 - a01 * a01
    with np.errstate(invalid="ignore", divide="ignore"):
        new = np.column_stack([(a11 * b0 - a01 * b1) / det, (a00 * b1 - a01 * b0) / det])
    old = np.array([G.nodes[n]["xy"] for n in nodes], dtype=float).reshape(-1, 2)
    ok = (np.abs(det) >= 1e-6) & (np.hypot(*(new - old).T) <= fit_px)
    return new, ok


def _move_node(sg: SkeletonGraph, n: int, new: NDArray[np.float64]) -> float:
    """Move node ``n`` to ``new`` (col, row), with the nearer end of each of its edge paths;
    returns the distance moved (px)."""
    G = sg.graph
    ox, oy = G.nodes[n]["xy"]
    x, y = float(new[0]), float(new[1])
    G.nodes[n]["xy"] = (x, y)
    for _, _, d in G.edges(n, data=True):
        p = d["path"]
        if math.hypot(p[0, 0] - ox, p[0, 1] - oy) <= math.hypot(p[-1, 0] - ox, p[-1, 1] - oy):
            p[0] = (x, y)
        else:
            p[-1] = (x, y)
    return math.hypot(x - ox, y - oy)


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

    ``to_xy(cols, rows) -> (x, y)`` maps pixel arrays to map metres (x east, y north). The
    sigma is the RMS distance of the branch lines from the junction point plus half a pixel, in
    metres. Every junction's branches are fitted in one pass and mapped in one ``to_xy`` call.
    """
    G = sg.graph
    nodes = [n for n in G.nodes if G.degree(n) >= 3]
    if not nodes:
        return []
    owner, Cs, Ds = _branch_lines(sg, nodes, fit_m / gsd_m)
    xy = np.array([G.nodes[n]["xy"] for n in nodes], dtype=float).reshape(-1, 2)
    # the nodes and a point 10 px along each branch, mapped in one call
    ex, ey = to_xy(  # type: ignore[operator]
        np.concatenate([xy[:, 0], xy[owner, 0] + Ds[:, 0] * 10]),
        np.concatenate([xy[:, 1], xy[owner, 1] + Ds[:, 1] * 10]),
    )
    J = len(nodes)
    X, Y = np.asarray(ex[:J], dtype=float), np.asarray(ey[:J], dtype=float)
    az = np.degrees(np.arctan2(ex[J:] - X[owner], ey[J:] - Y[owner])) % 360.0
    order = np.lexsort((az, owner))  # by junction, then azimuth
    az_s, own_s = az[order], owner[order]
    start = np.searchsorted(own_s, np.arange(J), side="left")
    stop = np.searchsorted(own_s, np.arange(J), side="right")
    nxt = np.arange(len(az_s)) + 1
    last = stop - 1
    nxt[last] = start  # the last branch of a junction is followed by its first
    angles = (az_s[nxt] - az_s) % 360.0
    v = xy[owner] - Cs
    resid = v - Ds * (Ds * v).sum(axis=1)[:, None]  # (I − d dᵀ)(xy − c) per branch
    sigma = np.sqrt(np.bincount(owner, (resid * resid).sum(axis=1), minlength=J) / (stop - start))
    sigma = sigma * gsd_m + 0.5 * gsd_m
    az_l, ang_l = az_s.tolist(), angles.tolist()
    return [
        Intersection(
            int(n),
            float(X[j]),
            float(Y[j]),
            int(stop[j] - start[j]),
            tuple(az_l[start[j] : stop[j]]),
            tuple(ang_l[start[j] : stop[j]]),
            float(sigma[j]),
        )
        for j, n in enumerate(nodes)
    ]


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
    return centreline_splines([path_xy], turn_deg=turn_deg, max_gap_m=max_gap_m, smooth_m=smooth_m)[0]


def centreline_splines(
    paths_xy: list[NDArray[np.float64]],
    *,
    turn_deg: float = 8.0,
    max_gap_m: float = 50.0,
    smooth_m: float = 1.0,
) -> list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]:
    """:func:`centreline_spline` of each ``(n_i, 2)`` path (metres), in order.

    The fits and their evaluation stay one FITPACK call each per path (the smoothing fit
    chooses its own knots per curve), but every elementwise step before and after them —
    de-duplication, lengths, curvature, steps, turning — runs once over all paths'
    concatenated samples: the same values (the same per-path sums and cumulative sums) at a
    fraction of the per-call overhead of ~20 small numpy operations per road.
    """
    ps = [np.asarray(p, dtype=float).reshape(-1, 2) for p in paths_xy]
    out: list[tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = []
    if not ps:
        return out
    allp = np.concatenate(ps)
    if not np.isfinite(allp).all():
        bad = next(i for i, p in enumerate(ps) if not np.isfinite(p).all())
        raise ValidationError(f"centreline_splines: path {bad} has non-finite coordinates")
    bounds = np.concatenate([[0], np.cumsum([len(p) for p in ps])]).tolist()
    seg = np.hypot(*np.diff(allp, axis=0).T) if len(allp) > 1 else np.zeros(0)  # seg[i]: i → i + 1
    keep_all = np.concatenate([[True], seg > 1e-9]) if len(allp) else np.zeros(0, bool)
    fits: list[tuple[int, list[NDArray[np.float64]]]] = []  # (path, [x, y, dx, dy, ddx, ddy])
    short: dict[int, NDArray[np.float64]] = {}
    # repeated points per path, after its first (whose seg is the previous path's gap): one
    # cumulative count for all paths instead of a copy and a test per path
    repeats = np.concatenate([[0], np.cumsum(~keep_all)]).tolist()
    for i, p in enumerate(ps):
        s, e = bounds[i], bounds[i + 1]
        if e - s < 2 or repeats[e] == repeats[s + 1]:  # no repeated point
            length = float(np.sum(seg[s : e - 1])) if e - s > 1 else 0.0
        else:
            keep = keep_all[s:e].copy()
            keep[0] = True
            p = p[keep]
            length = float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0
        if len(p) < 4 or length < 2.0:
            short[i] = p
            continue
        fits.append((i, _parametric_fit(p, len(p) * smooth_m**2, max(int(length), 8))))
    if fits:
        x, y, dx, dy, ddx, ddy = (np.concatenate([f[1][j] for f in fits]) for j in range(6))
        curv = (dx * ddy - dy * ddx) / np.maximum((dx * dx + dy * dy) ** 1.5, 1e-12)
        samples = np.column_stack([x, y])
        step = np.hypot(np.diff(x), np.diff(y))  # step[i]: sample i → i + 1 (across paths too)
        turn_step = np.abs(curv[1:]) * step
        fb = np.concatenate([[0], np.cumsum([len(f[1][0]) for f in fits])]).tolist()
    done: dict[int, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]] = {}
    thr = math.radians(turn_deg)
    for j, (i, _) in enumerate(fits):
        s, e = fb[j], fb[j + 1]
        n = e - s
        # scalar searches: lists and bisect
        turn_l = [0.0, *np.cumsum(turn_step[s : e - 1]).tolist()]
        dist_l = [0.0, *np.cumsum(step[s : e - 1]).tolist()]
        idx = [0]
        while True:  # the next node: the first sample past another turn_deg or max_gap_m
            last = idx[-1]
            nxt = min(_first_reaching(turn_l, last, thr), _first_reaching(dist_l, last, max_gap_m))
            if nxt >= n - 1:
                break
            idx.append(nxt)
        idx.append(n - 1)
        smp = samples[s:e]
        done[i] = (smp, smp[idx], curv[s:e])
    for i in range(len(ps)):
        if i in done:
            out.append(done[i])
        else:
            p = short[i]
            out.append((p, p[[0, -1]] if len(p) else p, np.zeros(len(p))))
    return out


@functools.lru_cache(maxsize=512)
def _unit_steps(n: int) -> NDArray[np.float64]:
    """``np.linspace(0, 1, n)``, read-only and cached per ``n`` (roads of one length share it;
    a fresh ``linspace`` costs ~25 µs, a tenth of a road's fit)."""
    u = np.linspace(0, 1, n)
    u.flags.writeable = False
    return u


_FAST_FITPACK: list[bool] = []  # the self-check's verdict, once per process


def _fast_fitpack_ok() -> bool:
    """Whether the private FITPACK calls of :func:`_parametric_fit` exist and give what the
    public ``splprep``/``splev`` give, checked once per process on a small curved path: a SciPy
    whose private signatures changed then falls back to the public calls instead of failing."""
    if not _FAST_FITPACK:
        ok = _fitpack is not None and _dfitpack is not None
        if ok:
            t = np.linspace(0.0, 3.0, 12)
            p = np.column_stack([10.0 * t, 4.0 * np.sin(t)])
            try:
                _FAST_FITPACK.append(True)  # so the fast path runs below
                fast = _parametric_fit(p, 2.0, 7)
                tck, _ = splprep([p[:, 0], p[:, 1]], k=3, s=2.0)
                u = np.linspace(0, 1, 7)
                ref = [*splev(u, tck), *splev(u, tck, der=1), *splev(u, tck, der=2)]
                ok = all(np.array_equal(a, b) for a, b in zip(fast, ref, strict=True))
            except Exception:  # any failure of a private API means: do not use it
                ok = False
            _FAST_FITPACK.clear()
        _FAST_FITPACK.append(ok)
    return _FAST_FITPACK[0]


def _parametric_fit(p: NDArray[np.float64], s: float, n: int) -> list[NDArray[np.float64]]:
    """A smoothing cubic B-spline of the path ``p`` ``(m, 2)`` (smoothing ``s``), sampled at
    ``n`` equal parameter steps over [0, 1]: ``[x, y, dx, dy, ddx, ddy]``, each ``(n,)``.

    ``splprep([p[:, 0], p[:, 1]], k=3, s=s)`` then ``splev`` at ``der`` = 0, 1, 2, as the very
    FITPACK routines those call (``_fitpack._parcur``, ``_dfitpack.splev``/``splder``) with
    the arguments they pass: the same numbers (``tests/features/test_roads_splines.py``), without
    the wrappers' ~25 µs of Python per call (9 calls per road: 27 → ~15 ms for the 138 roads of
    the 1024 × 768 benchmark crop). Hand-written because SciPy has no batched parametric fit;
    falls back to the public calls when the private modules are missing."""
    k = 3
    m = len(p)
    if not _fast_fitpack_ok() or m <= k:
        tck, _ = splprep([p[:, 0], p[:, 1]], k=k, s=s)
        u = np.linspace(0, 1, n)
        return [*splev(u, tck), *splev(u, tck, der=1), *splev(u, tck, der=2)]
    nest = max(m + 2 * k if s != 0 else m + k + 1, 2 * k + 3)
    t, c, o = _fitpack._parcur(
        np.ascontiguousarray(p, dtype=float).reshape(-1),
        np.ones(m, float),
        np.zeros(m, float),
        0,
        1,
        k,
        0,
        0,
        s,
        np.array([], float),
        nest,
        np.array([], float),
        np.array([], _dfitpack.types.intvar.dtype),
        0,
    )
    ier = int(o["ier"])
    if ier > 0:  # splprep's warnings and errors (rare: a degenerate path); let it report them
        tck, _ = splprep([p[:, 0], p[:, 1]], k=k, s=s)
        t, c = tck[0], np.concatenate(tck[1])
    cx, cy = np.asarray(c).reshape(2, len(t) - k - 1)
    u = _unit_steps(n)
    out = [_dfitpack.splev(t, cx, k, u, 0)[0], _dfitpack.splev(t, cy, k, u, 0)[0]]
    for der in (1, 2):
        out += [_dfitpack.splder(t, cx, k, u, der, 0)[0], _dfitpack.splder(t, cy, k, u, der, 0)[0]]
    return out


def _first_reaching(cum: list[float], last: int, step: float) -> int:
    """First ``i > last`` with ``cum[i] − cum[last] ≥ step`` (``len(cum)`` if none), for a
    non-decreasing ``cum``: a binary search, then the exact test (monotone in ``i``) settles
    rounding at the boundary. Replaces a per-sample Python loop; ``bisect`` on a list (what
    ``np.searchsorted`` gives, side left) costs a tenth of a numpy call per search."""
    n = len(cum)
    base = cum[last]
    i = max(bisect.bisect_left(cum, base + step), last + 1)
    while i > last + 1 and cum[i - 1] - base >= step:
        i -= 1
    while i < n and cum[i] - base < step:
        i += 1
    return i
