"""Project the footprint of a real camera (the DJI Phantom 3 of the Toledo survey) onto terrain.

Uses the real Colorado DEM from ../shared/data when it is there, otherwise a generated terrain;
prints the footprint and the ground sample distance, and writes footprints.gpkg.

    python examples/camera_footprints.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tan_gis.camera import footprint_layer, read_camera, tiled_rig
from tan_gis.frames import Pose
from tan_gis.imagery import read_dem
from tan_gis.sim import fractal_terrain
from tan_gis.vector_io import write_layers

HERE = Path(__file__).resolve().parent
REAL_DEM = HERE.parent.parent / "shared" / "data" / "dem" / "co_elevation_roi.tif"

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
camera = read_camera(HERE / "cameras" / "dji_fc350.json")
if REAL_DEM.exists():
    dem = read_dem(REAL_DEM)  # USGS 10 m DEM, heights taken as ellipsoidal (geoid_offset_m=0)
    lat, lon = 38.966, -107.10
else:
    lat, lon = -34.9, 138.6
    dem = fractal_terrain(lat, lon, size_m=8000, cell_m=40, seed=1)
ground = float(dem.sample_geodetic(lat, lon))
print(f"terrain: {dem.name}, ground at {ground:.1f} m under the aircraft")

uav = footprint_layer([camera], Pose(lat, lon, ground + 120.0, yaw_deg=45.0), dem=dem)
wami = footprint_layer(tiled_rig(), Pose(lat, lon, ground + 5000.0), dem=dem, crs=uav.crs)
for row in [*uav.itertuples(), *wami.itertuples()]:
    print(f"{row.camera_id:<10} {row.area_m2 / 1e6:8.4f} km²   GSD {row.gsd_centre_m:.3f} m/px")
path = write_layers(out_dir / "footprints.gpkg", {"uav": uav, "wami": wami})
print(f"wrote {path}")
