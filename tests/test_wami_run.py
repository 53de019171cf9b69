"""WAMI folder operations (calibrate_dir / correct_dir), the detector's registration tolerance,
detection scoring, and the demo stage."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import pixel_to_ground
from tan_gis.wami.calibrate import Correspondences
from tan_gis.wami.evaluate import detection_metrics, truth_at_frames
from tan_gis.wami.movers import DetectParams, detect_movers
from tan_gis.wami.scenario import WamiSpec


def _sequence(shift_px: float):
    """Three frames of a static texture misregistered by ``shift_px`` plus one moving 4×3 px blob."""
    spec = WamiSpec(n_frames=3, altitude_m=1500.0, gsd_m=1.0, seed=0)
    cam = spec.nominal_rig().cameras[2]
    from tan_gis.frames.pose import Pose

    pose = Pose(-34.9, 138.6, 1500.0, 0.0, 0.0, 0.0)
    # Isolated 4×4 px bright squares on grey (buildings): misregistered edges make small blobs.
    rng = np.random.default_rng(4)
    big = np.full((cam.height + 8, cam.width + 8), 90, np.uint8)
    for r in range(10, cam.height, 16):
        for c in range(10, cam.width, 16):
            if rng.random() < 0.5 and not (90 < r < 110 and 90 < c < 150):
                big[r : r + 4, c : c + 4] = 200
    frames = []
    for k, dx in enumerate((shift_px, 0.0, shift_px)):
        m = np.float32([[1, 0, 4 + dx], [0, 1, 4]])
        import cv2

        f = cv2.warpAffine(big, m, (cam.width, cam.height), flags=cv2.INTER_LINEAR)
        f = np.clip(f, 1, 255).astype(np.uint8)
        r, c = 100, 100 + 20 * k
        f[r : r + 3, c : c + 4] = 250 if f[r, c] < 128 else 5
        frames.append(f)
    return frames, cam, [pose] * 3


def test_registration_tolerance_removes_edge_clutter():
    frames, cam, poses = _sequence(0.8)
    # The tolerance alone: no image alignment, no blur.
    base = DetectParams(align_px=0, smooth_px=0.0)
    plain = detect_movers(frames, cam, poses, params=replace(base, tolerance_px=0))
    tol = detect_movers(frames, cam, poses, params=replace(base, tolerance_px=1))
    assert len(plain) > 5  # texture edges misregistered by 0.8 px come out as movers
    assert len(tol) == 1
    assert abs(tol.col.iloc[0] - 121.5) < 1.0 and abs(tol.row.iloc[0] - 101.0) < 1.0


def test_image_alignment_removes_misregistration_beyond_the_tolerance():
    # 3 px off (as the model homography is at 5 km): the 1 px tolerance cannot absorb it.
    frames, cam, poses = _sequence(3.0)
    model_only = detect_movers(frames, cam, poses, params=DetectParams(align_px=0))
    aligned = detect_movers(frames, cam, poses)
    assert len(model_only) > 5
    assert len(aligned) == 1
    assert abs(aligned.col.iloc[0] - 121.5) < 1.0 and abs(aligned.row.iloc[0] - 101.0) < 1.0


def test_blob_size_limits_are_in_metres():
    frames, cam, poses = _sequence(0.0)
    found = detect_movers(frames, cam, poses)
    assert len(found) == 1
    a = float(found.area_m2.iloc[0])
    # The same 3 × 4 px blob is rejected when the area range excludes its ground area and
    # when the largest side allowed is below its ~4 px (GSD ~1 m) extent.
    assert len(detect_movers(frames, cam, poses, params=DetectParams(area_m2=(1.2 * a, 100.0)))) == 0
    assert len(detect_movers(frames, cam, poses, params=DetectParams(max_length_m=2.0))) == 0


def test_detect_params_are_validated():
    with pytest.raises(ValidationError, match="tolerance_px"):
        DetectParams(tolerance_px=-1)
    with pytest.raises(ValidationError, match="grow_threshold"):
        DetectParams(threshold=10.0, grow_threshold=20.0)


def test_detection_metrics_count_hits_and_clutter():
    truth = np.array([[-34.9, 138.6, 0.0], [-34.9, 138.601, 0.0]])
    s = Correspondences(np.array([0, 0]), np.array([1, 1]), np.zeros((2, 2)), truth)
    det = np.array([[-34.9 + 2e-5, 138.6, 0.0], [-34.91, 138.6, 0.0], [-34.9, 138.601, 0.0]])
    m = detection_metrics(det, [1, 1, 1], s, match_m=6.0)
    assert (m.detected, m.clutter, m.truth_visible) == (2, 1, 2)
    assert m.rate == 1.0 and abs(m.clutter_fraction - 1 / 3) < 1e-12
    assert 1.0 < m.median_error_m < 2.0  # 2e-5° of latitude ≈ 2.2 m and 0 m


def test_truth_at_frames_speed():
    t = np.arange(5.0)
    truth = pd.DataFrame(
        {"time_s": t, "mover_id": 0, "lat_deg": -34.9 + t * 1e-4, "lon_deg": np.full(5, 138.6)}
    )
    at = truth_at_frames(truth, [1.0, 3.0])
    assert list(at.frame) == [0, 1] and list(at.time_s) == [1.0, 3.0]
    np.testing.assert_allclose(at.speed_mps, 11.09, atol=0.05)  # 1e-4° of latitude per second


def test_calibrate_dir_needs_a_source(tmp_path):
    from tan_gis.wami.run import calibrate_dir

    with pytest.raises(ValidationError, match="reference DB"):
        calibrate_dir(tmp_path)


def test_correct_dir_refuses_a_rig_of_other_cameras(tmp_path):
    from tan_gis.camera.io import write_poses_csv, write_rig
    from tan_gis.camera.rig import CameraRig
    from tan_gis.wami.run import correct_dir

    rig = WamiSpec(gsd_m=8.0).nominal_rig()
    write_rig(rig, tmp_path / "rig.json")
    from tan_gis.frames.pose import Pose

    write_poses_csv(tmp_path / "nav.csv", [0.0], [Pose(-34.9, 138.6, 5000.0, 0, 0, 0)])
    write_rig(CameraRig(rig.cameras[:2], name="two"), tmp_path / "two.json")
    with pytest.raises(ValidationError, match="not those of"):
        correct_dir(tmp_path, tmp_path / "two.json")
    with pytest.raises(ValidationError, match="no frames"):
        correct_dir(tmp_path, tmp_path / "rig.json")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from tan_gis.wami.demo import run_wami_demo

    out = tmp_path_factory.mktemp("wami_demo")
    return out, run_wami_demo(out, quick=True, seed=0)


def test_demo_stage_outputs(demo):
    import geopandas as gpd

    out, r = demo
    json.dumps(r)  # summary.json-ready
    for name in (
        "rig.json",
        "nav.csv",
        "movers_truth.csv",
        "ref.gpkg",
        "rig_corrected.json",
        "mover_errors.png",
    ):
        assert (out / name).exists(), name
    assert (out / "mover_errors.png").read_bytes()[:4] == b"\x89PNG"
    for name in ("movers.gpkg", "movers_uncorrected.gpkg"):
        m = gpd.read_file(out / name, layer="movers")
        tr = gpd.read_file(out / name, layer="tracks")
        assert {"time_s", "time", "track_id", "camera_id", "sigma_m", "raw_x", "raw_y"} <= set(m.columns)
        assert len(tr) > 0  # image detection without --detections gives tracks
    assert r["tracks"] > 0 and r["movers"] >= 3 * r["tracks"]
    assert 10.0 < r["mover_error_mean_m_before"] < 100.0
    assert r["mover_error_mean_m_after"] < 0.5 * r["mover_error_mean_m_before"]
    assert r["correspondences"] >= 20
    assert isinstance(r["uncalibrated_cameras"], list)
    assert set(r["uncalibrated_cameras"]) <= {f"cam{i}" for i in range(1, 7)}
    assert 0.0 < r["detection"]["rate"] <= 1.0
    assert set(r["seconds"]) >= {"simulate", "calibrate", "detect", "total"}


def test_demo_rig_corrected_reads_back(demo):
    from tan_gis.wami.io import read_corrected_rig

    out, _ = demo
    rig, corr = read_corrected_rig(out / "rig_corrected.json")
    assert corr is not None and len(rig) == 6
    assert np.linalg.norm(corr.position_ned_m) > 1.0  # a position bias was estimated
    # The corrected rig moves the image centre of cam1 on the ground by metres, not 0.
    from tan_gis.camera.io import read_poses_csv
    from tan_gis.wami.model import apply_to_pose, apply_to_rig

    _, poses = read_poses_csv(out / "nav.csv")
    c0 = rig.cameras[0]
    px = [[(c0.width - 1) / 2, (c0.height - 1) / 2]]
    a = pixel_to_ground(c0, poses[0], px, height_m=0.0)[0]
    fixed = apply_to_rig(rig, corr).cameras[0]
    b = pixel_to_ground(fixed, apply_to_pose(poses[0], corr.position_ned_m), px, height_m=0.0)[0]
    assert np.hypot((a[0] - b[0]) * 111e3, (a[1] - b[1]) * 91e3) > 1.0
