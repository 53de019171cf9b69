"""WAMI: mover geo-coding error for uncorrected / manual 8-point / automatic rigs; time per frame set.

Scenario (simulated, see docs/wami.md): 6-camera rig orbiting over a procedural world. Three runs:

1. the main scenario at ``ALT`` m and ``GSD`` m/px (scaled down from the issue's 5 km / 0.5 m:
   the geometry is the same and the errors are angular, so they scale with altitude), with the
   uncorrected, manual 8-point, automatic 50-frame and automatic N-frame rows (N =
   ``WAMI_BENCH_FRAMES``, default 300) and the detector's rows;
2. a run at 5 km altitude on ``WAMI_BENCH_HI_FRAMES`` frame sets (default 24; 0 skips it) of
   ``WAMI_BENCH_HI_PX`` × same px per camera (default 2048: ~0.9 m GSD at the centres; 0 gives
   the issue's 3600 × 2700 px at ``WAMI_BENCH_HI_GSD`` = 0.5 m, where rendering one frame takes
   ~10 s here, so only a few frame sets fit), with black top-hat matching
   (``MatchParams.tophat_m``) and the detector's rows: rows prefixed ``[5000 m, …]``;
3. the time of one 6-camera frame set at ``WAMI_BENCH_TIMING_PX`` × same px per camera (default
   2048; 0 skips it), from 5 km (~0.89 m GSD across): correspondence search (the coarse pass
   from the nominal model and the fine pass from a corrected one, both with top-hat matching)
   and three-frame detection. When the 5 km run has that frame size, its scenario is reused.

Mover error is measured the same way for every row: every truth mover at every frame time is
projected through the *true* model into each camera that sees it (+0.3 px detector noise) and
geo-coded back through the model under test with the recorded navigation; the error is the
horizontal distance to the truth (:func:`tan_gis.wami.evaluate.mover_sightings`).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from tan_gis.camera.ground import gsd_at_pixel, pixel_to_ground
from tan_gis.refdb.build_io import build_reference_db
from tan_gis.wami.calibrate import Correspondences, solve_rig
from tan_gis.wami.correspond import MatchParams, frame_correspondences
from tan_gis.wami.evaluate import mover_errors, mover_sightings, score_detector
from tan_gis.wami.io import load_map_features, read_frame_gray, read_wami, write_wami_scenario
from tan_gis.wami.model import RigCorrection, apply_to_pose, apply_to_rig
from tan_gis.wami.movers import detect_movers
from tan_gis.wami.pipeline import auto_calibrate
from tan_gis.wami.run import detect_dir
from tan_gis.wami.scenario import Scenario, WamiSpec

ALT, GSD = 2000.0, 1.0
HI_ALT, HI_GSD = 5000.0, 0.5
#: Black top-hat matching at 5 km (MatchParams.tophat_m): with plain grey levels the coarse
#: whole-frame correlation failed in 4 of 6 cameras even through the *true* model (scores ~0.05:
#: forest/field contrast swamps the few roads of the 1.8 × 1.3 km footprints).
TOPHAT_M = 20.0


def row(metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": "wami", "metric": metric, "value": float(value), "unit": unit, "data": data}


def _describe(sc: Scenario) -> str:
    cam = sc.nominal_rig.cameras[0]
    s = sc.spec
    return f"sim orbit {s.altitude_m:.0f} m, {s.gsd_m} m GSD, {cam.width}×{cam.height} px ×6"


def _manual(sc: Scenario, w, rng: np.random.Generator):
    """8 points per camera clicked by an expert (1 px noise), 2 in each of 4 frames at different headings."""
    n = len(w.poses)
    ci, fi, px, g = [], [], [], []
    for k in np.linspace(0, n - 1, 4).astype(int):
        for i, cam in enumerate(sc.true_rig.cameras):
            p = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (2, 2))
            g.append(pixel_to_ground(cam, sc.true_poses[k], p, height_m=0.0))
            px.append(p + rng.normal(0, 1.0, p.shape))
            ci += [i] * 2
            fi += [int(k)] * 2
    obs = Correspondences(np.array(ci), np.array(fi), np.vstack(px), np.vstack(g))
    return solve_rig(w.rig, w.poses, obs, loss="linear")


def _scenario_rows(
    spec: WamiSpec,
    auto_frames: list[int],
    *,
    prefix: str = "",
    detection: bool = True,
    params: MatchParams | None = None,
    timing_px: int = 0,
) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    n = spec.n_frames
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "w"
        t0 = time.perf_counter()
        sc = write_wami_scenario(d, spec, workers=2)
        data = _describe(sc)
        rows.append(
            row(
                f"{prefix}scenario write (world + frames)",
                time.perf_counter() - t0,
                "s",
                f"{data}, {n} frame sets",
            )
        )
        build_reference_db(d / "ref.gpkg", vectors=[d / "world" / "vectors.gpkg"])
        w = read_wami(d)
        feats = load_map_features(d / "ref.gpkg")
        truth = pd.read_csv(d / "movers_truth.csv")
        test = mover_sightings(sc.true_rig, sc.true_poses, sc.times_s, truth, rng=np.random.default_rng(0))
        tdata = f"{data}, {len(test)} mover sightings over {n} frame sets"

        def measure(label: str, corr) -> None:
            e = mover_errors(w.rig, corr, w.poses, test)
            rows.append(row(f"{prefix}{label}: mover error mean", float(np.nanmean(e)), "m", tdata))
            rows.append(row(f"{prefix}{label}: mover error max", float(np.nanmax(e)), "m", data))
            flags = (True,) * len(w.rig) if corr is None else corr.calibrated_flags
            for i, cam in enumerate(w.rig.cameras):
                s = test.camera_index == i
                if s.any():
                    rows.append(
                        row(
                            f"{prefix}{label}: mover error mean {cam.name}",
                            float(np.nanmean(e[s])),
                            "m",
                            data
                            + ("" if flags[i] else "; NOT CALIBRATED (flagged: no usable correspondences)"),
                        )
                    )

        measure("uncorrected", None)
        if detection:
            # Image detector (three-frame differencing) scored against truth movers faster than
            # 3 m/s, its detections geo-coded through the true model (detector on its own).
            nd = min(n, 12)
            t1 = time.perf_counter()
            det = detect_dir(d, max_frames=nd)
            rows.append(
                row(f"{prefix}detection time per frame set", (time.perf_counter() - t1) / nd, "s", data)
            )
            dm = score_detector(sc.true_rig, sc.true_poses, sc.times_s, truth, det, n_frames=nd)
            ddata = f"{data}, {nd} frame sets, {dm.truth_visible} moving truth sightings"
            rows.append(row(f"{prefix}detection rate (moving movers)", dm.rate, "", ddata))
            rows.append(row(f"{prefix}detection clutter per frame set", dm.clutter_per_frame, "", ddata))
            rows.append(row(f"{prefix}detection clutter fraction", dm.clutter_fraction, "", ddata))
            rows.append(row(f"{prefix}detection median position error", dm.median_error_m, "m", ddata))
        man = _manual(sc, w, np.random.default_rng(1))
        measure("manual 8-point/camera OLS", man.correction)
        for nf in auto_frames:
            frames = w.frames[w.frames.frame < nf]
            t1 = time.perf_counter()
            res = auto_calibrate(frames, read_frame_gray, w.rig, w.poses, feats, params=params)
            dt = time.perf_counter() - t1
            rows.append(
                row(f"{prefix}automatic {nf} frames: calibration time per frame set", dt / nf, "s", data)
            )
            rows.append(
                row(
                    f"{prefix}automatic {nf} frames: correspondences",
                    int(res.solution.inliers.sum()),
                    "",
                    data,
                )
            )
            corr = res.solution.correction
            wide = res.passes[1].get("wide_search_cameras", [])
            rows.append(
                row(
                    f"{prefix}automatic {nf} frames: cameras calibrated",
                    sum(corr.calibrated_flags),
                    f"of {len(w.rig)}",
                    f"{data}; searched wide in pass 2: {wide or 'none'}; "
                    f"not calibrated: {list(corr.uncalibrated_cameras) or 'none'}",
                )
            )
            measure(f"automatic {nf} frames", corr)
        if timing_px:
            rows += _time_frame_set(d, timing_px)
    return rows


def _timing_rows(px: int) -> list[dict[str, object]]:
    """Time one 6-camera frame set at ``px`` × ``px`` per camera (5 km; 3 frame sets rendered)."""
    spec = WamiSpec(n_frames=3, altitude_m=HI_ALT, gsd_m=0.9, frame_px=(px, px), seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "w"
        write_wami_scenario(d, spec, workers=2)
        build_reference_db(d / "ref.gpkg", vectors=[d / "world" / "vectors.gpkg"])
        return _time_frame_set(d, px)


def _time_frame_set(d: Path, px: int) -> list[dict[str, object]]:
    """Time frame set 1 of the 5 km scenario in ``d`` (frames 0–2 decoded)."""
    rows: list[dict[str, object]] = []
    w = read_wami(d)
    w = replace(w, frames=w.frames[w.frames.frame < 3])
    feats = load_map_features(d / "ref.gpkg")
    cams = w.rig.cameras
    g = [gsd_at_pixel(c, w.poses[1], height_m=0.0) for c in cams]
    data = (
        f"sim orbit {HI_ALT:.0f} m, {px}×{px} px ×6 ({min(g):.2f}–{max(g):.2f} m GSD at the centres), "
        "frame set 1, one process on a shared 2-core machine"
    )
    t0 = time.perf_counter()
    imgs = {(int(r.frame), int(r.camera_index)): read_frame_gray(r.path) for r in w.frames.itertuples()}
    rows.append(row(f"{px}² frame set: PNG decode", (time.perf_counter() - t0) / 3, "s", data))
    k = 1
    p = MatchParams(tophat_m=TOPHAT_M)
    t0 = time.perf_counter()
    coarse = Correspondences.concat(
        [frame_correspondences(imgs[k, i], c, i, k, w.poses[k], feats, p) for i, c in enumerate(cams)]
    )
    t_coarse = time.perf_counter() - t0
    # The fine pass runs from the model corrected by this frame set's coarse matches (nominal
    # if there are too few: the timing is what is measured here, not the accuracy).
    corr = solve_rig(w.rig, w.poses, coarse).correction if len(coarse) >= 6 else RigCorrection.zero(w.rig)
    fixed = apply_to_rig(w.rig, corr)
    pose = apply_to_pose(w.poses[k], corr.position_ned_m)
    fine = replace(p, search_m=15.0)
    t0 = time.perf_counter()
    obs = [frame_correspondences(imgs[k, i], c, i, k, pose, feats, fine) for i, c in enumerate(fixed.cameras)]
    t_fine = time.perf_counter() - t0
    t0 = time.perf_counter()
    n_det = 0
    for i, c in enumerate(cams):
        det = detect_movers([imgs[j, i] for j in range(3)], c, w.poses[:3])
        n_det += len(det)
    t_det = time.perf_counter() - t0
    n_fine = sum(len(o) for o in obs)
    rows.append(
        row(
            f"{px}² frame set: correspondence search, coarse pass (nominal model, 120 m)",
            t_coarse,
            "s",
            f"{data}, {len(coarse)} correspondences",
        )
    )
    rows.append(
        row(
            f"{px}² frame set: correspondence search, fine pass (corrected model, 15 m)",
            t_fine,
            "s",
            f"{data}, {n_fine} correspondences",
        )
    )
    rows.append(
        row(f"{px}² frame set: detection (three-frame differencing)", t_det, "s", f"{data}, {n_det} blobs")
    )
    rows.append(row(f"{px}² frame set: fine correspondences + detection", t_fine + t_det, "s", data))
    rows.append(row(f"{px}² frame set: coarse correspondences + detection", t_coarse + t_det, "s", data))
    return rows


def _part(name: str, fn, *args, **kw) -> list[dict[str, object]]:
    """Rows of one part; a failure becomes a FAILED row so the other parts' rows are kept."""
    t0 = time.perf_counter()
    try:
        got: list[dict[str, object]] = fn(*args, **kw)
    except Exception as e:  # reported as a row, as run.py does for a whole module
        import traceback

        traceback.print_exc()
        got = [row(f"FAILED: {name}", float("nan"), "", f"{type(e).__name__}: {e}")]
    for r in got:
        print("   ", r, flush=True)
    print(f"  wami part {name}: {len(got)} rows in {time.perf_counter() - t0:.0f} s", flush=True)
    return got


