"""Skeleton → graph: junctions and ends as nodes, centreline pixel paths as edges.

Written with numpy/scipy rather than taken from skan or sknw: both need numba, whose JIT costs
about 1.8 s in every new process (measured here, no cache hit), more than the whole extraction
budget of a frame. The steps are vectorised; only the ordering of the pixels along each edge
is a Python walk, linear in the number of skeleton pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

__all__ = ["SkeletonGraph", "prune_spurs", "skeleton_graph"]

_EIGHT = np.ones((3, 3), dtype=int)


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


def _neighbour_pairs(mask: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Flat indices (a, b) of every 8-adjacent pair of True pixels (each pair once)."""
    h, w = mask.shape
    idx = np.arange(h * w).reshape(h, w)
    pairs_a, pairs_b = [], []
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
        a = mask[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)]
        b = mask[max(0, dr) : max(0, dr) + h - abs(dr), max(0, dc) : max(0, dc) + w - abs(dc)]
        both = a & b
        ia = idx[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)][both]
        ib = idx[max(0, dr) : max(0, dr) + h - abs(dr), max(0, dc) : max(0, dc) + w - abs(dc)][both]
        pairs_a.append(ia)
        pairs_b.append(ib)
    return np.concatenate(pairs_a), np.concatenate(pairs_b)


