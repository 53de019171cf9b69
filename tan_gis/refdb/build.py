"""Builders of reference-DB layers (pure: GeoDataFrames and images in, schema layers out).

- :func:`layers_from_vectors` — roads, water, forest and building vectors (OSM, GEODATA, the
  simulated world, labelled centrelines) → the five schema layers and the optional buildings;
- :func:`tile_grid`, :func:`tile_layers` and :func:`merge_tiles` — the imagery builder's
  per-tile work (the extraction chain on one window, kept to the tile's core) and the merge
  across tile seams; the file side (windowed reads, process pool, cache) is in
  :mod:`tan_gis.refdb.build_io`;
- :func:`combine` — several sources into one set of layers with unique ids.

Every function takes and returns layers in one metric CRS; features keep their ``source`` and
``epoch``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from tan_gis._errors import CRSError, ValidationError
from tan_gis.frames.crs import as_crs
from tan_gis.refdb.schema import (
    BUILDINGS,
    COLUMNS,
    FEATURE_LAYERS,
    INTERSECTIONS,
    NO_INTERSECTION,
    PARCELS,
    RIDGE_LAYERS,
    ROAD_CENTRELINES,
    SHORELINES,
    VEGETATION_EDGES,
    WATER_BODIES,
)
from tan_gis.refdb.topology import (
    empty_layer,
    grid_north_offset_deg,
    line_parts,
    road_network,
    spline_centrelines,
)

__all__ = [
    "SIMPLIFY_M",
    "Layers",
    "Tile",
    "as_ridge",
    "combine",
    "conform",
    "layers_from_vectors",
    "merge_tiles",
    "ridge_as_layers",
    "simplify_layers",
    "tile_grid",
    "tile_layers",
]

#: Schema layer name → GeoDataFrame.
Layers = dict[str, gpd.GeoDataFrame]


def conform(name: str, gdf: gpd.GeoDataFrame) -> gpd.GeoDataFrame:
    """``gdf`` with exactly the columns of schema layer ``name``, in order and dtype.

    Missing columns are filled (empty text, NaN, or :data:`NO_INTERSECTION` for the
    intersection links); extra columns are dropped.
    """
    spec = COLUMNS[name]
    out: dict[str, Any] = {}
    for col, dtype in spec.columns:
        if col in gdf.columns:
            s = gdf[col]
            out[col] = s.fillna("").astype(str).astype(object) if dtype == "str" else s.astype(dtype)
        elif dtype == "str":
            out[col] = pd.Series([""] * len(gdf), index=gdf.index, dtype=object)
        elif col in ("start_intersection", "end_intersection"):
            out[col] = pd.Series(NO_INTERSECTION, index=gdf.index, dtype=dtype)
        elif dtype == "int64":
            out[col] = pd.Series(np.arange(len(gdf)), index=gdf.index, dtype=dtype)
        else:
            out[col] = pd.Series(np.nan, index=gdf.index, dtype=dtype)
    return gpd.GeoDataFrame(out, geometry=gdf.geometry.values, crs=gdf.crs).reset_index(drop=True)


def _polygons(gdf: gpd.GeoDataFrame | None, crs: Any) -> NDArray[Any]:
    if gdf is None or len(gdf) == 0:
        return np.empty(0, dtype=object)
    parts = shapely.get_parts(np.asarray(gdf.to_crs(crs).geometry.array, dtype=object))
    parts = parts[(shapely.get_type_id(parts) == 3) & ~shapely.is_empty(parts)]
    return shapely.make_valid(parts[shapely.area(parts) > 0])


def _boundaries(polys: NDArray[Any]) -> NDArray[Any]:
    return line_parts(shapely.line_merge(shapely.boundary(polys))) if len(polys) else polys


def _water_layer(polys: NDArray[Any], crs: Any, common: Mapping[str, Any]) -> gpd.GeoDataFrame:
    area, perim = shapely.area(polys), shapely.length(polys)
    gdf = gpd.GeoDataFrame(
        {
            "area_m2": area,
            "perimeter_m": perim,
            "compactness": 4 * np.pi * area / np.maximum(perim, 1e-9) ** 2,
            "class": "water",
            **common,
        },
        geometry=polys,
        crs=crs,
    )
    return conform(WATER_BODIES, gdf)


def _edge_layer(
    name: str, lines: NDArray[Any], crs: Any, klass: str, common: Mapping[str, Any]
) -> gpd.GeoDataFrame:
    gdf = gpd.GeoDataFrame(
        {"length_m": shapely.length(lines), "class": klass, **common}, geometry=lines, crs=crs
    )
    return conform(name, gdf)


def layers_from_vectors(
    *,
    crs: Any,
    source: str,
    epoch: str = "",
    roads: gpd.GeoDataFrame | None = None,
    water: gpd.GeoDataFrame | None = None,
    forest: gpd.GeoDataFrame | None = None,
    coastline: gpd.GeoDataFrame | None = None,
    buildings: gpd.GeoDataFrame | None = None,
    parcels: gpd.GeoDataFrame | None = None,
    class_column: str | None = "road_class",
    sigma_m: float = 2.0,
    confidence: float = 0.9,
    min_water_m2: float = 0.0,
) -> Layers:
    """The five schema layers from map vectors, and the optional ``buildings`` and ``parcels``.

    Parameters
    ----------
    crs : CRS-like
        The DB's projected CRS; inputs in any CRS are reprojected to it.
    source, epoch : str
        ``source`` and ``epoch`` of every feature.
    roads : GeoDataFrame, optional
        Road (multi)lines → ``intersections`` and ``road_centrelines``
        (:func:`tan_gis.refdb.topology.road_network`).
    water : GeoDataFrame, optional
        Water (multi)polygons → ``water_bodies`` and their boundaries as ``shorelines``.
    forest : GeoDataFrame, optional
        Forest / wood (multi)polygons → their boundaries as ``vegetation_edges``.
    coastline : GeoDataFrame, optional
        Coastline lines (OSM natural=coastline) → more ``shorelines``.
    buildings : GeoDataFrame, optional
        Building footprints ((multi)polygons; ``height_m`` or ``height`` in metres where known)
        → the optional :data:`~tan_gis.refdb.schema.BUILDINGS` layer, one polygon per part.
    parcels : GeoDataFrame, optional
        Land parcels (field (multi)polygons of a parcel register or cadastre) → the optional
        :data:`~tan_gis.refdb.schema.PARCELS` layer, one polygon per part.
    class_column : str or None
        Road class column of ``roads``.
    sigma_m, confidence : float
        Intersection position uncertainty (metres, 1 sigma) and confidence of every feature.
    min_water_m2 : float
        Smaller water polygons are dropped (square metres).

    Returns
    -------
    dict
        Layer name → GeoDataFrame in ``crs``, every layer of
        :data:`~tan_gis.refdb.schema.FEATURE_LAYERS` present (possibly empty), and
        ``buildings`` and ``parcels`` when they have a polygon.

    Raises
    ------
    CRSError
        ``crs`` is not projected, or an input has no CRS.
    """
    crs = as_crs(crs, name="reference DB CRS")
    if not crs.is_projected:
        raise CRSError(f"reference DB CRS: expected a projected (metric) CRS, got {crs.name}")
    given = (
        ("roads", roads),
        ("water", water),
        ("forest", forest),
        ("coastline", coastline),
        ("buildings", buildings),
        ("parcels", parcels),
    )
    for what, g in given:
        if g is not None and g.crs is None:
            raise CRSError(f"{source}: the {what} layer has no CRS; set one (e.g. ogr2ogr -a_srs)")
    common = {"source": source, "epoch": epoch, "confidence": float(confidence)}
    out: Layers = {}
    if roads is not None and len(roads):
        out[INTERSECTIONS], out[ROAD_CENTRELINES] = road_network(
            roads.to_crs(crs),
            source=source,
            epoch=epoch,
            sigma_m=sigma_m,
            confidence=confidence,
            class_column=class_column,
        )
    else:
        out[INTERSECTIONS], out[ROAD_CENTRELINES] = (
            empty_layer(INTERSECTIONS, crs),
            empty_layer(ROAD_CENTRELINES, crs),
        )
    wpolys = _polygons(water, crs)
    wpolys = wpolys[shapely.area(wpolys) >= min_water_m2] if len(wpolys) else wpolys
    wpolys = shapely.get_parts(wpolys)
    wpolys = wpolys[shapely.get_type_id(wpolys) == 3] if len(wpolys) else wpolys
    out[WATER_BODIES] = _water_layer(wpolys, crs, common)
    shore = _boundaries(wpolys)
    if coastline is not None and len(coastline):
        shore = np.concatenate([shore, line_parts(coastline.to_crs(crs).geometry)])
    out[SHORELINES] = _edge_layer(SHORELINES, shore, crs, "water", common)
    out[VEGETATION_EDGES] = _edge_layer(
        VEGETATION_EDGES, _boundaries(_polygons(forest, crs)), crs, "vegetation", common
    )
    result = {name: conform(name, out[name]) for name in FEATURE_LAYERS}
    if buildings is not None and len(buildings):
        b = _building_layer(buildings, crs, common)
        if len(b):
            result[BUILDINGS] = b
    if parcels is not None and len(parcels):
        polys = _valid_polygons(parcels, crs)[0]
        if len(polys):
            result[PARCELS] = conform(
                PARCELS,
                gpd.GeoDataFrame(
                    {"class": "parcel", **common}, index=range(len(polys)), geometry=polys, crs=crs
                ),
            )
    return result


def _valid_polygons(gdf: gpd.GeoDataFrame, crs: Any) -> tuple[np.ndarray, np.ndarray]:
    """One valid, non-empty polygon per part of each (multi)polygon of ``gdf`` (in ``crs``), and
    the row of ``gdf`` each came from."""
    geoms = np.asarray(gdf.to_crs(crs).geometry.array, dtype=object)
    parts, index = shapely.get_parts(geoms, return_index=True)
    # make_valid may return a collection (a bow-tie ring): its polygons
    polys, sub = shapely.get_parts(shapely.make_valid(parts), return_index=True)
    keep = (shapely.get_type_id(polys) == 3) & ~shapely.is_empty(polys) & (shapely.area(polys) > 0)
    return polys[keep], index[sub][keep]


def _building_layer(buildings: gpd.GeoDataFrame, crs: Any, common: Mapping[str, Any]) -> gpd.GeoDataFrame:
    """The :data:`~tan_gis.refdb.schema.BUILDINGS` layer: one valid polygon per part of each
    footprint, ``height_m`` from the ``height_m`` or ``height`` column (OSM's ``height`` tag is
    text such as ``"12"`` or ``"12 m"``: its leading number), NaN where there is none."""
    col = next((c for c in ("height_m", "height") if c in buildings.columns), None)
    height = (
        pd.to_numeric(buildings[col].astype(str).str.extract(r"^\s*([0-9.]+)", expand=False), errors="coerce")
        if col is not None
        else pd.Series(np.nan, index=buildings.index)
    )
    polys, rows = _valid_polygons(buildings, crs)  # each part with its footprint's height
    h = height.to_numpy(dtype=float)[rows]
    gdf = gpd.GeoDataFrame({"height_m": h, "class": "building", **common}, geometry=polys, crs=crs)
    return conform(BUILDINGS, gdf)


def ridge_as_layers(layers: Mapping[str, gpd.GeoDataFrame], crs: Any) -> Layers | None:
    """The ridge layers of ``layers`` (:data:`~tan_gis.refdb.schema.RIDGE_LAYERS`) as a full set
    of feature layers under the names they mirror (``intersections``, ``road_centrelines``; the
    others empty), so the feature layers' tile merging, combining and simplification apply to
    them unchanged; None when ``layers`` has none."""
    if not any(r in layers for r in RIDGE_LAYERS):
        return None
    out = {n: empty_layer(n, crs) for n in FEATURE_LAYERS}
    for r, base in RIDGE_LAYERS.items():
        if r in layers:
            out[base] = layers[r].set_crs(crs, allow_override=True)
    return out


def as_ridge(layers: Mapping[str, gpd.GeoDataFrame]) -> Layers:
    """The inverse of :func:`ridge_as_layers`: the mirrored feature layers of ``layers`` under
    the ridge names."""
    return {r: layers[base] for r, base in RIDGE_LAYERS.items()}


def combine(sources: Sequence[Mapping[str, gpd.GeoDataFrame]], crs: Any) -> Layers:
    """Concatenate the layers of several sources, renumbering ids so they stay unique.

    ``intersection_id`` and ``centreline_id`` are renumbered 0..N-1 over the whole DB and the
    centrelines' ``start_intersection`` / ``end_intersection`` follow their own source's
    intersections. No cross-source de-duplication is done: each feature keeps its source and
    epoch, and a consumer selects by them.
    """
    out: Layers = {}
    for name in (*FEATURE_LAYERS, BUILDINGS, PARCELS):
        frames = [conform(name, s[name].to_crs(crs)) for s in sources if name in s and len(s[name])]
        if name in (BUILDINGS, PARCELS) and not frames:
            continue  # optional: only when a source has it
        out[name] = conform(name, pd.concat(frames, ignore_index=True)) if frames else empty_layer(name, crs)
        out[name] = out[name].set_crs(crs, allow_override=True)
    offset = 0
    remap: list[dict[int, int]] = []
    for s in sources:
        ids = s[INTERSECTIONS]["intersection_id"].to_numpy() if INTERSECTIONS in s else np.empty(0, int)
        remap.append({int(i): offset + k for k, i in enumerate(ids)})
        offset += len(ids)
    out[INTERSECTIONS]["intersection_id"] = np.arange(len(out[INTERSECTIONS]), dtype=np.int64)
    new_start: list[int] = []
    new_end: list[int] = []
    for s, m in zip(sources, remap, strict=True):
        if ROAD_CENTRELINES not in s or not len(s[ROAD_CENTRELINES]):
            continue
        for col, acc in (("start_intersection", new_start), ("end_intersection", new_end)):
            acc.extend(m.get(int(v), NO_INTERSECTION) for v in s[ROAD_CENTRELINES][col])
    cl = out[ROAD_CENTRELINES]
    cl["centreline_id"] = np.arange(len(cl), dtype=np.int64)
    cl["start_intersection"] = np.asarray(new_start, dtype=np.int64)
    cl["end_intersection"] = np.asarray(new_end, dtype=np.int64)
    return out


# ------------------------------------------------------------------ imagery: tiles and seams
@dataclass(frozen=True)
class Tile:
    """One window of a mosaic: the pixels read (core plus overlap) and the core it owns.

    Attributes
    ----------
    index : (int, int)
        (column, row) of the tile in the grid.
    col0, row0, width, height : int
        The window read, pixels of the (metric) mosaic grid; (col0, row0) its top-left corner.
    core : (float, float, float, float)
        ``(xmin, ymin, xmax, ymax)`` of the core, CRS metres: the tiles' cores partition the
        mosaic, and a feature belongs to the tile whose core holds it.
    """

    index: tuple[int, int]
    col0: int
    row0: int
    width: int
    height: int
    core: tuple[float, float, float, float]


def tile_grid(width: int, height: int, transform: Any, *, tile_size_m: float, overlap_m: float) -> list[Tile]:
    """Cut a north-up raster grid into tiles of ``tile_size_m`` cores with ``overlap_m`` margins.

    Parameters
    ----------
    width, height : int
        Raster size, pixels.
    transform : affine.Affine
        Pixel-corner geotransform, north-up (no rotation), metres.
    tile_size_m, overlap_m : float
        Core size and the margin read around it on every side, metres.

    Returns
    -------
    list of Tile
        Row-major; edge tiles are smaller. The outer cores reach the raster edge.
    """
    if tile_size_m <= 0 or overlap_m < 0:
        raise ValidationError(
            f"tile_size_m must be > 0 and overlap_m >= 0, got {tile_size_m} and {overlap_m}"
        )
    if transform.b != 0 or transform.d != 0:
        raise ValidationError(
            f"imagery builder: the raster grid must be north-up, got transform {tuple(transform)}"
        )
    gsd = abs(transform.a)
    step = max(int(round(tile_size_m / gsd)), 16)
    pad = int(np.ceil(overlap_m / gsd))
    tiles = []
    for j, r in enumerate(range(0, height, step)):
        for i, c in enumerate(range(0, width, step)):
            c1, r1 = min(c + step, width), min(r + step, height)
            x0, y0 = transform @ (c, r)
            x1, y1 = transform @ (c1, r1)
            cc0, rr0 = max(c - pad, 0), max(r - pad, 0)
            cc1, rr1 = min(c1 + pad, width), min(r1 + pad, height)
            tiles.append(
                Tile(
                    (i, j),
                    cc0,
                    rr0,
                    cc1 - cc0,
                    rr1 - rr0,
                    (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)),
                )
            )
    return tiles


def _grid_to_true(crs: Any, gdf: gpd.GeoDataFrame) -> gpd.GeoDataFrame:
    """Intersections of the image chain (grid azimuths) with azimuths from true North."""
    if not len(gdf):
        return gdf
    xy = shapely.get_coordinates(gdf.geometry.values)
    off = grid_north_offset_deg(crs, xy[:, 0], xy[:, 1])
    az = [
        sorted(round((a - o) % 360.0, 2) % 360.0 for a in json.loads(s))
        for s, o in zip(gdf["branch_azimuths_deg"], off, strict=True)
    ]
    gdf = gdf.copy()
    gdf["branch_azimuths_deg"] = [json.dumps(a) for a in az]
    return gdf


def tile_layers(features: Mapping[str, gpd.GeoDataFrame], tile: Tile) -> Layers:
    """Keep a tile's features to its core (the per-tile half of the seam merge).

    Intersections are kept when they lie in the core (half-open: ``xmin <= x < xmax``,
    ``ymin <= y < ymax``, so a point on a seam belongs to one tile only); lines and polygons are
    clipped to the core (their pieces are joined again by :func:`merge_tiles`). Branch azimuths
    become true-North azimuths.

    Parameters
    ----------
    features : mapping
        The image chain's layers for the tile's window
        (:attr:`tan_gis.features.extract.FeatureSet.layers`), metric CRS.
    tile : Tile
        The tile.
    """
    xmin, ymin, xmax, ymax = tile.core
    box = shapely.box(*tile.core)
    out: Layers = {}
    crs = features[INTERSECTIONS].crs
    pts = features[INTERSECTIONS]
    if len(pts):
        xy = shapely.get_coordinates(pts.geometry.values)
        inside = (xy[:, 0] >= xmin) & (xy[:, 0] < xmax) & (xy[:, 1] >= ymin) & (xy[:, 1] < ymax)
        pts = pts[inside]
    out[INTERSECTIONS] = conform(INTERSECTIONS, _grid_to_true(crs, pts))
    for name in (ROAD_CENTRELINES, SHORELINES, VEGETATION_EDGES, WATER_BODIES):
        gdf = features[name]
        if len(gdf):
            clipped = shapely.intersection(np.asarray(gdf.geometry.array, dtype=object), box)
            gdf = gdf.set_geometry(gpd.GeoSeries(clipped, index=gdf.index, crs=crs))
            gdf = gdf[~gdf.geometry.is_empty].explode(index_parts=False)
            keep = 3 if name == WATER_BODIES else 1
            gdf = gdf[shapely.get_type_id(np.asarray(gdf.geometry.array, dtype=object)) == keep]
        out[name] = conform(name, gdf)
    return out


def _join_lines(lines: NDArray[Any], seams: shapely.Geometry, tol_m: float) -> NDArray[Any]:
    """Join line pieces whose ends meet on a seam within ``tol_m``, then merge them.

    Ends closer than ``tol_m`` to a seam are paired with the nearest other such end within
    ``tol_m`` (each end once), both moved to their midpoint, and ``shapely.line_merge`` joins
    the pieces.
    """
    if len(lines) < 2 or seams.is_empty:
        return lines
    coords = [shapely.get_coordinates(g) for g in lines]
    ends = np.array([[c[0], c[-1]] for c in coords]).reshape(-1, 2)
    on_seam = shapely.distance(shapely.points(ends), seams) <= tol_m
    idx = np.flatnonzero(on_seam)
    if len(idx) >= 2:
        tree = cKDTree(ends[idx])
        pairs = sorted(
            tree.query_pairs(tol_m, output_type="ndarray").tolist(),
            key=lambda p: np.hypot(*(ends[idx[p[0]]] - ends[idx[p[1]]])),
        )
        used: set[int] = set()
        for a, b in pairs:
            ea, eb = int(idx[a]), int(idx[b])
            if ea in used or eb in used or ea // 2 == eb // 2:
                continue
            used.update((ea, eb))
            mid = 0.5 * (ends[ea] + ends[eb])
            for e in (ea, eb):
                coords[e // 2][0 if e % 2 == 0 else -1] = mid
    merged = shapely.line_merge(shapely.MultiLineString([c for c in coords if len(c) >= 2]))
    return line_parts(np.array([merged], dtype=object))


def merge_tiles(
    tiles: Sequence[Mapping[str, gpd.GeoDataFrame]],
    cores: Sequence[tuple[float, float, float, float]],
    crs: Any,
    *,
    tol_m: float = 3.0,
    link_m: float = 5.0,
    dedupe_m: float = 1.0,
) -> Layers:
    """Merge per-tile layers (:func:`tile_layers`) of one mosaic across the tile seams.

    Intersections are concatenated. The cores are disjoint, but two tiles see a junction near
    their seam from different windows and may place it a few decimetres apart, on both sides
    of the seam: intersections of different tiles closer than ``dedupe_m`` are one, and the one
    with the smaller ``sigma_m`` is kept. Centreline
    pieces meeting on a seam within ``tol_m`` are joined and the joined lines refitted with the
    centreline spline; their ends link to the nearest intersection within ``link_m``.
    Shoreline and vegetation-edge pieces are joined the same way; water polygons clipped by
    a seam are dissolved again.

    Parameters
    ----------
    tiles : sequence of mapping
        Per-tile layers, all in ``crs``.
    cores : sequence of (xmin, ymin, xmax, ymax)
        The tiles' cores (metres), to find the seams.
    crs : CRS-like
        Their CRS.
    tol_m, link_m : float
        Seam join tolerance and the intersection link distance, metres.
    dedupe_m : float
        Distance (metres) under which intersections of two tiles are the same junction.
    """
    for k, v in {"tol_m": tol_m, "link_m": link_m, "dedupe_m": dedupe_m}.items():
        if not (np.isfinite(v) and v >= 0):
            raise ValidationError(f"merge_tiles: {k} must be finite metres ≥ 0, got {v}")
    boxes = shapely.box(*np.asarray(cores, dtype=float).T) if len(cores) else np.empty(0, dtype=object)
    outer = shapely.union_all(boxes).boundary if len(boxes) else shapely.GeometryCollection()
    seams = (
        shapely.difference(shapely.union_all(shapely.boundary(boxes)), outer.buffer(1e-6))
        if len(boxes)
        else outer
    )
    parts = [dict(t) for t in tiles]
    out: Layers = {}
    for name in FEATURE_LAYERS:
        frames = [p[name] for p in parts if len(p[name])]
        out[name] = pd.concat(frames, ignore_index=True) if frames else empty_layer(name, crs)
        out[name] = gpd.GeoDataFrame(out[name], geometry="geometry", crs=crs)
    inter = _dedupe_seam_intersections(
        out[INTERSECTIONS], np.repeat(np.arange(len(parts)), [len(p[INTERSECTIONS]) for p in parts]), dedupe_m
    )
    inter["intersection_id"] = np.arange(len(inter), dtype=np.int64)
    out[INTERSECTIONS] = conform(INTERSECTIONS, inter)
    # centrelines: join, refit, link
    cl = out[ROAD_CENTRELINES]
    if len(cl):
        meta = cl.iloc[0]
        joined = _join_lines(np.asarray(cl.geometry.array, dtype=object), seams, tol_m)
        splines, nodes_json, cmean, cmax = spline_centrelines(joined)
        start = shapely.get_coordinates(shapely.get_point(np.asarray(splines, dtype=object), 0))
        end = shapely.get_coordinates(shapely.get_point(np.asarray(splines, dtype=object), -1))
        ids = _nearest_ids(out[INTERSECTIONS], np.vstack([start, end]), link_m)
        n = len(splines)
        cl = gpd.GeoDataFrame(
            {
                "centreline_id": np.arange(n, dtype=np.int64),
                "start_intersection": ids[:n],
                "end_intersection": ids[n:],
                "length_m": shapely.length(np.asarray(splines, dtype=object)),
                "curvature_mean": cmean,
                "curvature_max": cmax,
                "spline_nodes": nodes_json,
                "road_class": "",
                "class": "road",
                "source": meta["source"],
                "epoch": meta["epoch"],
                "confidence": float(cl["confidence"].mean()),
            },
            geometry=splines,
            crs=crs,
        )
    out[ROAD_CENTRELINES] = conform(ROAD_CENTRELINES, cl)
    for name, klass in ((SHORELINES, "water"), (VEGETATION_EDGES, "vegetation")):
        g = out[name]
        if len(g):
            joined = _join_lines(np.asarray(g.geometry.array, dtype=object), seams, tol_m)
            meta = g.iloc[0]
            g = _edge_layer(
                name,
                joined,
                crs,
                klass,
                {
                    "source": meta["source"],
                    "epoch": meta["epoch"],
                    "confidence": float(g["confidence"].mean()),
                },
            )
        out[name] = conform(name, g)
    w = out[WATER_BODIES]
    if len(w):
        meta = w.iloc[0]
        polys = shapely.get_parts(
            shapely.union_all(shapely.buffer(np.asarray(w.geometry.array, dtype=object), 1e-6))
        )
        polys = polys[shapely.get_type_id(polys) == 3]
        w = _water_layer(
            polys,
            crs,
            {"source": meta["source"], "epoch": meta["epoch"], "confidence": float(w["confidence"].mean())},
        )
    out[WATER_BODIES] = conform(WATER_BODIES, w)
    return out


def _dedupe_seam_intersections(
    inter: gpd.GeoDataFrame, tile_of: NDArray[np.int64], dedupe_m: float
) -> gpd.GeoDataFrame:
    """``inter`` without the copies of a junction that another tile also kept: of each pair of
    different tiles' intersections closer than ``dedupe_m`` metres, the larger ``sigma_m`` goes
    (the first on a tie). ``tile_of`` is the tile index of each row."""
    if len(inter) < 2 or dedupe_m <= 0:
        return inter.reset_index(drop=True)
    xy = shapely.get_coordinates(np.asarray(inter.geometry.array, dtype=object))
    pairs = cKDTree(xy).query_pairs(dedupe_m, output_type="ndarray")
    pairs = pairs[tile_of[pairs[:, 0]] != tile_of[pairs[:, 1]]]
    if not len(pairs):
        return inter.reset_index(drop=True)
    sigma = inter["sigma_m"].to_numpy(dtype=float)
    i, j = pairs[:, 0], pairs[:, 1]  # i < j
    drop = np.where(sigma[j] < sigma[i], i, j)
    keep = np.ones(len(inter), dtype=bool)
    keep[drop] = False
    return inter[keep].reset_index(drop=True)


def _nearest_ids(inter: gpd.GeoDataFrame, xy: NDArray[np.float64], max_m: float) -> NDArray[np.int64]:
    """``intersection_id`` of the nearest intersection within ``max_m`` of each point, else -1."""
    if not len(inter) or not len(xy):
        return np.full(len(xy), NO_INTERSECTION, dtype=np.int64)
    tree = cKDTree(shapely.get_coordinates(inter.geometry.values))
    d, k = tree.query(xy, distance_upper_bound=max_m)
    ids = inter["intersection_id"].to_numpy()
    return np.where(np.isfinite(d), ids[np.minimum(k, len(ids) - 1)], NO_INTERSECTION).astype(np.int64)


#: Geometry simplification before writing (metres, Douglas-Peucker with topology kept): line
#: samples of the splines are ~1 m apart, and a straight road needs two. Registration samples
#: the DB lines itself, so only vertices that change the geometry by less than this are dropped.
SIMPLIFY_M: dict[str, float] = {
    ROAD_CENTRELINES: 0.05,
    SHORELINES: 0.25,
    VEGETATION_EDGES: 0.5,
    WATER_BODIES: 0.25,
}


def simplify_layers(
    layers: Mapping[str, gpd.GeoDataFrame], tolerances: Mapping[str, float] | None = None
) -> Layers:
    """Copies of the layers with line and polygon geometries simplified by ``tolerances``
    (metres per layer; default :data:`SIMPLIFY_M`); other layers unchanged."""
    tol = SIMPLIFY_M if tolerances is None else tolerances
    out: Layers = {}
    for name, gdf in layers.items():
        t = tol.get(name, 0.0)
        if t > 0 and len(gdf):
            gdf = gdf.copy()
            gdf["geometry"] = shapely.simplify(
                np.asarray(gdf.geometry.array, dtype=object), t, preserve_topology=True
            )
        out[name] = gdf
    return out
