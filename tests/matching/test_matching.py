"""Association modules on synthetic features: intersections, lines, ambiguity, degeneracy."""

from __future__ import annotations

import json
from dataclasses import replace

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
from pyproj import CRS
from shapely.geometry import LineString, Point
from shapely.ops import substring

from tan_gis.matching.intersections import (
    IntersectionSet,
    _branch_rotation,
    _branch_rotations,
    match_intersections,
)
from tan_gis.matching.lines import (
    _dist_at,
    distance_field,
    distance_map,
    line_evidence,
    polish_lines,
    refine_lines,
    sample_lines,
    search_lines,
)
from tan_gis.matching.register import RegistrationParams, register_features
from tan_gis.matching.result import FailedRegistration, Rigid2D
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.query import Region

UTM = CRS.from_epsg(32754)
C = (280_000.0, 6_135_000.0)
TRUE = Rigid2D(np.radians(2.5), 27.0, -19.0, *C)  # prior footprint → DB


def _irregular_intersections(rng: np.random.Generator, n: int = 120) -> IntersectionSet:
    xy = np.column_stack([rng.uniform(-400, 400, n), rng.uniform(-400, 400, n)]) + C
    az = tuple(
        np.sort(rng.choice(np.arange(0, 360, 5.0), size=rng.integers(3, 5), replace=False)) for _ in range(n)
    )
    return IntersectionSet(xy, az)


def test_the_inverse_undoes_the_motion() -> None:
    p = np.array([[C[0] + 100, C[1] - 50]])
    np.testing.assert_allclose(TRUE.inverse().apply(TRUE.apply(p)), p, atol=1e-9)


def test_intersection_polygon_recovers_the_correction(rng: np.random.Generator) -> None:
    db = _irregular_intersections(rng)
    near = np.flatnonzero(np.hypot(*(db.xy - C).T) < 200)[:7]
    assert len(near) >= 4
    inv = TRUE.inverse()
    fxy = inv.apply(db.xy[near]) + rng.normal(0, 0.5, (len(near), 2))
    faz = [
        ((db.azimuths[k] + np.degrees(TRUE.theta_rad)) % 360)[1:]
        if j == 0
        else (db.azimuths[k] + np.degrees(TRUE.theta_rad)) % 360
        for j, k in enumerate(near)
    ]  # one lost branch
    extra = np.column_stack([rng.uniform(-150, 150, 3), rng.uniform(-150, 150, 3)]) + C  # false detections
    frame = IntersectionSet(np.vstack([fxy, extra]), (*faz, *(np.array([10.0, 100.0, 200.0]),) * 3))
    best, second = match_intersections(frame, db, C, radius_m=150.0, yaw_range_deg=15.0)
    assert best is not None and best.size >= len(near) - 1
    moved = best.correction.apply(fxy)
    assert np.median(np.hypot(*(moved - db.xy[near]).T)) < 1.0
    assert abs(np.degrees(best.correction.theta_rad - TRUE.theta_rad)) < 0.5
    assert second is None or second.size <= best.size - 2


def test_self_similar_grid_is_refused() -> None:
    g = np.arange(-6, 7) * 60.0
    xx, yy = np.meshgrid(g, g)
    db = IntersectionSet(
        np.column_stack([xx.ravel(), yy.ravel()]) + C, (np.array([0.0, 90.0, 180.0, 270.0]),) * xx.size
    )
    block = np.flatnonzero((np.abs(xx.ravel()) <= 60) & (np.abs(yy.ravel()) <= 60))
    frame = IntersectionSet(db.xy[block] + (12.0, -7.0), (np.array([0.0, 90.0, 180.0, 270.0]),) * len(block))
    best, second = match_intersections(frame, db, C, radius_m=150.0, yaw_range_deg=15.0)
    assert best is not None and second is not None
    assert second.size >= best.size - 1  # one block over matches as well: ambiguous
    # the same frame with a tight prior (radius below the block size) is unique
    best, second = match_intersections(frame, db, C, radius_m=30.0, yaw_range_deg=15.0)
    assert best is not None and second is None
    assert best.correction.shift_m == pytest.approx(np.hypot(12.0, 7.0), abs=0.5)


