"""Skeleton → graph: junctions and ends as nodes, centreline pixel paths as edges.

Written with numpy/scipy rather than taken from skan or sknw: both need numba, whose JIT costs
about 1.8 s in every new process (measured here, no cache hit), more than the whole extraction
budget of a frame. The steps are vectorised; only the ordering of the pixels along each edge
is a Python walk, linear in the number of skeleton pixels.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order

__all__ = ["SkeletonGraph", "prune_spurs", "skeleton_graph"]


@dataclass
class SkeletonGraph:
    """An undirected multigraph of a skeleton, in pixel coordinates (col, row).

    Attributes
    ----------
    graph : networkx.MultiGraph
        Node attributes ``xy`` (col, row) float; edge attributes ``path`` ``(K, 2)`` (col, row)
        from the ``u`` end to the ``v`` end (both node positions included).
    """

    graph: nx.MultiGraph = field(default_factory=nx.MultiGraph)

    def degree(self, n: int) -> int:
        return int(self.graph.degree(n))


def _neighbour_pairs(
    flat: NDArray[np.int64], shape: tuple[int, int]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every 8-adjacent pair of the pixels at sorted flat indices ``flat`` of an image of
    ``shape``, each pair once, as positions (i, j) in ``flat``: by offset (right, down-left,
    down, down-right), then in raster order of the first pixel. Lookups in the sorted indices
    (O(K log K) in the K pixels) rather than whole-image shifts."""
    h, w = shape
    r, c = np.divmod(flat, w)
    out_a, out_b = [], []
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
        ok = (r + dr < h) & (c + dc >= 0) & (c + dc < w)
        i = np.flatnonzero(ok)
        target = flat[i] + dr * w + dc
        j = np.searchsorted(flat, target)
        hit = j < flat.size
        hit[hit] = flat[j[hit]] == target[hit]
        out_a.append(i[hit])
        out_b.append(j[hit])
    return np.concatenate(out_a), np.concatenate(out_b)


def _label(
    sel: NDArray[np.bool_], ia: NDArray[np.int64], ib: NDArray[np.int64]
) -> tuple[NDArray[np.int64], int]:
    """Connected components of the selected pixels over the pairs (ia, ib), labelled 1…K in
    raster order of their first pixel (as ``scipy.ndimage.label``), 0 elsewhere; and K."""
    idx = np.flatnonzero(sel)
    out = np.zeros(sel.size, dtype=np.int64)
    if idx.size == 0:
        return out, 0
    sub = np.full(sel.size, -1, dtype=np.int64)
    sub[idx] = np.arange(idx.size)
    both = sel[ia] & sel[ib]
    g = coo_matrix((np.ones(int(both.sum())), (sub[ia[both]], sub[ib[both]])), shape=(idx.size, idx.size))
    k, comp = connected_components(g, directed=False)
    _, first = np.unique(comp, return_index=True)  # first pixel of each component, raster order
    rank = np.empty(k, dtype=np.int64)
    rank[comp[np.sort(first)]] = np.arange(1, k + 1)
    out[idx] = rank[comp]
    return out, k


