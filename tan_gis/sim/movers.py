"""Movers: vehicles driving along a road network, with truth positions over time."""

from __future__ import annotations

import math

import cv2
import geopandas as gpd
import networkx as nx
import numpy as np
import pandas as pd
import shapely
from affine import Affine
from numpy.typing import NDArray
from shapely.geometry import LineString

from tan_gis._errors import ValidationError

__all__ = ["MOVER_COLUMNS", "draw_movers", "movers_at", "road_graph", "simulate_movers"]

#: Columns of a movers truth table (positions in the roads' projected CRS, metres).
MOVER_COLUMNS = ("time_s", "mover_id", "x", "y", "heading_deg", "speed_mps")

VEHICLE_LENGTH_M = 4.6
VEHICLE_WIDTH_M = 1.9
_COLOURS = np.array(
    [(230, 230, 228), (30, 30, 34), (170, 20, 24), (40, 70, 150), (160, 160, 166), (200, 170, 40)],
    dtype=np.float64,
)


def road_graph(roads: gpd.GeoDataFrame) -> nx.Graph:
    """Node a road layer at its crossings and build an undirected graph.

    Nodes are (x, y) tuples rounded to 1 cm; edges carry ``geometry`` (LineString oriented
    from the smaller to the larger node), ``length_m`` and ``speed_mps``.
    """
    if len(roads) == 0:
        raise ValidationError("the road layer is empty: movers need roads")
    speeds = roads["speed_mps"].to_numpy() if "speed_mps" in roads else np.full(len(roads), 10.0)
    noded = shapely.node(shapely.multilinestrings(list(roads.geometry.values)))
    parts = list(shapely.get_parts(noded))
    tree = shapely.STRtree(list(roads.geometry.values))
    G = nx.Graph()
    for seg in parts:
        coords = np.round(np.asarray(seg.coords), 2)
        a, b = tuple(coords[0]), tuple(coords[-1])
        if a == b:
            continue
        mid = seg.interpolate(0.5, normalized=True)
        owner = tree.query_nearest(mid)[0]
        if a > b:
            a, b, coords = b, a, coords[::-1]
        G.add_edge(
            a, b, geometry=LineString(coords), length_m=float(seg.length), speed_mps=float(speeds[owner])
        )
    return G


def simulate_movers(
    roads: gpd.GeoDataFrame,
    *,
    n_movers: int = 40,
    duration_s: float = 120.0,
    dt_s: float = 1.0,
    stop_probability: float = 0.3,
    seed: int = 0,
) -> pd.DataFrame:
    """Drive ``n_movers`` vehicles on the road network and sample their truth positions.

    Each vehicle starts at a random point of the network, drives a random walk of roads (no
    U-turns unless at a dead end) at its road's speed (±15 %), and at junctions of three or more
    branches stops with ``stop_probability`` for 2–6 s.

    Returns
    -------
    DataFrame
        One row per mover and time step, columns :data:`MOVER_COLUMNS`; x, y in the roads' CRS.
    """
    if n_movers < 0 or duration_s <= 0 or dt_s <= 0:
        raise ValidationError(
            f"need n_movers ≥ 0, duration_s > 0, dt_s > 0; got {n_movers}, {duration_s}, {dt_s}"
        )
    rng = np.random.default_rng(seed)
    G = road_graph(roads)
    nodes = list(G.nodes)
    times = np.arange(0.0, duration_s + 1e-9, dt_s)
    frames = []
    for mover in range(n_movers):
        u = nodes[int(rng.integers(len(nodes)))]
        if G.degree(u) == 0:
            continue
        prev = None
        coords: list[NDArray[np.float64]] = []
        t_at: list[float] = []  # time at each vertex of the route polyline
        t = -rng.uniform(0, 20.0)  # start mid-route: some vehicles are already moving at t = 0
        vfactor = rng.uniform(0.85, 1.15)
        while t < duration_s:
            nbrs = [v for v in G.neighbors(u) if v != prev] or list(G.neighbors(u))
            v = nbrs[int(rng.integers(len(nbrs)))]
            e = G.edges[u, v]
            xy = np.asarray(e["geometry"].coords)
            if tuple(np.round(xy[0], 2)) != u:
                xy = xy[::-1]
            seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
            speed = e["speed_mps"] * vfactor
            tt = t + np.concatenate([[0.0], np.cumsum(seg)]) / speed
            if coords:
                xy, tt = xy[1:], tt[1:]
            coords.append(xy)
            t_at.extend(tt.tolist())
            t = t_at[-1]
            if G.degree(v) >= 3 and rng.random() < stop_probability:
                t += rng.uniform(2.0, 6.0)
                coords.append(xy[-1:])
                t_at.append(t)
            prev, u = u, v
        path = np.vstack(coords)
        ta = np.asarray(t_at)
        keep = np.concatenate([[True], np.diff(ta) > 0])
        path, ta = path[keep], ta[keep]
        x = np.interp(times, ta, path[:, 0])
        y = np.interp(times, ta, path[:, 1])
        ahead = np.minimum(times + 0.5, ta[-1])
        dx = np.interp(ahead, ta, path[:, 0]) - np.interp(np.maximum(ahead - 1.0, ta[0]), ta, path[:, 0])
        dy = np.interp(ahead, ta, path[:, 1]) - np.interp(np.maximum(ahead - 1.0, ta[0]), ta, path[:, 1])
        speed = np.hypot(dx, dy)
        heading = np.degrees(np.arctan2(dx, dy)) % 360.0
        # While stopped keep the last heading instead of an arbitrary one.
        moving = speed > 0.05
        if moving.any():
            idx = np.maximum.accumulate(np.where(moving, np.arange(times.size), 0))
            heading = heading[idx]
        frames.append(
            pd.DataFrame(
                {
                    "time_s": times,
                    "mover_id": mover,
                    "x": x,
                    "y": y,
                    "heading_deg": heading,
                    "speed_mps": speed,
                }
            )
        )
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=float) for c in MOVER_COLUMNS})
    return pd.concat(frames, ignore_index=True)[list(MOVER_COLUMNS)]