def _curvy_roads() -> list[LineString]:
    t = np.linspace(0, 1, 200)
    roads = [
        LineString(np.column_stack([C[0] - 400 + 800 * t, C[1] + 60 * np.sin(6 * t)])),
        LineString(np.column_stack([C[0] - 100 + 40 * np.cos(5 * t), C[1] - 400 + 800 * t])),
        LineString(np.column_stack([C[0] - 400 + 800 * t, C[1] - 200 + 150 * t**2])),
        LineString(np.column_stack([C[0] + 150 + 30 * t, C[1] - 400 + 800 * t])),
    ]
    return roads


def test_line_search_and_refinement_recover_the_correction(rng: np.random.Generator) -> None:
    db = _curvy_roads()
    pts = sample_lines(db, 2.0)
    pts = pts[np.hypot(*(pts - C).T) < 150]
    frame = TRUE.inverse().apply(pts) + rng.normal(0, 0.5, pts.shape)
    hyp = search_lines(frame, db, C, radius_m=100.0, yaw_range_deg=8.0)
    assert hyp is not None and hyp.distinctiveness > 1.5
    assert np.hypot(hyp.correction.tx - TRUE.tx, hyp.correction.ty - TRUE.ty) < 6.0
    fit = refine_lines(frame, db, hyp.correction)
    assert fit is not None
    assert np.hypot(fit.correction.tx - TRUE.tx, fit.correction.ty - TRUE.ty) < 0.2  # from 0.5 m noise
    assert abs(np.degrees(fit.correction.theta_rad - TRUE.theta_rad)) < 0.05
    assert np.sqrt(fit.covariance[1, 1]) < 0.5 and np.isfinite(fit.covariance).all()


def _region(roads: list[LineString]) -> Region:
    layers = layers_from_vectors(crs=UTM, source="test", roads=gpd.GeoDataFrame(geometry=roads, crs=UTM))
    return Region.from_layers(layers)


def _frame_layers(lines: list[LineString]) -> dict[str, gpd.GeoDataFrame]:
    empty_pts = gpd.GeoDataFrame({"branch_azimuths_deg": []}, geometry=[], crs=UTM)
    return {"intersections": empty_pts, "road_centrelines": gpd.GeoDataFrame(geometry=lines, crs=UTM)}


def test_single_straight_road_is_refused() -> None:
    road = LineString([(C[0] - 500, C[1]), (C[0] + 500, C[1])])
    frame = [LineString([(C[0] - 300, C[1] - 10), (C[0] + 300, C[1] - 10)])]
    out = register_features(_frame_layers(frame), _region([road]), C, sigma_h_m=30.0, sigma_yaw_deg=3.0)
    assert isinstance(out, FailedRegistration) and not out
    assert "ambiguous" in out.reason or "one direction" in out.reason


def test_featureless_frame_fails_clearly() -> None:
    out = register_features(_frame_layers([]), _region(_curvy_roads()), C, sigma_h_m=30.0, sigma_yaw_deg=3.0)
    assert isinstance(out, FailedRegistration)
    assert "line samples" in out.reason


def _curvy_frame(db: list[LineString], radius_m: float = 150.0) -> list[LineString]:
    """The DB lines within ``radius_m`` of ``C``, as the frame sees them (in its frame, ``TRUE`` undone)."""
    window = Point(C).buffer(radius_m)
    return [
        LineString(TRUE.inverse().apply(np.asarray(g.intersection(window).coords)))
        for g in db
        if g.intersects(window) and g.intersection(window).geom_type == "LineString"
    ]


def test_register_features_on_curvy_roads(rng: np.random.Generator) -> None:
    db = _curvy_roads()
    frame = _curvy_frame(db)
    out = register_features(_frame_layers(frame), _region(db), C, sigma_h_m=40.0, sigma_yaw_deg=3.0)
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert np.hypot(corr.tx - TRUE.tx, corr.ty - TRUE.ty) < 0.5
    assert "lines" in details["modules"] and "refine" in details["modules"]
    json.dumps({k: v for k, v in details.items() if k != "covariance"}, default=str)


