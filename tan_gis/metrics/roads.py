"""Road-extraction metrics: completeness, correctness, quality (Wiedemann) and APLS-style.

All lengths in metres; both line sets must share one metric CRS.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import geopandas as gpd
import numpy as np
import shapely
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from tan_gis._errors import CRSError, ValidationError

__all__ = ["RoadScores", "apls_like", "score_roads"]


@dataclass(frozen=True)
class RoadScores:
    """Length-based scores of predicted vs reference centrelines within a buffer."""

    completeness: float  # reference length within buffer_m of the prediction / reference length
    correctness: float  # predicted length within buffer_m of the reference / predicted length
    quality: float  # TP / (TP + FP + FN) = comp·corr / (comp + corr − comp·corr)
    apls: float  # APLS-style path similarity in [0, 1] (see apls_like)
    buffer_m: float
    pred_length_m: float
    truth_length_m: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _lines(gdf: gpd.GeoDataFrame, what: str) -> shapely.Geometry:
    if gdf.crs is None:
        raise CRSError(f"{what} lines have no CRS")
    if gdf.crs.is_geographic:
        raise CRSError(
            f"{what} lines are in a geographic CRS ({gdf.crs.name}); reproject both to a metric CRS first"
        )
    geoms = [g for g in gdf.geometry.values if g is not None and not g.is_empty]
    return shapely.union_all(geoms) if geoms else shapely.LineString()


def score_roads(
    pred: gpd.GeoDataFrame, truth: gpd.GeoDataFrame, *, buffer_m: float = 2.0, apls_spacing_m: float = 25.0
) -> RoadScores:
    """Completeness, correctness and quality (Wiedemann et al. 1998), plus an APLS-style score.

    ``pred`` is reprojected to ``truth``'s CRS when they differ.
    """
    if not (np.isfinite(buffer_m) and buffer_m > 0):
        raise ValidationError(
            f"buffer_m (the buffer around the lines, --buffer-m) must be a finite distance > 0 metres, got {buffer_m}"
        )
    if pred.crs is not None and truth.crs is not None and not pred.crs.equals(truth.crs):
        pred = pred.to_crs(truth.crs)
    P, T = _lines(pred, "predicted"), _lines(truth, "reference")
    lp, lt = P.length, T.length
    if lt == 0:
        raise ValidationError("the reference has no line length to score against")
    if lp > 0 and shapely.box(*P.bounds).distance(shapely.box(*T.bounds)) > max(100.0, 10.0 * buffer_m):
        # extents 100 m apart: a score of 0 would read as a bad extraction; these are two
        # places (or CRSs)
        raise ValidationError(
            f"the predicted lines (bounds {tuple(round(v) for v in P.bounds)}) and the reference "
            f"(bounds {tuple(round(v) for v in T.bounds)}) do not overlap, in {truth.crs.name if truth.crs else 'no CRS'}: "
            "lines of different places, or a wrong CRS?"
        )
    corr = _within_fraction(P, T, buffer_m) if lp > 0 else 0.0
    comp = _within_fraction(T, P, buffer_m) if lp > 0 else 0.0
    denom = comp + corr - comp * corr
    quality = comp * corr / denom if denom > 0 else 0.0
    apls = apls_like(P, T, snap_m=3 * buffer_m, spacing_m=apls_spacing_m) if lp > 0 else 0.0
    return RoadScores(float(comp), float(corr), float(quality), float(apls), buffer_m, float(lp), float(lt))


def _within_fraction(A: shapely.Geometry, B: shapely.Geometry, dist_m: float, step_m: float = 0.25) -> float:
    """Fraction of A's length within ``dist_m`` of B: A sampled every ``step_m`` (midpoints of
    equal pieces, so each sample stands for the same length), tested with an STR-tree. Exact to
    the sampling step, and unlike buffering B it stays fast on networks of thousands of lines."""
    parts = [g for g in shapely.get_parts(A) if g.length > 0]
    if not parts:
        return 0.0
    pts, weights = [], []
    for g in parts:
        n = max(int(np.ceil(g.length / step_m)), 1)
        d = (np.arange(n) + 0.5) * (g.length / n)
        pts.append(shapely.line_interpolate_point(g, d))
        weights.append(np.full(n, g.length / n))
    p = np.concatenate(pts)
    w = np.concatenate(weights)
    tree = shapely.STRtree(list(shapely.get_parts(B)))
    hit = np.zeros(p.size, dtype=bool)
    idx = tree.query(p, predicate="dwithin", distance=dist_m)
    hit[np.unique(idx[0])] = True
    return float(w[hit].sum() / w.sum())


def _graph(lines: shapely.Geometry) -> tuple[np.ndarray, csr_matrix]:
    """Nodes ``(N, 2)`` and a symmetric sparse length matrix of a noded line network."""
    if lines.is_empty:
        return np.empty((0, 2)), csr_matrix((0, 0))
    segs = [np.asarray(g.coords) for g in shapely.get_parts(shapely.node(lines))]
    a = np.vstack([c[:-1] for c in segs])
    b = np.vstack([c[1:] for c in segs])
    nodes, inv = np.unique(np.round(np.vstack([a, b]), 2), axis=0, return_inverse=True)
    ia, ib = inv[: len(a)], inv[len(a) :]
    length = np.hypot(*(b - a).T)
    keep = ia != ib
    m = coo_matrix((length[keep], (ia[keep], ib[keep])), shape=(len(nodes), len(nodes))).tocsr()
    return nodes, m.maximum(m.T)


def _path_score(
    A: shapely.Geometry,
    B: shapely.Geometry,
    snap_m: float,
    spacing_m: float,
    n_sources: int = 20,
    n_targets: int = 20,
) -> float:
    """1 − mean min(1, |L_A − L_B| / L_A) over sampled node pairs of A, snapped to B (missing: 1)."""
    na, GA = _graph(shapely.segmentize(A, spacing_m))
    nb, GB = _graph(shapely.segmentize(B, spacing_m))
    if len(na) < 2 or len(nb) < 2:
        return 0.0
    rng = np.random.default_rng(0)
    src = rng.choice(len(na), size=min(n_sources, len(na)), replace=False)
    DA = dijkstra(GA, indices=src)
    tree = shapely.STRtree(shapely.points(nb))

    def snap(idx: np.ndarray) -> np.ndarray:
        out = np.full(idx.size, -1)
        for k, i in enumerate(idx):
            hit = tree.query_nearest(shapely.Point(na[i]), max_distance=snap_m)
            out[k] = hit[0] if len(hit) else -1
        return out

    src_b = snap(src)
    ok_src = src_b >= 0
    DB = dijkstra(GB, indices=src_b[ok_src]) if ok_src.any() else np.empty((0, len(nb)))
    row_b = np.cumsum(ok_src) - 1
    costs = []
    for r in range(src.size):
        reach = np.nonzero(np.isfinite(DA[r]) & (DA[r] > 0))[0]
        if reach.size == 0:
            continue
        tgt = rng.choice(reach, size=min(n_targets, reach.size), replace=False)
        if not ok_src[r]:
            costs.extend([1.0] * tgt.size)
            continue
        tgt_b = snap(tgt)
        for t, tb in zip(tgt, tgt_b, strict=True):
            la = DA[r, t]
            lb = DB[row_b[r], tb] if tb >= 0 else np.inf
            costs.append(min(1.0, abs(la - lb) / la) if np.isfinite(lb) else 1.0)
    return 1.0 - float(np.mean(costs)) if costs else 0.0


def apls_like(
    pred: shapely.Geometry, truth: shapely.Geometry, *, snap_m: float = 6.0, spacing_m: float = 25.0
) -> float:
    """APLS-style score (after Van Etten et al., SpaceNet 3), simplified and documented here.

    Both networks are noded and densified with control nodes every ``spacing_m``. For random
    pairs of control nodes of one network, the shortest-path length is compared with the path
    between the nearest nodes (within ``snap_m``) of the other; a missing node or path costs 1,
    otherwise ``min(1, |ΔL| / L)``. The score is 1 − mean cost, averaged over both directions
    (truth → prediction penalises gaps, prediction → truth penalises spurious roads). Unlike
    the SpaceNet implementation there is no node-insertion step at junction projections and
    pairs are sampled (20 sources × 20 targets per direction, seeded), so values are comparable
    within this project.
    """
    return 0.5 * (_path_score(truth, pred, snap_m, spacing_m) + _path_score(pred, truth, snap_m, spacing_m))
