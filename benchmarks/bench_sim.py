"""Simulation: world generation time and peak memory, frame and rig render times."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from tan_gis.camera import PinholeCamera, tiled_rig
from tan_gis.frames import Pose, from_projected
from tan_gis.imagery import open_raster
from tan_gis.sim.render import render_frame, render_rig
from tan_gis.sim.validate import marker_reprojection_errors

_WORLD_JOB = """
import json, resource, sys, time
from tan_gis.sim.io import write_world
from tan_gis.sim.world import WorldSpec
t = time.perf_counter()
write_world(WorldSpec(size_m={size}, gsd_m={gsd}), sys.argv[1])
dt = time.perf_counter() - t
# VmHWM, not ru_maxrss: on Linux ru_maxrss survives exec, so it would include the size of the
# benchmark process that started this one.
hwm = [int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM")][0] / 1024
print(json.dumps({{"seconds": dt, "parent_mb": hwm,
                  "worker_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}}))
"""


def row(bench: str, metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": bench, "metric": metric, "value": float(value), "unit": unit, "data": data}


def run() -> list[dict[str, object]]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for size, gsd in ((3000.0, 0.5), (6000.0, 1.0)):
            out = Path(tmp) / f"w{int(size)}"
            proc = subprocess.run(
                [sys.executable, "-c", _WORLD_JOB.format(size=size, gsd=gsd), str(out)],
                capture_output=True,
                text=True,
                check=True,
            )
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            label = f"{size / 1000:.0f} × {size / 1000:.0f} km at {gsd} m, 2 epochs, 40 movers, 2 processes"
            rows.append(row("world", "generation + writing", r["seconds"], "s", label))
            rows.append(row("world", "peak memory, main process", r["parent_mb"], "MB", label))
            rows.append(row("world", "peak memory, largest render worker", r["worker_mb"], "MB", label))
            size_mb = sum(f.stat().st_size for f in out.iterdir()) / 1e6
            rows.append(row("world", "files on disk", size_mb, "MB", label))
        ortho = Path(tmp) / "w3000" / "ortho_epoch2.tif"
        with open_raster(ortho) as src:
            cx, cy = src.transform @ (src.width / 2, src.height / 2)
            lat, lon = from_projected(cx, cy, src.crs)
            cam = PinholeCamera(1024, 768, 1000.0, 1000.0, 511.5, 383.5, k1=-0.05)
            pose = Pose(float(lat), float(lon), 300.0, 2.0, -1.0, 30.0)
            render_frame(src, cam, pose, height_m=0.0)
            times = []
            for _ in range(5):
                t = time.perf_counter()
                render_frame(src, cam, pose, height_m=0.0)
                times.append(time.perf_counter() - t)
            rows.append(
                row(
                    "render",
                    "1024 × 768 frame",
                    1000 * min(times),
                    "ms",
                    "over the 3 km world's 0.5 m ortho, 300 m AGL, 1 core",
                )
            )
            rig = tiled_rig(width=2048, height=2048, altitude_m=2500.0, extent_m=(1800.0, 2000.0))
            body = Pose(float(lat), float(lon), 2500.0)
            t = time.perf_counter()
            frames = render_rig(src, rig, body, height_m=0.0)
            rows.append(
                row(
                    "render",
                    "6 × 2048 × 2048 rig set",
                    time.perf_counter() - t,
                    "s",
                    "same ortho, 2.5 km AGL, 1 core",
                )
            )
            rows.append(
                row(
                    "render",
                    "rig frames' valid pixels",
                    100 * float(np.mean([f.valid.mean() for f in frames])),
                    "%",
                    "same",
                )
            )
    colorado = (
        Path(__file__).resolve().parents[2] / "shared" / "data" / "orthophotos" / "colorado_hro_0p15m.tif"
    )
    if colorado.exists():
        with open_raster(colorado) as real:
            cx, cy = real.transform @ (190.5, 115.5)
            clat, clon = from_projected(cx, cy, real.crs)
            cam = PinholeCamera(240, 160, 250.0, 250.0, 119.5, 79.5, k1=-0.02)
            pose = Pose(float(clat), float(clon), 1630.0, 2.0, -3.0, 25.0)
            gc, gr = np.meshgrid(np.arange(110, 281, 20), np.arange(60, 181, 20))
            err = marker_reprojection_errors(real, cam, pose, 1600.0, gc.ravel(), gr.ravel())
        label = (
            f"{err.size} markers on the real Colorado 0.15 m ortho, frame at 0.12 m/px, yaw 25°, k1 = −0.02"
        )
        rows.append(
            row("render geometry", "marker reprojection error, median", float(np.median(err)), "px", label)
        )
        rows.append(row("render geometry", "marker reprojection error, max", float(err.max()), "px", label))
    return rows