def test_line_evidence_penalises_db_roads_left_unseen() -> None:
    # DB: a road along x and a cross-road at x = +60; the frame (placed by the prior at the
    # truth) sees both. Moved 40 m along the road, the frame's road still fits forwards, but the
    # DB's cross-road is in view with no frame evidence there: the backward cost rises.
    db = [
        LineString([(C[0] - 500, C[1]), (C[0] + 500, C[1])]),
        LineString([(C[0] + 60, C[1] - 300), (C[0] + 60, C[1] + 300)]),
    ]
    frame = [
        LineString([(C[0] - 140, C[1]), (C[0] + 140, C[1])]),
        LineString([(C[0] + 60, C[1] - 100), (C[0] + 60, C[1] + 100)]),
    ]
    fp = Point(C).buffer(130.0)
    pts = sample_lines(frame, 2.0)
    at_truth = line_evidence(pts, frame, db, Rigid2D(0.0, 0.0, 0.0, *C), fp)
    slid = line_evidence(pts, frame, db, Rigid2D(0.0, 40.0, 0.0, *C), fp)
    assert at_truth.backward_fraction > 0.95 and at_truth.forward_inliers == at_truth.n_forward
    assert at_truth.n_backward > 100
    assert slid.backward_fraction < 0.9 and slid.backward_m2 > 10 * max(at_truth.backward_m2, 1.0)
    assert slid.cost > at_truth.cost


def test_refine_cost_is_lower_at_the_truth(rng: np.random.Generator) -> None:
    db = _curvy_roads()
    pts = sample_lines(db, 2.0)
    pts = pts[np.hypot(*(pts - C).T) < 150]
    frame = TRUE.inverse().apply(pts) + rng.normal(0, 0.3, pts.shape)
    good = refine_lines(frame, db, TRUE)
    # a start 30 m off the truth along x converges elsewhere or back; either way its cost is not lower
    off = refine_lines(frame, db, Rigid2D(TRUE.theta_rad, TRUE.tx + 30.0, TRUE.ty, *C))
    assert good is not None and off is not None
    assert good.cost_m2 < 0.1 * 9.0 * len(frame)  # 0.3 m noise: well below the 3 m truncation
    assert off.cost_m2 >= good.cost_m2 - 1e-6


def _two_places(wiggle_m: float) -> tuple[list[LineString], list[LineString]]:
    """The curvy roads within 120 m of the truth, and a copy 250 m east whose vertices are
    displaced by up to ``wiggle_m`` (a shorter-wavelength wiggle than a rigid motion can
    absorb): every frame sample still lies within 2 m of both, but the copy fits looser."""
    window = Point(C).buffer(120.0)
    near = [g.intersection(window) for g in _curvy_roads() if g.intersects(window)]
    parts = [p for g in near for p in shapely.get_parts(g) if p.length > 20]
    copy = []
    for p in parts:
        xy = np.asarray(shapely.segmentize(p, 1.0).coords)
        d = wiggle_m * np.column_stack([np.sin(2 * np.pi * xy[:, 1] / 30), np.sin(2 * np.pi * xy[:, 0] / 30)])
        copy.append(LineString(xy + d + np.array([250.0, 0.0])))
    frame = [LineString(TRUE.inverse().apply(np.asarray(p.coords))) for p in parts]
    return parts + copy, frame


# The two-places frames have ~170 samples (340 m of road) for a 300 m search, under the default
# evidence floor per metre of search radius: these tests are about the arbitration, so they
# lower it.
SMALL = RegistrationParams(min_samples_per_radius=0.0)


def test_equal_inliers_but_a_looser_fit_is_not_a_rival() -> None:
    db, frame = _two_places(1.0)
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL
    )
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert np.hypot(corr.tx - TRUE.tx, corr.ty - TRUE.ty) < 0.5
    assert max(f["cost_m2"] for f in details["fits"]) > 3 * details["refine"]["cost_m2"]
    # counting inliers alone (the rule before the robust cost) calls it ambiguous
    inliers_only = RegistrationParams(
        min_rival_cost_ratio=float("inf"), min_cost_margin=0.0, min_samples_per_radius=0.0
    )
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=inliers_only
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason


