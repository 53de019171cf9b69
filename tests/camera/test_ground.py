from __future__ import annotations

import numpy as np
import pytest
import rasterio
from affine import Affine
from hypothesis import given
from hypothesis import strategies as st
from rasterio.enums import ColorInterp

from tan_gis._errors import RasterError, ValidationError
from tan_gis.camera import (
    CAHVORCamera,
    Mount,
    PinholeCamera,
    footprint,
    gsd_at_pixel,
    intersect_dem,
    intersect_height,
    pixel_rays_ecef,
    pixel_to_ground,
    world_to_pixel,
)
from tan_gis.frames import Pose, ecef_to_geodetic, ecef_to_ned, geodetic_to_ecef
from tan_gis.imagery import DEM, read_dem
from tests.conftest import shared_file

DJI = PinholeCamera.from_sensor(3.61, 6.17, 2400, 1800, name="dji")
TOLEDO = Pose(41.59, -83.72, 190.0 + 120.0)


def corners_ned(cam: PinholeCamera, pose: Pose, ground: float) -> np.ndarray:
    px = np.array(
        [[-0.5, -0.5], [cam.width - 0.5, -0.5], [cam.width - 0.5, cam.height - 0.5], [-0.5, cam.height - 0.5]]
    )
    g = pixel_to_ground(cam, pose, px, height_m=ground)
    return ecef_to_ned(geodetic_to_ecef(g[:, 0], g[:, 1], g[:, 2]), pose.lat_deg, pose.lon_deg, ground)


def test_dji_footprint_at_120_m() -> None:
    c = corners_ned(DJI, TOLEDO, 190.0)
    width = np.linalg.norm(c[1] - c[0])
    height = np.linalg.norm(c[3] - c[0])
    # 120 m × 6.17 mm / 3.61 mm = 205.1 m across; 4:3 image with square pixels: 153.8 m along.
    assert width == pytest.approx(205.1, rel=2e-3)
    assert height == pytest.approx(153.8, rel=2e-3)
    # Nadir, heading North: the image top edge is the northern one, the right edge the eastern.
    assert c[0, 0] > 0 and c[3, 0] < 0 and c[1, 1] > 0 and c[0, 1] < 0
    assert gsd_at_pixel(DJI, TOLEDO, height_m=190.0) == pytest.approx(120.0 / DJI.fx, rel=1e-4)


def test_centre_pixel_straight_down() -> None:
    g = pixel_to_ground(DJI, TOLEDO, [[1199.5, 899.5]], height_m=190.0)[0]
    assert g[0] == pytest.approx(TOLEDO.lat_deg, abs=1e-10)
    assert g[1] == pytest.approx(TOLEDO.lon_deg, abs=1e-10)
    assert g[2] == pytest.approx(190.0, abs=1e-6)


def test_heading_east_turns_image() -> None:
    pose = Pose(TOLEDO.lat_deg, TOLEDO.lon_deg, TOLEDO.alt_m, yaw_deg=90.0)
    c = corners_ned(DJI, pose, 190.0)
    assert c[0, 1] > 0 and c[1, 1] > 0  # the top edge is now to the East


@given(st.floats(0, 2399), st.floats(0, 1799), st.floats(-8, 8), st.floats(-8, 8), st.floats(-180, 180))
def test_plane_round_trip(u: float, v: float, roll: float, pitch: float, yaw: float) -> None:
    pose = Pose(-34.9, 138.6, 600.0, roll, pitch, yaw)
    g = pixel_to_ground(DJI, pose, [[u, v]], height_m=20.0)
    assert g[0, 2] == pytest.approx(20.0, abs=1e-6)
    np.testing.assert_allclose(world_to_pixel(DJI, pose, g), [[u, v]], atol=1e-6)


def test_intersect_height_is_exact_on_curved_earth() -> None:
    # A ray 60° off nadir from 5 km reaches the ground ~8.7 km away, where the Earth has dropped ~6 m
    # below the tangent plane; the intersection must still land at exactly the target height.
    pose = Pose(10.0, 20.0, 5000.0)
    cam = PinholeCamera(100, 100, 50.0, 50.0, 49.5, 49.5, mount=Mount(pitch_deg=60.0))
    o, d = pixel_rays_ecef(cam, pose, [[49.5, 49.5]])
    t = intersect_height(o, d, 0.0)
    _, _, h = ecef_to_geodetic(o + t[:, None] * d)
    assert abs(h[0]) < 1e-6
    assert t[0] == pytest.approx(10_000.0, rel=2e-3)  # flat-Earth slant range 10 km


