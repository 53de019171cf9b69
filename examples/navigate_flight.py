"""Fly a simulated UAV without GNSS and navigate it with INS + optical flow + registration fixes.

A procedural world, a vector reference DB, a 1-minute flight at 300 m over the other season's
orthophoto, then the EKF with fixes from registering every frame; writes trajectory.gpkg and
navigation_error.png.

    python examples/navigate_flight.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tan_gis.camera import PinholeCamera
from tan_gis.frames.crs import from_projected
from tan_gis.imagery import open_raster
from tan_gis.matching.io import RegistrationFixSource
from tan_gis.navigation import Waypoint
from tan_gis.navigation.io import navigate_flight, write_flight
from tan_gis.refdb import ReferenceDB, build_reference_db
from tan_gis.sim.io import write_world
from tan_gis.sim.world import WorldSpec

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
world = write_world(WorldSpec(size_m=1200.0, gsd_m=1.0, seed=6), out_dir / "world", n_movers=0)
db = ReferenceDB.open(build_reference_db(out_dir / "reference.gpkg", vectors=[world["vectors_epoch1"]]).path)
x0, y0, x1, y1 = db.info()["extent"]
cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
lat, lon = from_projected([cx - 400, cx + 400, cx + 400], [cy - 150, cy - 150, cy + 150], db.crs)
waypoints = [Waypoint(float(a), float(o), 300.0, 25.0) for a, o in zip(lat, lon, strict=True)]
camera = PinholeCamera(480, 360, 480.0, 480.0, 239.5, 179.5, name="uav")
with open_raster(world["ortho_epoch2"]) as ortho:
    write_flight(out_dir / "flight", waypoints, ortho=ortho, camera=camera, frame_interval_s=3.0, seed=6)
fixes = RegistrationFixSource(db, camera, height_m=0.0)
nav = navigate_flight(
    out_dir / "flight",
    out_dir / "trajectory.gpkg",
    fixes=fixes,
    flow="frames",
    plot=out_dir / "navigation_error.png",
)
s = nav["summary"]
print(f"{s['frames']} frames, {s['fixes_accepted']} fixes accepted, {s['fixes_rejected']} rejected")
print(f"horizontal error: RMSE {s['rmse_h_m']:.2f} m, max {s['max_h_m']:.2f} m")
print(f"wrote {nav['paths']['trajectory']}")