def run() -> list[dict[str, object]]:
    n = int(os.environ.get("WAMI_BENCH_FRAMES", "300"))
    n_hi = int(os.environ.get("WAMI_BENCH_HI_FRAMES", "24"))
    hi_px = int(os.environ.get("WAMI_BENCH_HI_PX", "2048"))
    hi_gsd = float(os.environ.get("WAMI_BENCH_HI_GSD", "0.9" if hi_px else str(HI_GSD)))
    px = int(os.environ.get("WAMI_BENCH_TIMING_PX", "2048"))
    shared_timing = n_hi >= 3 and px > 0 and hi_px == px
    # The parts run shortest-first; the rows come out in table order.
    timing = _part("timing", _timing_rows, px) if px > 0 and not shared_timing else []
    hi: list[dict[str, object]] = []
    if n_hi > 0:
        spec_hi = WamiSpec(
            n_frames=n_hi,
            altitude_m=HI_ALT,
            gsd_m=hi_gsd,
            frame_px=(hi_px, hi_px) if hi_px else None,
            seed=0,
        )
        cam = spec_hi.nominal_rig().cameras[0]
        size = f"{cam.width}×{cam.height} px" + (f" (~{hi_gsd} m GSD)" if hi_px else f", {hi_gsd} m GSD")
        hi = _part(
            "5 km",
            _scenario_rows,
            spec_hi,
            [n_hi],
            prefix=f"[{HI_ALT:.0f} m, {size}, {n_hi} frame sets, top-hat matching] ",
            detection=True,
            params=MatchParams(tophat_m=TOPHAT_M),
            timing_px=px if shared_timing else 0,
        )
    spec = WamiSpec(n_frames=n, altitude_m=ALT, gsd_m=GSD, seed=0)
    return _part("main", _scenario_rows, spec, sorted({min(50, n), n})) + timing + hi


if __name__ == "__main__":
    for r in run():
        print(r)
