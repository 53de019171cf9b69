"""Road-extraction metrics: completeness, correctness, quality (Wiedemann) and APLS-style.

All lengths in metres; both line sets must share one metric CRS.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import geopandas as gpd
import networkx as nx
import numpy as np
import shapely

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
    if buffer_m <= 0:
        raise ValidationError(f"buffer_m must be > 0, got {buffer_m}")
    if pred.crs is not None and truth.crs is not None and not pred.crs.equals(truth.crs):
        pred = pred.to_crs(truth.crs)
    P, T = _lines(pred, "predicted"), _lines(truth, "reference")
    lp, lt = P.length, T.length
    if lt == 0:
        raise ValidationError("the reference has no line length to score against")
    corr = P.intersection(T.buffer(buffer_m)).length / lp if lp > 0 else 0.0
    comp = T.intersection(P.buffer(buffer_m)).length / lt
    denom = comp + corr - comp * corr
    quality = comp * corr / denom if denom > 0 else 0.0
    apls = apls_like(P, T, snap_m=3 * buffer_m, spacing_m=apls_spacing_m) if lp > 0 else 0.0
    return RoadScores(float(comp), float(corr), float(quality), float(apls), buffer_m, float(lp), float(lt))


def _graph(lines: shapely.Geometry) -> nx.Graph:
    noded = shapely.node(lines) if not lines.is_empty else lines
    G = nx.Graph()
    for seg in shapely.get_parts(noded):
        c = np.asarray(seg.coords)
        for a, b in itertools.pairwise(c):
            G.add_edge(tuple(np.round(a, 2)), tuple(np.round(b, 2)), length=float(np.hypot(*(b - a))))
    return G


def _path_score(
    A: shapely.Geometry, B: shapely.Geometry, snap_m: float, spacing_m: float, max_pairs: int = 400
) -> float:
    """1 − mean min(1, |L_A − L_B| / L_A) over node pairs of A, snapped to B (missing path: 1)."""
    dens_a = shapely.segmentize(A, spacing_m)
    GA, GB = _graph(dens_a), _graph(shapely.segmentize(B, spacing_m))
    if GA.number_of_nodes() < 2 or GB.number_of_nodes() < 2:
        return 0.0
    na = np.array(list(GA.nodes))
    nb = np.array(list(GB.nodes))
    tree = shapely.STRtree(shapely.points(nb))
    rng = np.random.default_rng(0)
    pairs = rng.choice(len(na), size=(min(max_pairs, len(na) * (len(na) - 1) // 2), 2))
    costs = []
    for i, j in pairs:
        if i == j:
            continue
        a, b = tuple(na[i]), tuple(na[j])
        try:
            la = nx.shortest_path_length(GA, a, b, weight="length")
        except nx.NetworkXNoPath:
            continue
        if la <= 0:
            continue
        ia = tree.query_nearest(shapely.Point(a), max_distance=snap_m)
        ib = tree.query_nearest(shapely.Point(b), max_distance=snap_m)
        if len(ia) == 0 or len(ib) == 0:
            costs.append(1.0)
            continue
        try:
            lb = nx.shortest_path_length(GB, tuple(nb[ia[0]]), tuple(nb[ib[0]]), weight="length")
            costs.append(min(1.0, abs(la - lb) / la))
        except nx.NetworkXNoPath:
            costs.append(1.0)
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
    pairs are sampled (400 per direction, seeded), so values are comparable within this project.
    """
    return 0.5 * (_path_score(truth, pred, snap_m, spacing_m) + _path_score(pred, truth, snap_m, spacing_m))