def skeleton_graph(skeleton: NDArray[np.bool_]) -> SkeletonGraph:
    """Build the graph of a one-pixel-wide skeleton (8-connectivity).

    Nodes are clusters of junction pixels (3 or more skeleton neighbours) and end pixels (one
    neighbour); edges are the chains of pixels between them. A closed loop without any node gets
    one node on it. Node labels are in raster order of their first pixel.

    Everything runs on the K skeleton pixels (their sorted flat indices and 8-adjacent pairs),
    not on whole-image arrays: a skeleton is a few per cent of an image at most.
    """
    sk = np.asarray(skeleton, dtype=bool)
    h, w = sk.shape
    F = np.flatnonzero(sk)
    G = nx.MultiGraph()
    if F.size == 0:
        return SkeletonGraph(G)
    ia, ib = _neighbour_pairs(F, (h, w))
    nb = np.bincount(ia, minlength=F.size) + np.bincount(ib, minlength=F.size)
    is_node = (nb == 1) | (nb >= 3) | (nb == 0)
    node_lab, n_nodes = _label(is_node, ia, ib)
    edge_lab, n_edges = _label(~is_node, ia, ib)
    # Loops without a node: promote one pixel of each to a node (the pixel
    # ndimage.minimum_position picks, on the label image; loops are rare).
    if n_edges:
        has_node = np.zeros(n_edges + 1, dtype=bool)
        for p, q in ((ia, ib), (ib, ia)):
            has_node[edge_lab[q[is_node[p] & ~is_node[q]]]] = True
        loops = np.flatnonzero(~has_node[1:]) + 1
        if loops.size:
            image = np.zeros(h * w, dtype=np.int64)
            image[F] = edge_lab
            image = image.reshape(h, w)
            first = ndimage.minimum_position(image, image, loops)
            is_node[np.searchsorted(F, [r * w + c for r, c in first])] = True
            node_lab, n_nodes = _label(is_node, ia, ib)
            edge_lab, n_edges = _label(~is_node, ia, ib)
    if n_nodes == 0:
        return SkeletonGraph(G)
    rows, cols = np.divmod(F[is_node], w)
    labs = node_lab[is_node]
    cnt = np.bincount(labs, minlength=n_nodes + 1)
    cx = np.bincount(labs, cols, minlength=n_nodes + 1) / np.maximum(cnt, 1)
    cy = np.bincount(labs, rows, minlength=n_nodes + 1) / np.maximum(cnt, 1)
    for k in range(1, n_nodes + 1):
        G.add_node(k, xy=(float(cx[k]), float(cy[k])))
    # Edge pixels by their index among the edge pixels (raster order).
    is_edge = ~is_node
    eidx = np.full(F.size, -1, dtype=np.int64)
    eidx[is_edge] = np.arange(int(is_edge.sum()))
    flat = F[is_edge]
    # Which nodes each edge touches, and through which of its pixels.
    attach = []  # (edge label, node label, edge pixel index)
    for p, q in ((ia, ib), (ib, ia)):
        m = (node_lab[p] > 0) & (edge_lab[q] > 0)
        attach.append(np.column_stack([edge_lab[q[m]], node_lab[p[m]], eidx[q[m]]]))
    # the unique rows in lexicographic order (np.unique(axis=0)'s), as unique int64 keys: a
    # fifth of the cost of the row-wise unique
    rows3 = np.vstack(attach)
    n_lab_span, px_span = int(n_nodes) + 1, int(flat.size) + 1
    keys = np.unique((rows3[:, 0] * n_lab_span + rows3[:, 1]) * px_span + rows3[:, 2])
    el, rest = np.divmod(keys, n_lab_span * px_span)
    att = np.column_stack([el, *np.divmod(rest, px_span)])
    # Direct node-node adjacency (two junction clusters touching diagonally, or an end next to a junction).
    la, lb = node_lab[ia], node_lab[ib]
    mnn = (la > 0) & (lb > 0) & (la != lb)
    for u, v in {tuple(sorted(x)) for x in zip(la[mnn].tolist(), lb[mnn].tolist(), strict=True)}:
        G.add_edge(int(u), int(v), path=np.array([G.nodes[u]["xy"], G.nodes[v]["xy"]]))
    # Order each edge's pixels: every edge pixel has at most two edge-pixel neighbours, so a walk
    # from the pixel next to a node follows the chain (linear in the number of pixels).
    me = is_edge[ia] & is_edge[ib]
    ea, eb = eidx[ia[me]], eidx[ib[me]]
    # The first two neighbours of each edge pixel, in the order of (ea → eb, then eb → ea):
    # a stable sort by pixel and each pixel's rank in its run.
    src = np.concatenate([ea, eb])
    dst = np.concatenate([eb, ea])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    rank = np.arange(src.size) - np.searchsorted(src, src, side="left")
    nbr = np.full((flat.size, 2), -1, dtype=np.int64)
    first2 = rank < 2
    nbr[src[first2], rank[first2]] = dst[first2]
    order_start: dict[int, list[tuple[int, int]]] = {}
    for e_lab, n_lab, px in att.tolist():
        order_start.setdefault(int(e_lab), []).append((int(n_lab), int(px)))
    starts = [ends[0][1] for ends in order_start.values()]
    if not starts:
        return SkeletonGraph(G)
    chains = None
    if bool((nbr[starts, 1] < 0).all()):
        chains = _chains_from_ends(ea, eb, starts, edge_lab[is_edge], list(order_start))
    # else a walk starting mid-chain (not seen on the chain's skeletons): the Python walk
    order, bounds = _walk(nbr, starts) if chains is None else chains
    # every edge's path [start node, chain pixels, end node] as rows of one array, built in
    # a few vectorised steps (each path a view of its rows; their rows never overlap)
    lens = np.diff(bounds)
    ends_of = list(order_start.values())
    last = order[np.maximum(np.asarray(bounds[1:]) - 1, 0)].tolist()
    n0s, n1s = [], []
    for j, ends in enumerate(ends_of):
        n0 = ends[0][0]
        n1 = next((n for n, p in ends[1:] if p == last[j]), None)
        if n1 is None:
            n1 = ends[1][0] if len(ends) > 1 else n0
        n0s.append(n0)
        n1s.append(n1)
    slot = np.asarray(bounds[:-1]) + 2 * np.arange(len(ends_of))  # each path's first row
    rr, cc = np.divmod(flat[order], w)
    paths = np.empty((len(order) + 2 * len(ends_of), 2))
    node_xy = np.column_stack([cx, cy])
    paths[slot] = node_xy[n0s]
    paths[slot + lens + 1] = node_xy[n1s]
    rows = np.repeat(slot + 1 - np.asarray(bounds[:-1]), lens) + np.arange(len(order))
    paths[rows, 0] = cc
    paths[rows, 1] = rr
    G.add_edges_from(
        (n0s[j], n1s[j], {"path": paths[slot[j] : slot[j] + lens[j] + 2]})
        for j in range(len(ends_of))
        if lens[j] > 0
    )
    return SkeletonGraph(G)


