"""Register a UAV frame to a vector reference DB: where is the camera, really?

A procedural world is generated, a DB is built from its road vectors, four frames are rendered
from known poses over the other season's orthophoto and registered from priors 40 m and 3° off;
each gives a fix or says why not (too few features, or ambiguous); writes fix.json.

    python examples/register_frame.py [OUTPUT_DIR]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from affine import Affine

from tan_gis.camera import PinholeCamera
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.imagery import GeoImage, open_raster
from tan_gis.matching import register_frame
from tan_gis.matching.io import load_search_region
from tan_gis.refdb import ReferenceDB, build_reference_db
from tan_gis.sim.io import write_world
from tan_gis.sim.render import render_frame
from tan_gis.sim.world import WorldSpec

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
world = write_world(WorldSpec(size_m=1000.0, gsd_m=1.0, seed=4), out_dir / "world", n_movers=0)
db = ReferenceDB.open(build_reference_db(out_dir / "reference.gpkg", vectors=[world["vectors_epoch1"]]).path)

camera = PinholeCamera(1024, 768, 1000.0, 1000.0, 511.5, 383.5, name="uav")
x0, y0, x1, y1 = db.info()["extent"]
rng = np.random.default_rng(0)
results = []
with open_raster(world["ortho_epoch2"]) as ortho:
    for k in range(4):  # four frames at random places and headings; some have too little to go on
        x, y = rng.uniform(x0 + 300, x1 - 300), rng.uniform(y0 + 300, y1 - 300)
        lat, lon = from_projected(x, y, db.crs)
        truth = Pose(float(lat), float(lon), 300.0, 0.0, 0.0, float(rng.uniform(0, 360)))
        shot = render_frame(ortho, camera, truth, height_m=0.0)
        frame = GeoImage(
            shot.image.astype(np.float32) / 255.0, shot.valid, Affine.identity(), None, 1.0, "frame"
        )
        plat, plon = from_projected(x + 30.0, y - 26.0, db.crs)  # the prior: 40 m and 3° off
        prior = Pose(float(plat), float(plon), 300.0, 0.0, 0.0, truth.yaw_deg + 3.0)
        region = load_search_region(db, camera, prior, sigma_h_m=25.0, height_m=0.0)
        fix = register_frame(frame, camera, prior, region, sigma_h_m=25.0, sigma_yaw_deg=3.0, height_m=0.0)
        if fix:
            ex, ey = to_projected(fix.lat_deg, fix.lon_deg, db.crs)
            print(
                f"frame {k}: fix {np.hypot(ex - x, ey - y):.2f} m from the truth, σ {fix.sigma_h_m:.2f} m, {fix.modules}"
            )
        else:
            print(f"frame {k}: no fix: {fix.reason}")
        results.append(fix.to_dict())
(out_dir / "fix.json").write_text(json.dumps(results, indent=2))
print(f"wrote {out_dir / 'fix.json'}")
