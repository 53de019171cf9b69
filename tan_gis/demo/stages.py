"""The demo's later stages: reference DBs, registration, navigation (each a function over the
world's files, returning its outputs and headline numbers for ``summary.json``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from tan_gis.camera import PinholeCamera, write_camera
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.progress import ProgressCallback, report

__all__ = ["navigation_stage", "reference_db_stage", "registration_stage"]


def reference_db_stage(
    out: Path,
    vectors: Path,
    ortho: Path,
    *,
    quick: bool,
    seed: int,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Reference DBs from the world's epoch-1 vectors and from its epoch-1 orthophoto."""
    from tan_gis.imagery.io import write_raster_window
    from tan_gis.refdb import ImageryParams, build_reference_db

    t = time.perf_counter()
    vec = build_reference_db(out / "reference_vectors.gpkg", vectors=[vectors], epoch="1", progress=progress)
    t_vec = time.perf_counter() - t
    src = ortho
    if not quick:  # the full world: the imagery DB of a central 1.2 km window (minutes otherwise)
        src = write_raster_window(ortho, out / "world" / "ortho_epoch1_centre.tif", size_m=1200.0)
    t = time.perf_counter()
    img = build_reference_db(
        out / "reference_imagery.gpkg",
        imagery=[src],
        epoch="1",
        params=ImageryParams(tile_size_m=1000.0 if quick else 600.0, seed=seed),
        workers=1 if quick else 2,
        progress=progress,
    )
    t_img = time.perf_counter() - t
    return {
        "paths": {"reference_vectors": vec.path, "reference_imagery": img.path},
        "summary": {
            "vectors": {
                "counts": vec.counts,
                "seconds": round(t_vec, 2),
                "size_mb": round(vec.path.stat().st_size / 1e6, 3),
            },
            "imagery": {
                "counts": img.counts,
                "seconds": round(t_img, 2),
                "size_mb": round(img.path.stat().st_size / 1e6, 3),
                "area": "whole world" if quick else "central 1.2 km",
            },
        },
    }


