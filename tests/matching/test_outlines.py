"""The outline resolver: land parcels (and buildings) place a frame along a road that alone
cannot."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import shapely
from affine import Affine
from click.testing import CliRunner
from rasterio.features import rasterize
from shapely.geometry import LineString

from tan_gis._errors import FileFormatError, ValidationError
from tan_gis.imagery.raster import GeoImage
from tan_gis.matching import register
from tan_gis.matching.edges import EdgeMap, edge_map, outline_contrast, outline_contrasts, outline_samples
from tan_gis.matching.lines import LineFit, sample_lines
from tan_gis.matching.register import RegistrationParams, _lines_move_max_m, _slide_turn, register_features
from tan_gis.matching.result import FailedRegistration, Rigid2D
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.io import read_vector_file
from tan_gis.refdb.query import Region
from tan_gis.refdb.schema import PARCELS
from tests.matching.test_matching import SMALL, TRUE, UTM, C, _frame_layers

GSD = 0.5
HALF = 140.0  # the frame image covers C ± 140 m under the prior
KW = dict(sigma_h_m=30.0, sigma_yaw_deg=3.0, params=SMALL)
ROAD = LineString([(C[0] - 600, C[1] + 5), (C[0] + 600, C[1] - 5)])  # DB metres, nearly east


def _parcels(seed: int, n: int = 40) -> list[shapely.Polygon]:
    """Irregular fields (a Voronoi tiling of ``n`` seeded points) over C ± 400 m."""
    rng = np.random.default_rng(seed)
    pts = shapely.MultiPoint(np.column_stack([rng.uniform(-400, 400, n), rng.uniform(-400, 400, n)]) + C)
    box = shapely.box(C[0] - 400, C[1] - 400, C[0] + 400, C[1] + 400)
    return [c.intersection(box) for c in shapely.get_parts(shapely.voronoi_polygons(pts))]


def _frame_image(fields_db: list[shapely.Polygon], seed: int = 0) -> GeoImage:
    """A grey frame under the prior whose fields are ``fields_db`` (DB metres) seen through the
    true motion, each of its own tone, on sensor noise."""
    n = int(2 * HALF / GSD)
    transform = Affine(GSD, 0.0, C[0] - HALF, 0.0, -GSD, C[1] + HALF)
    rng = np.random.default_rng(seed)
    inv = TRUE.inverse()
    shapes = [
        (shapely.Polygon(inv.apply(np.asarray(p.exterior.coords))), float(t))
        for p, t in zip(fields_db, rng.uniform(0.25, 0.75, len(fields_db)), strict=True)
    ]
    img = rasterize(shapes, out_shape=(n, n), transform=transform, fill=0.5, dtype="float32")
    img = img + 0.03 * rng.standard_normal((n, n)).astype(np.float32)
    return GeoImage(img, np.ones((n, n), bool), transform, UTM, GSD, "synthetic frame")


def _region(parcels: list[shapely.Polygon] | None) -> Region:
    layers = layers_from_vectors(
        crs=UTM,
        source="test",
        roads=gpd.GeoDataFrame(geometry=[ROAD], crs=UTM),
        parcels=gpd.GeoDataFrame(geometry=parcels, crs=UTM) if parcels else None,
    )
    return Region.from_layers(layers)


def _frame(half_length_m: float) -> dict[str, gpd.GeoDataFrame]:
    """The frame's features: the DB road within ``half_length_m`` of C, seen under the prior."""
    near = ROAD.intersection(shapely.box(C[0] - half_length_m, C[1] - 50, C[0] + half_length_m, C[1] + 50))
    return _frame_layers([LineString(TRUE.inverse().apply(np.asarray(shapely.segmentize(near, 2.0).coords)))])


def _error_m(corr: Rigid2D) -> float:
    return float(np.hypot(*(corr.apply(np.array([C])) - TRUE.apply(np.array([C])))[0]))


