"""The association's fast paths give what the plain formulations give (issue 6, speed round).

Every speed-up of this round was kept only if the decisions on the 360 cached benchmark frames
stayed the same, which needs the numbers to stay the same: these tests pin each fast path to a
plain reference written here (the formulation the code had before), bit for bit where the
arithmetic is the same, to rounding where it is not (the 3 × 3 solve).
"""

from __future__ import annotations

import json
from collections.abc import Callable

import geopandas as gpd
import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from pyproj import CRS
from shapely.geometry import LineString

from tan_gis.matching.lines import (
    DistanceField,
    LineFit,
    _block_mean,
    _present,
    _solve3,
    distance_field,
    refine_lines,
    sample_lines,
    search_lines,
)
from tan_gis.matching.register import _DB_SIDES, _db_side, register_features
from tan_gis.matching.result import FailedRegistration, Rigid2D
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.query import Region
from tan_gis.refdb.topology import grid_north_offset_deg
from tests.conftest import shared_file

UTM = CRS.from_epsg(32754)
C = (280_000.0, 6_135_000.0)
TRUE = Rigid2D(np.radians(2.5), 27.0, -19.0, *C)  # prior footprint → DB


def _roads() -> list[LineString]:
    t = np.linspace(0, 1, 200)
    return [
        LineString(np.column_stack([C[0] - 400 + 800 * t, C[1] + 60 * np.sin(6 * t)])),
        LineString(np.column_stack([C[0] - 100 + 40 * np.cos(5 * t), C[1] - 400 + 800 * t])),
        LineString(np.column_stack([C[0] - 400 + 800 * t, C[1] - 200 + 150 * t**2])),
        LineString(np.column_stack([C[0] + 150 + 30 * t, C[1] - 400 + 800 * t])),
    ]


def _frame(db: list[LineString], rng: np.random.Generator, radius_m: float = 150.0) -> NDArray[np.float64]:
    pts = sample_lines(db, 2.0)
    pts = pts[np.hypot(*(pts - C).T) < radius_m]
    return TRUE.inverse().apply(pts) + rng.normal(0, 0.5, pts.shape)


# --- the plain formulations (the code before this round), as references -----------------------


def _plain_lm(
    fun: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]],
    p0: NDArray[np.float64],
    f_scale: float,
    max_iter: int,
    tol_m: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    def rho(r: NDArray[np.float64]) -> float:
        return float(np.sum(np.log1p((r / f_scale) ** 2)))

    p = p0.copy()
    r, J = fun(p)
    cost = rho(r)
    lam = 1e-3
    for _ in range(max_iter):
        w = 1.0 / (1.0 + (r / f_scale) ** 2)
        Jw = J * w[:, None]
        A = Jw.T @ J
        g = Jw.T @ r
        diag = np.maximum(np.diag(A), 1e-12)
        accepted = converged = False
        for _ in range(8):
            step = np.linalg.solve(A + lam * np.diag(diag), -g)
            converged = abs(step[0]) < tol_m / 200.0 and np.hypot(step[1], step[2]) < tol_m
            if converged:
                break
            pn = p + step
            rn, Jn = fun(pn)
            cn = rho(rn)
            if cn <= cost:
                accepted = True
                break
            lam *= 4.0
        if converged or not accepted:
            break
        small = cost - cn <= 1e-9 * max(cost, 1.0)
        p, r, J, cost = pn, rn, Jn, cn
        lam = max(lam / 3.0, 1e-9)
        if small:
            break
    return p, r, J


def _plain_refine(
    pts: NDArray[np.float64], start: Rigid2D, field: DistanceField, clip_m: float, tol_m: float
) -> tuple[NDArray[np.float64], int, float]:
    """(θ, tx, ty), inliers and cost of the fit as :func:`refine_lines` computed them before."""
    cx, cy = start.cx, start.cy

    def fun(p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        q = Rigid2D(float(p[0]), float(p[1]), float(p[2]), cx, cy).apply(pts)
        rot = q - np.array([cx + p[1], cy + p[2]])
        r, gx, gy = field.sample(q, clip_m)
        return r, np.column_stack([gy * rot[:, 0] - gx * rot[:, 1], gx, gy])

    x, r, _ = _plain_lm(fun, np.array([start.theta_rad, start.tx, start.ty]), 1.0, 30, tol_m)
    return x, int(np.count_nonzero(r < 2.0)), float(np.sum(np.minimum(r, clip_m) ** 2))


# --- the tests ----------------------------------------------------------------------------------


def test_the_field_sampler_gives_the_samples_values_bit_for_bit(rng: np.random.Generator) -> None:
    db = _roads()
    field = distance_field(db, (C[0] - 150.0, C[1] - 150.0, C[0] + 150.0, C[1] + 150.0), 0.5, max_m=8.0)
    # inside, on the border, and outside the grid (the border value), 1300 points (3 remap rows)
    xy = np.column_stack([rng.uniform(-170, 170, 1300), rng.uniform(-170, 170, 1300)]) + C
    for clip in (3.0, 8.0, 20.0):
        want = field.sample(xy, clip)
        got = field.sampler(len(xy), clip)(np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]))
        for a, b in zip(want, got, strict=True):
            assert np.array_equal(a, b)
    # the sampler's buffers are reused: a second call at other points is not the first's answer
    at = field.sampler(len(xy), 3.0)
    first = at(xy[:, 0].copy(), xy[:, 1].copy())[0].copy()
    moved = xy + 5.0
    assert np.array_equal(at(moved[:, 0].copy(), moved[:, 1].copy())[0], field.sample(moved, 3.0)[0])
    assert not np.array_equal(first, field.sample(moved, 3.0)[0])


