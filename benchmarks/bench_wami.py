"""WAMI: mover geo-coding error for uncorrected / manual 8-point / automatic rigs; time per frame set.

Scenario (simulated, see docs/wami.md): 6-camera rig orbiting at ``ALT`` m over a procedural
world, frames at ``GSD`` m/px (full size 0.5 m from 5 km is too slow for this machine's run;
the geometry is the same scaled down, and the errors are angular, so they scale with altitude).
Mover error is measured the same way for every row: every truth mover at every frame time is
projected through the *true* model into each camera that sees it (+0.3 px detector noise) and
geo-coded back through the model under test with the recorded navigation; the error is the
horizontal distance to the truth.

Environment: WAMI_BENCH_FRAMES (default 50; 300 gives the 300-frame row).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from tan_gis.camera.ground import pixel_to_ground, world_to_pixel
from tan_gis.refdb.build_io import build_reference_db
from tan_gis.wami.calibrate import Correspondences, solve_rig
from tan_gis.wami.io import load_map_features, read_frame_gray, read_wami, write_wami_scenario
from tan_gis.wami.model import geocode, ground_distance_m
from tan_gis.wami.pipeline import auto_calibrate
from tan_gis.wami.scenario import WamiSpec

ALT, GSD = 2000.0, 1.0


def row(metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": "wami", "metric": metric, "value": float(value), "unit": unit, "data": data}


def _mover_obs(sc, truth: pd.DataFrame, rng: np.random.Generator) -> Correspondences:
    ci, fi, px, g = [], [], [], []
    for k, t in enumerate(sc.times_s):
        tt = truth[np.isclose(truth.time_s, t)]
        lla = np.column_stack([tt.lat_deg, tt.lon_deg, np.zeros(len(tt))])
        for i, cam in enumerate(sc.true_rig.cameras):
            p = world_to_pixel(cam, sc.true_poses[k], lla)
            ok = (
                np.all(np.isfinite(p), axis=1)
                & (p[:, 0] >= 0)
                & (p[:, 1] >= 0)
                & (p[:, 0] < cam.width)
                & (p[:, 1] < cam.height)
            )
            ci += [i] * int(ok.sum())
            fi += [k] * int(ok.sum())
            px.append(p[ok] + rng.normal(0, 0.3, (int(ok.sum()), 2)))
            g.append(lla[ok])
    return Correspondences(np.array(ci), np.array(fi), np.vstack(px), np.vstack(g))


def run() -> list[dict[str, object]]:
    n = int(os.environ.get("WAMI_BENCH_FRAMES", "50"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "w"
        t0 = time.perf_counter()
        sc = write_wami_scenario(d, WamiSpec(n_frames=n, altitude_m=ALT, gsd_m=GSD, seed=0), workers=2)
        data = f"sim orbit {ALT:.0f} m, {GSD} m GSD, {sc.nominal_rig.cameras[0].width}×{sc.nominal_rig.cameras[0].height} px ×6"
        rows.append(
            row("scenario write (world + frames)", time.perf_counter() - t0, "s", f"{data}, {n} frame sets")
        )
        build_reference_db(d / "ref.gpkg", vectors=[d / "world" / "vectors.gpkg"])
        w = read_wami(d)
        feats = load_map_features(d / "ref.gpkg")
        truth = pd.read_csv(d / "movers_truth.csv")
        test = _mover_obs(sc, truth, np.random.default_rng(0))

        def measure(label: str, corr) -> None:
            gc = geocode(w.rig, corr, w.poses, test.camera_index, test.frame_index, test.pixels)
            e = ground_distance_m(gc, test.lla)
            rows.append(
                row(
                    f"{label}: mover error mean",
                    float(np.nanmean(e)),
                    "m",
                    f"{data}, {len(e)} mover sightings",
                )
            )
            rows.append(row(f"{label}: mover error max", float(np.nanmax(e)), "m", data))
            for i, cam in enumerate(w.rig.cameras):
                s = test.camera_index == i
                if s.any():
                    rows.append(
                        row(f"{label}: mover error mean {cam.name}", float(np.nanmean(e[s])), "m", data)
                    )

        measure("uncorrected", None)
        # Image detector (three-frame differencing) scored against truth movers faster than
        # 3 m/s, its detections geo-coded through the true model (detector on its own).
        from tan_gis.wami.evaluate import detection_metrics, mover_sightings
        from tan_gis.wami.run import detect_dir

        nd = min(n, 12)
        t1 = time.perf_counter()
        det = detect_dir(d, max_frames=nd)
        rows.append(row("detection time per frame set", (time.perf_counter() - t1) / nd, "s", data))
        moving = mover_sightings(
            sc.true_rig, sc.true_poses, sc.times_s, truth, noise_px=0.0, min_speed_mps=3.0
        )
        lla = geocode(
            sc.true_rig, None, sc.true_poses, det.camera_index, det.frame, det[["col", "row"]].to_numpy(float)
        )
        dm = detection_metrics(lla, det.frame.to_numpy(), moving, frames=range(1, nd - 1))
        ddata = f"{data}, {nd} frame sets, {dm.truth_visible} moving truth sightings"
        rows.append(row("detection rate (moving movers)", dm.rate, "", ddata))
        rows.append(row("detection clutter per frame set", dm.clutter_per_frame, "", ddata))
        rows.append(row("detection clutter fraction", dm.clutter_fraction, "", ddata))
        rows.append(row("detection median position error", dm.median_error_m, "m", ddata))
        # Manual: 8 points per camera clicked by an expert (1 px noise) in 4 frames at different headings.
        rng = np.random.default_rng(1)
        ci, fi, px, g = [], [], [], []
        for k in np.linspace(0, n - 1, 4).astype(int):
            for i, cam in enumerate(sc.true_rig.cameras):
                p = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (2, 2))
                g.append(pixel_to_ground(cam, sc.true_poses[k], p, height_m=0.0))
                px.append(p + rng.normal(0, 1.0, p.shape))
                ci += [i] * 2
                fi += [int(k)] * 2
        man = solve_rig(
            w.rig,
            w.poses,
            Correspondences(np.array(ci), np.array(fi), np.vstack(px), np.vstack(g)),
            loss="linear",
        )
        measure("manual 8-point/camera OLS", man.correction)
        for nf in sorted({min(50, n), n}):
            frames = w.frames[w.frames.frame < nf]
            t1 = time.perf_counter()
            res = auto_calibrate(frames, read_frame_gray, w.rig, w.poses, feats)
            dt = time.perf_counter() - t1
            rows.append(row(f"automatic {nf} frames: calibration time per frame set", dt / nf, "s", data))
            rows.append(
                row(f"automatic {nf} frames: correspondences", int(res.solution.inliers.sum()), "", data)
            )
            measure(f"automatic {nf} frames", res.solution.correction)
    return rows


if __name__ == "__main__":
    for r in run():
        print(r)
