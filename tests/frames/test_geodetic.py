from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pyproj import Transformer

from tan_gis.frames import (
    WGS84_A,
    WGS84_B,
    WGS84_E2,
    WGS84_F,
    R_ecef_enu,
    R_ecef_ned,
    ecef_to_enu,
    ecef_to_geodetic,
    ecef_to_ned,
    enu_to_ecef,
    geodetic_to_ecef,
    is_rotation,
    ned_to_ecef,
)

# One ulp of an ECEF coordinate at the Earth's radius is 2**-30 m = 9.3e-10 m: the floor of any
# float64 round trip through ECEF. The round trips below are held to 4 ulp (3.7e-9 m); the
# benchmark measures the worst case over 1e6 points (2.9e-9 m).
ULP_EARTH = 2.0**-30
lat_st = st.floats(-90, 90)
lon_st = st.floats(-180, 180)
h_st = st.floats(-1000, 50_000)


def test_wgs84_constants() -> None:
    assert WGS84_A == 6378137.0
    assert 1 / WGS84_F == pytest.approx(298.257223563, rel=1e-15)
    assert WGS84_B == pytest.approx(6356752.314245179, abs=1e-9)
    assert WGS84_E2 == pytest.approx(0.00669437999014, rel=1e-12)


@pytest.mark.parametrize(
    ("lat", "lon", "h", "xyz"),
    [
        (0, 0, 0, (WGS84_A, 0, 0)),
        (0, 90, 0, (0, WGS84_A, 0)),
        (0, 180, 100, (-(WGS84_A + 100), 0, 0)),
        (90, 0, 0, (0, 0, WGS84_B)),
        (-90, 0, 10, (0, 0, -(WGS84_B + 10))),
    ],
)
def test_known_points(lat: float, lon: float, h: float, xyz: tuple[float, float, float]) -> None:
    np.testing.assert_allclose(geodetic_to_ecef(lat, lon, h), xyz, atol=1e-8)
    la, lo, hh = ecef_to_geodetic(np.array(xyz, dtype=float))
    assert la == pytest.approx(lat, abs=1e-12)
    assert hh == pytest.approx(h, abs=1e-8)
    if abs(lat) < 90:
        assert ((lo - lon + 180) % 360) - 180 == pytest.approx(0, abs=1e-12)


@given(lat_st, lon_st, h_st)
def test_geodetic_round_trip(lat: float, lon: float, h: float) -> None:
    la, lo, hh = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h))
    assert abs(hh - h) <= 4 * ULP_EARTH
    assert abs(np.radians(la - lat)) <= 1e-15  # rad; ~6e-9 m on the ground at most
    if abs(lat) < 89.999:
        dlon = ((lo - lon + 180) % 360) - 180
        assert abs(np.radians(dlon)) * np.cos(np.radians(lat)) * WGS84_A <= 4 * ULP_EARTH


@given(st.floats(-7e6, 7e6), st.floats(-7e6, 7e6), st.floats(-7e6, 7e6))
def test_ecef_round_trip(x: float, y: float, z: float) -> None:
    xyz = np.array([x, y, z])
    if np.linalg.norm(xyz) < 6.0e6:  # the method is for points near the Earth's surface and above
        return
    back = geodetic_to_ecef(*ecef_to_geodetic(xyz))
    assert np.max(np.abs(back - xyz)) <= 4 * ULP_EARTH * max(1.0, np.linalg.norm(xyz) / WGS84_A)


def test_agrees_with_pyproj(rng: np.random.Generator) -> None:
    lat, lon, h = rng.uniform(-90, 90, 1000), rng.uniform(-180, 180, 1000), rng.uniform(-500, 10000, 1000)
    t = Transformer.from_crs(4979, 4978, always_xy=True)
    x, y, z = t.transform(lon, lat, h)
    np.testing.assert_allclose(geodetic_to_ecef(lat, lon, h), np.column_stack([x, y, z]), atol=1e-6)
    la, _, hh = ecef_to_geodetic(np.column_stack([x, y, z]))
    np.testing.assert_allclose(hh, h, atol=1e-6)
    np.testing.assert_allclose(la, lat, atol=1e-11)