def test_an_exact_copy_elsewhere_is_ambiguous() -> None:
    db, frame = _two_places(0.0)
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason


def test_near_perfect_fits_at_two_places_are_ambiguous() -> None:
    # A copy 250 m east that leaves every sample 0.2–0.4 m off: without the noise floor its cost
    # is many times the exact fit's and the fix would be taken; both are near-perfect fits.
    db, frame = _two_places(0.4)
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    no_floor = RegistrationParams(cost_floor_m2=0.0, min_samples_per_radius=0.0)
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=no_floor
    )
    assert not isinstance(out, FailedRegistration), out
    assert np.hypot(out[0].tx - TRUE.tx, out[0].ty - TRUE.ty) < 0.5


def test_db_roads_in_view_that_the_frame_does_not_show_are_refused() -> None:
    # The frame sees two crossing roads of the DB's four in its view; the other two are there in
    # the DB and absent from the frame.
    db = _curvy_roads()
    window = Point(C).buffer(150.0)
    seen = db[:2]
    frame = [LineString(TRUE.inverse().apply(np.asarray(g.intersection(window).coords))) for g in seen]
    fp = Point(C).buffer(160.0)
    kw = dict(sigma_h_m=40.0, sigma_yaw_deg=3.0, footprint=fp)
    out = register_features(_frame_layers(frame), _region(db), C, **kw)  # type: ignore[arg-type]
    assert not isinstance(out, FailedRegistration), out
    assert np.hypot(out[0].tx - TRUE.tx, out[0].ty - TRUE.ty) < 0.5
    explained = out[1]["refine"]["db_in_view_explained"]
    assert 0.1 < explained < 0.8
    strict = RegistrationParams(min_db_explained=0.9)
    out = register_features(_frame_layers(frame), _region(db), C, params=strict, **kw)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "of the DB lines in its view" in out.reason, out


def test_distance_field_matches_the_distance_map_and_its_gradient(rng: np.random.Generator) -> None:
    db = _curvy_roads()
    bounds = (C[0] - 150.0, C[1] - 150.0, C[0] + 150.0, C[1] + 150.0)
    field = distance_field(db, bounds, 0.5, max_m=8.0)
    dm = distance_map(db, bounds, 0.5, max_m=8.0)
    xy = np.column_stack([rng.uniform(-120, 120, 5000), rng.uniform(-120, 120, 5000)]) + C
    d, gx, gy = field.sample(xy, 8.0)
    np.testing.assert_allclose(d, dm.sample(xy, outside_m=8.0), atol=0.02)
    # the gradient is the distance's slope (finite differences, away from the lines' ridges)
    h = 0.2
    fx = (
        dm.sample(xy + np.array([h, 0.0]), outside_m=8.0) - dm.sample(xy - np.array([h, 0.0]), outside_m=8.0)
    ) / (2 * h)
    fy = (
        dm.sample(xy + np.array([0.0, h]), outside_m=8.0) - dm.sample(xy - np.array([0.0, h]), outside_m=8.0)
    ) / (2 * h)
    smooth = (d > 1.5) & (d < 7.0) & (np.hypot(fx, fy) > 0.9)
    assert smooth.sum() > 100
    assert np.median(np.abs(gx[smooth] - fx[smooth])) < 0.05
    assert np.median(np.abs(gy[smooth] - fy[smooth])) < 0.05
    # clipped at 3 m: the distance stops at 3 and the gradient vanishes there
    d3, gx3, _ = field.sample(xy, 3.0)
    assert d3.max() <= 3.0 and np.all(gx3[d3 >= 3.0] == 0.0)
    assert not field.covers(xy, 40.0) and field.covers(xy, 20.0)


