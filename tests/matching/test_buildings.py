"""The building tie-break: DB building outlines against the frame's image edges."""

from __future__ import annotations

from dataclasses import replace

import geopandas as gpd
import numpy as np
import pytest
import shapely
from affine import Affine
from pyproj import CRS
from rasterio.features import rasterize
from shapely.geometry import LineString

from tan_gis._errors import ValidationError
from tan_gis.imagery.raster import GeoImage
from tan_gis.matching.edges import edge_map, outline_contrast, outline_samples
from tan_gis.matching.register import RegistrationParams, register_features
from tan_gis.matching.result import FailedRegistration, Rigid2D
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.query import Region
from tan_gis.refdb.schema import BUILDINGS
from tests.matching.test_matching import SMALL, TRUE, UTM, C, _frame_layers, _two_places

GSD = 0.5
HALF = 140.0  # the frame image covers C ± 140 m under the prior


def _houses(seed: int, n: int = 14) -> list[shapely.Polygon]:
    """``n`` rotated rectangles 8–20 m a side within 110 m of ``C`` (DB metres), seeded."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x, y = C[0] + rng.uniform(-100, 100), C[1] + rng.uniform(-100, 100)
        w, h = rng.uniform(8, 20, 2)
        box = shapely.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        out.append(shapely.affinity.rotate(box, rng.uniform(0, 90), origin="centroid"))
    return out


def _frame_image(roofs_db: list[shapely.Polygon], seed: int = 0) -> GeoImage:
    """A grey frame under the prior (pixels of ``GSD`` over ``C`` ± ``HALF``) whose roofs are
    ``roofs_db`` (DB metres) seen through the true motion, on a noisy background."""
    n = int(2 * HALF / GSD)
    transform = Affine(GSD, 0.0, C[0] - HALF, 0.0, -GSD, C[1] + HALF)
    rng = np.random.default_rng(seed)
    img = 0.45 + 0.03 * rng.standard_normal((n, n))
    inv = TRUE.inverse()
    shapes = [
        (shapely.Polygon(inv.apply(np.asarray(p.exterior.coords))), 0.8 if k % 2 else 0.2)
        for k, p in enumerate(roofs_db)
    ]
    if shapes:
        roofs = rasterize(shapes, out_shape=(n, n), transform=transform, fill=0.0, dtype="float32")
        img = np.where(roofs > 0, roofs + 0.03 * rng.standard_normal((n, n)), img)
    return GeoImage(img.astype(np.float32), np.ones((n, n), bool), transform, UTM, GSD, "synthetic frame")


def _region(roads: list[LineString], houses: list[shapely.Polygon]) -> Region:
    layers = layers_from_vectors(
        crs=UTM,
        source="test",
        roads=gpd.GeoDataFrame(geometry=roads, crs=UTM),
        buildings=gpd.GeoDataFrame({"height": ["6 m"] * len(houses)}, geometry=houses, crs=UTM)
        if houses
        else None,
    )
    return Region.from_layers(layers)


EAST = np.array([250.0, 0.0])  # where _two_places puts its copy of the roads
KW = dict(sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL)


def _shifted(polys: list[shapely.Polygon], d: np.ndarray) -> list[shapely.Polygon]:
    return [shapely.affinity.translate(p, *d) for p in polys]


def test_outlines_run_along_the_roof_edges_only_at_the_right_placement() -> None:
    houses = _houses(1)
    edges = edge_map(_frame_image(houses))
    assert edges is not None
    xy = outline_samples(houses)
    right, n = outline_contrast(edges, xy, TRUE)
    off = Rigid2D(TRUE.theta_rad, TRUE.tx + 37.0, TRUE.ty - 23.0, TRUE.cx, TRUE.cy)
    wrong, m = outline_contrast(edges, xy, off)
    assert n > 1000 and m > 1000
    assert right > 4.0 and wrong < 1.5  # relative to the frame's mean gradient
    # outlines outside the frame give nothing to measure
    far = Rigid2D(0.0, 5000.0, 0.0, *C)
    assert outline_contrast(edges, xy, far) == (pytest.approx(np.nan, nan_ok=True), 0)


def test_outline_samples_cover_every_ring_of_every_part() -> None:
    hole = shapely.Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(4, 4), (6, 4), (6, 6), (4, 6)]])
    two = shapely.MultiPolygon([shapely.box(20, 0, 22, 2), shapely.box(30, 0, 32, 2)])
    pts = outline_samples([hole, two], step_m=0.5)
    assert len(pts) >= (40 + 8 + 8 + 8) / 0.5  # 64 m of rings, every 0.5 m at most
    on_hole = (np.abs(pts[:, 0] - 5) <= 1.0 + 1e-9) & (np.abs(pts[:, 1] - 5) <= 1.0 + 1e-9)
    assert on_hole.any() and (pts[:, 0] > 29).any()
    assert outline_samples([]).shape == (0, 2)


def test_a_frame_with_too_little_valid_area_has_no_edge_map() -> None:
    img = _frame_image([])
    valid = np.zeros(img.valid.shape, bool)
    valid[:20, :20] = True
    tiny = GeoImage(img.data, valid, img.transform, img.crs, img.gsd_m, "tiny")
    assert edge_map(tiny) is None


def test_the_buildings_break_a_tie_between_two_road_places() -> None:
    # The roads alone fit the truth and an exact copy 250 m east equally (ambiguous); the DB's
    # buildings differ at the two places, and the frame shows those at the truth.
    roads, frame_lines = _two_places(0.0)
    houses = _houses(1)
    region = _region(roads, houses + _shifted(_houses(2), EAST))
    frame = _frame_layers(frame_lines)
    image = _frame_image(houses)
    out = register_features(frame, region, C, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out  # no image
    out = register_features(frame, region, C, image=image, **KW)  # type: ignore[arg-type]
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert np.hypot(corr.tx - TRUE.tx, corr.ty - TRUE.ty) < 0.5
    rec = details["buildings"]["rivals"]
    assert rec["picked"] in ("winner", "rival") and max(rec["contrast"]) > 2.0
    # switched off (and the outline resolver, which weighs the same outlines): refused as before
    off = replace(SMALL, building_tiebreak=False, outline_resolve=False)
    out = register_features(frame, region, C, image=image, **{**KW, "params": off})  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason


def test_the_buildings_can_overrule_the_lines_winner() -> None:
    # The copy 250 m east fits the roads a little worse (wiggled by 0.4 m), so the lines'
    # winner is the truth; but the frame shows the buildings the DB has at the copy: the
    # buildings move the fix there, and it passes the checks of any winner.
    roads, frame_lines = _two_places(0.4)
    houses = _houses(1)
    region = _region(roads, _houses(2) + _shifted(houses, EAST))
    out = register_features(
        _frame_layers(frame_lines),
        region,
        C,
        image=_frame_image(houses),
        **KW,  # type: ignore[arg-type]
    )
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert np.hypot(corr.tx - TRUE.tx - EAST[0], corr.ty - TRUE.ty - EAST[1]) < 1.0
    assert details["buildings"]["swapped"] and details["buildings"]["rivals"]["picked"] == "rival"
    assert details["buildings"]["after_swap"]["picked"] == "winner"


def _refused_by_the_buildings(db_houses: list[shapely.Polygon], seen: list[shapely.Polygon]) -> str:
    """The building tie-break's reason for leaving the two-places tie unbroken, with
    ``db_houses`` in the DB and ``seen`` (DB metres) on the frame's image."""
    roads, frame_lines = _two_places(0.0)
    frame = _frame_layers(frame_lines)
    out = register_features(frame, _region(roads, db_houses), C, image=_frame_image(seen), **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    return str(out.details["buildings"]["rivals"]["reason"])


def test_buildings_repeated_at_both_places_decide_nothing() -> None:
    houses = _houses(1)
    assert "no placement stands out" in _refused_by_the_buildings(houses + _shifted(houses, EAST), houses)


def test_a_few_houses_at_the_frame_s_edge_decide_nothing() -> None:
    houses = _houses(1, n=1)
    reason = _refused_by_the_buildings(houses + _shifted(_houses(2, n=1), EAST), houses)
    assert "too few building outline samples" in reason


def test_the_vector_builder_keeps_footprints_and_their_heights() -> None:
    houses = [
        shapely.box(C[0], C[1], C[0] + 10, C[1] + 8),
        shapely.MultiPolygon([shapely.box(0, 0, 1, 1), shapely.box(5, 5, 6, 6)]),
    ]
    layers = layers_from_vectors(
        crs=UTM,
        source="osm:x",
        buildings=gpd.GeoDataFrame({"height": ["12 m", None]}, geometry=houses, crs=UTM),
    )
    b = layers[BUILDINGS]
    assert len(b) == 3 and (b.geom_type == "Polygon").all()
    assert b["height_m"].iloc[0] == 12.0 and b["height_m"].iloc[1:].isna().all()
    assert set(b["class"]) == {"building"} and set(b["source"]) == {"osm:x"}
    assert BUILDINGS not in layers_from_vectors(crs=UTM, source="osm:x")


@pytest.mark.parametrize(
    "field, value",
    [
        ("min_building_ratio", 0.9),
        ("min_building_ratio", np.nan),
        ("building_tolerance_m", -1.0),
        ("min_building_contrast", 0.0),
        ("min_building_samples", 0),
    ],
)
def test_bad_building_parameters_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValidationError, match=field):
        RegistrationParams(**{field: value})  # type: ignore[arg-type]


def test_a_frame_image_in_another_crs_is_refused() -> None:
    roads, frame_lines = _two_places(0.0)
    img = _frame_image([])
    other = GeoImage(img.data, img.valid, img.transform, CRS.from_epsg(32633), img.gsd_m, "frame.tif")
    with pytest.raises(ValidationError, match=r"frame\.tif.*region's CRS"):
        register_features(_frame_layers(frame_lines), _region(roads, []), C, image=other, **KW)  # type: ignore[arg-type]
