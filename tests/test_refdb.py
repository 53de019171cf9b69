"""Reference DB: topology from vectors, schema, atomic writes, open/validate, region queries,
imagery tiles merged across seams (tiny synthetic fixtures)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import geopandas as gpd
import numpy as np
import pyogrio
import pytest
import shapely
from pyproj import Geod
from shapely.geometry import LineString, Point, Polygon

from tan_gis._errors import CRSError, ReferenceDBError, ValidationError
from tan_gis.frames.crs import from_projected
from tan_gis.refdb import (
    FEATURE_LAYERS,
    ReferenceDB,
    Region,
    build_reference_db,
    combine,
    grid_north_offset_deg,
    layers_from_vectors,
    merge_tiles,
    road_network,
    tile_grid,
    tile_layers,
)
from tan_gis.refdb.schema import COLUMNS, METADATA, SCHEMA_VERSION
from tan_gis.refdb.topology import empty_layer

UTM33 = "EPSG:32633"  # central meridian 15° E


def _grid_roads(
    n: int = 4, step: float = 100.0, x0: float = 500_000.0, y0: float = 6_600_000.0
) -> gpd.GeoDataFrame:
    """An n × n street grid: each street one way through all crossings (a shared vertex at each)."""
    lines = []
    for i in range(n):
        lines.append(LineString([(x0 + k * step, y0 + i * step) for k in range(n)]))
        lines.append(LineString([(x0 + i * step, y0 + k * step) for k in range(n)]))
    return gpd.GeoDataFrame({"road_class": ["residential"] * len(lines)}, geometry=lines, crs=UTM33)


def test_grid_topology_counts_and_degrees() -> None:
    inter, lines = road_network(_grid_roads(4), source="grid")
    # interior crossings have 4 branches, edge crossings 3, corners 2 (not intersections)
    assert len(inter) == 4 * 4 - 4
    assert sorted(inter.n_branches.value_counts().to_dict().items()) == [(3, 8), (4, 4)]
    # every street segment between crossings is one centreline; corners merge two half-streets
    assert len(lines) == 24 - 4
    assert set(lines.start_intersection) | set(lines.end_intersection) <= set(inter.intersection_id) | {-1}
    assert (lines.length_m > 90).all()
    assert list(inter.columns) == [*COLUMNS["intersections"].column_names, "geometry"]


def test_crossing_without_shared_vertex_is_no_intersection() -> None:
    roads = gpd.GeoDataFrame(
        geometry=[LineString([(0, 50), (100, 50)]), LineString([(50, 0), (50, 100)])], crs=UTM33
    )  # a bridge: the lines cross but share no vertex
    inter, lines = road_network(roads, source="bridge")
    assert len(inter) == 0 and len(lines) == 2


def test_ways_meeting_end_to_end_are_merged() -> None:
    roads = gpd.GeoDataFrame(
        {"road_class": ["a", "b", "b"]},
        geometry=[
            LineString([(0, 0), (50, 0)]),
            LineString([(50, 0), (100, 0), (150, 10)]),
            LineString([(150, 10), (200, 10)]),
        ],
        crs=UTM33,
    )
    inter, lines = road_network(roads, source="x")
    assert len(inter) == 0 and len(lines) == 1
    assert lines.road_class.iloc[0] == "b"  # the class of its longest piece
    assert lines.length_m.iloc[0] == pytest.approx(200.0, rel=0.02)


def test_branch_azimuths_are_true_north() -> None:
    """A T-junction far from the central meridian: branches due true N, E and S."""
    geod = Geod(ellps="WGS84")
    lat, lon = 60.0, 18.0  # 3° east of UTM 33's central meridian: convergence ~2.6°
    pts = {}
    for name, az in (("n", 0.0), ("e", 90.0), ("s", 180.0)):
        lo, la, _ = geod.fwd(lon, lat, az, 80.0)
        pts[name] = (lo, la)
    gdf = gpd.GeoDataFrame(
        geometry=[LineString([(lon, lat), pts[k]]) for k in ("n", "e", "s")], crs=4326
    ).to_crs(UTM33)
    inter, _ = road_network(gdf, source="t")
    az = json.loads(inter.branch_azimuths_deg.iloc[0])
    assert az == pytest.approx([0.0, 90.0, 180.0], abs=0.05)
    offset = grid_north_offset_deg(UTM33, *shapely.get_coordinates(inter.geometry).T)
    assert 2.0 < abs(offset[0]) < 3.5  # grid azimuths would be off by this much
    assert json.loads(inter.branch_angles_deg.iloc[0]) == pytest.approx([90.0, 90.0, 180.0], abs=0.1)


def test_layers_from_vectors_all_layers_and_crs() -> None:
    water = gpd.GeoDataFrame(geometry=[Point(500_300, 6_600_300).buffer(40)], crs=UTM33)
    forest = gpd.GeoDataFrame(geometry=[Polygon([(0, 0), (200, 0), (200, 100)])], crs=UTM33).translate(
        500_000, 6_600_000
    )
    layers = layers_from_vectors(
        crs=UTM33, source="s", epoch="2020", roads=_grid_roads(3), water=water, forest=forest
    )
    assert set(layers) == set(FEATURE_LAYERS)
    assert len(layers["water_bodies"]) == 1
    assert layers["water_bodies"].area_m2.iloc[0] == pytest.approx(np.pi * 40**2, rel=0.02)
    assert layers["water_bodies"].compactness.iloc[0] == pytest.approx(1.0, abs=0.02)
    assert len(layers["shorelines"]) == 1 and len(layers["vegetation_edges"]) == 1
    assert (layers["intersections"].epoch == "2020").all()
    with pytest.raises(CRSError, match="projected"):
        layers_from_vectors(crs=4326, source="s", roads=_grid_roads(3))


def test_combine_keeps_ids_unique_and_links_right() -> None:
    a = layers_from_vectors(crs=UTM33, source="a", roads=_grid_roads(3))
    b = layers_from_vectors(crs=UTM33, source="b", roads=_grid_roads(3, x0=501_000.0))
    both = combine([a, b], UTM33)
    inter, cl = both["intersections"], both["road_centrelines"]
    assert inter.intersection_id.is_unique and cl.centreline_id.is_unique
    assert len(inter) == len(a["intersections"]) + len(b["intersections"])
    pos = dict(zip(inter.intersection_id, inter.geometry, strict=True))
    for r in cl.itertuples():  # each linked end lies at its intersection, of its own source
        for iid, end in ((r.start_intersection, 0), (r.end_intersection, -1)):
            if iid >= 0:
                assert pos[iid].distance(Point(r.geometry.coords[end])) < 3.0
                assert inter.source[inter.intersection_id == iid].iloc[0] == r.source


def _db(tmp_path: Path, name: str = "ref.gpkg") -> Path:
    roads = _grid_roads(4).to_crs(4326)
    src = tmp_path / "roads.geojson"
    roads.to_file(src, driver="GeoJSON")
    build_reference_db(tmp_path / name, roads=[src], epoch="2021")
    return tmp_path / name


def test_build_writes_every_layer_with_rtree_and_metadata(tmp_path: Path) -> None:
    path = _db(tmp_path)
    names = dict(pyogrio.list_layers(path))
    assert set(FEATURE_LAYERS) <= set(names) and names[METADATA] is None
    con = sqlite3.connect(path)
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    con.close()
    assert all(f"rtree_{n}_geom" in tables for n in FEATURE_LAYERS)
    db = ReferenceDB.open(path)
    assert db.crs.to_epsg() == 32633
    info = db.info()
    assert info["layers"]["intersections"]["features"] == 12
    assert info["sources"][0]["sha256"] and info["sources"][0]["kind"] == "roads"
    lon0, lat0 = info["extent_wgs84"][:2]
    assert 14 < lon0 < 16 and 59 < lat0 < 60
    assert not list(tmp_path.glob(".ref*"))  # no temporary file or work dir left


def test_a_vector_db_has_no_ridge_layers(tmp_path: Path) -> None:
    # the dark-ridge roads come from imagery only; a DB without them (a vector DB, or one
    # built before them) opens and loads with Region.ridge None
    path = _db(tmp_path)
    db = ReferenceDB.open(path)
    assert db.layer_names() == FEATURE_LAYERS and set(db.counts()) == set(FEATURE_LAYERS)
    assert db.load_region().ridge is None
    layers = {n: empty_layer(n, 32633) for n in FEATURE_LAYERS}
    assert Region.from_layers(layers).ridge is None
    layers["ridge_centrelines"] = gpd.GeoDataFrame(
        {"centreline_id": [0]}, geometry=[LineString([(0, 0), (50, 0)])], crs=32633
    )
    r = Region.from_layers(layers)
    assert "ridge_centrelines" not in r.layers and r.ridge is not None
    assert len(r.ridge.layers["road_centrelines"]) == 1 and len(r.ridge.layers["intersections"]) == 0
    # a ridge-intersections layer without the schema's columns: one clear error, not a KeyError
    layers["ridge_intersections"] = gpd.GeoDataFrame({"x": [1]}, geometry=[Point(0, 0)], crs=32633)
    with pytest.raises(ValidationError, match="n_branches"):
        Region.from_layers(layers)


def test_open_refuses_other_schema_version_and_non_db(tmp_path: Path) -> None:
    path = _db(tmp_path)
    con = sqlite3.connect(path)
    con.execute(
        "UPDATE metadata SET value = ? WHERE key = 'schema_version'", (json.dumps(SCHEMA_VERSION + 1),)
    )
    con.commit()
    con.close()
    with pytest.raises(ReferenceDBError, match=f"schema version {SCHEMA_VERSION + 1}"):
        ReferenceDB.open(path)
    plain = tmp_path / "plain.gpkg"
    _grid_roads(2).to_file(plain, layer="roads")
    with pytest.raises(ReferenceDBError, match="no 'metadata' table"):
        ReferenceDB.open(plain)
    with pytest.raises(ReferenceDBError, match="does not exist"):
        ReferenceDB.open(tmp_path / "nothing.gpkg")
    junk = tmp_path / "junk.gpkg"
    junk.write_bytes(b"not a database")
    with pytest.raises(ReferenceDBError, match="not a readable"):
        ReferenceDB.open(junk)


def test_load_region_radius_in_wgs84(tmp_path: Path) -> None:
    db = ReferenceDB.open(_db(tmp_path))
    lat, lon = from_projected(500_100.0, 6_600_100.0, UTM33)
    lon, lat = float(lon), float(lat)
    region = db.load_region(center=(lon, lat), radius_m=120.0, crs="EPSG:4326")
    # crossings within 120 m of (100, 100) in the grid: itself, 4 neighbours at 100 m
    near = region.intersections_near(lon, lat, 120.0, crs="EPSG:4326")
    assert near.distance_m.iloc[0] < 0.01 and len(near) == 5
    assert sorted(near.n_branches) == [3, 3, 4, 4, 4]
    assert near.distance_m.is_monotonic_increasing
    assert len(region.intersections_near(500_100.0, 6_600_100.0, 120.0, n_branches=4)) == 3
    whole = db.load_region()
    assert len(whole.layers["intersections"]) == 12
    box = whole.lines_in((500_140.0, 6_599_990.0, 500_160.0, 6_600_310.0))
    assert len(box) == 4  # the E-W street segments crossing x = 150


def test_region_queries_match_brute_force() -> None:
    rng = np.random.default_rng(7)
    xy = rng.uniform(0, 10_000, (5000, 2))
    nb = rng.integers(3, 6, 5000)
    layers = {n: empty_layer(n, UTM33) for n in FEATURE_LAYERS}
    layers["intersections"] = gpd.GeoDataFrame({"n_branches": nb}, geometry=shapely.points(xy), crs=UTM33)
    region = Region.from_layers(layers)
    for q in rng.uniform(0, 10_000, (20, 2)):
        got = region.intersections_near(q[0], q[1], 300.0, n_branches=4)
        d = np.hypot(*(xy - q).T)
        want = np.flatnonzero((d <= 300.0) & (nb == 4))
        assert sorted(got.index) == sorted(want)
        k = region.nearest_intersections(q[0], q[1], 3)
        assert k.distance_m.to_numpy() == pytest.approx(np.sort(d)[:3])
    with pytest.raises(ValidationError, match="radius_m"):
        region.intersections_near(0, 0, -1)


def test_atomic_write_keeps_previous_db_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _db(tmp_path)
    before = path.read_bytes()
    import tan_gis.refdb.io as rio

    def boom(*a: object, **k: object) -> None:
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(rio, "_write_gpkg", boom)
    with pytest.raises(RuntimeError):
        _db(tmp_path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref.gpkg", "roads.geojson"]


# ------------------------------------------------------------------ imagery tiles and seams
def _fake_tile_features(tile_box: shapely.Polygon, crs: str) -> dict[str, gpd.GeoDataFrame]:
    """What the image chain would give for one window over a world with a cross street."""
    c = (480, 250)  # the image chain cuts lines at junctions
    world_lines = [
        LineString([(0, 250), c]),
        LineString([c, (1000, 250)]),
        LineString([(480, 0), c]),
        LineString([c, (480, 1000)]),
    ]
    layers = {n: empty_layer(n, crs) for n in FEATURE_LAYERS}
    layers["intersections"] = gpd.GeoDataFrame(
        {
            "n_branches": [4],
            "branch_azimuths_deg": ["[0, 90, 180, 270]"],
            "source": "img",
            "epoch": "",
            "confidence": 0.7,
        },
        geometry=[Point(480, 250)],
        crs=crs,
    )
    layers["intersections"] = layers["intersections"][layers["intersections"].intersects(tile_box)]
    dy = 0.7 * (int(tile_box.bounds[0] // 200) % 2)  # each window's features are off by a little
    layers["intersections"] = layers["intersections"].set_geometry(layers["intersections"].translate(dy, dy))
    clipped = [g.intersection(tile_box) for g in world_lines]
    # the image chain's line ends wobble by up to a metre at the window edge
    clipped = [shapely.affinity.translate(g, dy, dy) for g in clipped if not g.is_empty]
    layers["road_centrelines"] = gpd.GeoDataFrame(
        {"source": ["img"] * len(clipped), "epoch": "", "confidence": 0.7}, geometry=clipped, crs=crs
    )
    layers["water_bodies"] = gpd.GeoDataFrame(
        {"source": ["img"], "epoch": "", "confidence": 0.6},
        geometry=[shapely.box(600, 600, 900, 800).intersection(tile_box)],
        crs=crs,
    )
    layers["water_bodies"] = layers["water_bodies"][~layers["water_bodies"].is_empty]
    return layers


def test_tiles_merge_without_duplicates_or_cuts() -> None:
    from affine import Affine

    crs = UTM33
    tiles = tile_grid(1000, 1000, Affine(1, 0, 0, 0, -1, 1000), tile_size_m=300.0, overlap_m=50.0)
    assert len(tiles) == 16
    cores = shapely.box(*np.array([t.core for t in tiles]).T)
    assert shapely.union_all(cores).area == pytest.approx(1e6)
    assert sum(shapely.area(cores)) == pytest.approx(1e6)  # cores partition the mosaic
    per_tile = []
    for t in tiles:
        window = shapely.box(t.col0, 1000 - t.row0 - t.height, t.col0 + t.width, 1000 - t.row0)
        per_tile.append(tile_layers(_fake_tile_features(window, crs), t))
    merged = merge_tiles(per_tile, [t.core for t in tiles], crs)
    assert len(merged["intersections"]) == 1  # seen by 4 overlapping windows, kept once
    cl = merged["road_centrelines"]
    assert len(cl) == 4  # the two streets, each cut at the intersection only (not at seams)
    assert cl.length_m.sum() == pytest.approx(2000.0, rel=0.02)
    assert (cl.start_intersection.ge(0) | cl.end_intersection.ge(0)).all()
    assert len(merged["water_bodies"]) == 1
    assert merged["water_bodies"].area_m2.iloc[0] == pytest.approx(300 * 200, rel=0.01)


def test_tile_grid_validates() -> None:
    from affine import Affine

    with pytest.raises(ValidationError, match="tile_size_m"):
        tile_grid(10, 10, Affine.identity(), tile_size_m=0.0, overlap_m=1.0)


def test_schema_names_match_image_chain() -> None:
    from tan_gis.features.extract import LAYERS

    assert tuple(LAYERS) == FEATURE_LAYERS


def test_shipped_spec_matches_schema() -> None:
    """reference_db/schema_v<N>.json is the schema module written out; they must not drift."""
    from tan_gis.refdb.schema import METADATA_KEYS

    spec_path = Path(__file__).resolve().parents[1] / "reference_db" / f"schema_v{SCHEMA_VERSION}.json"
    spec = json.loads(spec_path.read_text())
    assert spec["schema_version"] == SCHEMA_VERSION
    assert spec["layers"] == {
        n: {"geometry_type": s.geometry_type, "columns": dict(s.columns)} for n, s in COLUMNS.items()
    }
    assert spec["metadata_table"]["keys"] == list(METADATA_KEYS)
    from tan_gis.refdb.schema import OPTIONAL_LAYERS

    assert list(spec["optional_layers"]) == list(OPTIONAL_LAYERS)
    from tan_gis.refdb.schema import CLASSIFIER_MODEL_COLUMNS, CLASSIFIER_MODELS

    models = spec["classifier_models_table"]
    assert models["name"] == CLASSIFIER_MODELS
    assert list(models["columns"]) == list(CLASSIFIER_MODEL_COLUMNS)


def test_a_junction_kept_by_two_tiles_on_both_sides_of_their_seam_is_kept_once() -> None:
    # two tiles saw the same junction from different windows and placed it 0.15 m apart, each
    # copy in its own core (cores [0, 100) and [100, 200) in x); a second junction 3 m from the
    # first, in the same tile, is a different one and stays
    crs = UTM33

    def tile(points: list[tuple[float, float]], sigmas: list[float]) -> dict[str, gpd.GeoDataFrame]:
        layers = {name: empty_layer(name, crs) for name in FEATURE_LAYERS}
        layers["intersections"] = gpd.GeoDataFrame(
            {
                "intersection_id": np.arange(len(points)),
                "n_branches": 3,
                "branch_azimuths_deg": "[0, 90, 270]",
                "branch_angles_deg": "[90, 180, 90]",
                "sigma_m": sigmas,
                "class": "road",
                "source": "test",
                "epoch": "",
                "confidence": 0.7,
            },
            geometry=gpd.points_from_xy(*np.array(points).T),
            crs=crs,
        )
        return layers

    west = tile([(99.95, 50.0), (99.95, 47.0)], [0.4, 0.4])
    east = tile([(100.10, 50.0)], [0.3])
    cores = [(0.0, 0.0, 100.0, 100.0), (100.0, 0.0, 200.0, 100.0)]
    merged = merge_tiles([west, east], cores, crs)["intersections"]
    assert len(merged) == 2
    xs = sorted(merged.geometry.x.round(2))
    assert xs == [99.95, 100.1]  # the east copy (smaller sigma) kept, the other junction too
    assert list(merged.intersection_id) == [0, 1]
    assert len(merge_tiles([west, east], cores, crs, dedupe_m=0.0)["intersections"]) == 3


@pytest.mark.parametrize("kwargs", [{"dedupe_m": float("nan")}, {"tol_m": -1.0}])
def test_merge_tiles_refuses_impossible_distances(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValidationError, match=next(iter(kwargs))):
        merge_tiles([], [], UTM33, **kwargs)


def test_build_refuses_a_bad_crs_before_reading_anything(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tan_gis.refdb.build_io as bio

    src = tmp_path / "roads.geojson"
    _grid_roads(4).to_crs(4326).to_file(src, driver="GeoJSON")

    def no_reading(*a: object, **k: object) -> None:
        raise AssertionError("an input was read before the CRS was checked")

    monkeypatch.setattr(bio, "read_vector_file", no_reading)
    with pytest.raises(CRSError, match=r"--crs\) 'junk' is not a coordinate reference system"):
        build_reference_db(tmp_path / "x.gpkg", roads=[src], crs="junk")
    with pytest.raises(CRSError, match="expected a projected"):
        build_reference_db(tmp_path / "x.gpkg", roads=[src], crs="EPSG:4326")
    assert not (tmp_path / "x.gpkg").exists()


def test_build_refuses_inputs_too_far_apart_for_one_utm_zone(tmp_path: Path) -> None:
    # roads at 15° E and at 45° E: the UTM zone of their centre (30° E) was taken before
    a, b = tmp_path / "a.geojson", tmp_path / "b.geojson"
    _grid_roads(3).to_crs(4326).to_file(a, driver="GeoJSON")
    far = _grid_roads(3).set_crs(None, allow_override=True).set_crs("EPSG:32638", allow_override=True)
    far.to_crs(4326).to_file(b, driver="GeoJSON")
    with pytest.raises(ValidationError, match=r"span .* of longitude .* give --crs"):
        build_reference_db(tmp_path / "x.gpkg", roads=[a, b])
    assert not (tmp_path / "x.gpkg").exists()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1.0])
def test_imagery_params_refuse_non_finite_tiling(value: float) -> None:
    from tan_gis.refdb.build_io import ImageryParams

    with pytest.raises(ValidationError, match=r"overlap_m \(--overlap-m\)"):
        ImageryParams(overlap_m=value)
    with pytest.raises(ValidationError, match=r"tile_size_m \(--tile-size-m\)"):
        ImageryParams(tile_size_m=value if value != -1.0 else 0.0)
