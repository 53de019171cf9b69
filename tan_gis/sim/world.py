"""Procedural world layout: roads, water, forest, buildings, fields — as GeoDataFrames.

The layout is the vector truth of a simulated area, in the shape an OSM/GEODATA import gives:
road centrelines as ways (class, width, lanes) that may cross without shared vertices, water,
forest and building polygons. It holds every epoch: roads carry ``epoch_added`` and
``epoch_removed``, fields a land cover per epoch. :mod:`tan_gis.sim.ortho` renders it to
imagery; :mod:`tan_gis.sim.movers` drives vehicles on it.

What is in a default 3 × 3 km world (all deterministic from the seed):

- a self-similar suburban street grid (constant block size, slightly rotated): on purpose, it
  challenges intersection matching;
- two curved arterial roads crossing the area, curved rural roads leaving them at T-junctions,
  and a star junction of 4–5 branches at uneven angles;
- a coastline along the south edge with a beach, a meandering river into the sea, lakes;
- forest patches, crop/grass/bare fields, and buildings on the grid's blocks and in a village.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from numpy.typing import NDArray
from pyproj import CRS
from scipy.interpolate import splev, splprep
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import unary_union

from tan_gis._errors import ValidationError
from tan_gis.frames.crs import to_projected, utm_crs_for
from tan_gis.frames.pose import Pose

__all__ = [
    "COVER_CLASSES",
    "DEFAULT_ORIGIN",
    "ROAD_CLASSES",
    "WorldLayout",
    "WorldSpec",
    "flight_line",
    "generate_layout",
    "layout_from_osm",
]

#: Centre of the embedded default world (WGS84 lat, lon): the Adelaide plains, UTM 54S.
DEFAULT_ORIGIN: tuple[float, float] = (-34.90, 138.60)

#: Road classes (OSM ``highway`` values) with carriageway width (m), lanes and typical speed (m/s).
ROAD_CLASSES: dict[str, dict[str, float]] = {
    "primary": {"width_m": 14.0, "lanes": 4, "speed_mps": 16.0},
    "secondary": {"width_m": 10.0, "lanes": 2, "speed_mps": 13.0},
    "tertiary": {"width_m": 7.0, "lanes": 2, "speed_mps": 11.0},
    "residential": {"width_m": 8.0, "lanes": 2, "speed_mps": 8.0},
    "unclassified": {"width_m": 5.5, "lanes": 1, "speed_mps": 9.0},
}

#: Field land covers.
COVER_CLASSES: tuple[str, ...] = ("grass", "crop", "bare", "sand")


@dataclass(frozen=True)
class WorldSpec:
    """Parameters of a procedural world.

    Attributes
    ----------
    size_m : float
        Side of the square world in metres (default 3 km).
    gsd_m : float
        Ground sample distance of its orthophotos, metres per pixel.
    seed : int
        Seed of every random choice.
    origin_lat_deg, origin_lon_deg : float
        WGS84 centre; the world is laid out in that point's UTM zone.
    epochs : int
        Number of epochs (1 or 2).
    """

    size_m: float = 3000.0
    gsd_m: float = 0.5
    seed: int = 0
    origin_lat_deg: float = DEFAULT_ORIGIN[0]
    origin_lon_deg: float = DEFAULT_ORIGIN[1]
    epochs: int = 2

    def __post_init__(self) -> None:
        if not (200.0 <= self.size_m <= 20_000.0):
            raise ValidationError(f"world size_m must be within 200 m and 20 km, got {self.size_m}")
        if not (0.05 <= self.gsd_m <= 10.0):
            raise ValidationError(f"world gsd_m must be within 0.05 and 10 m/px, got {self.gsd_m}")
        if self.epochs not in (1, 2):
            raise ValidationError(f"world epochs must be 1 or 2, got {self.epochs}")
        if abs(self.origin_lat_deg) > 80:
            raise ValidationError(f"world origin latitude must be within ±80°, got {self.origin_lat_deg}")

    @property
    def crs(self) -> CRS:
        return utm_crs_for(self.origin_lat_deg, self.origin_lon_deg)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(minx, miny, maxx, maxy) in UTM metres, aligned to whole pixels."""
        e, n = to_projected(self.origin_lat_deg, self.origin_lon_deg, self.crs)
        half = self.size_m / 2.0
        step = self.gsd_m
        minx = math.floor((float(e) - half) / step) * step
        miny = math.floor((float(n) - half) / step) * step
        return minx, miny, minx + self.size_m, miny + self.size_m


