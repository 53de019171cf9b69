from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tan_gis.camera import Mount, PinholeCamera, tiled_rig
from tan_gis.frames import Pose, from_projected
from tan_gis.imagery import ArraySource, open_raster
from tan_gis.sim.ortho import render_ortho_tile, world_transform
from tan_gis.sim.render import frame_to_ortho_map, render_frame, render_rig
from tan_gis.sim.validate import marker_reprojection_errors
from tan_gis.sim.world import WorldLayout
from tests.conftest import shared_file

GROUND_H = 1600.0


@pytest.mark.realdata
def test_known_ground_points_land_on_the_right_pixels() -> None:
    """Render over a real orthophoto; markers at known ground points must appear exactly where
    the camera model projects them (sub-pixel)."""
    with open_raster(shared_file("orthophotos/colorado_hro_0p15m.tif")) as real:
        cx, cy = real.transform @ (190.5, 115.5)
        clat, clon = from_projected(cx, cy, real.crs)
        cam = PinholeCamera(240, 160, 250.0, 250.0, 119.5, 79.5, k1=-0.02)
        pose = Pose(float(clat), float(clon), GROUND_H + 30.0, 2.0, -3.0, 25.0)
        errors = marker_reprojection_errors(
            real,
            cam,
            pose,
            GROUND_H,
            [120, 160, 200, 240, 140, 180, 220, 260, 190],
            [80, 80, 80, 80, 120, 120, 120, 120, 150],
        )
    assert errors.size >= 6
    assert errors.max() < 0.05 and np.median(errors) < 0.02, errors


def test_mapping_grid_interpolation_is_exact_enough(small_layout: WorldLayout) -> None:
    n = round(small_layout.spec.size_m / small_layout.spec.gsd_m)
    source = ArraySource(np.zeros((3, n, n), np.uint8), world_transform(small_layout), small_layout.crs)
    c = world_transform(small_layout) @ (n / 2, n / 2)
    lat, lon = from_projected(c[0], c[1], small_layout.crs)
    cam = PinholeCamera(320, 240, 260.0, 260.0, 159.5, 119.5, k1=-0.08, k2=0.01, mount=Mount(pitch_deg=10.0))
    pose = Pose(float(lat), float(lon), 250.0, 1.0, 2.0, 33.0)
    mc, mr = frame_to_ortho_map(cam, pose, source, height_m=0.0, grid_step_px=8)
    ec, er = frame_to_ortho_map(cam, pose, source, height_m=0.0, grid_step_px=1)
    assert np.nanmax(np.abs(mc - ec)) < 0.01 and np.nanmax(np.abs(mr - er)) < 0.01


def test_anti_aliasing_reads_a_decimated_ortho(small_layout: WorldLayout) -> None:
    n = round(small_layout.spec.size_m / small_layout.spec.gsd_m)
    img = np.moveaxis(render_ortho_tile(small_layout, 1, 0, 0, n, n), -1, 0)
    source = ArraySource(img, world_transform(small_layout), small_layout.crs)
    c = world_transform(small_layout) @ (n / 2, n / 2)
    lat, lon = from_projected(c[0], c[1], small_layout.crs)
    cam = PinholeCamera(200, 150, 100.0, 100.0, 99.5, 74.5)
    near = render_frame(source, cam, Pose(float(lat), float(lon), 100.0), height_m=0.0)  # 1 m/px
    far = render_frame(source, cam, Pose(float(lat), float(lon), 450.0), height_m=0.0)  # 4.5 m/px
    assert near.decimation == 1 and far.decimation == 4
    assert near.valid.all() and far.valid.all()


@pytest.mark.realdata
def test_ortho_nodata_is_not_rendered() -> None:
    with open_raster(shared_file("orthophotos/bali_pix4d_0p35m.tif")) as src:
        corner = src.transform @ (20, 20)  # the nodata corner
        lat, lon = from_projected(corner[0], corner[1], src.crs)
        cam = PinholeCamera(200, 200, 150.0, 150.0, 99.5, 99.5)
        frame = render_frame(src, cam, Pose(float(lat), float(lon), 60.0), height_m=0.0)
    assert 0.05 < frame.valid.mean() < 0.95
    assert (frame.image[~frame.valid] == 0).all()


def test_rig_and_movers(small_layout: WorldLayout) -> None:
    n = round(small_layout.spec.size_m / small_layout.spec.gsd_m)
    img = np.moveaxis(render_ortho_tile(small_layout, 1, 0, 0, n, n), -1, 0)
    T = world_transform(small_layout)
    source = ArraySource(img, T, small_layout.crs)
    cx, cy = T @ (n / 2, n / 2)
    lat, lon = from_projected(cx, cy, small_layout.crs)
    rig = tiled_rig(width=320, height=240, altitude_m=900.0, extent_m=(600.0, 700.0))
    frames = render_rig(source, rig, Pose(float(lat), float(lon), 900.0), height_m=0.0)
    assert len(frames) == 6 and all(f.image.shape == (240, 320, 3) and f.valid.mean() > 0.9 for f in frames)
    cam = PinholeCamera(200, 200, 400.0, 400.0, 99.5, 99.5)
    pose = Pose(float(lat), float(lon), 100.0)  # 0.25 m/px
    mover = pd.DataFrame({"mover_id": [1], "x": [cx], "y": [cy], "heading_deg": [0.0]})
    with_car = render_frame(source, cam, pose, height_m=0.0, movers=mover).image.astype(int)
    without = render_frame(source, cam, pose, height_m=0.0).image.astype(int)
    diff = np.abs(with_car - without).sum(axis=2) > 30
    rows, cols = np.nonzero(diff)
    assert diff.sum() > 50
    assert abs(rows.mean() - 99.5) < 3 and abs(cols.mean() - 99.5) < 3  # the car is under the camera
    assert np.ptp(rows) > np.ptp(cols)  # heading North: long along the image's rows


def test_cahvor_camera_and_dem_render_like_pinhole_and_plane(small_layout: WorldLayout) -> None:
    from affine import Affine

    from tan_gis.camera import pinhole_to_cahvor
    from tan_gis.imagery import DEM

    n = round(small_layout.spec.size_m / small_layout.spec.gsd_m)
    T = world_transform(small_layout)
    img = np.moveaxis(render_ortho_tile(small_layout, 1, 0, 0, n, n), -1, 0)
    source = ArraySource(img, T, small_layout.crs)
    cx, cy = T @ (n / 2, n / 2)
    lat, lon = from_projected(cx, cy, small_layout.crs)
    pin = PinholeCamera(256, 192, 220.0, 220.0, 127.5, 95.5, k1=-0.05, mount=Mount(pitch_deg=8.0))
    cahvor = pinhole_to_cahvor(pin).camera
    pose = Pose(float(lat), float(lon), 200.0, 1.0, 1.0, 20.0)
    a = render_frame(source, pin, pose, height_m=0.0).image.astype(int)
    b = render_frame(source, cahvor, pose, height_m=0.0).image.astype(int)
    assert np.abs(a - b).max() <= 1
    flat = DEM(np.zeros((60, 60)), Affine(25.0, 0, T.c, 0, -25.0, T.f), small_layout.crs)
    c = render_frame(source, pin, pose, dem=flat).image.astype(int)
    assert np.abs(a - c).mean() < 0.5
