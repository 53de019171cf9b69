"""Road topology from vector lines: intersections with branch azimuths, merged centrelines.

Pure functions over GeoDataFrames in a metric (projected) CRS. Ways meet where they share a
vertex, as OSM ways share nodes (and as the simulated world's roads and the SpaceNet labels
do): lines that cross without a shared vertex (bridges, tunnels) do not make an intersection.

The node graph is built with numpy (vertex keys by ``np.unique``, degrees by ``np.bincount``)
and the merge of ways between intersections with ``scipy.sparse.csgraph`` plus
``shapely.line_merge``, all vectorised: osmnx would give the same topology from OSM XML but not
from an arbitrary line layer, and networkx walks node by node in Python.
"""

from __future__ import annotations

import json
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from tan_gis._errors import CRSError
from tan_gis.features.roads import centreline_spline
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.refdb.schema import COLUMNS, INTERSECTIONS, NO_INTERSECTION, ROAD_CENTRELINES

__all__ = [
    "branch_angles",
    "empty_layer",
    "grid_north_offset_deg",
    "line_parts",
    "road_network",
    "spline_centrelines",
]


def empty_layer(name: str, crs: Any) -> gpd.GeoDataFrame:
    """An empty GeoDataFrame with the columns and dtypes of schema layer ``name``."""
    spec = COLUMNS[name]
    data = {c: pd.Series([], dtype="object" if t == "str" else t) for c, t in spec.columns}
    return gpd.GeoDataFrame(data, geometry=gpd.GeoSeries([], crs=crs), crs=crs)