def test_the_batched_contrast_is_the_mean_edge_under_each_motion() -> None:
    fields = _parcels(1)
    edges = edge_map(_frame_image(fields))
    assert edges is not None
    xy = outline_samples(fields)
    th, tx, ty = np.array([TRUE.theta_rad, 0.01]), np.array([TRUE.tx, 40.0]), np.array([TRUE.ty, -3.0])
    many, n = outline_contrasts(edges, xy, th, tx, ty, C)
    for k in range(2):
        # the reference in float64: samples taken back to the prior placement, onto pixels
        back = Rigid2D(th[k], tx[k], ty[k], *C).inverse().apply(xy)
        a = edges.to_pixel
        col, row = a.a * back[:, 0] + a.b * back[:, 1] + a.c, a.d * back[:, 0] + a.e * back[:, 1] + a.f
        ci, ri = np.floor(col).astype(int), np.floor(row).astype(int)
        ok = (ci >= 0) & (ri >= 0) & (ci < edges.core.shape[1]) & (ri < edges.core.shape[0])
        ok[ok] = edges.core[ri[ok], ci[ok]]
        # float32 pixel coordinates: a sample on a pixel boundary may fall on its neighbour
        assert many[k] == pytest.approx(edges.magnitude[ri[ok], ci[ok]].mean(), rel=1e-3)
        assert abs(n[k] - ok.sum()) <= 0.002 * ok.sum()
        assert outline_contrast(edges, xy, Rigid2D(th[k], tx[k], ty[k], *C)) == (many[k], n[k])
    assert many[0] > 2.0 > many[1]  # the fields' edges only under the true motion


def test_the_contrast_of_no_samples_or_no_motions() -> None:
    edges = edge_map(_frame_image(_parcels(1)))
    assert edges is not None
    xy = outline_samples(_parcels(1))
    g, n = outline_contrasts(edges, xy[:0], np.array([0.0]), np.array([0.0]), np.array([0.0]), C)
    assert np.isnan(g).all() and n.tolist() == [0]
    g, n = outline_contrasts(edges, xy, np.zeros(0), np.zeros(0), np.zeros(0), C)
    assert g.shape == n.shape == (0,)


def test_a_sample_on_a_pixel_boundary_is_in_the_pixel_it_starts() -> None:
    # (0, 0) is the corner of the top-left pixel: a sample at a whole pixel coordinate belongs
    # to the pixel to its right and below, at even and odd columns alike
    n = 40
    mag = np.tile(np.arange(n, dtype=np.float32), (n, 1))  # the magnitude is the column
    edges = EdgeMap(mag, np.ones((n, n), bool), ~Affine(1.0, 0.0, 0.0, 0.0, -1.0, float(n)))
    xs = np.arange(2.0, 30.0)  # metres = pixel columns; row 10 of the image is y = n - 10
    xy = np.column_stack([xs, np.full(xs.size, n - 10.5)])
    for x, want in zip(xs, xs, strict=True):
        g, _ = outline_contrasts(edges, xy[xs == x], np.zeros(1), np.zeros(1), np.zeros(1), (0.0, 0.0))
        assert g[0] == want


def test_the_edge_map_of_a_colour_frame_is_that_of_its_luminance() -> None:
    grey = _frame_image(_parcels(1))
    rng = np.random.default_rng(4)
    tint = rng.uniform(0.8, 1.2, 3).astype(np.float32)
    data = np.clip(grey.data * tint, 0.0, 1.0)  # three bands of another weight each
    colour = replace(grey, data=np.ascontiguousarray(data, dtype=np.float32))
    lum = replace(grey, data=colour.grey[..., None])
    a, b = edge_map(colour), edge_map(lum)
    assert a is not None and b is not None
    np.testing.assert_allclose(a.magnitude, b.magnitude, atol=1e-4)
    np.testing.assert_array_equal(a.core, b.core)


def test_a_cache_makes_the_frames_edge_map_once(monkeypatch: pytest.MonkeyPatch) -> None:
    # register_frame's colour and dark-ridge passes run on the same working image
    made: list[GeoImage] = []

    def counted(image: GeoImage, **kw: float) -> object:
        made.append(image)
        return edge_map(image, **kw)

    monkeypatch.setattr(register, "edge_map", counted)
    frame, image, region = _frame(220.0), _frame_image(_parcels(1)), _region(_parcels(1))
    cache: dict[str, object] = {}
    first = register_features(frame, region, C, image=image, cache=cache, **KW)  # type: ignore[arg-type]
    again = register_features(frame, region, C, image=image, cache=cache, **KW)  # type: ignore[arg-type]
    assert len(made) == 1
    assert not isinstance(first, FailedRegistration) and not isinstance(again, FailedRegistration)
    assert first[0] == again[0]
    register_features(frame, region, C, image=image, **KW)  # type: ignore[arg-type]
    assert len(made) == 2  # without a cache, each call makes its own
    other = _frame_image(_parcels(1), seed=5)  # another image: the cache's map is not its own
    register_features(frame, region, C, image=other, cache=cache, **KW)  # type: ignore[arg-type]
    assert len(made) == 3 and made[-1] is other