def movers_at(truth: pd.DataFrame, time_s: float) -> pd.DataFrame:
    """Positions of every mover at ``time_s`` (linear interpolation between samples)."""
    out = []
    for mover_id, g in truth.groupby("mover_id", sort=True):
        t = g.time_s.to_numpy()
        if time_s < t[0] or time_s > t[-1]:
            continue
        h = np.radians(g.heading_deg.to_numpy())
        out.append(
            {
                "mover_id": mover_id,
                "x": float(np.interp(time_s, t, g.x.to_numpy())),
                "y": float(np.interp(time_s, t, g.y.to_numpy())),
                "heading_deg": float(
                    np.degrees(np.arctan2(np.interp(time_s, t, np.sin(h)), np.interp(time_s, t, np.cos(h))))
                    % 360
                ),
            }
        )
    return pd.DataFrame(out, columns=["mover_id", "x", "y", "heading_deg"])


def draw_movers(image: NDArray[np.uint8], transform: Affine, movers: pd.DataFrame) -> NDArray[np.uint8]:
    """Draw vehicles (4.6 × 1.9 m, oriented, colour by id, with a shadow) into a georeferenced image.

    ``image`` is ``(rows, cols, 3)`` uint8 with geotransform ``transform`` (pixel corners);
    ``movers`` has x, y (same CRS) and heading_deg (from North). A copy is returned.
    """
    out = image.copy()
    if len(movers) == 0:
        return out
    gsd = abs(transform.a)
    inv = ~transform
    shift = 16  # sub-pixel precision for cv2.fillPoly
    for r in movers.itertuples():
        h = math.radians(r.heading_deg)
        fwd = np.array([math.sin(h), math.cos(h)])
        right = np.array([math.cos(h), -math.sin(h)])
        for offset, colour in (((0.6, -0.6), None), ((0.0, 0.0), _COLOURS[int(r.mover_id) % len(_COLOURS)])):
            c = np.array([r.x + offset[0], r.y + offset[1]])
            corners = np.array(
                [
                    c + s * VEHICLE_LENGTH_M / 2 * fwd + t * VEHICLE_WIDTH_M / 2 * right
                    for s, t in ((1, 1), (1, -1), (-1, -1), (-1, 1))
                ]
            )
            cols, rows = inv @ (corners[:, 0], corners[:, 1])
            pts = np.round(np.column_stack([cols - 0.5, rows - 0.5]) * (1 << shift)).astype(np.int32)
            if colour is None:  # shadow: darken what is under it
                mask = np.zeros(out.shape[:2], dtype=np.uint8)
                cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_AA, shift=shift)
                out[mask > 0] = (out[mask > 0] * 0.55).astype(np.uint8)
            else:
                cv2.fillPoly(out, [pts], tuple(float(v) for v in colour), lineType=cv2.LINE_AA, shift=shift)
    del gsd
    return out
