"""Navigation: 10-minute simulated flight (INS only / + flow / + flow + fixes / 30 % false fixes)
and frame-to-frame motion on the real Toledo DJI frames.

The flight part uses SIMULATED flow (truth displacement + noise) and SIMULATED fixes (truth +
4 m noise, 80 % availability); the IMU is the default MEMS model. Baro height (σ 1.5 m) is used
in (b) and (c). No frames are rendered in this benchmark.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tan_gis.navigation import (
    FlightFrame,
    ImuErrorModel,
    InitialSigma,
    NavState,
    SimulatedBaro,
    SimulatedFixSource,
    SimulatedFlowSource,
    Waypoint,
    corrupt_imu,
    fly_waypoints,
    ideal_imu,
    navigate,
    position_errors,
)

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
LAT0, LON0 = -34.9, 138.6


def row(bench: str, metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": bench, "metric": metric, "value": float(value), "unit": unit, "data": data}


def _flight() -> list[Waypoint]:
    d = 0.03  # ~3.3 km legs: a lawnmower of 4 legs and back, ~11 min at 30 m/s
    wps = []
    for i in range(5):
        lon = LON0 + 0.008 * i
        a, b = (LAT0, LAT0 + d) if i % 2 == 0 else (LAT0 + d, LAT0)
        wps += [Waypoint(a, lon, 400.0, 30.0), Waypoint(b, lon, 400.0, 30.0)]
    return wps


def run() -> list[dict[str, object]]:
    rows = []
    truth = fly_waypoints(_flight(), imu_rate_hz=100.0)
    dur = float(truth.time_s[-1])
    label = f"simulated {dur / 60:.1f} min lawnmower, 400 m AGL, 30 m/s, default MEMS IMU, 1 Hz frames"
    imu, _ = corrupt_imu(ideal_imu(truth), ImuErrorModel(), seed=1)
    init = InitialSigma().sample(NavState.from_truth(truth), seed=2)
    frames = [FlightFrame(i, t) for i, t in enumerate(np.arange(0.0, truth.time_s[-2], 1.0))]

    def go(name: str, outliers: float | None, flow: bool) -> dict[str, float]:
        src = (
            SimulatedFixSource(truth, sigma_m=4.0, availability=0.8, outlier_fraction=outliers, seed=5)
            if outliers is not None
            else None
        )
        r = navigate(
            imu,
            init,
            frames,
            truth.frame,
            fixes=src,
            flow=SimulatedFlowSource(truth, seed=3) if flow else None,
            height=SimulatedBaro(truth, seed=4) if flow else None,
        )
        h = np.hypot(*position_errors(r, truth)[:, :2].T)
        third = len(h) // 3
        out = {
            "rmse": float(np.sqrt(np.mean(h**2))),
            "max": float(h.max()),
            "rmse_first_third": float(np.sqrt(np.mean(h[:third] ** 2))),
            "rmse_last_third": float(np.sqrt(np.mean(h[-third:] ** 2))),
        }
        if src is not None:
            fixes = [u for u in r.updates if u.kind == "fix"]
            bad = set(src.outlier_times_s)
            out["availability"] = (
                100.0 * sum(1 for u in fixes if u.reason != "no fix (simulated unavailability)") / len(frames)
            )
            out["rejected"] = float(sum(1 for u in fixes if not u.accepted and u.nis == u.nis))
            out["false"] = float(len(bad))
            out["false_rejected"] = float(sum(1 for u in fixes if u.time_s in bad and not u.accepted))
        return out

    a = go("a", None, False)
    b = go("b", None, True)
    c = go("c", 0.0, True)
    d = go("d", 0.3, True)
    for tag, res in (("(a) INS only", a), ("(b) INS + flow + baro", b), ("(c) INS + flow + baro + fixes", c)):
        rows.append(row("navigation", f"{tag}: horizontal RMSE", res["rmse"], "m", label))
        rows.append(row("navigation", f"{tag}: max horizontal error", res["max"], "m", label))
    rows.append(row("navigation", "(c): RMSE first third", c["rmse_first_third"], "m", label))
    rows.append(row("navigation", "(c): RMSE last third", c["rmse_last_third"], "m", label))
    rows.append(row("navigation", "(c): fix availability", c["availability"], "% of frames", label))
    rows.append(row("navigation", "(c): clean fixes rejected by gating", c["rejected"], "fixes", label))
    rows.append(row("navigation", "30 % false fixes: horizontal RMSE", d["rmse"], "m", label))
    rows.append(
        row("navigation", "30 % false fixes: RMSE / clean RMSE", d["rmse"] / c["rmse"], "ratio", label)
    )
    rows.append(
        row(
            "navigation",
            "30 % false fixes: false fixes rejected",
            100 * d["false_rejected"] / d["false"],
            "%",
            f"{d['false']:.0f} false fixes, 20–300 m",
        )
    )
    rows += _toledo()
    rows += _end_to_end()
    return rows


def _toledo() -> list[dict[str, object]]:
    folder = DATA / "drone_toledo"
    if not folder.is_dir():
        return []
    import cv2
    import pandas as pd

    from tan_gis.camera import read_camera
    from tan_gis.navigation import LocalNED
    from tan_gis.navigation.flow import frame_motion

    md = pd.read_csv(folder / "frames_metadata.csv")
    cam = read_camera(Path(__file__).resolve().parents[1] / "examples" / "cameras" / "dji_fc350.json")
    fr = LocalNED(float(md.lat[0]), float(md.lon[0]), 0.0)
    ned = fr.from_geodetic(md.lat.to_numpy(), md.lon.to_numpy(), np.zeros(len(md)))
    errs, rots, fails = [], [], 0
    for i in range(len(md) - 1):
        if abs((md.flight_yaw[i] - md.flight_yaw[i + 1] + 180) % 360 - 180) > 20:
            continue  # a turn between passes: not the same pass
        a = cv2.imread(str(folder / md.file[i]), cv2.IMREAD_GRAYSCALE)
        b = cv2.imread(str(folder / md.file[i + 1]), cv2.IMREAD_GRAYSCALE)
        m = frame_motion(a, b, cam, float(md.gps_alt_m[i]))  # type: ignore[arg-type]
        if not m:
            fails += 1
            continue
        errs.append(m.displacement_m - float(np.hypot(*(ned[i + 1, :2] - ned[i, :2]))))
        rots.append(abs(m.rotation_deg))
    data = f"drone_toledo: {len(errs) + fails} same-pass consecutive pairs, 120 m, SIFT at 1200 px"
    return [
        row("motion", "median |displacement error| vs GPS", float(np.median(np.abs(errs))), "m", data),
        row("motion", "mean displacement error (bias) vs GPS", float(np.mean(errs)), "m", data),
        row("motion", "median |rotation| within a pass", float(np.median(rots)), "deg", data),
        row("motion", "failed pairs", float(fails), "pairs", data),
    ]


def _end_to_end() -> list[dict[str, object]]:
    """The whole chain, nothing from truth but the IMU's errors: frames rendered over the
    procedural world's epoch-2 orthophoto, optical flow from the frames, fixes from registering
    every frame to a reference DB built from the world's epoch-1 road vectors."""
    import os
    import tempfile

    from tan_gis.camera import PinholeCamera
    from tan_gis.frames.crs import from_projected
    from tan_gis.imagery import open_raster
    from tan_gis.matching.io import RegistrationFixSource
    from tan_gis.navigation.io import navigate_flight, write_flight
    from tan_gis.refdb import ReferenceDB, build_reference_db
    from tan_gis.sim.io import write_world
    from tan_gis.sim.world import WorldSpec

    minutes = float(os.environ.get("TAN_BENCH_NAV_E2E_MIN", "5"))
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        world = write_world(WorldSpec(size_m=3000.0, gsd_m=0.5, seed=3), t / "world", n_movers=0)
        db = ReferenceDB.open(build_reference_db(t / "ref.gpkg", vectors=[world["vectors_epoch1"]]).path)
        x0, y0, x1, y1 = db.info()["extent"]
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        # a lawnmower of 2 km legs, 300 m apart, until the duration is flown (25 m/s)
        legs = max(2, int(minutes * 60 * 25 / 2300))
        xs, ys = [], []
        for k in range(legs):
            y = cy - 0.4 * (y1 - y0) + k * 300.0
            xs += [cx - 1000, cx + 1000] if k % 2 == 0 else [cx + 1000, cx - 1000]
            ys += [y, y]
        lat, lon = from_projected(xs, ys, db.crs)
        wps = [Waypoint(float(a), float(o), 300.0, 25.0) for a, o in zip(lat, lon, strict=True)]
        cam = PinholeCamera(480, 360, 480.0, 480.0, 239.5, 179.5, name="uav_480")
        with open_raster(world["ortho_epoch2"]) as ortho:
            write_flight(
                t / "flight",
                wps,
                ortho=ortho,
                camera=cam,
                frame_interval_s=4.0,
                effects="blur=0.6,noise=2",
                seed=3,
            )
        fixes = RegistrationFixSource(db, cam, height_m=0.0)
        nav = navigate_flight(t / "flight", t / "traj.gpkg", fixes=fixes, flow="frames", seed=3)
        free = navigate_flight(t / "flight", t / "free.gpkg", fixes=None, flow=None, seed=3)
    s, f = nav["summary"], free["summary"]
    label = (
        f"procedural 3 km world (seed 3, 0.5 m), {s['duration_s'] / 60:.1f} min lawnmower at 300 m AGL, 25 m/s; "
        "480 × 360 frames every 4 s over epoch 2; flow from the frames, fixes from registration to the epoch-1 "
        "vector DB; baro from truth (σ 1.5 m)"
    )
    ok = sum(1 for r in fixes.results if r)
    return [
        row("navigation, end to end", "INS only (+ baro): horizontal RMSE", f["rmse_h_m"], "m", label),
        row("navigation, end to end", "INS only (+ baro): max horizontal error", f["max_h_m"], "m", label),
        row(
            "navigation, end to end",
            "INS + frame flow + registration fixes: horizontal RMSE",
            s["rmse_h_m"],
            "m",
            label,
        ),
        row(
            "navigation, end to end",
            "INS + frame flow + registration fixes: max horizontal error",
            s["max_h_m"],
            "m",
            label,
        ),
        row(
            "navigation, end to end", "frames registered", 100.0 * ok / max(len(fixes.results), 1), "%", label
        ),
        row(
            "navigation, end to end",
            "registration fixes rejected by the NIS gate",
            s["fixes_rejected"],
            "fixes",
            label,
        ),
        row(
            "navigation, end to end",
            "mean horizontal NEES (2 expected)",
            s.get("mean_nees_h", float("nan")),
            "",
            label,
        ),
    ]