def grid_north_offset_deg(crs: Any, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Grid azimuth of true North at projected points, degrees (the meridian convergence).

    A direction with grid azimuth ``a_grid`` (clockwise from the CRS's +y axis) has true azimuth
    ``a_grid - offset``. Computed numerically by projecting a point 1e-4° north of each point,
    so it holds for any projected CRS; in UTM it is 0 on the central meridian and reaches ~1-3°
    at the zone edges.

    Parameters
    ----------
    crs : CRS-like
        A projected CRS.
    x, y : (N,) ndarray of float
        Eastings and northings in ``crs``, metres.

    Returns
    -------
    (N,) ndarray of float
        Degrees in (-180, 180].
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    lat, lon = from_projected(x, y, crs)
    xn, yn = to_projected(np.minimum(lat + 1e-4, 90.0), lon, crs)
    return np.degrees(np.arctan2(xn - x, yn - y))


def branch_angles(azimuths_deg: list[float]) -> list[float]:
    """Angles between consecutive sorted azimuths, degrees (sum 360 for two or more)."""
    az = sorted(azimuths_deg)
    return [float((az[(i + 1) % len(az)] - a) % 360.0) for i, a in enumerate(az)]


def line_parts(geoms: gpd.GeoSeries | NDArray[Any]) -> NDArray[Any]:
    """Non-empty LineString parts (two or more distinct vertices) of (multi)line geometries."""
    arr = np.asarray(geoms, dtype=object)
    if len(arr) == 0:
        return np.empty(0, dtype=object)
    parts = shapely.get_parts(arr[~shapely.is_missing(arr)])
    parts = parts[shapely.get_type_id(parts) == 1]
    return parts[~shapely.is_empty(parts) & (shapely.length(parts) > 0)]


def spline_centrelines(
    lines: NDArray[Any], *, densify_m: float = 2.0, smooth_m: float = 0.1
) -> tuple[list[shapely.LineString], list[str], NDArray[np.float64], NDArray[np.float64]]:
    """Fit the image chain's centreline spline to each polyline (metric CRS).

    The polylines are densified to ``densify_m`` first, so sparse vector vertices and dense
    skeleton paths give splines of the same node placement. Map vectors are the reference, so
    the fit may leave them by only ``smooth_m`` RMS (the image chain's pixel paths use 1 m):
    registration aligns frames to these lines, and a smoothed-away bend is a registration error.

    Returns
    -------
    geometries, spline_nodes_json, curvature_mean, curvature_max
        The spline sampled every ~1 m as LineStrings, the JSON node lists ([[x, y], ...],
        metres), and mean / max |curvature| (1/m), one per input line.
    """
    geoms, nodes_json, cmean, cmax = [], [], [], []
    for line in shapely.segmentize(np.asarray(lines, dtype=object), densify_m):
        samples, nodes, curv = centreline_spline(shapely.get_coordinates(line), smooth_m=smooth_m)
        if len(samples) < 2:  # a degenerate fit: keep the input polyline
            samples = shapely.get_coordinates(line)
            nodes = samples[[0, -1]]
        geoms.append(shapely.LineString(samples))
        nodes_json.append(json.dumps(np.round(nodes, 3).tolist()))
        cmean.append(float(np.mean(np.abs(curv))) if len(curv) else 0.0)
        cmax.append(float(np.max(np.abs(curv))) if len(curv) else 0.0)
    return geoms, nodes_json, np.asarray(cmean), np.asarray(cmax)


def road_network(
    roads: gpd.GeoDataFrame,
    *,
    source: str,
    epoch: str = "",
    sigma_m: float = 2.0,
    confidence: float = 0.9,
    class_column: str | None = "road_class",
    snap_m: float = 0.01,
    branch_m: float = 10.0,
    first_id: int = 0,
) -> tuple[gpd.GeoDataFrame, gpd.GeoDataFrame]:
    """Intersections and merged centrelines of a road line layer.

    Vertices closer than ``snap_m`` (a grid snap) are one node. A node's degree counts each
    way through it twice and each way ending at it once; degree ≥ 3 is an intersection. Ways
    are cut at intersections, and pieces that meet end to end at a degree-2 node are merged,
    so every centreline runs from an intersection or a dead end to the next.

    Parameters
    ----------
    roads : GeoDataFrame
        (Multi)LineStrings in a projected CRS (metres).
    source, epoch : str
        Written to the ``source`` and ``epoch`` columns.
    sigma_m : float
        Position uncertainty given to every intersection (metres, 1 sigma).
    confidence : float
        ``confidence`` column of both layers, in [0, 1].
    class_column : str or None
        Column of ``roads`` with the road class (kept as ``road_class``; a merged centreline
        takes the class of its longest piece). Missing column or None: empty class.
    snap_m : float
        Grid snap of vertices before matching them, metres.
    branch_m : float
        A branch's azimuth is that of the chord from the intersection to the point this far
        along the branch (or its far end when shorter), metres.
    first_id : int
        ``intersection_id`` and ``centreline_id`` of the first feature (to keep ids unique
        when several sources are combined).

    Returns
    -------
    intersections, road_centrelines : GeoDataFrame
        The schema layers (:data:`tan_gis.refdb.schema.COLUMNS`), in ``roads.crs``. Branch
        azimuths are degrees clockwise from true North (grid azimuths corrected by
        :func:`grid_north_offset_deg`).

    Raises
    ------
    CRSError
        ``roads`` has no CRS or a geographic one.

    Examples
    --------
    A T-junction: three ways ending at one shared vertex.

    >>> import geopandas as gpd
    >>> from shapely import LineString
    >>> roads = gpd.GeoDataFrame(geometry=[LineString([(0, 0), (100, 0)]),
    ...     LineString([(100, 0), (200, 0)]), LineString([(100, 0), (100, 100)])], crs=32633)
    >>> inter, lines = road_network(roads, source="test")
    >>> int(inter.n_branches.iloc[0]), len(lines)
    (3, 3)
    """
    crs = roads.crs
    if crs is None or not crs.is_projected:
        raise CRSError(
            f"road lines of {source!r}: expected a projected (metric) CRS, got {crs.name if crs else None}"
        )
    klass = (
        roads[class_column].astype("object").where(roads[class_column].notna(), "").astype(str).to_numpy()
        if class_column and class_column in roads.columns
        else np.full(len(roads), "", dtype=object)
    )
    geoms = np.asarray(roads.geometry.array, dtype=object)
    parts, part_of = shapely.get_parts(geoms, return_index=True)
    is_line = (shapely.get_type_id(parts) == 1) & ~shapely.is_empty(parts)
    parts, part_class = parts[is_line], klass[part_of[is_line]]
    coords, way = shapely.get_coordinates(parts, return_index=True)
    if len(coords) == 0:
        return empty_layer(INTERSECTIONS, crs), empty_layer(ROAD_CENTRELINES, crs)
    keys = np.round(coords / snap_m).astype(np.int64)
    _, vid = np.unique(keys, axis=0, return_inverse=True)
    vid = vid.ravel()
    # drop repeated consecutive vertices of a way (they would make zero-length segments)
    keep = np.ones(len(vid), dtype=bool)
    keep[1:] = ~((vid[1:] == vid[:-1]) & (way[1:] == way[:-1]))
    coords, way, vid = coords[keep], way[keep], vid[keep]
    first = np.ones(len(way), dtype=bool)
    first[1:] = way[1:] != way[:-1]
    last = np.ones(len(way), dtype=bool)
    last[:-1] = way[1:] != way[:-1]
    single = first & last  # a way reduced to one vertex
    coords, way, vid, first, last = (a[~single] for a in (coords, way, vid, first, last))
    degree = np.bincount(vid, weights=np.where(first | last, 1, 2)).astype(int)
    # cut each way at its interior intersection vertices: that vertex ends one piece and starts the next
    cut = ~first & ~last & (degree[vid] >= 3)
    rep = 1 + cut.astype(int)
    c2, w2, v2 = np.repeat(coords, rep, axis=0), np.repeat(way, rep), np.repeat(vid, rep)
    start = np.repeat(first, rep)
    second_copy = np.zeros(len(c2), dtype=bool)
    second_copy[np.cumsum(rep)[cut] - 1] = True
    start |= second_copy
    piece = np.cumsum(start) - 1
    pieces = shapely.linestrings(c2, indices=piece)
    starts = np.flatnonzero(start)
    ends = np.append(starts[1:] - 1, len(c2) - 1)
    p_from, p_to = v2[starts], v2[ends]
    p_class = part_class[w2[starts]]
    p_len = shapely.length(pieces)
    n_pieces = len(pieces)

    # merge pieces meeting end to end at degree-2 nodes (union-find through connected components)
    end_vid = np.concatenate([p_from, p_to])
    end_piece = np.concatenate([np.arange(n_pieces), np.arange(n_pieces)])
    order = np.argsort(end_vid, kind="stable")
    ev, ep = end_vid[order], end_piece[order]
    pair = (ev[1:] == ev[:-1]) & (degree[ev[1:]] == 2)
    adj = coo_matrix((np.ones(int(pair.sum())), (ep[:-1][pair], ep[1:][pair])), shape=(n_pieces, n_pieces))
    _, chain = connected_components(adj, directed=False)
    by_chain = np.argsort(chain, kind="stable")
    merged = shapely.line_merge(shapely.multilinestrings(pieces[by_chain], indices=chain[by_chain]))
    chain_class = (
        pd.DataFrame({"chain": chain, "len": p_len, "cls": p_class})
        .sort_values("len", ascending=False)
        .drop_duplicates("chain")
        .set_index("chain")
        .sort_index()["cls"]
        .to_numpy()
    )

    # intersections: degree >= 3 vertices; one branch per piece end there
    junction_vids = np.unique(end_vid[degree[end_vid] >= 3])
    jid = np.full(len(degree), NO_INTERSECTION, dtype=np.int64)
    jid[junction_vids] = first_id + np.arange(len(junction_vids))
    at_j = degree[end_vid] >= 3
    b_piece, b_vid = end_piece[at_j], end_vid[at_j]
    b_from_start = np.arange(2 * n_pieces)[at_j] < n_pieces
    d = np.minimum(branch_m, p_len[b_piece])
    far = shapely.line_interpolate_point(pieces[b_piece], np.where(b_from_start, d, p_len[b_piece] - d))
    near = shapely.line_interpolate_point(pieces[b_piece], np.where(b_from_start, 0.0, p_len[b_piece]))
    fxy, nxy = shapely.get_coordinates(far), shapely.get_coordinates(near)
    grid_az = np.degrees(np.arctan2(fxy[:, 0] - nxy[:, 0], fxy[:, 1] - nxy[:, 1]))
    true_az = (grid_az - grid_north_offset_deg(crs, nxy[:, 0], nxy[:, 1])) % 360.0
    jpos = pd.DataFrame({"vid": b_vid, "x": nxy[:, 0], "y": nxy[:, 1]}).groupby("vid")[["x", "y"]].first()
    az_lists = pd.Series(np.round(true_az, 2) % 360.0).groupby(b_vid).agg(lambda s: sorted(s.tolist()))
    jpos = jpos.loc[junction_vids]
    az_lists = az_lists.loc[junction_vids]
    inter = gpd.GeoDataFrame(
        {
            "intersection_id": jid[junction_vids],
            "n_branches": [len(a) for a in az_lists],
            "branch_azimuths_deg": [json.dumps(a) for a in az_lists],
            "branch_angles_deg": [json.dumps([round(x, 2) for x in branch_angles(a)]) for a in az_lists],
            "sigma_m": float(sigma_m),
            "class": "road",
            "source": source,
            "epoch": epoch,
            "confidence": float(confidence),
        },
        geometry=shapely.points(jpos[["x", "y"]].to_numpy()),
        crs=crs,
    )

    # centrelines: the merged chains, spline-fitted; ends mapped to intersections
    lines, line_chain = shapely.get_parts(merged, return_index=True)
    ok = (shapely.get_type_id(lines) == 1) & ~shapely.is_empty(lines) & (shapely.length(lines) > 0)
    lines, line_chain = lines[ok], line_chain[ok]
    end_keys = np.round(
        np.vstack(
            [
                shapely.get_coordinates(shapely.get_point(lines, 0)),
                shapely.get_coordinates(shapely.get_point(lines, -1)),
            ]
        )
        / snap_m
    ).astype(np.int64)
    vkeys = np.unique(keys, axis=0)
    pos = np.searchsorted(_rowkey(vkeys), _rowkey(end_keys))
    pos = np.clip(pos, 0, len(vkeys) - 1)
    found = _rowkey(vkeys)[pos] == _rowkey(end_keys)
    end_j = np.where(found, jid[pos], NO_INTERSECTION)
    splines, nodes_json, cmean, cmax = spline_centrelines(lines)
    n = len(lines)
    cl = gpd.GeoDataFrame(
        {
            "centreline_id": first_id + np.arange(n, dtype=np.int64),
            "start_intersection": end_j[:n],
            "end_intersection": end_j[n:],
            "length_m": shapely.length(np.asarray(splines, dtype=object)) if n else np.empty(0),
            "curvature_mean": cmean,
            "curvature_max": cmax,
            "spline_nodes": nodes_json,
            "road_class": chain_class[line_chain] if n else np.empty(0, dtype=object),
            "class": "road",
            "source": source,
            "epoch": epoch,
            "confidence": float(confidence),
        },
        geometry=splines,
        crs=crs,
    )
    return inter, cl


def _rowkey(keys: NDArray[np.int64]) -> NDArray[Any]:
    """Rows of an (N, 2) int64 array as one sortable structured value each."""
    k = np.ascontiguousarray(keys)
    return k.view([("x", np.int64), ("y", np.int64)]).ravel()