def test_the_written_out_3x3_solve_matches_numpy_and_refuses_singular_systems(
    rng: np.random.Generator,
) -> None:
    worst = 0.0
    for _ in range(2000):  # normal equations of the fits: θ column scaled by lever arms of ~150 m
        n = int(rng.integers(20, 400))
        dx, dy = rng.uniform(-150, 150, n), rng.uniform(-120, 120, n)
        gx, gy = rng.normal(size=n), rng.normal(size=n)
        J = np.column_stack([gy * dx - gx * dy, gx, gy])
        w = rng.random(n)
        A = (J * w[:, None]).T @ J
        g = (J * w[:, None]).T @ rng.normal(size=n)
        lam = 10 ** rng.uniform(-9, 3)
        diag = np.maximum(np.diag(A), 1e-12)
        want = np.linalg.solve(A + lam * np.diag(diag), -g)
        got = _solve3(A.tolist(), diag.tolist(), lam, (-g).tolist())
        assert got is not None
        worst = max(worst, float(np.max(np.abs(got - want)) / np.max(np.abs(want))))
    assert worst < 1e-10
    # a singular system (rank 1, no damping) is refused, not solved into infinities
    v = np.array([1.0, 2.0, 3.0])
    assert _solve3(np.outer(v, v).tolist(), [0.0, 0.0, 0.0], 0.0, [1.0, 0.0, 0.0]) is None
    assert _solve3([[0.0] * 3] * 3, [1e-12] * 3, 0.0, [1.0, 1.0, 1.0]) is None


@pytest.mark.parametrize(("dx", "dy", "dth"), [(0.0, 0.0, 0.0), (3.0, -2.0, 0.01), (-5.0, 4.0, -0.02)])
def test_the_fit_is_the_plain_fit(rng: np.random.Generator, dx: float, dy: float, dth: float) -> None:
    db = _roads()
    frame = _frame(db, rng)
    start = Rigid2D(TRUE.theta_rad + dth, TRUE.tx + dx, TRUE.ty + dy, *C)
    moved = start.apply(frame)
    lo, hi = moved.min(axis=0) - 32.0, moved.max(axis=0) + 32.0
    field = distance_field(db, (lo[0], lo[1], hi[0], hi[1]), 0.5, max_m=8.0)
    for clip, tol, pts in ((8.0, 0.05, frame[::2]), (3.0, 0.01, frame)):
        fit = refine_lines(pts, [], start, clip_m=clip, field=field, tol_m=tol)
        assert isinstance(fit, LineFit)
        x, inliers, cost = _plain_refine(pts, start, field, clip, tol)
        c = fit.correction
        np.testing.assert_allclose([c.theta_rad, c.tx, c.ty], x, rtol=0, atol=1e-9)
        assert fit.inliers == inliers
        assert fit.cost_m2 == pytest.approx(cost, rel=1e-12)
    # and it is a fit: from 5 m off it comes back to the truth
    assert np.hypot(fit.correction.tx - TRUE.tx, fit.correction.ty - TRUE.ty) < 0.5


def test_the_coarse_level_is_numpys_block_mean_bit_for_bit(rng: np.random.Generator) -> None:
    for shape in ((101, 203), (64, 64), (7, 3)):
        img = (rng.random(shape) ** 3).astype(np.float32)
        for f in (2, 3):
            hc, wc = shape[0] // f, shape[1] // f
            want = img[: hc * f, : wc * f].reshape(hc, f, wc, f).mean(axis=(1, 3))
            got = _block_mean(img, f)
            assert got.dtype == np.float32 and got.shape == (hc, wc)
            assert np.array_equal(got, want)


