"""The WAMI stage of ``tan demo``: simulate, build the DB, calibrate, geo-correct movers, plot.

An io-level module (it writes the scenario folder and the results). Mover error is measured
as in ``benchmarks/bench_wami.py`` (:mod:`tan_gis.wami.evaluate`): truth movers projected
through the true model (+0.3 px), geo-coded through the nominal and the calibrated model.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from tan_gis.progress import ProgressCallback, report
from tan_gis.wami.scenario import WamiSpec

__all__ = ["demo_spec", "run_wami_demo"]

logger = logging.getLogger(__name__)


def demo_spec(*, quick: bool, seed: int) -> WamiSpec:
    """The demo scenario at 1.5 km: 1.5 m GSD, 5 frame sets 2 s apart (quick) or 1 m, 12 frame sets.

    Smaller than the issue's 5 km / 0.5 m (the geometry scales with the altitude, the errors
    are angular): sized for ~12 s (quick) and ~60 s on a 2-core machine.
    """
    if quick:
        return WamiSpec(
            seed=seed, n_frames=5, frame_interval_s=2.0, altitude_m=1500.0, gsd_m=1.5, n_movers=25
        )
    return WamiSpec(seed=seed, n_frames=12, altitude_m=1500.0, gsd_m=1.0, n_movers=40)


def _plot(path: Path, names: list[str], before: Any, after: Any, cams: Any) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tan_gis._atomic import atomic_path

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    x = np.arange(len(names))
    mb = [float(np.nanmean(before[cams == i])) if (cams == i).any() else np.nan for i in x]
    ma = [float(np.nanmean(after[cams == i])) if (cams == i).any() else np.nan for i in x]
    a.bar(x - 0.2, mb, 0.4, label="nominal rig")
    a.bar(x + 0.2, ma, 0.4, label="calibrated")
    a.set_xticks(x, names)
    a.set_yscale("log")
    a.set_ylabel("mean mover error (m)")
    a.set_title("Mover geo-coding error per camera")
    a.legend()
    for e, lab in ((before, "nominal rig"), (after, "calibrated")):
        v = np.sort(e[np.isfinite(e)])
        b.plot(v, np.arange(1, v.size + 1) / max(v.size, 1), label=lab)
    b.set_xscale("log")
    b.set_xlabel("mover error (m)")
    b.set_ylabel("fraction of sightings")
    b.set_title("CDF")
    b.grid(True, which="both", alpha=0.3)
    b.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)
    return path


def run_wami_demo(
    out_dir: str | Path,
    *,
    quick: bool,
    seed: int,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Simulate a small WAMI scenario in ``out_dir``, calibrate its rig from the DB, geo-correct movers.

    Writes into ``out_dir``: the scenario (``world/``, ``rig.json``, ``nav.csv``, ``frames/``,
    ``movers_truth.csv``, ``truth/``), ``ref.gpkg`` (reference DB from ``world/vectors.gpkg``),
    ``rig_corrected.json``, ``movers_uncorrected.gpkg`` (nominal rig) and ``movers.gpkg``
    (calibrated rig), both with layers ``movers`` and ``tracks`` from the image detector, and
    ``mover_errors.png`` (per-camera mean error and CDF, before/after).

    Parameters
    ----------
    out_dir : path
        Folder to write (created).
    quick : bool
        Small scenario (~12 s) instead of the ~60 s one (:func:`demo_spec`).
    seed : int
        Seeds the world, the errors and the movers.
    progress : callable, optional

    Returns
    -------
    dict
        ``mover_error_mean_m_before/after``, ``mover_error_max_m_before/after`` (metres, every
        truth sighting), ``sightings``, ``correspondences`` (automatic, inliers),
        ``consistent``, ``uncalibrated_cameras`` (flagged: no usable correspondences),
        ``detection`` (rate, clutter, … of the image detector against the
        truth movers faster than 3 m/s, its detections geo-coded through the true model), ``movers``, ``tracks``, ``seconds`` (per stage),
        ``paths`` (str), ``scenario`` (altitude, GSD, frame size, frame sets).
    """
    import pandas as pd

    from tan_gis.refdb.build_io import build_reference_db
    from tan_gis.wami.evaluate import mover_errors, mover_sightings, score_detector
    from tan_gis.wami.io import write_wami_scenario
    from tan_gis.wami.run import calibrate_dir, correct_dir, detect_dir, write_calibration, write_correction

    out = Path(out_dir)
    spec = demo_spec(quick=quick, seed=seed)
    secs: dict[str, float] = {}
    t = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        secs[name] = round(now - t, 3)
        t = now

    sc = write_wami_scenario(out, spec, workers=2, progress=progress)
    lap("simulate")
    db = out / "ref.gpkg"
    build_reference_db(db, vectors=[out / "world" / "vectors.gpkg"])
    lap("reference_db")
    cal = calibrate_dir(out, db=db, progress=progress)
    write_calibration(cal, out / "rig_corrected.json")
    lap("calibrate")
    det = detect_dir(out, progress=progress)
    lap("detect")
    paths = {"rig_corrected": out / "rig_corrected.json", "reference_db": db}
    counts: dict[str, dict[str, int]] = {}
    for name, rig_file in (("movers_uncorrected", out / "rig.json"), ("movers", out / "rig_corrected.json")):
        movers, tracks, s = correct_dir(out, rig_file, detections=det)
        paths[name] = write_correction(out / f"{name}.gpkg", movers, tracks)
        counts[name] = {"movers": s.movers, "tracks": s.tracks}
    lap("geocode_track")
    truth = pd.read_csv(out / "movers_truth.csv")
    sights = mover_sightings(sc.true_rig, sc.true_poses, sc.times_s, truth, rng=np.random.default_rng(seed))
    before = mover_errors(sc.nominal_rig, None, sc.recorded_poses, sights)
    after = mover_errors(sc.nominal_rig, cal.correction, sc.recorded_poses, sights)
    dm = score_detector(sc.true_rig, sc.true_poses, sc.times_s, truth, det, n_frames=spec.n_frames)
    names = [c.name for c in sc.nominal_rig.cameras]
    paths["plot"] = _plot(out / "mover_errors.png", names, before, after, sights.camera_index)
    lap("evaluate")
    cam = sc.nominal_rig.cameras[0]
    result: dict[str, Any] = {
        "mover_error_mean_m_before": float(np.nanmean(before)),
        "mover_error_max_m_before": float(np.nanmax(before)),
        "mover_error_mean_m_after": float(np.nanmean(after)),
        "mover_error_max_m_after": float(np.nanmax(after)),
        "mover_error_mean_m_after_per_camera": {
            n: float(np.nanmean(after[sights.camera_index == i]))
            for i, n in enumerate(names)
            if (sights.camera_index == i).any()
        },
        "sightings": len(sights),
        "correspondences": int(cal.counts.get("inliers", 0)),
        "consistent": cal.consistent,
        "uncalibrated_cameras": list(cal.uncalibrated),
        "detection": dm.as_dict(),
        "movers": counts["movers"]["movers"],
        "tracks": counts["movers"]["tracks"],
        "tracks_uncorrected": counts["movers_uncorrected"]["tracks"],
        "seconds": {**secs, "total": round(sum(secs.values()), 3)},
        "paths": {k: str(v) for k, v in paths.items()},
        "scenario": {
            "altitude_m": spec.altitude_m,
            "gsd_m": spec.gsd_m,
            "frame_px": [cam.width, cam.height],
            "cameras": len(names),
            "frame_sets": spec.n_frames,
            "simulated": True,
        },
    }
    report(
        progress,
        "wami_demo",
        1.0,
        f"mover error {result['mover_error_mean_m_before']:.1f} m -> {result['mover_error_mean_m_after']:.2f} m",
    )
    return result