@dataclass(frozen=True, eq=False)
class WorldLayout:
    """The vector truth of a world, every epoch included (UTM metres, one CRS).

    Attributes
    ----------
    spec : WorldSpec
    roads : GeoDataFrame
        LineStrings: ``road_id``, ``highway`` (class), ``width_m``, ``lanes``, ``speed_mps``,
        ``epoch_added``, ``epoch_removed`` (0: never removed).
    water : GeoDataFrame
        Polygons: ``water_id``, ``kind`` (sea, river, lake).
    forest : GeoDataFrame
        Polygons: ``forest_id``.
    buildings : GeoDataFrame
        Polygons: ``building_id``, ``height_m``, ``roof`` (palette index).
    fields : GeoDataFrame
        Polygons: ``field_id``, ``cover_1``, ``cover_2`` (land cover per epoch), ``row_angle_deg``.
    urban : GeoDataFrame
        Polygons of built-up ground (pavements, lawns) under the grid and the village.
    """

    spec: WorldSpec
    roads: gpd.GeoDataFrame
    water: gpd.GeoDataFrame
    forest: gpd.GeoDataFrame
    buildings: gpd.GeoDataFrame
    fields: gpd.GeoDataFrame
    urban: gpd.GeoDataFrame
    notes: Mapping[str, object] = field(default_factory=dict)

    @property
    def crs(self) -> CRS:
        return self.spec.crs

    def roads_at(self, epoch: int) -> gpd.GeoDataFrame:
        """Roads that exist in ``epoch`` (1-based)."""
        r = self.roads
        keep = (r.epoch_added <= epoch) & ((r.epoch_removed == 0) | (r.epoch_removed > epoch))
        return r[keep].reset_index(drop=True)

    def vector_layers(self, epoch: int = 1) -> dict[str, gpd.GeoDataFrame]:
        """The layers as an OSM/GEODATA import of ``epoch`` would give them."""
        return {
            "roads": self.roads_at(epoch).drop(columns=["epoch_added", "epoch_removed"]),
            "water": self.water,
            "forest": self.forest,
            "buildings": self.buildings,
            # the fields' outlines as a land-parcel register gives them (their covers change
            # with the season, their boundaries do not)
            "parcels": self.fields[["field_id", "geometry"]],
        }


# ---------------------------------------------------------------------------- geometry helpers
def _smooth_curve(points: NDArray[np.float64], step_m: float = 5.0, smoothing: float = 0.0) -> LineString:
    """A smooth polyline through control points (parametric cubic B-spline), sampled every step."""
    pts = np.asarray(points, dtype=float)
    k = min(3, len(pts) - 1)
    tck, _ = splprep([pts[:, 0], pts[:, 1]], k=k, s=smoothing)
    length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    u = np.linspace(0.0, 1.0, max(int(length / step_m), 8))
    x, y = splev(u, tck)
    return LineString(np.column_stack([x, y]))


def _blob(rng: np.random.Generator, cx: float, cy: float, radius: float, roughness: float = 0.25) -> Polygon:
    """A blobby closed shape: a circle with low-frequency radial Fourier noise."""
    theta = np.linspace(0, 2 * np.pi, 96, endpoint=False)
    r = np.ones_like(theta)
    for k in range(2, 7):
        r += roughness / k * rng.normal() * np.cos(k * theta + rng.uniform(0, 2 * np.pi))
    r = radius * np.clip(r, 0.35, None)
    return Polygon(np.column_stack([cx + r * np.cos(theta), cy + r * np.sin(theta)])).buffer(0)