def test_present_filters_like_the_loop_it_replaces() -> None:
    geoms = [LineString([(0, 0), (1, 1)]), None, LineString(), shapely.Point(2, 2), shapely.Polygon()]
    want = [g for g in geoms if g is not None and not g.is_empty]
    for given in (geoms, tuple(geoms), iter(geoms)):
        got = _present(given)
        assert got.dtype == object and list(got) == want
    assert len(_present([])) == 0


def _region(roads: list[LineString]) -> Region:
    noded = list(shapely.get_parts(shapely.node(shapely.MultiLineString(roads))))  # crossings → intersections
    layers = layers_from_vectors(crs=UTM, source="test", roads=gpd.GeoDataFrame(geometry=noded, crs=UTM))
    return Region.from_layers(layers)


def test_the_db_side_is_kept_per_region_and_changes_no_result(rng: np.random.Generator) -> None:
    db = _roads()
    frame_lines = [LineString(_frame([g], rng, 1e9)) for g in db]  # the whole roads, moved
    frame = {
        "intersections": gpd.GeoDataFrame({"branch_azimuths_deg": []}, geometry=[], crs=UTM),
        "road_centrelines": gpd.GeoDataFrame(geometry=frame_lines, crs=UTM),
    }
    region = _region(db)
    side = _db_side(region)
    assert _db_side(region) is side and region in _DB_SIDES
    pts = region.layers["intersections"]
    assert len(side.lines) == len(region.layers["road_centrelines"]) > len(db)
    assert len(side.intersections) == len(pts) > 0
    # grid azimuths: the layer's true azimuths turned by the grid convergence there
    conv = grid_north_offset_deg(UTM, pts.geometry.x.to_numpy(), pts.geometry.y.to_numpy())
    assert np.all(np.abs(conv) > 0.1)
    for az, true, off in zip(side.intersections.azimuths, pts["branch_azimuths_deg"], conv, strict=True):
        want = (np.asarray(json.loads(true) if isinstance(true, str) else true, dtype=float) + off) % 360.0
        np.testing.assert_allclose(az, want, atol=1e-9)
    kw = dict(sigma_h_m=20.0, sigma_yaw_deg=3.0)
    first = register_features(frame, region, C, **kw)  # type: ignore[arg-type]
    again = register_features(frame, region, C, **kw)  # type: ignore[arg-type]
    fresh = register_features(frame, _region(db), C, **kw)  # type: ignore[arg-type]
    assert not isinstance(first, FailedRegistration), first
    for other in (again, fresh):
        assert not isinstance(other, FailedRegistration)
        assert other[0] == first[0]
        assert json.dumps(other[1]["refine"], sort_keys=True) == json.dumps(
            first[1]["refine"], sort_keys=True
        )
    assert np.hypot(first[0].tx - TRUE.tx, first[0].ty - TRUE.ty) < 0.5
    # the cache dies with its region
    n = len(_DB_SIDES)
    del region, side
    import gc

    gc.collect()
    assert len(_DB_SIDES) < n


@pytest.mark.realdata
def test_on_the_vegas_labelled_roads_the_fits_and_search_are_the_plain_ones(rng: np.random.Generator) -> None:
    path = shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")
    roads = gpd.read_file(path).to_crs(32611)
    db = [g for g in roads.geometry if g is not None and not g.is_empty]
    assert len(db) >= 5
    pts = sample_lines(db, 2.0)
    c0 = (float(pts[:, 0].mean()), float(pts[:, 1].mean()))
    truth = Rigid2D(np.radians(1.5), 6.0, -4.0, *c0)
    assert len(pts) > 100
    frame = truth.inverse().apply(pts) + rng.normal(0, 0.3, pts.shape)
    hyp = search_lines(frame, db, c0, radius_m=20.0, yaw_range_deg=4.0)
    assert hyp is not None
    start = hyp.correction
    moved = start.apply(frame)
    lo, hi = moved.min(axis=0) - 32.0, moved.max(axis=0) + 32.0
    field = distance_field(db, (lo[0], lo[1], hi[0], hi[1]), 0.5, max_m=8.0)
    fit = refine_lines(frame, [], start, clip_m=3.0, field=field, tol_m=0.01)
    assert fit is not None
    x, inliers, cost = _plain_refine(frame, start, field, 3.0, 0.01)
    np.testing.assert_allclose([fit.correction.theta_rad, fit.correction.tx, fit.correction.ty], x, atol=1e-9)
    assert fit.inliers == inliers and fit.cost_m2 == pytest.approx(cost, rel=1e-12)
    assert np.hypot(fit.correction.tx - truth.tx, fit.correction.ty - truth.ty) < 1.0