def test_coarse_to_fine_headings_find_the_full_search_s_place(rng: np.random.Generator) -> None:
    db = _curvy_roads()
    pts = sample_lines(db, 2.0)
    pts = pts[np.hypot(*(pts - C).T) < 150]
    odd = Rigid2D(np.radians(3.0), 27.0, -19.0, *C)  # a heading between two coarse (even) steps
    frame = odd.inverse().apply(pts) + rng.normal(0, 0.3, pts.shape)
    full = search_lines(frame, db, C, radius_m=100.0, yaw_range_deg=8.0, refine_yaw=False)
    fast = search_lines(frame, db, C, radius_m=100.0, yaw_range_deg=8.0)
    assert full is not None and fast is not None
    assert np.degrees(full.correction.theta_rad) == pytest.approx(3.0, abs=1e-6)
    assert np.degrees(fast.correction.theta_rad) == pytest.approx(3.0, abs=1e-6)
    assert fast.score == pytest.approx(full.score, rel=1e-5)
    assert np.hypot(fast.correction.tx - full.correction.tx, fast.correction.ty - full.correction.ty) < 1e-6


def test_vectorised_branch_rotations_match_the_per_pair_search() -> None:
    # random branch sets, and DB copies of the frame's rotated by 30° with 5° noise (so that many
    # pairs are compatible): the array version finds the same pairs and the same rotations
    rng = np.random.default_rng(0)
    fa = tuple(np.sort(rng.uniform(0, 360, rng.integers(1, 5))) for _ in range(40))
    da = tuple(np.sort(rng.uniform(0, 360, rng.integers(1, 6))) for _ in range(40))
    da = da + tuple((f + rng.normal(0, 5, len(f)) + 30) % 360 for f in fa)
    fi, dj = (g.ravel() for g in np.meshgrid(np.arange(len(fa)), np.arange(len(da)), indexing="ij"))
    fast = _branch_rotations(fa, da, fi, dj, 15.0)
    slow = np.array(
        [
            np.nan if (r := _branch_rotation(fa[i], da[j], 15.0)) is None else r
            for i, j in zip(fi, dj, strict=True)
        ]
    )
    assert np.isfinite(slow).sum() > 40
    assert np.array_equal(np.isfinite(fast), np.isfinite(slow))
    assert np.allclose(fast[np.isfinite(fast)], slow[np.isfinite(slow)], atol=1e-9)


def test_line_evidence_distances_are_exact_to_half_the_densification() -> None:
    # KD-tree distances to lines densified every 0.5 m: within 0.25 m of the exact distance,
    # clipped at 3 m, and the clip for points with nothing near
    lines = [LineString([(0, 0), (100, 0)]), LineString([(50, -40), (50, 40)])]
    xy = np.array([[10.0, 1.0], [50.3, 20.0], [70.0, -2.5], [20.0, 30.0], [80.0, 0.0]])
    exact = np.minimum(shapely.distance(shapely.points(xy), shapely.MultiLineString(lines)), 3.0)
    got = _dist_at(lines, xy, 0.5, 3.0)
    assert np.all(np.abs(got - exact) <= 0.25 + 1e-9) and got[3] == 3.0
    assert np.all(_dist_at([], xy, 0.5, 3.0) == 3.0)


def test_polish_recovers_the_correction_on_exact_distances() -> None:
    # DB vertices on a 0.5 m lattice (a DB drawn from a 0.5 m orthophoto); noise-free frame
    # samples; a start 0.4 m and 0.2° off: the polish lands within centimetres of the truth.
    db = [LineString(np.round(np.asarray(g.coords) / 0.5) * 0.5 + 0.25) for g in _curvy_roads()]
    pts = sample_lines(db, 2.0)
    pts = pts[np.hypot(*(pts - C).T) < 150]
    frame = TRUE.inverse().apply(pts)
    start = Rigid2D(TRUE.theta_rad + np.radians(0.2), TRUE.tx + 0.3, TRUE.ty - 0.25, *C)
    fit = polish_lines(frame, db, start)
    assert fit is not None
    assert np.hypot(fit.correction.tx - TRUE.tx, fit.correction.ty - TRUE.ty) < 0.03
    assert abs(np.degrees(fit.correction.theta_rad - TRUE.theta_rad)) < 0.01
    assert fit.inliers == len(frame) and fit.cost_m2 < 0.01 * len(frame)
    assert np.isfinite(fit.covariance).all() and np.sqrt(fit.covariance[1, 1]) < 0.5
    assert polish_lines(frame[:5], db, start) is None


