"""The extraction chain: a georeferenced image → semantic features (pure, per image/tile).

classification (memberships) → adaptive thresholds → morphology in metres → road-like
components → skeleton graph → revised junctions → intersections and centreline splines; water
bodies with their shorelines; vegetation edges. The same chain serves the reference DB (tiles of
a mosaic) and onboard frames.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

import cv2
import geopandas as gpd
import numpy as np
import shapely
from affine import Affine
from numpy.typing import NDArray
from rasterio.features import shapes
from shapely.geometry import Point
from skimage.morphology import skeletonize

from tan_gis.features.roads import centreline_splines, intersections_from_graph, road_graph_from_mask
from tan_gis.features.skeleton import SkeletonGraph
from tan_gis.imagery.classify import (
    BARE,
    CLASSES,
    ROAD,
    URBAN,
    VEGETATION,
    WATER,
    Classification,
    classify_unsupervised,
)
from tan_gis.imagery.discriminate import discriminate_road_components
from tan_gis.imagery.model import work_image
from tan_gis.imagery.morphology import (
    Context,
    RoadMaskParams,
    _filter_components,
    _union,
    adaptive_threshold,
    binary_morphology,
    components_with_stats,
    content_context,
    directional_opening,
    disk,
    linear_support_with_seeds,
    soft_keep,
)
from tan_gis.imagery.raster import GeoImage
from tan_gis.imagery.ridge_mask import keep_wide_components, width_tested_ridge
from tan_gis.progress import ProgressCallback, report

__all__ = ["LAYERS", "FeatureSet", "extract_features", "road_mask"]

#: Output layer names (the reference DB uses the same).
LAYERS = ("intersections", "road_centrelines", "water_bodies", "shorelines", "vegetation_edges")


@dataclass(frozen=True, eq=False)
class FeatureSet:
    """Features of one image, as GeoDataFrames in the image's metric CRS.

    ``road_mask`` and ``classification`` are on the pixels of ``image``, the image the chain
    worked on (the input, or its copy at the working resolution).
    """

    layers: dict[str, gpd.GeoDataFrame]
    image: GeoImage
    road_mask: NDArray[np.bool_]
    context: Context
    classification: Classification
    info: dict[str, object] = field(default_factory=dict)


def road_mask(
    image: GeoImage,
    cls: Classification,
    context: Context | None = None,
    *,
    params: RoadMaskParams | None = None,
) -> tuple[NDArray[np.bool_], Context]:
    """Binary road mask: adaptive threshold of the road membership, closing, linear support
    (with hysteresis in urban scenes), directional opening and component shape filtering, with
    parameters chosen by the scene context (or ``params``, e.g. for an ablation).

    Returns the ``(rows, cols)`` bool mask on ``image``'s pixels and the scene context."""
    mask, ctx, _ = _road_mask(image, cls, context, params)
    return mask, ctx


def _road_mask(
    image: GeoImage,
    cls: Classification,
    context: Context | None = None,
    params: RoadMaskParams | None = None,
) -> tuple[NDArray[np.bool_], Context, NDArray[np.bool_]]:
    """:func:`road_mask` and the mask's skeleton."""
    ctx = context or content_context(_class_fractions(cls))
    p = params or RoadMaskParams.for_context(ctx)
    mu = np.asarray(
        cv2.GaussianBlur(cls.memberships[..., ROAD], (0, 0), max(0.5 / image.gsd_m, 0.5)), dtype=np.float32
    )
    binary = (mu > adaptive_threshold(mu, image.valid)) & image.valid
    binary = binary_morphology(binary.view(np.uint8), cv2.MORPH_CLOSE, disk(p.close_m, image.gsd_m)).astype(
        bool
    )
    grow = p.support_min_along - p.support_grow_slack if p.support_grow_slack > 0 else None
    binary, strong = linear_support_with_seeds(
        binary,
        image.gsd_m,
        length_m=p.support_length_m,
        width_m=p.support_width_m,
        min_along=p.support_min_along,
        max_across=p.support_max_across,
        cell_m=max(p.support_cell_m, p.support_cell_px * image.gsd_m),
        grow_min_along=grow,
    )
    binary = binary_morphology(binary.view(np.uint8), cv2.MORPH_CLOSE, disk(2.0, image.gsd_m)).astype(bool)
    binary = directional_opening(binary, p.line_m, image.gsd_m)
    mask, skeleton, comps = _filter_components(binary, image.gsd_m, p)
    if grow is not None and mask.any() and comps is not None:
        # hysteresis, second half: a component must hold min_area_m2 of fully supported road
        # (the weak growth continues roads; alone it would also make roads of garden paths).
        # The kept mask's components are the filter's kept ones: their labels are reused.
        n = comps.stats.shape[0]
        strong_px = np.bincount(comps.labels[strong & mask], minlength=n)
        if p.component_margin > 0:
            # soft: surely seeded components, and those near the margin next to one
            cand = np.zeros(n, dtype=bool)
            cand[comps.kept] = True
            score = np.log(np.maximum(strong_px * image.gsd_m**2, 1e-12) / p.min_area_m2)
            near_px = int(round(p.component_near_m / image.gsd_m))
            ok = soft_keep(comps.labels, comps.stats, score, p.component_margin, near_px, cand)
            seeded = np.flatnonzero(ok)
        else:
            seeded = comps.kept[strong_px[comps.kept] * image.gsd_m**2 >= p.min_area_m2]
        if seeded.size < comps.kept.size:
            mask = _union(comps, seeded, mask.shape)
            skeleton &= mask
    return mask, ctx, skeleton