def _road_rows(
    lines: list[LineString], highway: str, epoch_added: int = 1, epoch_removed: int = 0
) -> list[dict[str, object]]:
    c = ROAD_CLASSES[highway]
    return [
        {
            "highway": highway,
            "width_m": c["width_m"],
            "lanes": int(c["lanes"]),
            "speed_mps": c["speed_mps"],
            "epoch_added": epoch_added,
            "epoch_removed": epoch_removed,
            "geometry": g,
        }
        for g in lines
        if g is not None and not g.is_empty and g.length > 20.0
    ]


def _parts(geom: shapely.Geometry) -> list[LineString]:
    """LineString parts of a (multi)line geometry, dropping points and empties."""
    if geom.is_empty:
        return []
    if isinstance(geom, LineString):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, LineString) and not g.is_empty]


def _insert_vertex(coords: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Insert point p into a polyline at its projection (no-op if it is already a vertex)."""
    if np.any(np.all(np.abs(coords - p) < 1e-9, axis=1)):
        return coords
    line = LineString(coords)
    d = line.project(Point(p))
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(coords, axis=0), axis=1))])
    i = int(np.searchsorted(cum, d))
    return np.vstack([coords[:i], p[None, :], coords[i:]])


def _share_nodes(lines: list[LineString], snap_m: float = 1.5) -> list[LineString]:
    """Make roads meet the way OSM ways do: at shared vertices.

    An end within ``snap_m`` of another road is moved onto it (a T-junction), and every
    crossing or touching point is inserted as a vertex into both roads.
    """
    coords = [np.asarray(g.coords, dtype=float) for g in lines]
    tree = shapely.STRtree(lines)
    for i in range(len(coords)):
        for end in (0, -1):
            pt = Point(coords[i][end])
            for j in tree.query(pt.buffer(snap_m)):
                if j == i:
                    continue
                other = LineString(coords[j])
                dist = other.distance(pt)
                if 1e-9 < dist <= snap_m:
                    q = other.interpolate(other.project(pt))
                    coords[i][end] = (q.x, q.y)
                    break
    current = [LineString(c) for c in coords]
    tree = shapely.STRtree(current)
    left, right = tree.query(current, predicate="intersects")
    for i, j in zip(left, right, strict=True):
        if i >= j:
            continue
        inter = current[i].intersection(current[j])
        pts = [g for g in shapely.get_parts(inter) if isinstance(g, Point)]
        for q in pts:
            xy = np.array([q.x, q.y])
            coords[i] = _insert_vertex(coords[i], xy)
            coords[j] = _insert_vertex(coords[j], xy)
    return [LineString(c) for c in coords]


def _make_fields(
    rng: np.random.Generator, spec: WorldSpec, world: Polygon, farmland: shapely.Geometry
) -> gpd.GeoDataFrame:
    """Voronoi cells of random seeds over ``farmland``, with a land cover per epoch."""
    minx, miny, maxx, maxy = world.bounds
    n_fields = max(12, int((spec.size_m / 170.0) ** 2))
    seeds_xy = np.column_stack([rng.uniform(minx, maxx, n_fields), rng.uniform(miny, maxy, n_fields)])
    cells = shapely.voronoi_polygons(shapely.multipoints(seeds_xy), extend_to=world)
    field_geoms = [c.intersection(farmland) for c in getattr(cells, "geoms", [])]
    cover_1 = rng.choice(["grass", "crop", "crop", "bare"], len(field_geoms))
    cover_2 = cover_1.copy()
    change = rng.random(len(field_geoms)) < 0.4
    cover_2[change] = rng.choice(["grass", "crop", "bare"], int(change.sum()))
    return gpd.GeoDataFrame(
        {
            "cover_1": cover_1,
            "cover_2": cover_2,
            "row_angle_deg": rng.uniform(0, 180, len(field_geoms)),
            "geometry": field_geoms,
        },
        geometry="geometry",
        crs=spec.crs,
    )


def _finish_fields(fields: gpd.GeoDataFrame, crs: CRS) -> gpd.GeoDataFrame:
    fields = gpd.GeoDataFrame(fields, geometry="geometry", crs=crs)
    fields = fields[~fields.geometry.is_empty].explode(index_parts=False).reset_index(drop=True)
    fields = fields[fields.geometry.area > 100.0].reset_index(drop=True)
    fields.insert(0, "field_id", np.arange(len(fields), dtype=np.int64))
    return fields


def layout_from_osm(path: str | Path, spec: WorldSpec) -> WorldLayout:
    """A world laid out from a real OSM extract: its roads, water, forest and buildings.

    The world is centred on the extract's data (the median road and building vertex; ``spec``'s
    origin is replaced) and, when the data cover less than ``spec.size_m``, shrunk to the
    smaller side of the box holding their central 90 % (whole 100 m). Road
    classes follow :data:`tan_gis.features.io.OSM_ROAD_CLASSES`; buildings get 6 m heights;
    fields under the rest are procedural, from ``spec.seed``. A single epoch of roads is used
    (OSM has no history here); the second epoch changes season and field covers only.
    """
    from tan_gis.features.io import read_osm

    layers = read_osm(path)
    if len(layers["roads"]) == 0:
        raise ValidationError(f"OSM file {path}: no roads of the classes {sorted(set(ROAD_CLASSES))} found")
    # Ways that cross the extract's bounding box run far beyond it, so the roads' full extent
    # is not where the data is: centre on the median vertex of roads and buildings, and size the
    # world by the box holding the central 90 % of those vertices.
    pts = shapely.get_coordinates(
        np.concatenate([layers["roads"].geometry.values, layers["buildings"].geometry.values])
    )
    lon, lat = (float(v) for v in np.median(pts, axis=0))
    crs = utm_crs_for(lat, lon)
    px, py = to_projected(pts[:, 1], pts[:, 0], crs)
    x0, x1 = np.percentile(px, [5, 95])
    y0, y1 = np.percentile(py, [5, 95])
    size = min(spec.size_m, math.floor(min(x1 - x0, y1 - y0) / 100.0) * 100.0)
    if size < 200.0:
        raise ValidationError(
            f"OSM file {path}: the roads cover only {x1 - x0:.0f} × {y1 - y0:.0f} m; a world needs 200 m at least"
        )
    spec = WorldSpec(
        size_m=size,
        gsd_m=spec.gsd_m,
        seed=spec.seed,
        origin_lat_deg=lat,
        origin_lon_deg=lon,
        epochs=spec.epochs,
    )
    world = box(*spec.bounds)
    rng = np.random.default_rng(spec.seed)

    def clip(gdf: gpd.GeoDataFrame) -> gpd.GeoDataFrame:
        g = gdf.to_crs(spec.crs)
        g["geometry"] = g.geometry.make_valid()  # real OSM polygons self-intersect now and then
        g = g[g.intersects(world)].copy()
        g["geometry"] = g.geometry.intersection(world)
        return g[~g.geometry.is_empty].explode(index_parts=False).reset_index(drop=True)

    r = clip(layers["roads"])
    r = r[r.geom_type == "LineString"]
    rows = []
    for cls, g in zip(r.road_class, r.geometry, strict=True):
        rows += _road_rows([g], cls)
    roads = gpd.GeoDataFrame(rows, geometry="geometry", crs=spec.crs)
    roads.insert(0, "road_id", np.arange(len(roads), dtype=np.int64))
    water = clip(layers["water"])
    water = water[water.geom_type == "Polygon"]
    water = gpd.GeoDataFrame(
        {"water_id": np.arange(len(water)), "kind": "lake", "geometry": water.geometry.values}, crs=spec.crs
    )
    forest = clip(layers["forest"])
    forest = forest[forest.geom_type == "Polygon"]
    forest = gpd.GeoDataFrame(
        {"forest_id": np.arange(len(forest)), "geometry": forest.geometry.values}, crs=spec.crs
    )
    b = clip(layers["buildings"])
    b = b[b.geom_type == "Polygon"]
    bld = gpd.GeoDataFrame(
        {
            "building_id": np.arange(len(b)),
            "height_m": 6.0,
            "roof": rng.integers(0, 5, len(b)),
            "geometry": b.geometry.values,
        },
        crs=spec.crs,
    )
    built = unary_union([g.buffer(25.0) for g in bld.geometry.values]) if len(bld) else Polygon()
    all_water = unary_union(water.geometry.values) if len(water) else Polygon()
    fields = _finish_fields(
        _make_fields(rng, spec, world, world.difference(all_water).difference(built)), spec.crs
    )
    urban = gpd.GeoDataFrame(
        {"geometry": [built.intersection(world).difference(all_water)]}, geometry="geometry", crs=spec.crs
    )
    notes = {"source": f"OSM {Path(path).name}", "roads": len(roads), "buildings": len(bld)}
    return WorldLayout(spec, roads, water, forest, bld, fields, urban, dict(notes))


# ---------------------------------------------------------------------------- generation
def generate_layout(spec: WorldSpec) -> WorldLayout:
    """Generate the vector layout of a world, deterministically from ``spec.seed``."""
    rng = np.random.default_rng(spec.seed)
    minx, miny, maxx, maxy = spec.bounds
    S = spec.size_m
    world = box(minx, miny, maxx, maxy)

    def at(fx: float, fy: float) -> tuple[float, float]:
        return minx + fx * S, miny + fy * S

    # --- coastline along the south edge, with a beach
    xs = np.linspace(minx - 50, maxx + 50, 200)
    phase = rng.uniform(0, 2 * np.pi, 4)
    coast_y = (
        miny
        + 0.10 * S
        + sum(
            0.025 * S / (k + 1) * np.sin((k + 1) * 2 * np.pi * (xs - minx) / S * 1.3 + phase[k])
            for k in range(4)
        )
    )
    coast = LineString(np.column_stack([xs, coast_y]))
    sea = Polygon(
        np.vstack([np.column_stack([xs, coast_y]), [[maxx + 50, miny - 50], [minx - 50, miny - 50]]])
    ).buffer(0)
    sea = sea.intersection(world)
    land = world.difference(sea)

    # --- river: meanders from the north edge into the sea
    x0 = minx + rng.uniform(0.62, 0.80) * S
    ys = np.linspace(maxy + 20, miny + 0.05 * S, 60)
    amp = 0.05 * S
    wander = np.cumsum(rng.normal(0, 1, ys.size))
    wander = (wander - np.linspace(wander[0], wander[-1], ys.size)) / max(np.ptp(wander), 1e-9)
    river_line = _smooth_curve(np.column_stack([x0 + amp * wander, ys]), step_m=5.0, smoothing=ys.size * 40.0)
    river = river_line.buffer(11.0, cap_style="flat").intersection(world)

    # --- suburban grid district (self-similar on purpose)
    dcx, dcy = at(rng.uniform(0.22, 0.32), rng.uniform(0.55, 0.68))
    side = 0.36 * S
    angle = rng.uniform(-18.0, 18.0)
    spacing = 100.0 if S >= 1500 else 70.0
    district = shapely.affinity.rotate(
        box(dcx - side / 2, dcy - side / 2, dcx + side / 2, dcy + side / 2), angle, origin=(dcx, dcy)
    )
    n_lines = int(side // spacing) + 1
    grid_lines: list[LineString] = []
    for i in range(n_lines):
        off = -side / 2 + i * spacing + (side - (n_lines - 1) * spacing) / 2
        for seg in (
            LineString([(dcx + off, dcy - side / 2), (dcx + off, dcy + side / 2)]),
            LineString([(dcx - side / 2, dcy + off), (dcx + side / 2, dcy + off)]),
        ):
            grid_lines.append(shapely.affinity.rotate(seg, angle, origin=(dcx, dcy)))
    grid_lines.append(LineString(np.asarray(district.exterior.coords)))  # the district's ring street
    no_build = unary_union([sea, river.buffer(8.0)])
    grid_lines = [p for g in grid_lines for p in _parts(g.difference(no_build))]

    # --- arterials: one W–E through the district's south edge, one N–S east of the river
    w_e_ctrl = np.array(
        [
            at(-0.02, 0.45),
            at(0.2, 0.46 + rng.uniform(-0.03, 0.03)),
            (dcx, dcy - side / 2 - 25),
            at(0.6, 0.42 + rng.uniform(-0.05, 0.05)),
            at(1.02, 0.48),
        ]
    )
    n_s_ctrl = np.array(
        [at(0.86, 1.02), at(0.88 + rng.uniform(-0.03, 0.03), 0.7), at(0.84, 0.45), at(0.9, 0.25)]
    )
    arterial_we = _smooth_curve(w_e_ctrl, smoothing=len(w_e_ctrl) * 400.0)
    arterial_ns = _smooth_curve(n_s_ctrl, smoothing=len(n_s_ctrl) * 400.0)
    arterials = [p for a in (arterial_we, arterial_ns) for p in _parts(a.intersection(land))]

    # --- rural roads leaving the arterials at T-junctions, curving into the country
    rural: list[LineString] = []
    for frac, fy_goal in ((0.62, 0.20), (0.78, 0.85), (0.12, 0.22)):
        start = arterial_we.interpolate(frac, normalized=True)
        goal = at(rng.uniform(0.35, 0.75), fy_goal)
        mid = (
            (start.x + goal[0]) / 2 + rng.uniform(-0.08, 0.08) * S,
            (start.y + goal[1]) / 2 + rng.uniform(-0.05, 0.05) * S,
        )
        rural.append(_smooth_curve(np.array([(start.x, start.y), mid, goal]), smoothing=30.0))
    # a road that joins the two arterials
    s2 = arterial_ns.interpolate(0.3, normalized=True)
    rural.append(
        _smooth_curve(np.array([(s2.x, s2.y), at(0.7, 0.72), at(0.55, 0.62), at(0.5, 0.48)]), smoothing=200.0)
    )

    # --- a star junction of 4-5 branches at uneven angles, with a village around it
    hub = np.array(at(rng.uniform(0.45, 0.55), rng.uniform(0.74, 0.80)))
    n_branch = int(rng.integers(4, 6))
    base = np.sort(rng.uniform(0, 360, n_branch))
    # keep branches at least 40° apart so they are distinct roads
    for i in range(1, n_branch):
        base[i] = max(base[i], base[i - 1] + 40.0)
    star: list[LineString] = []
    for az in base[base < 360.0 - 30.0 + base[0]]:
        length = rng.uniform(180, 420)
        bend = rng.uniform(-25, 25)
        a1, a2 = np.radians(90 - az), np.radians(90 - az - bend)
        p1 = hub + 0.5 * length * np.array([np.cos(a1), np.sin(a1)])
        p2 = p1 + 0.5 * length * np.array([np.cos(a2), np.sin(a2)])
        star.append(
            _smooth_curve(
                np.array([hub, hub + 0.2 * length * np.array([np.cos(a1), np.sin(a1)]), p1, p2]),
                smoothing=0.0,
            )
        )

    rural_parts = [
        p for g in rural + star for p in _parts(g.intersection(land).difference(river.buffer(2.0)))
    ]
    # Bridges: the arterials may cross the river; rural roads stop at its banks.

    roads_rows = (
        _road_rows(arterials, "primary")
        + _road_rows(grid_lines, "residential")
        + _road_rows(rural_parts[: len(rural_parts) // 2], "tertiary")
        + _road_rows(rural_parts[len(rural_parts) // 2 :], "unclassified")
    )
    # Epoch 2: one rural road removed, one new road (a cul-de-sac off the N–S arterial) added.
    if spec.epochs == 2:
        candidates = [i for i, r in enumerate(roads_rows) if r["highway"] == "unclassified"]
        if candidates:
            roads_rows[int(rng.choice(candidates))]["epoch_removed"] = 2
        s3 = arterial_ns.interpolate(0.75, normalized=True)
        new = _smooth_curve(
            np.array([(s3.x, s3.y), (s3.x - 0.08 * S, s3.y + 0.02 * S), (s3.x - 0.13 * S, s3.y - 0.03 * S)]),
            smoothing=0.0,
        )
        roads_rows += _road_rows([p for p in _parts(new.intersection(land))], "tertiary", epoch_added=2)
    shared = _share_nodes([r["geometry"] for r in roads_rows])
    for r, g in zip(roads_rows, shared, strict=True):
        r["geometry"] = g
    roads = gpd.GeoDataFrame(roads_rows, geometry="geometry", crs=spec.crs)
    roads.insert(0, "road_id", np.arange(len(roads), dtype=np.int64))

    road_area = unary_union([r.geometry.buffer(r.width_m / 2 + 4.0) for r in roads.itertuples()])

    # --- lakes: blobs away from roads, river and the district
    lakes: list[Polygon] = []
    avoid = unary_union([road_area.buffer(15.0), river.buffer(40.0), district.buffer(40.0), sea.buffer(60.0)])
    area_factor = (S / 3000.0) ** 2  # feature counts grow with the area
    n_lakes = 1 if S < 1500 else min(60, max(3, round(3 * area_factor)))
    for _ in range(30 * n_lakes):
        if len(lakes) >= n_lakes:
            break
        c = at(rng.uniform(0.08, 0.92), rng.uniform(0.2, 0.92))
        cand = _blob(rng, c[0], c[1], rng.uniform(0.025, 0.06) * S)
        if (
            cand.within(world)
            and not cand.intersects(avoid)
            and not any(cand.buffer(30).intersects(lk) for lk in lakes)
        ):
            lakes.append(cand)
    water_rows = [{"kind": "sea", "geometry": sea}, {"kind": "river", "geometry": river.difference(sea)}]
    water_rows += [{"kind": "lake", "geometry": lk} for lk in lakes]
    water = gpd.GeoDataFrame(water_rows, geometry="geometry", crs=spec.crs)
    water = water[~water.geometry.is_empty].explode(index_parts=False).reset_index(drop=True)
    water = water[water.geometry.area > 50.0].reset_index(drop=True)
    water.insert(0, "water_id", np.arange(len(water), dtype=np.int64))
    all_water = unary_union(water.geometry.values)

    # --- village: the built-up area around the star junction
    village = Point(hub).buffer(0.07 * S)
    built = unary_union([district, village])

    # --- forest: blobs off roads, water and built-up areas
    forests: list[Polygon] = []
    avoid_forest = unary_union([road_area, all_water.buffer(12.0), built.buffer(20.0)])
    n_forests = 2 if S < 1500 else min(150, max(8, round(8 * area_factor)))
    for _ in range(12 * n_forests):
        if len(forests) >= n_forests:
            break
        c = at(rng.uniform(0.03, 0.97), rng.uniform(0.15, 0.97))
        cand = (
            _blob(rng, c[0], c[1], rng.uniform(0.02, 0.07) * S, roughness=0.4)
            .difference(avoid_forest)
            .intersection(world)
        )
        if cand.area > 2000.0 and not any(cand.intersects(f) for f in forests):
            forests.append(cand)
    forest = gpd.GeoDataFrame({"geometry": forests}, geometry="geometry", crs=spec.crs)
    forest = forest.explode(index_parts=False).reset_index(drop=True)
    forest = forest[forest.geometry.area > 500.0].reset_index(drop=True)
    forest.insert(0, "forest_id", np.arange(len(forest), dtype=np.int64))

    # --- buildings: lots on the grid's blocks, and along the village roads
    buildings: list[Polygon] = []
    heights: list[float] = []
    street_area = unary_union(
        [g.buffer(ROAD_CLASSES["residential"]["width_m"] / 2 + 5.0) for g in grid_lines] + [road_area]
    )
    blocks = district.difference(street_area).difference(all_water.buffer(5.0))
    lot_w, lot_d, gap = 14.0, 18.0, 5.0
    ca, sa = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    for block in getattr(blocks, "geoms", [blocks]):
        if block.area < 400:
            continue
        bx0, by0, bx1, by1 = shapely.affinity.rotate(block, -angle, origin=(dcx, dcy)).bounds
        for gx in np.arange(bx0 + gap, bx1 - lot_w, lot_w + gap):
            for gy in np.arange(by0 + gap, by1 - lot_d, lot_d + gap):
                if rng.random() < 0.22:
                    continue
                w, d = lot_w * rng.uniform(0.7, 1.0), lot_d * rng.uniform(0.6, 1.0)
                cx, cy = gx + w / 2, gy + d / 2
                # back to the grid's rotation about the district centre
                rx = dcx + (cx - dcx) * ca - (cy - dcy) * sa
                ry = dcy + (cx - dcx) * sa + (cy - dcy) * ca
                b = shapely.affinity.rotate(
                    box(rx - w / 2, ry - d / 2, rx + w / 2, ry + d / 2), angle, origin=(rx, ry)
                )
                if b.within(block):
                    buildings.append(b)
                    heights.append(float(rng.uniform(4.0, 9.0)))
    for line in star:
        for dist in np.arange(40.0, line.length - 20.0, 28.0):
            if rng.random() < 0.35:
                continue
            p = line.interpolate(dist)
            q = line.interpolate(min(dist + 1.0, line.length))
            heading = math.atan2(q.y - p.y, q.x - p.x)
            side_sign = 1 if rng.random() < 0.5 else -1
            off = ROAD_CLASSES["unclassified"]["width_m"] / 2 + rng.uniform(9, 16)
            cx = p.x - side_sign * off * math.sin(heading)
            cy = p.y + side_sign * off * math.cos(heading)
            w, d = rng.uniform(9, 15), rng.uniform(8, 12)
            b = shapely.affinity.rotate(
                box(cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2), math.degrees(heading), origin=(cx, cy)
            )
            if (
                not b.intersects(road_area)
                and not b.intersects(all_water)
                and not any(b.intersects(o) for o in buildings[-6:])
            ):
                buildings.append(b)
                heights.append(float(rng.uniform(3.5, 7.0)))
    bld = gpd.GeoDataFrame(
        {"height_m": heights, "roof": rng.integers(0, 5, len(heights)), "geometry": buildings},
        geometry="geometry",
        crs=spec.crs,
    )
    bld.insert(0, "building_id", np.arange(len(bld), dtype=np.int64))

    # --- fields: Voronoi cells over the land, each with a cover per epoch and a row direction
    fields = _make_fields(rng, spec, world, land.difference(all_water).difference(built))
    beach = land.intersection(coast.buffer(0.012 * S + 12.0))
    sand_rows = gpd.GeoDataFrame(
        {"cover_1": ["sand"], "cover_2": ["sand"], "row_angle_deg": [0.0], "geometry": [beach]}, crs=spec.crs
    )
    fields = _finish_fields(pd.concat([fields, sand_rows], ignore_index=True), spec.crs)

    urban = gpd.GeoDataFrame({"geometry": [built.difference(all_water)]}, geometry="geometry", crs=spec.crs)
    notes = {
        "grid_angle_deg": angle,
        "grid_spacing_m": spacing,
        "star_branches": len(star),
        "lakes": len(lakes),
    }
    return WorldLayout(spec, roads, water, forest, bld, fields, urban, dict(notes))


def flight_line(
    spec: WorldSpec,
    *,
    n_frames: int = 8,
    alt_agl_m: float = 300.0,
    overlap: float = 0.6,
    footprint_m: float | None = None,
    speed_mps: float = 25.0,
) -> tuple[list[float], list[Pose]]:
    """Poses of a straight west→east flight across the middle of a world (level, heading East).

    Frames are spaced so that consecutive footprints (``footprint_m`` along track, default
    ``0.77 × alt_agl_m``) overlap by ``overlap``; times follow from ``speed_mps``. Heights are
    ellipsoidal above a ground at 0 m.
    """
    from tan_gis.frames.crs import from_projected

    minx, miny, _, maxy = spec.bounds
    along = 0.77 * alt_agl_m if footprint_m is None else footprint_m
    step = along * (1.0 - overlap)
    x0 = minx + 0.5 * (spec.size_m - step * (n_frames - 1))
    xs = x0 + step * np.arange(n_frames)
    lat, lon = from_projected(xs, np.full(n_frames, 0.5 * (miny + maxy) + 0.08 * spec.size_m), spec.crs)
    times = (step * np.arange(n_frames) / speed_mps).tolist()
    return times, [Pose(float(a), float(o), alt_agl_m, 0.0, 0.0, 90.0) for a, o in zip(lat, lon, strict=True)]