def test_ray_above_horizon_misses() -> None:
    cam = PinholeCamera(100, 100, 50.0, 50.0, 49.5, 49.5, mount=Mount(pitch_deg=100.0))
    g = pixel_to_ground(cam, Pose(0, 0, 100), [[49.5, 49.5]], height_m=0.0)
    assert np.isnan(g).all()
    with pytest.raises(ValidationError, match="do not reach the ground"):
        footprint(cam, Pose(0, 0, 100), height_m=0.0)


def test_needs_one_ground_model() -> None:
    with pytest.raises(ValidationError, match="exactly one"):
        pixel_to_ground(DJI, TOLEDO, [[0, 0]])


def _tilted_plane_dem() -> DEM:
    # A plane rising 10 m per 100 m towards the East, in UTM 54S around (-34.9, 138.6).
    from tan_gis.frames import to_projected

    e0, n0 = to_projected(-34.9, 138.6, 32754)
    cell = 5.0
    cols = np.arange(400)
    heights = np.tile(100.0 + 0.1 * (cols + 0.5) * cell, (400, 1))
    return DEM(heights, Affine(cell, 0, float(e0) - 1000, 0, -cell, float(n0) + 1000), 32754)


def test_dem_intersection_on_analytic_plane(rng: np.random.Generator) -> None:
    dem = _tilted_plane_dem()
    pose = Pose(-34.9, 138.6, 900.0, 2.0, -3.0, 40.0)
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
    px = rng.uniform([0, 0], [639, 479], (300, 2))
    g = pixel_to_ground(cam, pose, px, dem=dem)
    assert np.isfinite(g).all()
    from tan_gis.frames import to_projected

    x, _ = to_projected(g[:, 0], g[:, 1], 32754)
    expected = 100.0 + 0.1 * (x - dem.transform.c)
    np.testing.assert_allclose(g[:, 2], expected, atol=2e-3)  # DEM-vs-geodetic grid convergence is ~mm here
    np.testing.assert_allclose(world_to_pixel(cam, pose, g), px, atol=1e-4)


@pytest.mark.realdata
@pytest.mark.parametrize(
    ("name", "agl"),
    [("dem/co_elevation_roi.tif", 1500.0), ("dem/duluth_odm_dtm.tif", 60.0), ("dem/elevation1.tif", 300.0)],
)
def test_dem_intersection_on_real_dems(name: str, agl: float, rng: np.random.Generator) -> None:
    dem = read_dem(shared_file(name))
    w, s, e, n = dem.bounds_geographic()
    lat, lon = (s + n) / 2, (w + e) / 2
    pose = Pose(lat, lon, float(dem.sample_geodetic(lat, lon)) + agl, 3.0, -2.0, 25.0)
    cam = PinholeCamera(400, 300, 900.0, 900.0, 199.5, 149.5)
    px = rng.uniform([0, 0], [399, 299], (200, 2))
    g = pixel_to_ground(cam, pose, px, dem=dem)
    hit = np.isfinite(g[:, 0])
    assert hit.mean() > 0.5, "most rays of a camera above the DEM's centre must hit it"
    # On the DEM surface (bilinear), within the stated tolerance.
    np.testing.assert_allclose(g[hit, 2], dem.sample_geodetic(g[hit, 0], g[hit, 1]), atol=1e-3)
    # On the ray: projecting back gives the pixel.
    np.testing.assert_allclose(world_to_pixel(cam, pose, g[hit]), px[hit], atol=1e-3)
    # It is the first crossing: no sample of the ray before it is below the terrain.
    o, d = pixel_rays_ecef(cam, pose, px[hit][:20])
    t = intersect_dem(o, d, dem)
    for oi, di, ti in zip(o, d, t, strict=True):
        ts = np.linspace(0.0, ti, 4000)[:-1]
        la, lo, h = ecef_to_geodetic(oi + ts[:, None] * di)
        terrain = dem.sample_geodetic(la, lo)
        assert not np.any(h < terrain - 1e-3)