def registration_stage(
    out: Path,
    frames_csv: Path,
    camera: PinholeCamera,
    dbs: dict[str, Path],
    *,
    seed: int,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Register the demo flight's frames (epoch 2) to each DB from priors 30–60 m and ±3° off."""
    import pandas as pd

    from tan_gis.matching.io import fix_row, register_file, write_fixes
    from tan_gis.refdb.io import ReferenceDB

    truth = pd.read_csv(frames_csv)
    rng = np.random.default_rng(seed + 60)
    out_dir = frames_csv.parent
    summary: dict[str, Any] = {}
    paths: dict[str, Path] = {}
    for name, db_path in dbs.items():
        db = ReferenceDB.open(db_path)
        rows, errors, times, split = [], [], [], []
        anchored = fell_back = 0  # frames classified with a stored DB classifier, and of them
        # the ones registered with the frame's own classifier after all (anchor="fallback")
        ridge_tried = ridge_fixed = 0  # frames the colour classes left unfixed, and of them the
        # ones fixed from the dark-ridge road (register_frame's ridge_fallback)
        ridge_db_fixed = 0  # of those, the ones fixed against the DB's own dark-ridge roads
        veg_fixed = 0  # frames fixed with their vegetation edges as evidence (imagery DBs only)
        bld_fixed = 0  # frames the lines left ambiguous and the DB's buildings decided
        outl_fixed = 0  # frames the lines pinned one way only and the DB's outlines placed along it
        for k, r in enumerate(truth.itertuples()):
            report(progress, "register", k / len(truth), f"{name} DB: frame {k + 1}/{len(truth)}")
            x, y = to_projected(r.lat_deg, r.lon_deg, db.crs)
            off, ang = rng.uniform(30.0, 60.0), rng.uniform(0, 2 * np.pi)
            plat, plon = from_projected(x + off * np.cos(ang), y + off * np.sin(ang), db.crs)
            prior = Pose(
                float(plat), float(plon), r.alt_m, r.roll_deg, r.pitch_deg, r.yaw_deg + rng.uniform(-3, 3)
            )
            t = time.perf_counter()
            res = register_file(
                out_dir / r.file,
                db,
                camera,
                prior,
                sigma_h_m=30.0,
                sigma_yaw_deg=3.0,
                height_m=0.0,
                seed=seed,
            )
            times.append(time.perf_counter() - t)
            anchor = res.details.get("anchor")
            anchored += anchor is not None
            fell_back += bool(anchor and anchor.get("fell_back"))
            ridge_tried += "ridge" in res.modules
            ridge_fixed += bool(res) and res.details.get("evidence") == "dark ridge"
            ridge_db_fixed += bool(res) and res.details.get("ridge_against") == "ridge roads"
            veg_fixed += bool(res) and "vegetation_evidence" in res.details
            bld_fixed += bool(res) and "buildings" in res.modules
            outl_fixed += bool(res) and "outlines" in res.modules
            timing = res.details.get("timing", {})
            split.append((timing.get("features_ms", np.nan), timing.get("association_ms", np.nan)))
            row = fix_row(r.file, res)
            if res:
                ex, ey = to_projected(row["lat_deg"], row["lon_deg"], db.crs)
                row["error_m"] = float(np.hypot(ex - x, ey - y))
                errors.append(row["error_m"])
            row["prior_error_m"] = float(off)
            rows.append(row)
        report(progress, "register", 1.0, f"{name} DB: {len(errors)}/{len(truth)} frames registered")
        paths[f"fixes_{name}"] = write_fixes(rows, out / f"fixes_{name}_db.gpkg")
        summary[name] = {
            "frames": len(truth),
            "registered": len(errors),
            "median_error_m": float(np.median(errors)) if errors else None,
            "max_error_m": float(np.max(errors)) if errors else None,
            "false_fixes_over_5m": int(sum(e > 5.0 for e in errors)),
            "ms_per_frame": round(1000.0 * float(np.median(times)), 1),
            # of which rectification + extraction, and association + refinement (medians)
            "features_ms_per_frame": round(float(np.nanmedian([s[0] for s in split])), 1) if split else None,
            "association_ms_per_frame": round(float(np.nanmedian([s[1] for s in split])), 1)
            if split
            else None,
            "prior_error_m": "30-60",
            "frames_anchored": anchored,
            "frames_anchored_then_own_classifier": fell_back,
            "frames_tried_from_dark_ridges": ridge_tried,
            "frames_fixed_from_dark_ridges": ridge_fixed,
            "frames_fixed_against_db_ridge_roads": ridge_db_fixed,
            "frames_fixed_with_vegetation_evidence": veg_fixed,
            "frames_fixed_by_buildings": bld_fixed,
            "frames_placed_by_outlines": outl_fixed,
            "db_ridge_centrelines": db.counts().get("ridge_centrelines", 0),
            "db_buildings": db.counts().get("buildings", 0),
            "db_parcels": db.counts().get("parcels", 0),
        }
    return {"paths": paths, "summary": summary}


def navigation_stage(
    out: Path,
    ortho_epoch2: Path,
    db: Path,
    bounds: tuple[float, float, float, float],
    crs: Any,
    *,
    quick: bool,
    seed: int,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """A UAV flies a loop over epoch 2 without GNSS: INS + optical flow + registration fixes
    against the vector DB; and the same IMU with no aiding, for comparison."""
    from tan_gis.imagery import open_raster
    from tan_gis.navigation import Waypoint
    from tan_gis.navigation.io import navigate_flight, write_flight

    minx, miny, maxx, maxy = bounds
    cx, cy = (minx + maxx) / 2, (miny + maxy) / 2
    r = 0.28 * (maxx - minx)
    corners = [(cx - r, cy - r / 2), (cx + r, cy - r / 2), (cx + r, cy + r / 2), (cx - r, cy + r / 2)]
    if quick:
        corners = corners[:2]
    lat, lon = from_projected([p[0] for p in corners], [p[1] for p in corners], crs)
    wps = [Waypoint(float(a), float(o), 300.0, 25.0) for a, o in zip(lat, lon, strict=True)]
    cam = PinholeCamera(480, 360, 480.0, 480.0, 239.5, 179.5, name="uav_480")
    flight = out / "nav_flight"
    t = time.perf_counter()
    with open_raster(ortho_epoch2) as ortho:
        write_flight(
            flight, wps, ortho=ortho, camera=cam, ground_alt_m=0.0,
            frame_interval_s=3.0 if quick else 4.0, effects="blur=0.6,noise=2", seed=seed, progress=progress,
        )  # fmt: skip
    write_camera(cam, flight / "camera.json")
    t_sim = time.perf_counter() - t
    from tan_gis.matching.io import RegistrationFixSource
    from tan_gis.refdb.io import ReferenceDB

    fixes = RegistrationFixSource(ReferenceDB.open(db), cam, height_m=0.0, seed=seed)
    t = time.perf_counter()
    nav = navigate_flight(
        flight,
        out / "trajectory.gpkg",
        fixes=fixes,
        flow="frames",
        plot=out / "navigation_error.png",
        seed=seed,
        progress=progress,
    )
    t_nav = time.perf_counter() - t
    free = navigate_flight(
        flight, out / "trajectory_ins_only.gpkg", fixes=None, flow=None, baro=True, seed=seed
    )
    ok = [res for res in fixes.results if res]
    return {
        "paths": {
            "trajectory": out / "trajectory.gpkg",
            "navigation_plot": out / "navigation_error.png",
            "nav_flight": flight,
        },
        "summary": {
            **{k: v for k, v in nav["summary"].items()},
            "ins_only_rmse_h_m": free["summary"].get("rmse_h_m"),
            "ins_only_max_h_m": free["summary"].get("max_h_m"),
            "registrations": len(fixes.results),
            "registered": len(ok),
            "seconds_simulate": round(t_sim, 2),
            "seconds_navigate": round(t_nav, 2),
        },
    }