def test_a_short_stretch_of_road_is_not_enough() -> None:
    db = _curvy_roads()
    window = Point(C).buffer(150.0)
    full = [LineString(TRUE.inverse().apply(np.asarray(g.intersection(window).coords))) for g in db[:2]]
    out = register_features(_frame_layers(full), _region(db), C, sigma_h_m=40.0, sigma_yaw_deg=3.0)
    assert not isinstance(out, FailedRegistration), out
    short = [substring(g, 0.0, 80.0) for g in full]  # 2 × 80 m of road
    n = len(sample_lines(short, 2.0))
    assert 20 <= n < RegistrationParams().min_line_samples
    out = register_features(_frame_layers(short), _region(db), C, sigma_h_m=40.0, sigma_yaw_deg=3.0)
    assert isinstance(out, FailedRegistration) and "too little line evidence" in out.reason, out
    # the full frame is enough for a 120 m search, not for one wider than it has samples
    n_full = len(sample_lines(full, 2.0))
    wide = (n_full + 30) / 3.0  # search radius = 3 σ > n_full metres
    out = register_features(_frame_layers(full), _region(db), C, sigma_h_m=wide, sigma_yaw_deg=3.0)
    assert isinstance(out, FailedRegistration) and "too little line evidence" in out.reason, out


def test_a_frame_refused_by_its_hypotheses_runs_no_basin_probes() -> None:
    # An exact copy 250 m east is a rival among the coarse hypotheses' fits: the probes could
    # only add rivals, so they are skipped, and the decision is the one taken without probes.
    db, frame = _two_places(0.0)
    out = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason
    assert out.details["refine"]["probes"] == 0
    assert np.isnan(out.details["refine"]["db_in_view_explained"])  # not measured
    no_probes = RegistrationParams(probe_m=0.0, min_samples_per_radius=0.0)
    ref = register_features(
        _frame_layers(frame), _region(db), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=no_probes
    )
    assert isinstance(ref, FailedRegistration) and ref.reason == out.reason


def test_a_frame_that_passes_its_hypotheses_checks_is_probed() -> None:
    db = _curvy_roads()
    frame = _curvy_frame(db)
    out = register_features(_frame_layers(frame), _region(db), C, sigma_h_m=40.0, sigma_yaw_deg=3.0)
    assert not isinstance(out, FailedRegistration), out
    assert out[1]["refine"]["probes"] == 4
    assert 0.0 <= out[1]["refine"]["db_in_view_explained"] <= 1.0


@pytest.mark.parametrize("bad", [0.0, -0.5, float("nan")])
def test_register_frame_refuses_a_bad_working_grid(bad: float) -> None:
    from affine import Affine

    from tan_gis._errors import ValidationError
    from tan_gis.camera import PinholeCamera
    from tan_gis.frames import Pose
    from tan_gis.imagery.raster import GeoImage
    from tan_gis.matching import register_frame

    cam = PinholeCamera(64, 48, 50.0, 50.0, 31.5, 23.5, name="tiny")
    frame = GeoImage(
        np.zeros((48, 64), np.float32), np.ones((48, 64), bool), Affine.identity(), None, 1.0, "f"
    )
    prior = Pose(-34.9, 138.6, 300.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValidationError, match="work_gsd_m"):
        register_frame(frame, cam, prior, _region(_curvy_roads()), height_m=0.0, work_gsd_m=bad)