@given(lat_st, lon_st)
def test_local_frames_are_rotations(lat: float, lon: float) -> None:
    assert is_rotation(R_ecef_ned(lat, lon), atol=1e-12)
    assert is_rotation(R_ecef_enu(lat, lon), atol=1e-12)


def test_ned_enu_axes() -> None:
    lat0, lon0, h0 = 45.0, 10.0, 200.0
    up = geodetic_to_ecef(lat0, lon0, h0 + 100.0)
    np.testing.assert_allclose(ecef_to_ned(up, lat0, lon0, h0), [0, 0, -100], atol=1e-8)
    np.testing.assert_allclose(ecef_to_enu(up, lat0, lon0, h0), [0, 0, 100], atol=1e-8)
    north = geodetic_to_ecef(lat0 + 1e-4, lon0, h0)
    ned = ecef_to_ned(north, lat0, lon0, h0)
    assert ned[0] > 11.0 and abs(ned[1]) < 1e-6  # 1e-4 deg of latitude is ~11.1 m
    east = geodetic_to_ecef(lat0, lon0 + 1e-4, h0)
    enu = ecef_to_enu(east, lat0, lon0, h0)
    assert enu[0] > 7.8 and abs(enu[1]) < 1e-3


def test_enu_agrees_with_proj_topocentric(rng: np.random.Generator) -> None:
    lat0, lon0, h0 = -34.9, 138.6, 50.0
    pts = geodetic_to_ecef(
        lat0 + rng.uniform(-0.1, 0.1, 100), lon0 + rng.uniform(-0.1, 0.1, 100), rng.uniform(0, 3000, 100)
    )
    topo = Transformer.from_pipeline(f"+proj=topocentric +ellps=WGS84 +lat_0={lat0} +lon_0={lon0} +h_0={h0}")
    e, n, u = topo.transform(pts[:, 0], pts[:, 1], pts[:, 2])
    np.testing.assert_allclose(ecef_to_enu(pts, lat0, lon0, h0), np.column_stack([e, n, u]), atol=1e-6)


@given(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.floats(-1e4, 1e4))
def test_local_round_trips(a: float, b: float, c: float) -> None:
    p = np.array([a, b, c])
    np.testing.assert_allclose(
        ecef_to_ned(ned_to_ecef(p, 12.0, -70.0, 30.0), 12.0, -70.0, 30.0), p, atol=1e-8
    )
    np.testing.assert_allclose(ecef_to_enu(enu_to_ecef(p, -60.0, 5.0, 0.0), -60.0, 5.0, 0.0), p, atol=1e-8)


EXTENDED = np.finfo(np.longdouble).nmant > np.finfo(np.float64).nmant


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is plain double on this platform")
@given(lat_st, lon_st, h_st)
def test_precise_round_trip_within_1e9_m(lat: float, lon: float, h: float) -> None:
    la, lo, hh = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h, precise=True), precise=True)
    assert abs(hh - h) <= 1e-9
    assert abs(np.radians(la - lat)) * WGS84_A <= 1e-9
    if abs(lat) < 89.999:
        dlon = ((lo - lon + 180) % 360) - 180
        assert abs(np.radians(dlon)) * np.cos(np.radians(lat)) * WGS84_A <= 1e-9


@pytest.mark.skipif(not EXTENDED, reason="np.longdouble is plain double on this platform")
@given(st.floats(-7e6, 7e6), st.floats(-7e6, 7e6), st.floats(-7e6, 7e6))
def test_precise_ecef_round_trip_within_1e9_m(x: float, y: float, z: float) -> None:
    xyz = np.array([x, y, z])
    if np.linalg.norm(xyz) < 6.0e6:
        return
    la, lo, hh = ecef_to_geodetic(xyz, precise=True)
    back = geodetic_to_ecef(la, lo, hh, precise=True)
    # Latitude and longitude come back as float64 *degrees*, whose own spacing near 180° is
    # 2.8e-14° = 3.2e-9 m on the ground: that representation limit is added to the 1e-9 m.
    degree_ulp_m = (np.spacing(abs(la)) + np.spacing(abs(lo))) * np.pi / 180 * WGS84_A
    assert np.linalg.norm(back - xyz) <= 1e-9 + degree_ulp_m