@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_read_dem_errors(tmp_path) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "not_a_raster.tif"
    bad.write_text("hello")
    with pytest.raises(RasterError, match=r"not_a_raster\.tif"):
        read_dem(bad)
    nocrs = tmp_path / "nocrs.tif"
    with rasterio.open(nocrs, "w", driver="GTiff", width=4, height=4, count=1, dtype="float32") as dst:
        dst.write(np.ones((1, 4, 4), dtype="float32"))
    with pytest.raises(RasterError, match="no CRS"):
        read_dem(nocrs)
    allnd = tmp_path / "nodata.tif"
    with rasterio.open(
        allnd,
        "w",
        driver="GTiff",
        width=4,
        height=4,
        count=1,
        dtype="float32",
        crs="EPSG:32633",
        transform=Affine(1, 0, 0, 0, -1, 0),
        nodata=-9999,
    ) as dst:
        dst.write(np.full((1, 4, 4), -9999, dtype="float32"))
    with pytest.raises(RasterError, match="every cell is nodata"):
        read_dem(allnd)
    rgb = tmp_path / "rgb.tif"  # an image given as a DEM: refused, not read as heights
    with rasterio.open(
        rgb, "w", driver="GTiff", width=4, height=4, count=3, dtype="uint8", crs="EPSG:32633",
        transform=Affine(1, 0, 0, 0, -1, 0),
    ) as dst:  # fmt: skip
        dst.write(np.full((3, 4, 4), 200, dtype="uint8"))
    with pytest.raises(RasterError, match=r"rgb\.tif: the raster has 3 bands .* a DEM has one band"):
        read_dem(rgb)
    assert read_dem(rgb, band=2).sample(np.array([1.5]), np.array([-1.5]))[0] == 200.0  # asked for
    alpha = tmp_path / "alpha.tif"  # heights and an alpha band (gdalwarp -dstalpha): a DEM
    with rasterio.open(
        alpha, "w", driver="GTiff", width=4, height=4, count=2, dtype="float32", crs="EPSG:32633",
        transform=Affine(1, 0, 0, 0, -1, 0), ALPHA="YES",
    ) as dst:  # fmt: skip
        dst.write(np.stack([np.full((4, 4), 55.0, np.float32), np.full((4, 4), 255.0, np.float32)]))
    with rasterio.open(alpha) as src:
        assert src.colorinterp[1] == ColorInterp.alpha
    assert read_dem(alpha).height_range_m == (55.0, 55.0)


def test_cahvor_ground_projection_matches_pinhole(rng: np.random.Generator) -> None:
    cahv = CAHVORCamera(2400, 1800, C=(0, 0, 0), A=(0, 0, 1), H=(DJI.fx, 0, DJI.cx), V=(0, DJI.fy, DJI.cy))
    px = rng.uniform([0, 0], [2399, 1799], (100, 2))
    a = pixel_to_ground(cahv, TOLEDO, px, height_m=190.0)
    b = pixel_to_ground(DJI, TOLEDO, px, height_m=190.0)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_camera_below_the_ground_plane_has_no_hit() -> None:
    pose = Pose(41.65, -83.53, 100.0)
    g = pixel_to_ground(DJI, pose, [[1199.5, 899.5]], height_m=200.0)
    assert np.isnan(g).all()  # not the far side of the Earth
    with pytest.raises(ValidationError, match="at 100 m is not above the ground at 200 m"):
        footprint(DJI, pose, height_m=200.0)


@pytest.mark.realdata
def test_oblique_rays_over_real_dem_never_hit_below_the_surface(rng: np.random.Generator) -> None:
    # 60° oblique view from outside the DEM: rays cross nodata (off the grid) before entering it,
    # often already below the terrain's level. Every reported hit must still be on the surface.
    dem = read_dem(shared_file("dem/co_elevation_roi.tif"))
    w, s, e, n = dem.bounds_geographic()
    lat, lon = (s + n) / 2, (w + e) / 2
    hmin, hmax = dem.height_range_m
    alt = hmax + 2500.0
    back = (alt - (hmin + hmax) / 2) * np.tan(np.radians(60.0))
    pose = Pose(lat - back / 111_000, lon, alt)
    cam = PinholeCamera(200, 150, 150.0, 150.0, 99.5, 74.5, mount=Mount(pitch_deg=60.0))
    px = np.column_stack([rng.uniform(-0.5, 199.5, 1500), rng.uniform(-0.5, 149.5, 1500)])
    g = pixel_to_ground(cam, pose, px, dem=dem)
    hit = np.isfinite(g[:, 0])
    assert hit.sum() > 300
    np.testing.assert_allclose(g[hit, 2], dem.sample_geodetic(g[hit, 0], g[hit, 1]), atol=1e-3)