def test_register_frame_extracts_on_the_working_grid_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    from affine import Affine

    import tan_gis.matching.register as reg
    from tan_gis.camera import PinholeCamera
    from tan_gis.frames import Pose
    from tan_gis.imagery.raster import GeoImage

    seen: list[object] = []

    class Stop(Exception):
        pass

    def fake_extract(image: GeoImage, **kw: object) -> None:
        seen.append(kw.get("work_gsd_m"))
        raise Stop

    monkeypatch.setattr(reg, "extract_features", fake_extract)
    cam = PinholeCamera(64, 48, 50.0, 50.0, 31.5, 23.5, name="tiny")
    frame = GeoImage(
        np.zeros((48, 64), np.float32), np.ones((48, 64), bool), Affine.identity(), None, 1.0, "f"
    )
    prior = Pose(-34.9, 141.0, 300.0, 0.0, 0.0, 0.0)
    for gsd in (None, 0.6):
        with pytest.raises(Stop):
            reg.register_frame(frame, cam, prior, _region(_curvy_roads()), height_m=0.0, work_gsd_m=gsd)
    assert seen == [None, 0.6]


def _woods_near_the_truth() -> list[shapely.Polygon]:
    """Two irregular woods inside the frame's view of ``_two_places`` (DB coordinates), none at
    the copy 250 m east."""
    t = np.linspace(0.0, 2 * np.pi, 40, endpoint=False)
    out = []
    for (x, y), r in (((C[0] - 40.0, C[1] + 35.0), 25.0), ((C[0] + 50.0, C[1] - 30.0), 18.0)):
        rho = r * (1.0 + 0.3 * np.sin(3 * t) + 0.15 * np.cos(5 * t))
        out.append(shapely.Polygon(np.column_stack([x + rho * np.cos(t), y + rho * np.sin(t)])))
    return out


def _with_woods(source: str) -> tuple[dict[str, gpd.GeoDataFrame], Region]:
    db, frame = _two_places(0.0)
    woods = _woods_near_the_truth()
    layers = layers_from_vectors(
        crs=UTM,
        source=source,
        roads=gpd.GeoDataFrame(geometry=db, crs=UTM),
        forest=gpd.GeoDataFrame(geometry=woods, crs=UTM),
    )
    f = _frame_layers(frame)
    edges = [LineString(TRUE.inverse().apply(np.asarray(w.exterior.coords))) for w in woods]
    f["vegetation_edges"] = gpd.GeoDataFrame(geometry=edges, crs=UTM)
    return f, Region.from_layers(layers)


def _fixed_at_the_truth_by_the_vegetation(out: object) -> dict[str, object]:
    """The details of ``out``, a fix within 0.5 m of ``TRUE`` with the vegetation among its modules."""
    assert not isinstance(out, FailedRegistration), out
    corr, details = out  # type: ignore[misc]
    assert np.hypot(corr.tx - TRUE.tx, corr.ty - TRUE.ty) < 0.5
    assert "vegetation" in details["modules"]
    return details  # type: ignore[no-any-return]


def test_vegetation_edges_of_an_imagery_db_break_a_tie_between_two_road_places() -> None:
    # The roads alone fit the truth and an exact copy 250 m east equally (ambiguous); the woods
    # of the imagery DB, which the frame shows too, lie only at the truth.
    frame, region = _with_woods("imagery:ortho.tif")
    kw = dict(sigma_h_m=100.0, sigma_yaw_deg=3.0)
    off = RegistrationParams(min_samples_per_radius=0.0, vegetation_tiebreak=False)
    out = register_features(frame, region, C, params=off, **kw)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    details = _fixed_at_the_truth_by_the_vegetation(register_features(frame, region, C, params=SMALL, **kw))  # type: ignore[arg-type]
    assert "ambiguous" in details["tiebreak"]["lines_refusal"]


def test_vegetation_edges_of_a_map_do_not_break_ties() -> None:
    # the same woods as a map's forest outlines (not drawn by the image chain): still refused
    frame, region = _with_woods("osm")
    out = register_features(frame, region, C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL)
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    assert "tiebreak" not in out.details


