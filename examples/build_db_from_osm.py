"""Build a reference DB from an OpenStreetMap extract, then query it around a point.

Uses the real central-Helsinki extract from ../shared/data when it is there, otherwise the
procedural world's vectors (generated here); writes reference.gpkg.

    python examples/build_db_from_osm.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

from tan_gis.refdb import ReferenceDB, build_reference_db

HERE = Path(__file__).resolve().parent
OSM = HERE.parent.parent / "shared" / "data" / "osm" / "Helsinki.osm.pbf"

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
if OSM.exists():
    result = build_reference_db(out_dir / "reference.gpkg", osm=[OSM], epoch="osm")
else:  # no real data here: a small procedural world's vectors instead
    from tan_gis.sim.io import write_world
    from tan_gis.sim.world import WorldSpec

    world = write_world(WorldSpec(size_m=600.0, gsd_m=2.0, seed=1), out_dir / "world", n_movers=0)
    result = build_reference_db(out_dir / "reference.gpkg", vectors=[world["vectors_epoch1"]], epoch="1")
print({name: n for name, n in result.counts.items()})

db = ReferenceDB.open(result.path)
x0, y0, x1, y1 = db.info()["extent"]
region = db.load_region(center=((x0 + x1) / 2, (y0 + y1) / 2), radius_m=400.0)
near = region.intersections_near((x0 + x1) / 2, (y0 + y1) / 2, 400.0, n_branches=4)
print(f"{len(near)} four-way intersections within 400 m of the centre of {db.crs.name}")
print(f"wrote {result.path}")