@pytest.mark.realdata
def test_rays_climbing_into_terrain_hit_it() -> None:
    # A camera 5 m above a mountainside looking just above the horizon: the rays rise and never
    # come down to the DEM's lowest height, yet they meet the slope in front.
    dem = read_dem(shared_file("dem/co_elevation_roi.tif"))
    w, s, e, n = dem.bounds_geographic()
    lat, lon = (s + n) / 2, (w + e) / 2
    pose = Pose(lat, lon, float(dem.sample_geodetic(lat, lon)) + 5.0, yaw_deg=270.0)
    cam = PinholeCamera(9, 9, 10.0, 10.0, 4.0, 4.0, mount=Mount(pitch_deg=92.0))  # 2° above horizontal
    o, d = pixel_rays_ecef(cam, pose, [[4.0, 4.0]])
    t = intersect_dem(o, d, dem)
    assert np.isfinite(t[0])
    ts = np.linspace(0.0, t[0], 2000)[1:-1]
    la, lo, h = ecef_to_geodetic(o[0] + ts[:, None] * d[0])
    assert np.all(h >= dem.sample_geodetic(la, lo) - 1e-3)  # the first crossing, not a later one


@pytest.mark.realdata
def test_toledo_dji_frame_footprint_from_exif() -> None:
    import pandas as pd

    from tan_gis.camera import camera_from_exif

    image = shared_file("drone_toledo/DJI_0061.JPG")
    cam = camera_from_exif(image)
    assert (cam.width, cam.height, cam.name) == (2400, 1800, "FC350")
    meta = pd.read_csv(image.parent / "frames_metadata.csv").set_index("file").loc["DJI_0061.JPG"]
    # GPS altitude is above take-off; the ground there is flat, so it is the height above ground.
    pose = Pose(meta.lat, meta.lon, 190.0 + 120.0)
    c = corners_ned(cam, pose, 190.0)
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(205.1, rel=2e-3)
    assert np.linalg.norm(c[3] - c[0]) == pytest.approx(153.8, rel=2e-3)


def test_footprint_refuses_a_camera_not_above_the_ground() -> None:
    # at the ground the footprint was a zero-area polygon; below it, or with a NaN ground, the
    # message blamed the horizon
    with pytest.raises(ValidationError, match=r"at 310 m is not above the ground at 310 m"):
        footprint(DJI, TOLEDO, height_m=TOLEDO.alt_m)
    with pytest.raises(ValidationError, match="is not above the ground at 400 m"):
        footprint(DJI, TOLEDO, height_m=400.0)
    with pytest.raises(ValidationError, match="ground height must be a finite number"):
        footprint(DJI, TOLEDO, height_m=float("nan"))
    assert footprint(DJI, TOLEDO, height_m=190.0).area > 0


def test_footprint_refuses_a_dem_that_does_not_cover_the_pose() -> None:
    dem = read_dem(shared_file("dem/co_elevation_roi.tif"))  # Colorado (2543–3946 m); the pose is in Ohio
    with pytest.raises(ValidationError, match=r"at 310 m is not above the DEM's lowest ground at 25\d\d"):
        footprint(DJI, TOLEDO, dem=dem)
    high = Pose(TOLEDO.lat_deg, TOLEDO.lon_deg, 5000.0)
    with pytest.raises(
        ValidationError, match=r"do not reach the ground .*; the DEM .* has no height under the pose"
    ):
        footprint(DJI, high, dem=dem)


def test_footprint_over_a_void_in_the_dem_under_the_pose() -> None:
    # a lake's nodata right under a nadir camera: the rays need no height at nadir
    h = np.full((200, 200), 100.0)
    h[95:105, 95:105] = np.nan
    dem = DEM(h, Affine(1.0, 0.0, 500_000.0 - 100.0, 0.0, -1.0, 4_600_000.0 + 100.0), "EPSG:32617", 0.0)
    from tan_gis.frames.crs import from_projected

    lat, lon = from_projected(500_000.0, 4_600_000.0, "EPSG:32617")
    cam = PinholeCamera(64, 48, 100.0, 100.0, 31.5, 23.5, name="small")
    assert footprint(cam, Pose(float(lat), float(lon), 200.0), dem=dem).area > 0
