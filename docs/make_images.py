"""Make the pictures in docs/images from a `tan demo` output folder.

    python docs/make_images.py tan_demo_output

Writes world previews of both epochs, a strip of rendered frames (same pose: epoch 1, epoch 2,
epoch 2 with a strong seasonal change, epoch 2 with clouds), and one frame with movers drawn.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

from tan_gis.camera import PinholeCamera
from tan_gis.frames import Pose, from_projected
from tan_gis.imagery import open_raster
from tan_gis.sim.effects import apply_effects
from tan_gis.sim.io import read_movers, write_preview
from tan_gis.sim.movers import movers_at
from tan_gis.sim.render import render_frame

demo = Path(sys.argv[1] if len(sys.argv) > 1 else "tan_demo_output")
out = Path(__file__).resolve().parent / "images"
out.mkdir(exist_ok=True)
world = demo / "world"
meta = json.loads((world / "world.json").read_text())
for e in (1, 2):
    write_preview(world / f"ortho_epoch{e}.tif", out / f"world_epoch{e}.png", max_px=900)

minx, miny, maxx, maxy = meta["bounds"]
cam = PinholeCamera(640, 480, 640.0, 640.0, 319.5, 239.5, k1=-0.03)
x, y = minx + 0.42 * (maxx - minx), miny + 0.47 * (maxy - miny)
lat, lon = from_projected(x, y, meta["crs"])
pose = Pose(float(lat), float(lon), 250.0, 1.5, -2.0, 35.0)
tiles = []
for e, fx in ((1, None), (2, None), (2, "season=snow,blur=0.8"), (2, "clouds=0.3,jpeg=60")):
    with open_raster(world / f"ortho_epoch{e}.tif") as src:
        img = render_frame(src, cam, pose, height_m=0.0).image
    tiles.append(apply_effects(img, fx, seed=1) if fx else img)
strip = np.hstack([np.vstack(tiles[:2]), np.vstack(tiles[2:])])
cv2.imwrite(str(out / "frames_epochs.png"), strip[:, :, ::-1])

movers = read_movers(world / "movers.gpkg")
at = movers_at(movers, 30.0)
if len(at):
    m = at.iloc[0]
    mlat, mlon = from_projected(m.x, m.y, meta["crs"])
    close = PinholeCamera(480, 360, 1200.0, 1200.0, 239.5, 179.5)
    with open_raster(world / "ortho_epoch1.tif") as src:
        img = render_frame(
            src,
            close,
            Pose(float(mlat), float(mlon), 120.0, yaw_deg=float(m.heading_deg)),
            height_m=0.0,
            movers=at,
        ).image
    cv2.imwrite(str(out / "frame_movers.png"), img[:, :, ::-1])
print(f"wrote images to {out}")
