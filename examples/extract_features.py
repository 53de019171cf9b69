"""Extract semantic features from a georeferenced image and score its roads.

Uses the real SpaceNet Vegas tile (11-bit grey, 0.3 m) and its labelled centrelines when
../shared/data is there, otherwise a procedural world's orthophoto and its road vectors;
writes features.gpkg.

    python examples/extract_features.py [OUTPUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import geopandas as gpd

from tan_gis.features.extract import extract_features
from tan_gis.imagery import read_image
from tan_gis.metrics import score_roads
from tan_gis.vector_io import write_layers

HERE = Path(__file__).resolve().parent
VEGAS = HERE.parent.parent / "shared" / "data" / "spacenet_vegas_gray"

out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(".")
if (VEGAS / "road_mask_input.tif").exists():
    image = read_image(VEGAS / "road_mask_input.tif")
    truth = gpd.read_file(VEGAS / "sample_roads_for_masking.geojson")
else:
    from tan_gis.sim.io import write_world
    from tan_gis.sim.world import WorldSpec

    world = write_world(WorldSpec(size_m=600.0, gsd_m=1.0, seed=2), out_dir / "world", n_movers=0)
    image = read_image(world["ortho_epoch1"])
    truth = gpd.read_file(world["vectors_epoch1"], layer="roads")
features = extract_features(image, source=image.name)
print(f"{image.shape[1]} × {image.shape[0]} px at {image.gsd_m:.2f} m, a {features.context.kind} scene")
for name, layer in features.layers.items():
    print(f"  {name}: {len(layer)}")
scores = score_roads(features.layers["road_centrelines"], truth.to_crs(image.crs), buffer_m=2.0)
print(f"roads vs the reference: {scores}")
print(f"wrote {write_layers(out_dir / 'features.gpkg', features.layers)}")