def _class_fractions(cls: Classification) -> dict[str, float]:
    """``Classification.fraction`` of every class (fraction of the valid pixels labelled so),
    from one 8-bit comparison per class (a tenth of the cost of the masked means)."""
    counts = [np.count_nonzero(cls.labels == k) for k in range(len(CLASSES))]
    n = sum(counts)
    return {name: counts[k] / n if n else 0.0 for k, name in enumerate(CLASSES)}


def _polygons(
    mask: NDArray[np.bool_], image: GeoImage, min_area_m2: float, simplify_px: float = 1.0
) -> list[shapely.Polygon]:
    """Polygons of the 8-connected regions of ``mask`` (outlines on the pixel edges, holes
    kept), simplified by ``simplify_px`` pixels, at least ``min_area_m2``.

    The regions are traced by ``cv2.findContours`` (outer rings and holes, ``RETR_CCOMP``) and
    each ring simplified by ``cv2.approxPolyDP`` (Douglas–Peucker) in pixel coordinates. The
    rings pass through the centres of the boundary pixels, so the polygons are then grown by
    half a pixel (mitred: square corners stay square) onto the pixel edges, where
    :func:`_polygons_exact` (rasterio's tracing, then shapely's topology-preserving
    simplification) puts them; ring building, growth and the map transform are vectorised
    shapely calls. Measured on the 1024 × 768 benchmark crop (1 m): water 39 → 5 ms and
    vegetation 44 → 6 ms CPU, the same polygons, outlines 0.2–0.3 px from the exact ones on
    average (symmetric difference / length; at most 2 px, the two tolerances), areas within
    2 % and perimeters 2–6 % shorter (less of the pixel staircase is kept); checked in
    ``tests/features/test_outlines.py``. A region or hole too thin to keep a ring of three
    vertices is dropped: the chain's masks are opened first (:func:`_clean`), which removes
    such slivers anyway.
    """
    if not mask.any():
        return []
    contours, hierarchy = cv2.findContours(mask.view(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
    if hierarchy is None:
        return []
    parent = hierarchy[0][:, 3]
    simple = [
        c.reshape(-1, 2) if len(c) < 4 else cv2.approxPolyDP(c, simplify_px, True).reshape(-1, 2)
        for c in contours
    ]
    ok = np.array([len(s) >= 3 for s in simple])
    holes: dict[int, list[int]] = {}
    for i in np.flatnonzero(ok & (parent >= 0)):
        holes.setdefault(int(parent[i]), []).append(int(i))
    rings: list[NDArray[np.int32]] = []
    poly_of_ring: list[int] = []
    for k, i in enumerate(np.flatnonzero(ok & (parent < 0))):
        for j in (int(i), *holes.get(int(i), ())):
            rings.append(simple[j])
            poly_of_ring.append(k)
    if not rings:
        return []
    coords = np.concatenate(rings).astype(np.float64)
    ring_id = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    polys = shapely.polygons(shapely.linearrings(coords, indices=ring_id), indices=np.asarray(poly_of_ring))
    polys = shapely.get_parts(shapely.buffer(polys, 0.5, join_style="mitre"))
    t = image.transform

    def to_map(cr: NDArray[np.float64]) -> NDArray[np.float64]:
        # pixel (col, row) of a pixel's centre → map (x, y); the affine is of pixel corners
        c, r = cr[:, 0] + 0.5, cr[:, 1] + 0.5
        return np.column_stack([t.a * c + t.b * r + t.c, t.d * c + t.e * r + t.f])

    polys = shapely.transform(polys, to_map)
    return [g for g in polys[shapely.area(polys) >= min_area_m2]]


def _polygons_exact(
    mask: NDArray[np.bool_], image: GeoImage, min_area_m2: float, simplify_px: float = 1.0
) -> list[shapely.Polygon]:
    """:func:`_polygons` exactly on the pixel edges: rasterio's tracing (pixel-edge outlines,
    holes kept), then shapely's topology-preserving simplification (``simplify_px`` pixels).
    Kept for the image border, whose invalid regions are not opened first.

    Only regions that could reach ``min_area_m2`` after simplification are simplified: a
    simplified polygon stays within the tolerance ``tol`` of the original, so its area is at
    most ``A + P·tol + π tol²`` (A, P: the traced polygon's area and perimeter). Tracing scans
    the whole raster even when nothing is kept, so on a sparse mask the regions are first
    bounded by their pixel counts (``P ≤ 4·count`` pixel edges) and only the candidates'
    bounding box is traced. The rings are built into polygons in one vectorised shapely call.
    """
    tol = simplify_px * image.gsd_m
    slack = np.pi * tol**2
    if not mask.any():
        return []
    transform = image.transform
    sub = mask
    if np.count_nonzero(mask) / mask.size < 0.05:  # mask.mean() without a float64 copy
        _, lab, stats = components_with_stats(mask)
        area = stats[:, cv2.CC_STAT_AREA] * image.gsd_m**2
        could = area + 4.0 * area / image.gsd_m * tol + slack >= min_area_m2
        could[0] = False
        if not could.any():
            return []
        if not could[1:].all():
            keep = could[lab]
            rows, cols = np.nonzero(keep.any(axis=1))[0], np.nonzero(keep.any(axis=0))[0]
            r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
            sub = keep[r0:r1, c0:c1]
            transform = transform @ Affine.translation(c0, r0)
    rings: list[NDArray[np.float64]] = []
    poly_of_ring: list[int] = []
    for geom, val in shapes(sub.astype(np.uint8), mask=sub, transform=transform, connectivity=8):
        if val != 1:
            continue
        k = poly_of_ring[-1] + 1 if poly_of_ring else 0
        for ring in geom["coordinates"]:
            rings.append(np.asarray(ring, dtype=float))
            poly_of_ring.append(k)
    return _simplified_polygons(rings, poly_of_ring, tol, min_area_m2)


def _simplified_polygons(
    rings: list[NDArray[np.float64]], poly_of_ring: list[int], tol: float, min_area_m2: float
) -> list[shapely.Polygon]:
    """:func:`_polygons_exact`'s polygons from traced ``rings`` (map coordinates, each closed;
    ``poly_of_ring``: the polygon of each, its shell first): those that could reach
    ``min_area_m2``, simplified by ``tol`` metres (topology kept), of at least that area."""
    if not rings:
        return []
    slack = np.pi * tol**2
    coords = np.concatenate(rings)
    ring_id = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    polys = shapely.polygons(shapely.linearrings(coords, indices=ring_id), indices=np.asarray(poly_of_ring))
    polys = polys[shapely.area(polys) + shapely.length(polys) * tol + slack >= min_area_m2]
    simple = shapely.simplify(polys, tol, preserve_topology=True)
    return [g for g in simple[shapely.area(simple) >= min_area_m2]]


def _span_rings(valid: NDArray[np.bool_], transform: Affine) -> list[NDArray[np.float64]] | None:
    """The rings rasterio's tracing (:func:`_polygons_exact`) gives the invalid pixels of the
    common rectified frame, built from the valid pixels' row spans; None when it is not that
    case (then trace).

    The case: the image's outer ring of pixels is invalid and the valid pixels are one run per
    row, on consecutive rows, each run overlapping the next by a column or more. The invalid
    pixels are then one 8-connected region whose shell is the image's box and whose one hole
    is the valid area's pixel-edge outline. GDAL (under rasterio) writes the shell from (0, 0)
    down first, the hole from the top-left corner of the first valid pixel in raster order,
    rightwards, with a vertex at every change of direction only, and maps pixel corners by the
    geotransform as ``c + col·a + row·b`` (north-up transforms only here). Hand-written: the
    tracing scans every pixel (a 0.3 m frame, ~2.6 Mpx: ~50 ms), the spans cost ~2 ms; on
    77 rectified frames the 56 of this case gave the same coordinates bit for bit, and
    ``tests/features/test_image_border.py`` checks it against the tracing on random masks.
    """
    if transform.b != 0.0 or transform.d != 0.0:
        return None
    rows, cols = valid.shape
    if valid[0].any() or valid[-1].any() or valid[:, 0].any() or valid[:, -1].any():
        return None
    count = np.count_nonzero(valid, axis=1)
    used = np.flatnonzero(count)
    if used.size == 0 or used.size != used[-1] - used[0] + 1:
        return None
    r0, r1 = int(used[0]), int(used[-1])
    v = valid[r0 : r1 + 1]
    start = np.argmax(v, axis=1)
    end = cols - np.argmax(v[:, ::-1], axis=1)  # one past each run's last pixel
    if np.any(end - start != count[r0 : r1 + 1]):
        return None  # a row with two runs
    if np.any(np.maximum(start[1:], start[:-1]) >= np.minimum(end[1:], end[:-1])):
        return None  # consecutive runs that touch at a corner only, or not at all
    # right side downwards: at each row boundary where the run's end moves, two vertices
    k = np.flatnonzero(end[1:] != end[:-1]) + 1
    right = np.empty((2 * k.size, 2))
    right[0::2, 0], right[1::2, 0] = end[k - 1], end[k]
    right[:, 1] = np.repeat(r0 + k, 2)
    # left side upwards, likewise where the run's start moves
    k = (np.flatnonzero(start[1:] != start[:-1]) + 1)[::-1]
    left = np.empty((2 * k.size, 2))
    left[0::2, 0], left[1::2, 0] = start[k], start[k - 1]
    left[:, 1] = np.repeat(r0 + k, 2)
    first = [[start[0], r0], [end[0], r0]]
    bottom = [[end[-1], r1 + 1], [start[-1], r1 + 1]]
    hole = np.vstack([first, right, bottom, left, first[:1]]).astype(np.float64)
    shell = np.array([[0, 0], [0, rows], [cols, rows], [cols, 0], [0, 0]], dtype=np.float64)
    t = transform
    return [
        np.column_stack([t.c + p[:, 0] * t.a + p[:, 1] * t.b, t.f + p[:, 0] * t.d + p[:, 1] * t.e])
        for p in (shell, hole)
    ]


def _invalid_polygons(image: GeoImage) -> list[shapely.Polygon]:
    """``_polygons_exact(~image.valid, image, 0.0)``: from the valid pixels' row spans in the
    common case of a rectified frame (:func:`_span_rings`), else traced."""
    rings = _span_rings(image.valid, image.transform)
    if rings is None:
        return _polygons_exact(~image.valid, image, 0.0)
    return _simplified_polygons(rings, [0, 0], 1.0 * image.gsd_m, 0.0)


def _clean(mask: NDArray[np.bool_], gsd_m: float, radius_m: float) -> NDArray[np.bool_]:
    """Opening then closing by a disk of ``radius_m`` (an empty mask stays empty).

    Computed on the mask's bounding box grown by twice the disk's radius only: the result is
    zero beyond the box grown by one radius, and every pixel there reads pixels of the grown
    box only, so the same pixels (a sparse water mask at 0.3 m: ~9 → ~2 ms CPU)."""
    if not mask.any():
        return mask
    k = disk(radius_m, gsd_m)
    rows, cols = mask.shape
    x, y, bw, bh = cv2.boundingRect(mask.view(np.uint8))
    r = 2 * (k.shape[0] // 2)
    y0, y1, x0, x1 = max(y - r, 0), min(y + bh + r, rows), max(x - r, 0), min(x + bw + r, cols)
    roi = np.ascontiguousarray(mask[y0:y1, x0:x1]).view(np.uint8)
    m = binary_morphology(binary_morphology(roi, cv2.MORPH_OPEN, k), cv2.MORPH_CLOSE, k)
    if (y0, y1, x0, x1) == (0, rows, 0, cols):
        return m.astype(bool)
    out = np.zeros(mask.shape, dtype=bool)
    out[y0:y1, x0:x1] = m > 0
    return out


def _outline_lines(
    polygons: list[shapely.Polygon], border: shapely.Geometry, min_length_m: float
) -> NDArray[np.object_]:
    """The polygons' boundaries off the image border, as single lines longer than
    ``min_length_m`` (in polygon order), from one vectorised difference and merge."""
    if not polygons:
        return np.empty(0, dtype=object)
    # the pieces merged where they meet (a ring's start vertex would otherwise split the
    # piece running through it in two)
    parts = shapely.get_parts(
        shapely.line_merge(shapely.difference(shapely.boundary(np.asarray(polygons, dtype=object)), border))
    )
    return np.asarray(parts[shapely.length(parts) > min_length_m], dtype=object)


def _image_border(image: GeoImage) -> shapely.Geometry:
    """The edge of the valid image area (boundaries along it are not real feature edges)."""
    rows, cols = image.shape
    x0, y0 = image.transform @ (0, 0)
    x1, y1 = image.transform @ (cols, rows)
    frame = shapely.box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1)).boundary
    invalid = _invalid_polygons(image) if not image.valid.all() else []
    return shapely.union_all([frame, *[p.boundary for p in invalid]]).buffer(1.5 * image.gsd_m)


_CENTRELINE_COLUMNS = [
    "start_node",
    "end_node",
    "length_m",
    "curvature_mean",
    "curvature_max",
    "spline_nodes",
    "class",
    "source",
    "epoch",
    "confidence",
    "geometry",
]


def _centrelines(sg: SkeletonGraph, image: GeoImage, common: dict[str, str]) -> gpd.GeoDataFrame:
    """The ``road_centrelines`` layer: a B-spline per graph edge (map metres). The pixel paths
    are mapped in one call, the splines' elementwise steps run over all edges at once
    (:func:`~tan_gis.features.roads.centreline_splines`) and the lines are built in one
    vectorised shapely call; the spline fits stay one per edge (FITPACK's smoothing fit
    chooses its own knots per curve)."""
    edges = [(int(u), int(v), d["path"]) for u, v, d in sg.graph.edges(data=True)]
    if not edges:
        return gpd.GeoDataFrame(columns=_CENTRELINE_COLUMNS, geometry="geometry", crs=image.crs)
    allp = np.concatenate([p for *_, p in edges])
    x, y = image.pixel_to_xy(allp[:, 0], allp[:, 1])
    xy = np.split(np.column_stack([x, y]), np.cumsum([len(p) for *_, p in edges])[:-1])
    start, end, curvs, node_sets, samples = [], [], [], [], []
    for (u, v, _), (s, nodes, curv) in zip(edges, centreline_splines(xy), strict=True):
        if len(s) < 2:
            continue
        start.append(u)
        end.append(v)
        curvs.append(curv)
        node_sets.append(nodes)
        samples.append(s)
    if not samples:
        return gpd.GeoDataFrame(columns=_CENTRELINE_COLUMNS, geometry="geometry", crs=image.crs)
    # per-line attributes over all lines at once (a few µs of numpy and json overhead per
    # line otherwise): |curvature|'s mean as np.mean sums it (np.add.reduce of the line's
    # values, divided by their count) and its maximum by one reduceat; the node lists
    # rounded in one call and written by one json.dumps, then cut into the lines' lists
    # (numbers only, so "], [" separates the points): the same strings as a json.dumps per line
    a = np.abs(np.concatenate(curvs))
    cb = np.concatenate([[0], np.cumsum([len(c) for c in curvs])]).tolist()
    cm = [float(np.add.reduce(a[cb[i] : cb[i + 1]]) / (cb[i + 1] - cb[i])) for i in range(len(curvs))]
    cx = np.maximum.reduceat(a, cb[:-1]).tolist()
    nb = np.concatenate([[0], np.cumsum([len(n) for n in node_sets])]).tolist()
    points = json.dumps(np.round(np.concatenate(node_sets), 3).tolist())[2:-2].split("], [")
    nodes_json = ["[[" + "], [".join(points[nb[i] : nb[i + 1]]) + "]]" for i in range(len(node_sets))]
    lines = shapely.linestrings(
        np.concatenate(samples), indices=np.repeat(np.arange(len(samples)), [len(s) for s in samples])
    )
    return gpd.GeoDataFrame(
        {
            "start_node": start,
            "end_node": end,
            "length_m": shapely.length(lines),
            "curvature_mean": cm,
            "curvature_max": cx,
            "spline_nodes": nodes_json,
            "class": "road",
            **common,
            "confidence": 0.7,
        },
        geometry=lines,
        crs=image.crs,
    )[_CENTRELINE_COLUMNS]


def extract_features(
    image: GeoImage,
    *,
    classification: Classification | None = None,
    source: str = "imagery",
    epoch: str = "",
    seed: int = 0,
    work_gsd_m: float | None = None,
    discriminate: bool = True,
    context: Context | None = None,
    ridge_road: bool = False,
    progress: ProgressCallback | None = None,
) -> FeatureSet:
    """Run the whole chain on one image.

    Parameters
    ----------
    image : GeoImage
        In a metric CRS (or none, for image + mask experiments).
    classification : Classification, optional
        Per-pixel class memberships of ``image`` (e.g. from a supervised model); by default the
        unsupervised classifier runs.
    source, epoch : str
        Copied into every feature's ``source`` and ``epoch`` columns.
    seed : int
        Seed of the unsupervised classifier.
    work_gsd_m : float, optional
        Images finer than this (metres/pixel) are area-averaged to it first (default
        :data:`tan_gis.settings.extract_work_gsd_m`); ``FeatureSet.image`` is the image worked on.
        Ignored when ``classification`` is given (it is tied to the input's pixels).
    discriminate : bool
        In urban scenes, hand ambiguous road-mask components whose fine-scale texture fits a
        rival class to it (:func:`tan_gis.imagery.discriminate.discriminate_road_components`;
        on by default: SpaceNet Vegas over FCM seeds 0–4 min 0.20 → 0.30, no measured loss;
        rural scenes are left alone, where it lost, see ``docs/extraction.md``).
    context : Context, optional
        Scene context that chooses the road-mask parameters (e.g. a reference-DB tile's, for
        a frame classified with that tile's model); by default decided from this image's class
        fractions (:func:`~tan_gis.imagery.morphology.content_context`).
    ridge_road : bool
        On grey images, add the wide components of a road mask made from a width-tested dark
        ridge (:mod:`tan_gis.imagery.ridge_mask`) to the road mask before the graph (opt-in:
        SpaceNet Vegas quality over FCM seeds 0–4 0.566 / 0.296 / 0.520 / 0.541 / 0.510 →
        0.593 / 0.536 / 0.589 / 0.601 / 0.576, but steep in its strength threshold; see
        ``docs/extraction.md``). Colour images are left alone.

    Returns
    -------
    FeatureSet
        Layers (all in ``image.crs``): ``intersections`` (Point: ``n_branches``,
        ``branch_azimuths_deg`` and ``branch_angles_deg`` as JSON lists, ``sigma_m``),
        ``road_centrelines`` (LineString: ``length_m``, ``curvature_mean``, ``curvature_max``,
        ``spline_nodes`` JSON, ``start_node``, ``end_node``), ``water_bodies`` (Polygon:
        ``area_m2``, ``perimeter_m``, ``compactness``), ``shorelines`` and
        ``vegetation_edges`` (LineString). Every layer has ``class``, ``source``, ``epoch`` and
        ``confidence``. ``info["timings_s"]`` and ``info["cpu_s"]`` give each stage's wall
        clock and CPU time (seconds).
    """
    t0 = time.perf_counter(), time.process_time()
    if classification is None:  # the working grid, and a grey image stored as RGB made grey
        image = work_image(image, work_gsd_m)
    report(progress, "extract", 0.0, "classifying")
    cls = classification or classify_unsupervised(image, seed=seed)
    t_cls = time.perf_counter(), time.process_time()
    report(progress, "extract", 0.3, "road mask")
    fractions = _class_fractions(cls)
    mask, ctx, skeleton = _road_mask(image, cls, context or content_context(fractions))
    if discriminate and ctx.kind == "urban":  # rural scenes lose by it (docs/extraction.md)
        mask = discriminate_road_components(image, cls, mask).mask
        skeleton &= mask
    if ridge_road and image.data.shape[2] == 1:  # grey only (docs/extraction.md)
        ridge = width_tested_ridge(image.grey, image.gsd_m, valid=image.valid)
        wide, _, _ = _road_mask(image, Classification.from_mask(ridge.mask, image.valid), ctx)
        mask = mask | keep_wide_components(wide, ridge.ratio)
        skeleton = skeletonize(mask)
    t_mask = time.perf_counter(), time.process_time()
    report(progress, "extract", 0.5, "road graph")
    sg = road_graph_from_mask(mask, image.gsd_m, skeleton=skeleton)
    common = {"source": source, "epoch": epoch}
    t_graph = time.perf_counter(), time.process_time()
    inter = intersections_from_graph(sg, image.pixel_to_xy, image.gsd_m)
    layers: dict[str, gpd.GeoDataFrame] = {}
    layers["intersections"] = gpd.GeoDataFrame(
        {
            "node_id": [i.node for i in inter],
            "n_branches": [i.n_branches for i in inter],
            "branch_azimuths_deg": [json.dumps([round(a, 2) for a in i.branch_azimuths_deg]) for i in inter],
            "branch_angles_deg": [json.dumps([round(a, 2) for a in i.branch_angles_deg]) for i in inter],
            "sigma_m": [i.sigma_m for i in inter],
            "class": "road",
            **common,
            "confidence": [float(np.clip(1.0 - i.sigma_m / 10.0, 0.05, 1.0)) for i in inter],
        },
        geometry=[Point(i.x, i.y) for i in inter],
        crs=image.crs,
    )
    layers["road_centrelines"] = _centrelines(sg, image, common)
    t_roads = time.perf_counter(), time.process_time()
    report(progress, "extract", 0.75, "water and vegetation")
    water = _polygons(_clean(cls.labels == WATER, image.gsd_m, 1.0), image, 100.0)
    veg = _polygons(_clean(cls.labels == VEGETATION, image.gsd_m, 1.5), image, 500.0, simplify_px=1.5)
    border = _image_border(image) if water or veg else shapely.Point()  # only to cut outlines
    layers["water_bodies"] = gpd.GeoDataFrame(
        {
            "area_m2": [p.area for p in water],
            "perimeter_m": [p.length for p in water],
            "compactness": [4 * np.pi * p.area / max(p.length, 1e-9) ** 2 for p in water],
            "class": "water",
            **common,
            "confidence": 0.6,
        },
        geometry=water,
        crs=image.crs,
    )
    shore = _outline_lines(water, border, 5 * image.gsd_m)
    layers["shorelines"] = gpd.GeoDataFrame(
        {"class": "water", **common, "confidence": 0.6, "length_m": shapely.length(shore)},
        geometry=shore,
        crs=image.crs,
    )
    edges = _outline_lines(veg, border, 10.0)
    layers["vegetation_edges"] = gpd.GeoDataFrame(
        {"class": "vegetation", **common, "confidence": 0.5, "length_m": shapely.length(edges)},
        geometry=edges,
        crs=image.crs,
    )
    report(
        progress,
        "extract",
        1.0,
        f"{len(inter)} intersections, {len(layers['road_centrelines'])} centrelines, {len(water)} water bodies",
    )
    t_end = time.perf_counter(), time.process_time()
    info = {
        # seconds per stage: wall clock (the caller's threads; OpenCV may use several) and the
        # process's CPU time (all its threads; one core's work when OpenCV runs on one)
        **{
            key: {
                "classification": t_cls[i] - t0[i],
                "road_mask": t_mask[i] - t_cls[i],
                "road_graph": t_graph[i] - t_mask[i],
                "intersections_and_centrelines": t_roads[i] - t_graph[i],
                "water_and_vegetation": t_end[i] - t_roads[i],
                "total": t_end[i] - t0[i],
            }
            for i, key in enumerate(("timings_s", "cpu_s"))
        },
        "context": ctx.kind,
        "fractions": {k: round(v, 4) for k, v in ctx.fractions.items()},
        "gsd_m": image.gsd_m,
        "urban_fraction": fractions[CLASSES[URBAN]],
        "bare_fraction": fractions[CLASSES[BARE]],
    }
    return FeatureSet(layers, image, mask, ctx, cls, info)