def test_the_batched_contrast_is_the_same_in_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    # OpenCV's remap takes maps under 2^15 on a side: more samples or motions go in blocks
    from tan_gis.matching import edges as edges_mod

    fields = _parcels(2)
    edges = edge_map(_frame_image(fields))
    assert edges is not None
    xy = outline_samples(fields)
    rng = np.random.default_rng(3)
    th, tx, ty = rng.uniform(-0.05, 0.05, 50), rng.uniform(-30, 30, 50), rng.uniform(-30, 30, 50)
    whole = outline_contrasts(edges, xy, th, tx, ty, C)
    monkeypatch.setattr(edges_mod, "_REMAP_MAX", 7)
    blocks = outline_contrasts(edges, xy, th, tx, ty, C)
    np.testing.assert_array_equal(blocks[1], whole[1])
    np.testing.assert_allclose(blocks[0], whole[0], rtol=1e-12)
    assert len(xy) > 7 * 10 and (whole[1] > 0).all()
    # an edge map too large for remap: numpy's lookups of the same pixels
    monkeypatch.setattr(edges_mod, "_REMAP_IMAGE_MAX", 100)
    assert max(edges.core.shape) >= 100
    big = outline_contrasts(edges, xy, th, tx, ty, C)
    np.testing.assert_array_equal(big[1], whole[1])
    np.testing.assert_allclose(big[0], whole[0], rtol=1e-12)


def _imagery_region(fields: list[shapely.Polygon]) -> Region:
    """The road and, as an imagery DB draws them, the fields' boundaries as vegetation edges
    (no buildings, no parcels)."""
    layers = layers_from_vectors(
        crs=UTM,
        source="imagery:ortho.tif",
        roads=gpd.GeoDataFrame(geometry=[ROAD], crs=UTM),
        forest=gpd.GeoDataFrame(geometry=fields, crs=UTM),
    )
    return Region.from_layers(layers)