def _chains_from_ends(
    ea: NDArray[np.int64],
    eb: NDArray[np.int64],
    starts: list[int],
    chain_of: NDArray[np.int64],
    labels: list[int],
) -> tuple[NDArray[np.int64], list[int]] | None:
    """The pixels of each chain in walk order from its start, when every start is an end of
    its chain (at most one chain neighbour): :func:`_walk`'s result, from one depth-first
    traversal (scipy) of the chain pixels' adjacency (pairs ``ea``–``eb``) from a virtual
    root joined to the ``starts``. On a chain (a path: every pixel has at most two chain
    neighbours) the depth-first order from an end is the walk itself, and the traversal
    finishes one chain before it starts the next; a stable sort by chain label ``chain_of``
    (per chain pixel) then puts the chains in the order of ``labels`` (ascending, the chains
    of the ``starts``). Returns the concatenated pixel indices and the chain bounds."""
    n = chain_of.size
    root = n
    src = np.concatenate([ea, np.full(len(starts), root, dtype=np.int64)])
    dst = np.concatenate([eb, np.asarray(starts, dtype=np.int64)])
    g = coo_matrix((np.ones(src.size), (src, dst)), shape=(n + 1, n + 1)).tocsr()
    seen = depth_first_order(g, root, directed=False, return_predecessors=False)[1:]
    lab = chain_of[seen]
    order = seen[np.argsort(lab, kind="stable")]
    counts = np.bincount(lab, minlength=max(labels) + 1)[labels]
    return order.astype(np.int64), [0, *np.cumsum(counts).tolist()]