def test_a_vegetation_fit_away_from_every_road_place_is_not_taken() -> None:
    # The imagery DB's woods drawn 30 m east of where the roads put them (a misregistered or
    # changed vegetation layer) and far more vegetation edge than road in the frame: the
    # vegetation run alone fixes where the woods are, more than 5 m from both places the roads
    # fit; that fix would be false, and the tie-break refuses it.
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 2 * np.pi, 60, endpoint=False)
    woods = []
    for _ in range(7):
        x, y = C[0] + rng.uniform(-90, 90), C[1] + rng.uniform(-90, 90)
        r, a, ph = rng.uniform(12, 22), rng.uniform(0.1, 0.35, 3), rng.uniform(0, 6.3, 3)
        rho = r * (
            1 + a[0] * np.sin(2 * t + ph[0]) + a[1] * np.sin(3 * t + ph[1]) + a[2] * np.cos(5 * t + ph[2])
        )
        woods.append(shapely.Polygon(np.column_stack([x + rho * np.cos(t), y + rho * np.sin(t)])))
    db, frame_roads = _two_places(0.0)
    layers = layers_from_vectors(
        crs=UTM,
        source="imagery:ortho.tif",
        roads=gpd.GeoDataFrame(geometry=db, crs=UTM),
        forest=gpd.GeoDataFrame(geometry=[shapely.affinity.translate(w, 30.0, 0.0) for w in woods], crs=UTM),
    )
    frame = _frame_layers(frame_roads)
    edges = [LineString(TRUE.inverse().apply(np.asarray(w.exterior.coords))) for w in woods]
    frame["vegetation_edges"] = gpd.GeoDataFrame(geometry=edges, crs=UTM)
    out = register_features(
        frame, Region.from_layers(layers), C, sigma_h_m=100.0, sigma_yaw_deg=3.0, params=SMALL
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    reason = out.details["tiebreak"]["reason"]
    assert "from every place the lines fitted" in reason
    assert float(reason.split(" lies ")[1].split(" m ")[0]) > 10.0


def _woods_only_frame(source: str) -> tuple[dict[str, gpd.GeoDataFrame], Region]:
    """A frame that shows no road, only the two woods of :func:`_woods_near_the_truth` (their
    edges as the image chain's vegetation edges), and a DB with the roads and the woods."""
    f, region = _with_woods(source)
    f["road_centrelines"] = f["road_centrelines"].iloc[:0]
    return f, region


def test_the_vegetation_edges_of_an_imagery_db_fix_a_frame_without_roads() -> None:
    frame, region = _woods_only_frame("imagery:ortho.tif")
    params = RegistrationParams(min_samples_per_radius=0.0, min_line_samples=60)
    kw = dict(sigma_h_m=30.0, sigma_yaw_deg=3.0)
    off = register_features(frame, region, C, params=replace(params, vegetation_evidence=False), **kw)  # type: ignore[arg-type]
    assert isinstance(off, FailedRegistration) and "0 line samples" in off.reason, off
    details = _fixed_at_the_truth_by_the_vegetation(register_features(frame, region, C, params=params, **kw))  # type: ignore[arg-type]
    assert "0 line samples" in details["vegetation_evidence"]["lines_refusal"]
    # the stricter inlier test applies: 120 m of edge the DB does not have (a field boundary
    # that changed) leaves 78 % of the samples on DB features, under the 80 % needed, where the
    # lines' own 30 % would pass
    clutter = LineString([(C[0] - 60.0, C[1] - 200.0), (C[0] + 60.0, C[1] - 200.0)])
    frame["vegetation_edges"] = pd.concat(
        [frame["vegetation_edges"], gpd.GeoDataFrame(geometry=[clutter], crs=UTM)], ignore_index=True
    )
    out = register_features(frame, region, C, params=params, **kw)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and "with the vegetation edges: only" in out.reason, out
    loose = replace(params, vegetation_min_inlier_fraction=0.5)
    assert not isinstance(register_features(frame, region, C, params=loose, **kw), FailedRegistration)  # type: ignore[arg-type]


def test_a_maps_forest_outlines_are_no_vegetation_evidence() -> None:
    frame, region = _woods_only_frame("osm")
    params = RegistrationParams(min_samples_per_radius=0.0, min_line_samples=60)
    out = register_features(frame, region, C, sigma_h_m=30.0, sigma_yaw_deg=3.0, params=params)
    assert isinstance(out, FailedRegistration) and "vegetation_evidence" not in out.details, out
