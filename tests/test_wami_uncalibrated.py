"""WAMI: a camera without usable DB correspondences is searched wide, or flagged uncalibrated.

One small rendered scenario (2 km, 1.5 m GSD, 480 × 360 px, 6 frame sets, mount errors of
0.5°): its frames of one camera are blanked (no data) in pass 1 only, or everywhere.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tan_gis.wami.evaluate import mover_errors, mover_sightings
from tan_gis.wami.io import load_map_features, read_corrected_rig, read_frame_gray, read_wami
from tan_gis.wami.pipeline import auto_calibrate, geocode_sigma_m
from tan_gis.wami.scenario import WamiSpec, simulate_scenario

SPEC = WamiSpec(n_frames=6, altitude_m=2000.0, gsd_m=1.5, mount_error_deg=(0.5, 0.5), n_movers=10, seed=0)
CAM = 0  # cam1: its DB intersections are in frame sets 4 and 5 of this scenario


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    from tan_gis.refdb.build_io import build_reference_db
    from tan_gis.wami.io import write_wami_scenario

    d = tmp_path_factory.mktemp("wami_uncal") / "w"
    sc = write_wami_scenario(d, SPEC)
    build_reference_db(d / "ref.gpkg", vectors=[d / "world" / "vectors.gpkg"])
    truth = pd.read_csv(d / "movers_truth.csv")
    test = mover_sightings(sc.true_rig, sc.true_poses, sc.times_s, truth, rng=np.random.default_rng(0))
    return d, sc, test


def _blanking(camera: str, before_frame: int):
    def read(path: Path) -> np.ndarray:
        g = read_frame_gray(path)
        _, k, cam = Path(path).stem.split("_")
        return np.zeros_like(g) if cam == camera and int(k) < before_frame else g

    return read


def _per_camera(errors: np.ndarray, test) -> dict[int, float]:
    return {
        i: float(np.nanmean(errors[test.camera_index == i])) for i in np.unique(test.camera_index).tolist()
    }


def test_camera_missing_from_pass_1_is_searched_wide_in_pass_2(world):
    d, _, test = world
    w = read_wami(d)
    # fine_search_m = 5 m: with the fine template matches' own ±6 px (9 m) reach, a camera off
    # by more than ~15 m cannot be found by the fine pass (the default 15 m would reach ~25 m).
    res = auto_calibrate(
        w.frames,
        _blanking("cam1", 4),
        w.rig,
        w.poses,
        load_map_features(d / "ref.gpkg"),
        fine_search_m=5.0,
    )
    assert "cam1" in res.passes[1]["wide_search_cameras"]
    corr = res.solution.correction
    obs = res.correspondences
    frames_seen = set(obs.frame_index[obs.camera_index == CAM].tolist())
    assert frames_seen and min(frames_seen) >= 4  # only the frames pass 1 did not have
    assert corr.calibrated_flags[CAM]
    # Precondition: through the pass-1 model (nominal mount + shared bias) cam1 is further off
    # than the fine pass can reach, so only the wide search could find its intersections.
    m = corr.mount_rotvec_rad.copy()
    m[CAM] = 0.0
    e_nominal_mount = mover_errors(w.rig, dataclasses.replace(corr, mount_rotvec_rad=m), w.poses, test)
    assert _per_camera(e_nominal_mount, test)[CAM] > 15.0
    e = _per_camera(mover_errors(w.rig, corr, w.poses, test), test)
    assert e[CAM] < 2.0, e


def test_camera_without_correspondences_is_flagged_in_files_and_cli(world, tmp_path):
    from tan_gis.cli.wami import wami

    d0, sc, test = world
    d = tmp_path / "w"
    shutil.copytree(d0, d)
    for p in (d / "frames").glob("frame_*_cam1.png"):
        blank = np.zeros_like(read_frame_gray(p))
        import cv2

        cv2.imwrite(str(p), blank)
    out = tmp_path / "rc.json"
    r = CliRunner().invoke(
        wami, ["calibrate", str(d), "--db", str(d / "ref.gpkg"), "-o", str(out)], obj={"progress": "none"}
    )
    assert r.exit_code == 0, r.output
    assert "cam1: 0 points" in r.output and "NOT CALIBRATED" in r.output
    assert "not calibrated" in r.output  # the warning
    data = json.loads(out.read_text())
    flags = data["wami_correction"]["calibrated"]
    assert flags["cam1"] is False
    assert data["calibration_report"]["uncalibrated_cameras"][0] == "cam1"
    nominal, corr = read_corrected_rig(out)
    assert corr is not None and corr.covariance is not None
    assert corr.calibrated_flags[CAM] is False
    solved = [i for i, ok in enumerate(corr.calibrated_flags) if ok]
    assert len(solved) >= 3  # the others are still calibrated
    err = mover_errors(nominal, corr, sc.recorded_poses, test)
    per = _per_camera(err, test)
    for i in solved:
        if i in per:
            assert per[i] < 1.5, per
    # cam1: nominal mount + the shared correction. Its σ comes from the mount prior (metres,
    # not the centimetres of the fit), and its error is within what that prior says.
    sig = geocode_sigma_m(nominal, corr, sc.recorded_poses[0])
    assert sig[CAM] > 10 * max(sig[i] for i in solved)
    assert per[CAM] < 2.5 * sig[CAM], (per[CAM], sig[CAM])
    # tan wami correct warns and writes that σ into the movers of cam1.
    rows = []
    for i in (CAM, solved[0]):
        s = test.camera_index == i
        for k, (c, rr) in zip(test.frame_index[s][:5], test.pixels[s][:5], strict=True):
            rows.append({"frame": k, "camera": f"cam{i + 1}", "col": c, "row": rr, "time": sc.times_s[k]})
    pd.DataFrame(rows).to_csv(tmp_path / "det.csv", index=False)
    r = CliRunner().invoke(
        wami,
        [
            "correct",
            str(d),
            "--rig",
            str(out),
            "--detections",
            str(tmp_path / "det.csv"),
            "-o",
            str(tmp_path / "m.gpkg"),
        ],
        obj={"progress": "none"},
    )
    assert r.exit_code == 0, r.output
    assert "cam1" in r.output and "not calibrated" in r.output


def test_model_of_an_uncalibrated_camera_beats_the_nominal_one_in_expectation():
    """The choice in mark_uncalibrated: nominal mount + shared correction vs no correction at all.

    Over many seeded scenarios (no rendering: truth composite pointing from the spec), the
    first has the smaller mean pointing error of a camera left out of the solve.
    """
    from scipy.spatial.transform import Rotation

    a, b = [], []
    for seed in range(40):
        sc = simulate_scenario(dataclasses.replace(SPEC, seed=seed, mount_error_deg=(0.1, 0.5)))
        t = sc.true_correction
        w = t.mount_rotvec_rad
        beta = Rotation.from_rotvec(t.attitude_rotvec_rad)
        # Perfect solve of cameras 1..5 under the gauge Σ ω = 0 over them: the estimated bias
        # is β · Exp(mean ω), camera 0 keeps ω = 0.
        est = beta * Rotation.from_rotvec(w[1:].mean(axis=0))
        true0 = beta * Rotation.from_rotvec(w[0])
        a.append(np.degrees((est.inv() * true0).magnitude()))
        # Fully nominal: also the 30 m position bias, as an angle at this altitude.
        tilt = np.degrees(np.hypot(*t.position_ned_m[:2]) / SPEC.altitude_m)
        b.append(np.hypot(np.degrees(true0.magnitude()), tilt))
    assert np.mean(a) < np.mean(b), (np.mean(a), np.mean(b))


def test_wide_search_radius_follows_the_slant_range_and_the_solved_cameras(world):
    """The pass-2 radius of an unsolved camera is 3.5 σ of what is still unknown, clipped."""
    from tan_gis.wami.pipeline import wide_search_radius_m

    _, sc, _ = world
    cam, pose = sc.nominal_rig.cameras[CAM], sc.recorded_poses[0]
    r5 = wide_search_radius_m(cam, pose, height_m=0.0, n_solved=5, max_m=500.0, min_m=1.0)
    r1 = wide_search_radius_m(cam, pose, height_m=0.0, n_solved=1, max_m=500.0, min_m=1.0)
    # 0.3° × √(1 + 1/5) × 3.5 over a slant range of at least the 2 km altitude: ≥ 40 m
    assert 40.0 < r5 < 80.0
    assert r1 == pytest.approx(r5 * np.sqrt(2.0 / 1.2), rel=1e-6)
    higher = dataclasses.replace(pose, alt_m=pose.alt_m + 2000.0)
    assert wide_search_radius_m(cam, higher, height_m=0.0, n_solved=5, max_m=500.0, min_m=1.0) > 1.8 * r5
    assert wide_search_radius_m(cam, pose, height_m=0.0, n_solved=5, max_m=20.0, min_m=1.0) == 20.0
    assert wide_search_radius_m(cam, pose, height_m=0.0, n_solved=5, max_m=500.0, min_m=90.0) == 90.0