def test_an_imagery_dbs_vegetation_edges_place_a_frame_along_its_one_road() -> None:
    fields = _parcels(1)
    frame, image, region = _frame(220.0), _frame_image(fields), _imagery_region(fields)
    off = replace(SMALL, vegetation_outlines=False)
    out = register_features(frame, region, C, image=image, **{**KW, "params": off})  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out  # the road slides along itself
    out = register_features(frame, region, C, image=image, **KW)  # type: ignore[arg-type]
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert _error_m(corr) < 1.0
    assert "outlines" in details["modules"] and details["outline_resolve"]["contrast"] >= 2.0
    # a map's forest outlines are not the image chain's vegetation edges: not scanned
    mapped = layers_from_vectors(
        crs=UTM,
        source="osm",
        roads=gpd.GeoDataFrame(geometry=[ROAD], crs=UTM),
        forest=gpd.GeoDataFrame(geometry=fields, crs=UTM),
    )
    out = register_features(frame, Region.from_layers(mapped), C, image=image, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out


def test_parcels_place_a_frame_along_its_one_road() -> None:
    frame, image = _frame(220.0), _frame_image(_parcels(1))
    out = register_features(frame, _region(None), C, image=image, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out  # one straight road: it slides along itself
    out = register_features(frame, _region(_parcels(1)), C, image=image, **KW)  # type: ignore[arg-type]
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert _error_m(corr) < 1.0
    assert "outlines" in details["modules"] and details["outline_resolve"]["picked"] == "winner"
    assert details["outline_resolve"]["contrast"] > 2.0
    # at the fix itself the outlines still stand out as the scan said
    assert details["outline_resolve"]["contrast_at_fix"] >= SMALL.min_building_contrast
    # one straight road pins nothing along itself: the lines may move the placement the most
    assert details["outline_resolve"]["lines_move_max_m"] == pytest.approx(2 * SMALL.outline_peak_m)
    # the along-road 1-σ is the resolver's, across the road the lines'
    sigmas = np.sqrt(np.linalg.eigvalsh(np.asarray(details["covariance"])[1:, 1:]))
    assert sigmas.max() == pytest.approx(SMALL.outline_sigma_m, rel=1e-6) and sigmas.min() < 0.3
    # switched off: refused as without parcels
    off = replace(SMALL, outline_resolve=False)
    out = register_features(frame, _region(_parcels(1)), C, image=image, **{**KW, "params": off})  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration)


def test_a_frame_of_too_little_road_is_fixed_only_by_the_parcels() -> None:
    # 170 m of road: under the 150 samples the lines need alone; the parcels decide or refuse
    frame, image = _frame(85.0), _frame_image(_parcels(1))
    out = register_features(frame, _region(_parcels(1)), C, image=image, **KW)  # type: ignore[arg-type]
    assert not isinstance(out, FailedRegistration), out
    assert _error_m(out[0]) < 1.0 and "outlines" in out[1]["modules"]
    out = register_features(frame, _region(_parcels(1)), C, **KW)  # type: ignore[arg-type]  # no image
    assert isinstance(out, FailedRegistration) and "too little line evidence" in out.reason
    # the frame shows other fields than the DB has: nothing stands out, refused
    out = register_features(frame, _region(_parcels(1)), C, image=_frame_image(_parcels(7)), **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "too little line evidence" in out.reason
    assert "did not place it" in out.reason


def test_fields_that_repeat_along_the_road_decide_nothing() -> None:
    # identical 40 m strips across the road: every 40 m along it the outlines fit as well
    strips = [shapely.box(C[0] + x, C[1] - 300, C[0] + x + 40, C[1] + 300) for x in range(-400, 400, 40)]
    frame, image = _frame(220.0), _frame_image(strips)
    out = register_features(frame, _region(strips), C, image=image, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out
    assert "stands out" in out.details["outline_resolve"]["reason"]


def test_the_vector_builder_keeps_parcels_one_polygon_per_part(tmp_path: Path) -> None:
    two = shapely.MultiPolygon([shapely.box(0, 0, 10, 10), shapely.box(20, 0, 30, 10)])
    layers = layers_from_vectors(crs=UTM, source="lpis:x", parcels=gpd.GeoDataFrame(geometry=[two], crs=UTM))
    p = layers[PARCELS]
    assert len(p) == 2 and (p.geom_type == "Polygon").all() and set(p["class"]) == {"parcel"}
    assert PARCELS not in layers_from_vectors(crs=UTM, source="x")
    lines = tmp_path / "lines.gpkg"
    gpd.GeoDataFrame(geometry=[ROAD], crs=UTM).to_file(lines)
    with pytest.raises(FileFormatError, match=r"parcels file .*lines\.gpkg.*Polygon"):
        read_vector_file(lines, kind="parcels")


def test_tan_db_build_takes_parcels(tmp_path: Path) -> None:
    import sqlite3

    from tan_gis.cli.db import db

    roads, parcels = tmp_path / "roads.gpkg", tmp_path / "fields ü.gpkg"
    gpd.GeoDataFrame(geometry=[ROAD], crs=UTM).to_file(roads)
    gpd.GeoDataFrame(geometry=_parcels(1), crs=UTM).to_file(parcels)
    out = tmp_path / "db.gpkg"
    res = CliRunner().invoke(db, ["build", "-o", str(out), "--roads", str(roads), "--parcels", str(parcels)],
                             obj={"progress": "none"})  # fmt: skip
    assert res.exit_code == 0, res.output
    con = sqlite3.connect(out)
    try:
        (n,) = con.execute("SELECT COUNT(*) FROM parcels").fetchone()
    finally:
        con.close()
    assert n == len(_parcels(1))


RADIUS = 300.0  # a road curving one way: an arc about ARC_O, through C heading east
ARC_O = np.array([C[0], C[1] - RADIUS])
_ARC_A = np.linspace(-0.9, 0.9, 600)  # radians from north about the centre
ARC = LineString(ARC_O + RADIUS * np.column_stack([np.sin(_ARC_A), np.cos(_ARC_A)]))


def _slid(s_m: float) -> Rigid2D:
    """The true motion slid ``s_m`` metres eastwards along the arc (turned about its centre)."""
    a = -s_m / RADIUS
    q = TRUE.apply(np.array([C]))[0] - ARC_O
    t = np.array([np.cos(a) * q[0] - np.sin(a) * q[1], np.sin(a) * q[0] + np.cos(a) * q[1]]) + ARC_O - C
    return Rigid2D(TRUE.theta_rad + a, float(t[0]), float(t[1]), *C)


def _fit_at(motion: Rigid2D) -> LineFit:
    return LineFit(motion, np.diag([1e-4, 0.1, 1.0]), 0.1, 200, 220, 10.0)


def test_fits_along_an_arc_turn_by_its_curvature() -> None:
    fits = [_fit_at(_slid(s)) for s in (-20.0, 0.0, 25.0)]
    u = np.array([1.0, 0.0])  # along the road at C
    # the frame's centre turns about the arc's centre at its own distance from it
    r = float(np.hypot(*(TRUE.apply(np.array([C]))[0] - ARC_O)))
    assert _slide_turn(fits[1], fits, u, SMALL) == pytest.approx(-1 / r, rel=0.02)
    # a straight road's rivals share the heading; a rival on a road 30 m across is not along it
    straight = [_fit_at(Rigid2D(TRUE.theta_rad, TRUE.tx + s, TRUE.ty, *C)) for s in (-20.0, 0.0, 25.0)]
    assert _slide_turn(straight[1], straight, u, SMALL) == 0.0
    across = _fit_at(Rigid2D(TRUE.theta_rad + 0.05, TRUE.tx + 3.0, TRUE.ty + 30.0, *C))
    assert _slide_turn(straight[1], [straight[1], across], u, SMALL) == 0.0


def test_parcels_place_a_frame_along_a_curved_road(monkeypatch: pytest.MonkeyPatch) -> None:
    # Two fits 20 m either side of the truth along the arc, headings 3.8° apart from it: the
    # scan must turn with the road (a straight scan at their heading sees blurred fields)
    near = ARC.intersection(shapely.box(C[0] - 220, C[1] - 80, C[0] + 220, C[1] + 80))
    samples = sample_lines([LineString(TRUE.inverse().apply(np.asarray(near.coords)))], 2.0)
    fits = [register._refine(samples, [ARC], _slid(s), 2.0, [], []) for s in (20.0, -20.0)]
    assert all(f is not None and _error_m(f.correction) > 15.0 for f in fits)
    fields = _parcels(1)
    edges, outlines = edge_map(_frame_image(fields)), outline_samples(fields)
    record: dict[str, object] = {}
    out = register._resolve_along(
        fits[0], [fits[1]], samples, [ARC], outlines, edges, [], [], 30.0, SMALL, record
    )
    assert out is not None, record
    assert _error_m(out.correction) < 0.5 and record["contrast"] > 2.0  # type: ignore[operator]
    r = float(np.hypot(*(TRUE.apply(np.array([C]))[0] - ARC_O)))
    # (its sign is the scan axis's, which points either way along the road)
    assert abs(record["turn_deg_per_100m"]) == pytest.approx(np.degrees(100 / r), rel=0.1)  # type: ignore[arg-type]
    monkeypatch.setattr(register, "_slide_turn", lambda *a: 0.0)  # scanned straight: refused
    assert (
        register._resolve_along(fits[0], [fits[1]], samples, [ARC], outlines, edges, [], [], 30.0, SMALL, {})
        is None
    )


def test_the_lines_may_move_the_placement_by_their_own_looseness() -> None:
    p = RegistrationParams()  # 3 σ, outlines 0.5 m, within [2.5 m, 5 m]
    assert _lines_move_max_m(0.1**2, p) == p.outline_peak_m  # lines that pin the axis: the shoulder
    assert _lines_move_max_m(0.87**2, p) == pytest.approx(3 * np.hypot(0.87, 0.5))  # 3.0 m
    assert _lines_move_max_m(np.inf, p) == 2 * p.outline_peak_m
    assert _lines_move_max_m(0.87**2, replace(p, outline_move_sigmas=0.0)) == p.outline_peak_m


@pytest.mark.parametrize(
    "field, value",
    [
        ("outline_scan_m", 0.0),
        ("outline_peak_m", np.nan),
        ("outline_sigma_m", -1.0),
        ("outline_across_m", 0.0),
        ("outline_theta_deg", -0.5),
        ("outline_min_line_samples", 0),
        ("outline_move_sigmas", -1.0),
    ],
)
def test_bad_outline_parameters_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValidationError, match=field):
        RegistrationParams(**{field: value})  # type: ignore[arg-type]
