"""``tan demo``: every capability that exists, run on an embedded default world.

Stages, in order (each reports progress under its name):

1. ``layout``/``ortho_epoch*``/``movers`` — the procedural world (vectors, orthophotos of two
   epochs, movers) in ``world/``, with PNG previews;
2. ``frames`` — a UAV flight line rendered over the epoch-2 ortho, in ``flight/``;
3. ``extract`` — the extraction chain on the epoch-1 orthophoto (a central 1 km window of the
   full world), scored against the world's road vectors, in ``features.gpkg``;
4. ``refdb`` — reference DBs from the world's vectors and from its epoch-1 imagery
   (``reference_vectors.gpkg``, ``reference_imagery.gpkg``);
5. ``register`` — the flight's frames registered to the DBs from priors 30–60 m off
   (``fixes_*_db.gpkg``);
6. ``navigate`` — a UAV loop without GNSS: INS + optical flow + registration fixes, and the INS
   alone (``trajectory.gpkg``, ``navigation_error.png``);
7. ``wami`` — a 6-camera WAMI scenario calibrated from its DB, movers before/after (``wami/``);
8. ``terrain``, ``camera``, ``rig`` — a fractal DEM, the DJI FC350 camera and its CAHVOR
   conversion, the WAMI rig's footprints (``footprints.gpkg``, ``terrain.tif``, JSON files);
9. ``write``/``report`` — ``summary.json``, ``trajectory_map.png``, ``report.md``,
   ``report.html`` and the QGIS project ``tan_demo.qgs``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import geopandas as gpd
import pandas as pd
from affine import Affine

from tan_gis import __version__
from tan_gis._atomic import atomic_write_text
from tan_gis.camera import (
    PinholeCamera,
    cahvor_to_pinhole,
    footprint_layer,
    pinhole_to_cahvor,
    tiled_rig,
    union_summary,
    write_camera,
    write_pose,
    write_rig,
)
from tan_gis.demo.report import trajectory_map, write_report
from tan_gis.demo.stages import navigation_stage, reference_db_stage, registration_stage
from tan_gis.features.extract import extract_features
from tan_gis.frames import Pose
from tan_gis.imagery import GeoImage, open_raster, read_image, write_dem
from tan_gis.metrics import score_roads
from tan_gis.progress import ProgressCallback, report
from tan_gis.sim import fractal_terrain
from tan_gis.sim.io import read_movers, write_frames, write_preview, write_world
from tan_gis.sim.world import DEFAULT_ORIGIN as WORLD_ORIGIN
from tan_gis.sim.world import WorldSpec, flight_line
from tan_gis.vector_io import write_layers

__all__ = ["DEFAULT_ORIGIN", "DemoResult", "run_demo"]

#: Centre of the embedded default world (WGS84 lat, lon): the Adelaide plains, UTM 54S.
DEFAULT_ORIGIN: tuple[float, float] = WORLD_ORIGIN


@dataclass(frozen=True)
class DemoResult:
    """What ``tan demo`` produced: output paths and headline numbers."""

    out_dir: Path
    outputs: dict[str, Path]
    summary: dict[str, Any] = field(default_factory=dict)


def run_demo(
    out_dir: str | Path = "tan_demo_output",
    *,
    quick: bool = False,
    world_size_km: float | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
) -> DemoResult:
    """Run every stage of the demo and write its outputs to ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Output folder, created if needed; existing outputs are replaced atomically.
    quick : bool
        Coarser terrain (for tests): the same stages, faster.
    world_size_km : float, optional
        Side of the procedural world (default 3 km, or 1 km with ``quick``).
    seed : int
        Seed of every random generator of the demo.
    progress : callable, optional
        Receives :class:`~tan_gis.progress.ProgressEvent` per stage.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lat0, lon0 = DEFAULT_ORIGIN

    # --- the procedural world and a short flight over its second epoch
    size_m = 1000.0 * world_size_km if world_size_km else (1000.0 if quick else 3000.0)
    spec = WorldSpec(size_m=size_m, gsd_m=1.0 if quick else 0.5, seed=seed)
    t_world = time.perf_counter()
    world_files = write_world(spec, out / "world", n_movers=10 if quick else 40, progress=progress)
    t_world = time.perf_counter() - t_world
    previews = {
        f"preview_epoch{e}": write_preview(world_files[f"ortho_epoch{e}"], out / f"world_epoch{e}.png")
        for e in (1, 2)
    }
    meta = json.loads(world_files["world"].read_text())
    flight_cam = PinholeCamera(1024, 768, 1000.0, 1000.0, 511.5, 383.5, name="uav_1024")
    times, poses = flight_line(spec, n_frames=4 if quick else 8, alt_agl_m=250.0 if quick else 300.0)
    t_frames = time.perf_counter()
    with open_raster(world_files["ortho_epoch2"]) as ortho:
        flight = write_frames(
            ortho,
            flight_cam,
            times,
            poses,
            out / "flight",
            height_m=0.0,
            effects="blur=0.6,noise=2,jpeg=90",
            movers=read_movers(world_files["movers"]),
            image_format="jpg",
            seed=seed,
            progress=progress,
        )
    t_frames = time.perf_counter() - t_frames

    # --- features of the epoch-1 orthophoto (the reference-DB side of the chain)
    t_extract = time.perf_counter()
    ortho_img = read_image(world_files["ortho_epoch1"])
    if max(ortho_img.shape) > 2048:  # the full world: extract a central 1 km window only
        r0, c0 = (ortho_img.shape[0] - 2000) // 2, (ortho_img.shape[1] - 2000) // 2
        ortho_img = GeoImage(
            ortho_img.data[r0 : r0 + 2000, c0 : c0 + 2000],
            ortho_img.valid[r0 : r0 + 2000, c0 : c0 + 2000],
            ortho_img.transform @ Affine.translation(c0, r0),
            ortho_img.crs,
            ortho_img.gsd_m,
            ortho_img.name,
        )
    features = extract_features(ortho_img, source="demo world ortho", epoch="1", seed=seed, progress=progress)
    t_extract = time.perf_counter() - t_extract
    world_roads = gpd.read_file(world_files["vectors_epoch1"], layer="roads").clip(ortho_img.bounds_box())
    road_scores = score_roads(features.layers["road_centrelines"], world_roads, buffer_m=2.0)

    # --- reference DBs, registration of the flight's frames, navigation without GNSS
    refdb = reference_db_stage(
        out,
        world_files["vectors_epoch1"],
        world_files["ortho_epoch1"],
        quick=quick,
        seed=seed,
        progress=progress,
    )
    # both DBs; against the imagery DB the frames are classified with its stored classifiers
    dbs = {"vector": refdb["paths"]["reference_vectors"], "imagery": refdb["paths"]["reference_imagery"]}
    registration = registration_stage(out, flight["truth"], flight_cam, dbs, seed=seed, progress=progress)
    roads_all = gpd.read_file(world_files["vectors_epoch1"], layer="roads")
    navigation = navigation_stage(
        out,
        world_files["ortho_epoch2"],
        refdb["paths"]["reference_vectors"],
        tuple(roads_all.total_bounds),
        roads_all.crs,
        quick=quick,
        seed=seed,
        progress=progress,
    )
    from tan_gis.wami.demo import run_wami_demo

    wami_demo = run_wami_demo(out / "wami", quick=quick, seed=seed, progress=progress)

    report(progress, "terrain", 0.0, "generating fractal terrain")
    dem = fractal_terrain(
        lat0,
        lon0,
        size_m=14_000.0,
        cell_m=60.0 if quick else 20.0,
        base_height_m=40.0,
        relief_m=180.0,
        seed=seed,
    )
    ground_h = float(dem.sample_geodetic(lat0, lon0))
    report(progress, "terrain", 1.0, f"{dem.shape[1]}×{dem.shape[0]} cells of {dem.cell_size_m:.0f} m")

    report(progress, "camera", 0.0, "DJI FC350 camera, 120 m above ground")
    dji = PinholeCamera.from_sensor(3.61, 6.17, 2400, 1800, name="dji_fc350")
    to_cahvor = pinhole_to_cahvor(dji)
    back = cahvor_to_pinhole(to_cahvor.camera)  # type: ignore[arg-type]
    uav_pose = Pose(lat0, lon0, ground_h + 120.0, 0.0, 0.0, 30.0)
    uav = footprint_layer([dji], uav_pose, dem=dem)
    uav["platform"] = "uav"
    report(progress, "camera", 1.0, f"footprint {uav.area_m2.iloc[0]:.0f} m²")

    report(progress, "rig", 0.0, "6-camera WAMI rig, 5 km above ground")
    rig = tiled_rig()
    aircraft = Pose(lat0, lon0, ground_h + 5000.0, 0.0, 0.0, 0.0)
    wami = footprint_layer(rig, aircraft, dem=dem, crs=uav.crs)
    wami["platform"] = "wami"
    tiling = union_summary(wami)
    report(progress, "rig", 1.0, f"union {tiling['union_area_m2'] / 1e6:.2f} km²")

    report(progress, "write", 0.0, "writing outputs")
    layer = gpd.GeoDataFrame(pd.concat([uav, wami], ignore_index=True), geometry="geometry", crs=uav.crs)
    outputs = {
        "world": out / "world",
        **previews,
        "flight": flight["truth"],
        "features": write_layers(out / "features.gpkg", dict(features.layers)),
        "footprints": write_layers(out / "footprints.gpkg", {"footprints": layer}),
        "terrain": write_dem(dem, out / "terrain.tif"),
        **refdb["paths"],
        **registration["paths"],
        **navigation["paths"],
        "wami": out / "wami",
    }
    write_camera(dji, out / "camera_dji_fc350.json")
    write_camera(to_cahvor.camera, out / "camera_dji_fc350.cahvor")
    write_rig(rig, out / "rig_wami.json")
    write_pose(aircraft, out / "pose_wami.json")
    outputs.update(
        camera=out / "camera_dji_fc350.json",
        cahvor=out / "camera_dji_fc350.cahvor",
        rig=out / "rig_wami.json",
        pose=out / "pose_wami.json",
    )
    summary = {
        "version": __version__,
        "seed": seed,
        "quick": quick,
        "origin_lat_lon_deg": [lat0, lon0],
        "ground_height_m": ground_h,
        "world": {
            "size_m": spec.size_m,
            "gsd_m": spec.gsd_m,
            "crs": meta["crs"],
            "seconds": t_world,
            "notes": meta["notes"],
        },
        "flight": {
            "frames": len(poses),
            "ms_per_frame": 1000.0 * t_frames / len(poses),
            "alt_agl_m": poses[0].alt_m,
        },
        "features": {
            "counts": {k: len(v) for k, v in features.layers.items()},
            "context": features.context.kind,
            "seconds": t_extract,
            "roads_vs_world_vectors": {k: round(v, 4) for k, v in road_scores.as_dict().items()},
        },
        "reference_db": refdb["summary"],
        "registration": registration["summary"],
        "navigation": navigation["summary"],
        "wami": {k: v for k, v in wami_demo.items() if k != "paths"},
        "terrain": {
            "cells": list(dem.shape),
            "cell_m": dem.cell_size_m,
            "height_range_m": list(dem.height_range_m),
        },
        "uav_camera": {
            "footprint_area_m2": float(uav.area_m2.iloc[0]),
            "gsd_centre_m": float(uav.gsd_centre_m.iloc[0]),
            "pinhole_to_cahvor_max_px": to_cahvor.max_px,
            "cahvor_to_pinhole_max_px": back.max_px,
        },
        "wami_rig": {
            "cameras": len(rig),
            "union_area_km2": tiling["union_area_m2"] / 1e6,
            "union_extent_m": [tiling["extent_x_m"], tiling["extent_y_m"]],
            "overlap_fraction": tiling["overlap_fraction"],
            "gsd_centre_m": [float(g) for g in wami.gsd_centre_m],
        },
        "footprints": [
            {
                "camera_id": r.camera_id,
                "platform": r.platform,
                "area_m2": float(r.area_m2),
                "gsd_centre_m": float(r.gsd_centre_m),
            }
            for r in layer.itertuples()
        ],
        "seconds": time.perf_counter() - t0,
    }
    from tan_gis.demo.qgs import write_demo_project

    outputs["qgis_project"] = write_demo_project(out)  # every layer above, styled, for QGIS
    summary["qgis_project"] = outputs["qgis_project"].name
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    outputs["summary"] = out / "summary.json"
    report(progress, "report", 0.0, "figures and report")
    outputs["trajectory_map"] = trajectory_map(
        out / "trajectory_map.png",
        world_files["ortho_epoch2"],
        navigation["paths"]["trajectory"],
        navigation["paths"]["nav_flight"] / "truth.csv",
    )
    outputs.update(write_report(out, summary))
    report(progress, "report", 1.0, f"{out / 'report.html'}")
    report(progress, "write", 1.0, f"outputs in {out}")
    return DemoResult(out, outputs, summary)