def _walk(nbr: NDArray[np.int64], starts: list[int]) -> tuple[NDArray[np.int64], list[int]]:
    """The pixels of each chain in walk order from its start pixel (``nbr``: each chain
    pixel's first two chain neighbours, −1 for none), concatenated, and the chain bounds; a
    pixel already walked ends a walk."""
    # the walk on Python lists: numpy scalar indexing costs ~10× more per step
    nbr_a, nbr_b = nbr[:, 0].tolist(), nbr[:, 1].tolist()
    visited = [False] * len(nbr_a)
    order: list[int] = []
    bounds = [0]
    for p0 in starts:
        cur, prev = p0, -1
        while cur >= 0 and not visited[cur]:
            visited[cur] = True
            order.append(cur)
            n_a, n_b = nbr_a[cur], nbr_b[cur]
            nxt = n_a if n_a != prev else n_b
            if nxt >= 0 and visited[nxt]:
                nxt = n_b if nxt == n_a else n_a
                nxt = nxt if nxt >= 0 and not visited[nxt] else -1
            prev, cur = cur, nxt
        bounds.append(len(order))
    return np.asarray(order, dtype=np.int64), bounds


def _path_length(path: NDArray[np.float64]) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def _path_lengths(paths: list[NDArray[np.float64]]) -> list[float]:
    """:func:`_path_length` of each ``(K, 2)`` path: the steps of all of them in one
    ``np.hypot`` call, each path's summed by ``np.sum`` over its own steps (the same
    pairwise sum, so the same floats), without three numpy calls per path."""
    if not paths:
        return []
    bounds = np.cumsum([0, *(len(p) for p in paths)]).tolist()
    allp = np.concatenate(paths)
    steps = np.hypot(*np.diff(allp, axis=0).T) if len(allp) > 1 else np.zeros(0)
    return [float(np.sum(steps[a : b - 1])) if b - a > 1 else 0.0 for a, b in itertools.pairwise(bounds)]


def _close(a: NDArray[np.float64], b: tuple[float, float]) -> bool:
    """``np.allclose(a, b)`` for two 2-vectors, in plain floats (a tenth of its cost)."""
    return all(abs(float(x) - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a, b, strict=True))


def prune_spurs(sg: SkeletonGraph, min_length_px: float, *, rounds: int = 3) -> SkeletonGraph:
    """Remove dead-end edges shorter than ``min_length_px`` (repeatedly), then merge the paths
    through nodes left with two edges."""
    G = sg.graph
    for _ in range(rounds):
        deg = dict(G.degree())
        ends = [
            (u, v, k, d["path"])
            for u, v, k, d in G.edges(keys=True, data=True)
            if (deg[u] == 1) != (deg[v] == 1)
        ]
        lengths = _path_lengths([p for *_, p in ends])
        spurs = [(u, v, k) for (u, v, k, _), n in zip(ends, lengths, strict=True) if n < min_length_px]
        if not spurs:
            break
        for u, v, k in spurs:
            if G.has_edge(u, v, k):
                G.remove_edge(u, v, k)
        G.remove_nodes_from([n for n in list(G.nodes) if G.degree(n) == 0])
    # Merge through degree-2 nodes (not self-loops).
    for n in [n for n in list(G.nodes) if G.degree(n) == 2]:
        edges = list(G.edges(n, keys=True, data=True))
        if len(edges) != 2 or any(u == v for u, v, _, _ in edges):
            continue
        (_, a, _, da), (_, b, _, db) = edges
        xy = G.nodes[n]["xy"]
        pa = da["path"] if _close(da["path"][-1], xy) else da["path"][::-1]
        pb = db["path"] if _close(db["path"][0], xy) else db["path"][::-1]
        G.remove_node(n)
        G.add_edge(a, b, path=np.vstack([pa, pb[1:]]))
    return sg