def skeleton_graph(skeleton: NDArray[np.bool_]) -> SkeletonGraph:
    """Build the graph of a one-pixel-wide skeleton (8-connectivity).

    Nodes are clusters of junction pixels (3 or more skeleton neighbours) and end pixels (one
    neighbour); edges are the chains of pixels between them. A closed loop without any node gets
    one node on it.
    """
    sk = np.asarray(skeleton, dtype=bool)
    h, w = sk.shape
    nb = ndimage.convolve(sk.astype(np.int32), _EIGHT, mode="constant") - 1
    node_px = sk & ((nb == 1) | (nb >= 3) | (nb == 0))
    node_lab, n_nodes = ndimage.label(node_px, structure=_EIGHT)
    edge_px = sk & ~node_px
    edge_lab, n_edges = ndimage.label(edge_px, structure=_EIGHT)
    # Loops without a node: promote one pixel of each to a node.
    if n_edges:
        touches = ndimage.binary_dilation(node_px, structure=_EIGHT)
        has_node = np.zeros(n_edges + 1, dtype=bool)
        has_node[np.unique(edge_lab[touches & edge_px])] = True
        loops = np.nonzero(~has_node[1:])[0] + 1
        if loops.size:
            first = ndimage.minimum_position(edge_lab, edge_lab, loops)
            for r, c in first:
                node_px[r, c] = True
                edge_px[r, c] = False
            node_lab, n_nodes = ndimage.label(node_px, structure=_EIGHT)
            edge_lab, n_edges = ndimage.label(edge_px, structure=_EIGHT)
    G = nx.MultiGraph()
    if n_nodes == 0:
        return SkeletonGraph(G)
    rows, cols = np.nonzero(node_px)
    labs = node_lab[rows, cols]
    cnt = np.bincount(labs, minlength=n_nodes + 1)
    cx = np.bincount(labs, cols, minlength=n_nodes + 1) / np.maximum(cnt, 1)
    cy = np.bincount(labs, rows, minlength=n_nodes + 1) / np.maximum(cnt, 1)
    for k in range(1, n_nodes + 1):
        G.add_node(k, xy=(float(cx[k]), float(cy[k])))
    # Which nodes each edge touches, and through which of its pixels.
    a, b = _neighbour_pairs(sk)
    la, lb = node_lab.ravel(), edge_lab.ravel()
    attach = []  # (edge label, node label, edge pixel flat index)
    for p, q in ((a, b), (b, a)):
        m = (la[p] > 0) & (lb[q] > 0)
        attach.append(np.column_stack([lb[q[m]], la[p[m]], q[m]]))
    att = np.unique(np.vstack(attach), axis=0) if attach else np.empty((0, 3), int)
    # Direct node-node adjacency (two junction clusters touching diagonally, or an end next to a junction).
    mnn = (la[a] > 0) & (la[b] > 0) & (la[a] != la[b])
    for u, v in {tuple(sorted(x)) for x in zip(la[a[mnn]], la[b[mnn]], strict=True)}:
        G.add_edge(int(u), int(v), path=np.array([G.nodes[u]["xy"], G.nodes[v]["xy"]]))
    # Order each edge's pixels: every edge pixel has at most two edge-pixel neighbours, so a walk
    # from the pixel next to a node follows the chain (linear in the number of pixels).
    me = (lb[a] > 0) & (lb[b] > 0)
    ea, eb = a[me], b[me]
    flat = np.nonzero(edge_px.ravel())[0]
    compact = np.full(h * w, -1, dtype=np.int64)
    compact[flat] = np.arange(flat.size)
    # The first two neighbours of each edge pixel, in the order of (ea → eb, then eb → ea):
    # a stable sort by pixel and each pixel's rank in its run.
    src = np.concatenate([compact[ea], compact[eb]])
    dst = np.concatenate([compact[eb], compact[ea]])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    rank = np.arange(src.size) - np.searchsorted(src, src, side="left")
    nbr = np.full((flat.size, 2), -1, dtype=np.int64)
    first2 = rank < 2
    nbr[src[first2], rank[first2]] = dst[first2]
    order_start: dict[int, list[tuple[int, int]]] = {}
    for e_lab, n_lab, px in att.tolist():
        order_start.setdefault(int(e_lab), []).append((int(n_lab), int(px)))
    # the walk on Python lists: numpy scalar indexing costs ~10× more per step
    nbr_a, nbr_b = nbr[:, 0].tolist(), nbr[:, 1].tolist()
    visited = [False] * flat.size
    for ends in order_start.values():
        n0, p0 = ends[0]
        cur, prev = int(compact[p0]), -1
        chain = []
        while cur >= 0 and not visited[cur]:
            visited[cur] = True
            chain.append(cur)
            n_a, n_b = nbr_a[cur], nbr_b[cur]
            nxt = n_a if n_a != prev else n_b
            if nxt >= 0 and visited[nxt]:
                nxt = n_b if nxt == n_a else n_a
                nxt = nxt if nxt >= 0 and not visited[nxt] else -1
            prev, cur = cur, nxt
        if not chain:
            continue
        rr, cc = np.divmod(flat[np.asarray(chain)], w)
        path = np.column_stack([cc, rr]).astype(float)
        last_px = int(flat[chain[-1]])
        n1 = next((n for n, p in ends[1:] if p == last_px), None)
        if n1 is None:
            n1 = ends[1][0] if len(ends) > 1 else n0
        G.add_edge(n0, n1, path=np.vstack([G.nodes[n0]["xy"], path, G.nodes[n1]["xy"]]))
    return SkeletonGraph(G)


def _path_length(path: NDArray[np.float64]) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def prune_spurs(sg: SkeletonGraph, min_length_px: float, *, rounds: int = 3) -> SkeletonGraph:
    """Remove dead-end edges shorter than ``min_length_px`` (repeatedly), then merge the paths
    through nodes left with two edges."""
    G = sg.graph
    for _ in range(rounds):
        spurs = [
            (u, v, k)
            for u, v, k, d in G.edges(keys=True, data=True)
            if (G.degree(u) == 1) != (G.degree(v) == 1) and _path_length(d["path"]) < min_length_px
        ]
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
        pa = da["path"] if np.allclose(da["path"][-1], G.nodes[n]["xy"]) else da["path"][::-1]
        pb = db["path"] if np.allclose(db["path"][0], G.nodes[n]["xy"]) else db["path"][::-1]
        G.remove_node(n)
        G.add_edge(a, b, path=np.vstack([pa, pb[1:]]))
    return sg
