"""Frames and camera models: accuracy of round trips and conversions, and throughput."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from tan_gis.camera import (
    CAHVORCamera,
    PinholeCamera,
    cahvor_to_pinhole,
    pixel_to_ground,
    world_to_pixel,
)
from tan_gis.frames import Pose, ecef_to_geodetic, euler_321_to_dcm, geodetic_to_ecef
from tan_gis.imagery import read_dem

DEM_PATH = Path(__file__).resolve().parents[2] / "shared" / "data" / "dem" / "co_elevation_roi.tif"


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def row(bench: str, metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": bench, "metric": metric, "value": float(value), "unit": unit, "data": data}


def run() -> list[dict[str, object]]:
    rng = np.random.default_rng(0)
    rows = []
    n = 1_000_000
    lat, lon, h = rng.uniform(-90, 90, n), rng.uniform(-180, 180, n), rng.uniform(-500, 20000, n)
    xyz = geodetic_to_ecef(lat, lon, h)
    _, _, hh = ecef_to_geodetic(xyz)
    rows.append(
        row(
            "geodetic",
            "round-trip height error, max",
            np.max(np.abs(hh - h)),
            "m",
            "1e6 random points, h ∈ [-0.5, 20] km",
        )
    )
    rows.append(
        row(
            "geodetic",
            "ECEF → geodetic",
            n / best_of(lambda: ecef_to_geodetic(xyz), 3) / 1e6,
            "M points/s",
            "1e6 points, 1 core",
        )
    )

    cam = PinholeCamera(
        1280, 960, 1000.0, 1010.0, 645.0, 470.0, k1=-0.25, k2=0.08, p1=0.0012, p2=-0.0008, k3=-0.01
    )
    pts = rng.uniform([-6, -4, 4], [6, 4, 30], (n, 3))
    rows.append(
        row(
            "pinhole",
            "project",
            n / best_of(lambda: cam.project(pts)) / 1e6,
            "M points/s",
            "Brown–Conrady k1,k2,p1,p2,k3",
        )
    )
    rows.append(
        row(
            "pinhole",
            "cv2.projectPoints (reference)",
            n
            / best_of(lambda: cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs))
            / 1e6,
            "M points/s",
            "same points",
        )
    )
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist_coeffs)
    rows.append(
        row(
            "pinhole",
            "max |ours − cv2.projectPoints|",
            np.max(np.abs(cam.project(pts) - ref[:, 0])),
            "px",
            "same points",
        )
    )
    px = rng.uniform([0, 0], [1279, 959], (n, 2))
    rows.append(
        row(
            "pinhole",
            "unproject (Newton)",
            n / best_of(lambda: cam.unproject(px), 3) / 1e6,
            "M pixels/s",
            "strong distortion",
        )
    )
    rays = cam.unproject(px)
    rows.append(
        row(
            "pinhole",
            "project∘unproject error, max",
            np.max(np.abs(cam.project(rays) - px)),
            "px",
            "1e6 pixels",
        )
    )
    und = cv2.undistortPoints(px.reshape(-1, 1, 2), cam.K, cam.dist_coeffs).reshape(-1, 2)
    cv_err = np.max(np.abs(cam.project(np.column_stack([und, np.ones(n)])) - px))
    rows.append(
        row("pinhole", "cv2.undistortPoints round-trip error, max (reference)", cv_err, "px", "same pixels")
    )

    o = euler_321_to_dcm(0.0, np.radians(1.0), np.radians(0.5)) @ [0, 0, 1.0]
    cahvor = CAHVORCamera(
        1024,
        768,
        C=(0, 0, 0),
        A=(0, 0, 1),
        H=(800, 0, 511.5),
        V=(0, 800, 383.5),
        O=tuple(o),
        R=(0.001, -0.12, 0.03),
    )
    px = rng.uniform([0, 0], [1023, 767], (n, 2))
    rows.append(
        row(
            "cahvor",
            "unproject",
            n / best_of(lambda: cahvor.unproject(px), 3) / 1e6,
            "M pixels/s",
            "O tilted 1.1°, R = (0.001, −0.12, 0.03)",
        )
    )
    rows.append(
        row(
            "cahvor",
            "project∘unproject error, max",
            np.max(np.abs(cahvor.project(cahvor.unproject(px)) - px)),
            "px",
            "1e6 pixels",
        )
    )
    conv = cahvor_to_pinhole(cahvor)
    rows.append(
        row(
            "cahvor → pinhole",
            "conversion residual RMS",
            conv.rms_px,
            "px",
            "O tilted 1.1° (not exactly representable)",
        )
    )
    rows.append(
        row(
            "cahvor → pinhole", "conversion residual max", conv.max_px, "px", "25 × 25 grid, corners included"
        )
    )

    if DEM_PATH.exists():
        dem = read_dem(DEM_PATH)
        w, s, e, nn = dem.bounds_geographic()
        latc, lonc = (s + nn) / 2, (w + e) / 2
        pose = Pose(latc, lonc, float(dem.sample_geodetic(latc, lonc)) + 1500.0, 2.0, -3.0, 30.0)
        cam2 = PinholeCamera(1024, 768, 900.0, 900.0, 511.5, 383.5)
        px = rng.uniform([0, 0], [1023, 767], (20_000, 2))
        t = best_of(lambda: pixel_to_ground(cam2, pose, px, dem=dem), 2)
        g = pixel_to_ground(cam2, pose, px, dem=dem)
        hit = np.isfinite(g[:, 0])
        rows.append(
            row(
                "ray–DEM",
                "intersections",
                px.shape[0] / t,
                "rays/s",
                "USGS 10 m DEM (Colorado, 2543–3946 m), 1500 m AGL, 59° × 46° FOV",
            )
        )
        rows.append(row("ray–DEM", "rays that hit", 100 * hit.mean(), "%", "same"))
        rows.append(
            row(
                "ray–DEM",
                "max |h − DEM(lat, lon)|",
                np.max(np.abs(g[hit, 2] - dem.sample_geodetic(g[hit, 0], g[hit, 1]))),
                "m",
                "same",
            )
        )
        rows.append(
            row(
                "ray–DEM",
                "max reprojection error",
                np.max(np.abs(world_to_pixel(cam2, pose, g[hit]) - px[hit])),
                "px",
                "same",
            )
        )
    return rows
