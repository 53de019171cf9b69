"""WAMI: calibration recovers injected errors, GCP parsing of bad input, tracking across a seam, CLI."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import pixel_to_ground, world_to_pixel
from tan_gis.frames.crs import to_projected
from tan_gis.wami.calibrate import Correspondences, solve_rig
from tan_gis.wami.gcps import check_location, parse_gcp_text
from tan_gis.wami.model import RigCorrection, apply_to_rig, geocode, ground_distance_m
from tan_gis.wami.movers import mover_layers, track_movers
from tan_gis.wami.pipeline import geocode_tracks, rotation_error_deg
from tan_gis.wami.scenario import WamiSpec, simulate_scenario
from tests.conftest import shared_file


@pytest.fixture(scope="module")
def scenario():
    return simulate_scenario(WamiSpec(n_frames=40, gsd_m=4.0, seed=3))


def _obs(sc, frames, per_cam, noise_px, seed=1):
    rng = np.random.default_rng(seed)
    ci, fi, px, g = [], [], [], []
    for k in frames:
        for i, cam in enumerate(sc.true_rig.cameras):
            p = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (per_cam, 2))
            g.append(pixel_to_ground(cam, sc.true_poses[k], p, height_m=0.0))
            px.append(p + rng.normal(0, noise_px, p.shape))
            ci += [i] * per_cam
            fi += [k] * per_cam
    return Correspondences(np.array(ci), np.array(fi), np.vstack(px), np.vstack(g))


def test_scenario_errors_give_tens_of_metres(scenario):
    test = _obs(scenario, range(0, 40, 4), 10, 0.0)
    err = ground_distance_m(
        geocode(
            scenario.nominal_rig,
            None,
            scenario.recorded_poses,
            test.camera_index,
            test.frame_index,
            test.pixels,
        ),
        test.lla,
    )
    assert 10.0 < err.mean() < 100.0


def test_calibration_recovers_injected_errors(scenario):
    sc = scenario
    sol = solve_rig(sc.nominal_rig, sc.recorded_poses, _obs(sc, range(0, 40, 2), 15, 0.1))
    assert sol.consistent, sol.message
    # Gauge-free comparison: the composite R_body_cam (attitude bias folded in) against the truth.
    truth = RigCorrection(
        sc.true_correction.camera_names, np.zeros((6, 3)), sc.true_correction.attitude_rotvec_rad
    )
    R_true = np.stack([c.mount.R_body_ref for c in apply_to_rig(sc.true_rig, truth).cameras])
    R_est = np.stack([c.mount.R_body_ref for c in apply_to_rig(sc.nominal_rig, sol.correction).cameras])
    R_nom = np.stack(
        [c.mount.R_body_ref for c in apply_to_rig(sc.nominal_rig, RigCorrection.zero(sc.nominal_rig)).cameras]
    )
    assert rotation_error_deg(R_true, R_nom).min() > 0.05  # there was something to recover
    assert rotation_error_deg(R_true, R_est).max() < 0.01  # stated tolerance: 0.01°
    np.testing.assert_allclose(sol.correction.position_ned_m, sc.true_correction.position_ned_m, atol=1.0)
    test = _obs(sc, range(1, 40, 4), 10, 0.0, seed=7)
    err = ground_distance_m(
        geocode(
            sc.nominal_rig,
            sol.correction,
            sc.recorded_poses,
            test.camera_index,
            test.frame_index,
            test.pixels,
        ),
        test.lla,
    )
    assert err.mean() < 1.0


def test_outliers_are_rejected(scenario):
    obs = _obs(scenario, range(0, 40, 5), 10, 0.1)
    px = obs.pixels.copy()
    px[::17] += 40.0  # gross blunders
    bad = Correspondences(obs.camera_index, obs.frame_index, px, obs.lla)
    sol = solve_rig(scenario.nominal_rig, scenario.recorded_poses, bad, loss="linear")
    assert not sol.inliers[::17].any()
    assert sol.inliers.sum() >= len(obs) - len(px[::17])
    assert np.all(np.isfinite(np.diag(sol.correction.covariance)))


def test_too_few_points_is_refused(scenario):
    obs = _obs(scenario, [0], 1, 0.0)
    with pytest.raises(ValidationError, match="fewer than"):
        solve_rig(scenario.nominal_rig, scenario.recorded_poses, obs)


def test_csv_gcps_bad_lines_reported():
    text = "camera,col,row,lat,lon,h\ncam1,10,20,-34.9,138.6,0\ncam9,1,2,-34.9,138.6,0\ncam1,x,2,-34.9,138.6,0\ncam1,1,2\n"
    g = parse_gcp_text(text, source="g.csv", cameras=["cam1", "cam2"])
    assert len(g.points) == 1
    msgs = {i.line: i.message for i in g.issues}
    assert set(msgs) == {3, 4, 5}
    assert "cam9" in msgs[3] and "not a number" in msgs[4] and "fields" in msgs[5]


def test_toledo_gcp_file_every_bad_line_reported_and_wrong_zone_detected():
    path = shared_file("drone_toledo/gcp_list_as_published.txt")
    g = parse_gcp_text(path.read_text(), source=path.name)
    lines = {i.line for i in g.issues}
    # Lines 7 and 16 have merged fields; every line has a negative image row or a non-WAMI name.
    assert {7, 16} <= lines
    assert len(lines) == 18 and len(g.points) == 0
    assert any("1JI_0076" in i.message for i in g.issues)
    meta = pd.read_csv(shared_file("drone_toledo/frames_metadata.csv"))
    msg = check_location(g, float(meta.lat.mean()), float(meta.lon.mean()))
    assert msg is not None and "UTM 17N" in msg and "32N" in msg


def test_tracking_across_a_camera_seam(scenario):
    sc = scenario
    # A vehicle driving East at 12 m/s across the seam between cam1 and cam2 (left/right).
    c1, _c2 = sc.true_rig.cameras[0], sc.true_rig.cameras[1]
    k0 = 0
    mid = pixel_to_ground(c1, sc.true_poses[k0], [[c1.width - 1.0, c1.height / 2]], height_m=0.0)[0]
    from tan_gis.frames.crs import from_projected, metric_crs_for

    crs = metric_crs_for(mid[0], mid[1])
    x0, y0 = to_projected(mid[0], mid[1], crs)
    rows = []
    for k in range(12):
        lat, lon = from_projected(float(x0) - 60 + 12 * k, float(y0), crs)
        for i, cam in enumerate(sc.true_rig.cameras):
            p = world_to_pixel(cam, sc.true_poses[k], [[float(lat), float(lon), 0.0]])[0]
            if np.all(np.isfinite(p)) and 0 <= p[0] < cam.width and 0 <= p[1] < cam.height:
                rows.append(
                    {"frame": k, "camera_index": i, "col": p[0], "row": p[1], "time_s": float(sc.times_s[k])}
                )
    det = pd.DataFrame(rows)
    assert {0, 1} <= set(det.camera_index)  # seen by both cameras
    out = geocode_tracks(sc.true_rig, None, sc.true_poses, sc.times_s, det)
    ids = out["track_id"]
    assert (ids >= 0).all() and len(set(ids)) == 1
    assert set(out["camera_id"]) >= {"cam1", "cam2"}
    _movers, tracks = mover_layers(
        out["lla"], out["raw_lla"], out["time_s"], ids, out["camera_id"], out["sigma_m"], out["crs"]
    )
    assert len(tracks) == 1 and abs(tracks.mean_speed_mps.iloc[0] - 12.0) < 1.0


def test_two_vehicles_keep_their_ids():
    t = np.arange(10.0)
    a = np.column_stack([t * 10.0, np.zeros(10)])
    b = np.column_stack([t * 10.0, np.full(10, 30.0)])
    xy = np.vstack([a, b])
    frame = np.r_[np.arange(10), np.arange(10)]
    order = np.argsort(frame, kind="stable")
    ids = track_movers(xy[order], frame[order], t)
    back = np.empty_like(ids)
    back[order] = ids
    assert len(set(back[:10])) == 1 and len(set(back[10:])) == 1 and back[0] != back[10]


def test_movers_layers_load_into_movingpandas(scenario):
    mpd = pytest.importorskip("movingpandas", reason="movingpandas is an optional [dev] dependency")
    sc = scenario
    n = 8
    lla = np.column_stack(
        [
            np.full(n, sc.true_poses[0].lat_deg) + np.arange(n) * 1e-4,
            np.full(n, sc.true_poses[0].lon_deg),
            np.zeros(n),
        ]
    )
    from tan_gis.frames.crs import metric_crs_for

    crs = metric_crs_for(lla[0, 0], lla[0, 1])
    movers, _ = mover_layers(
        lla, lla, np.arange(n, dtype=float), np.zeros(n, np.int64), ["cam1"] * n, np.ones(n), crs
    )
    tc = mpd.TrajectoryCollection(movers, traj_id_col="track_id", t="time")
    assert len(tc) == 1


def test_cli_simulate_calibrate_correct(tmp_path):
    from tan_gis.cli.simulate_wami import wami as sim
    from tan_gis.cli.wami import wami

    d = tmp_path / "w"
    r = CliRunner().invoke(
        sim,
        ["-o", str(d), "--frames", "3", "--altitude-m", "1500", "--gsd-m", "6", "--movers", "10"],
        obj={"progress": "none"},
    )
    assert r.exit_code == 0, r.output
    for f in ("rig.json", "nav.csv", "movers_truth.csv", "world/vectors.gpkg", "world/ortho_epoch1.tif"):
        assert (d / f).exists(), f
    assert len(list((d / "frames").glob("frame_*_cam*.png"))) == 18
    truth = pd.read_csv(d / "movers_truth.csv")
    assert list(truth.columns) == ["time_s", "mover_id", "lat_deg", "lon_deg"]
    # Manual calibration from a CSV of clicked points (simulated from the truth, 0.3 px noise).
    from tan_gis.camera.io import read_poses_csv, read_rig

    true_rig = read_rig(d / "truth" / "rig_true.json")
    _, tp = read_poses_csv(d / "truth" / "poses_true.csv")
    rng = np.random.default_rng(0)
    lines = ["camera,col,row,lat,lon,h,frame"]
    for k in range(3):
        for cam in true_rig.cameras:
            p = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (4, 2))
            g = pixel_to_ground(cam, tp[k], p, height_m=0.0)
            for (c, rr), (la, lo, _) in zip(p + rng.normal(0, 0.3, p.shape), g, strict=True):
                lines.append(f"{cam.name},{c:.3f},{rr:.3f},{la:.9f},{lo:.9f},0,{k}")
    lines.append("cam1,oops,1,2,3,0,0")
    (tmp_path / "gcps.csv").write_text("\n".join(lines) + "\n")
    r = CliRunner().invoke(
        wami,
        ["calibrate", str(d), "--gcps", str(tmp_path / "gcps.csv"), "-o", str(tmp_path / "rc.json")],
        obj={"progress": "none"},
    )
    assert r.exit_code == 0, r.output
    assert "line 74" in r.output and "not a number" in r.output
    # Detections from the truth (a perfect detector) through the true model, then correct.
    rows = []
    for _, t in truth[truth.time_s < 3].iterrows():
        k = int(round(t.time_s))
        for _i, cam in enumerate(true_rig.cameras):
            p = world_to_pixel(cam, tp[k], [[t.lat_deg, t.lon_deg, 0.0]])[0]
            if np.all(np.isfinite(p)) and 0 <= p[0] < cam.width and 0 <= p[1] < cam.height:
                rows.append({"frame": k, "camera": cam.name, "col": p[0], "row": p[1], "time": t.time_s})
    pd.DataFrame(rows).to_csv(tmp_path / "det.csv", index=False)
    errs = {}
    for name, rig in (("raw", d / "rig.json"), ("fixed", tmp_path / "rc.json")):
        out = tmp_path / f"{name}.gpkg"
        r = CliRunner().invoke(
            wami,
            ["correct", str(d), "--rig", str(rig), "--detections", str(tmp_path / "det.csv"), "-o", str(out)],
            obj={"progress": "none"},
        )
        assert r.exit_code == 0, r.output
        import geopandas as gpd

        m = gpd.read_file(out, layer="movers")
        tr = gpd.read_file(out, layer="tracks")
        assert {"time_s", "time", "track_id", "camera_id", "sigma_m", "raw_x", "raw_y"} <= set(m.columns)
        assert {"track_id", "start_time", "end_time", "mean_speed_mps"} <= set(tr.columns)
        assert len(m) > 0 and len(tr) > 0
        x, y = to_projected(truth.lat_deg.to_numpy(), truth.lon_deg.to_numpy(), m.crs)
        e = []
        for t, g in m.groupby("time_s"):
            sel = np.isclose(truth.time_s.to_numpy(), t)
            dd = np.hypot(
                g.geometry.x.to_numpy()[:, None] - x[sel][None],
                g.geometry.y.to_numpy()[:, None] - y[sel][None],
            )
            e += list(dd.min(axis=1))
        errs[name] = float(np.mean(e))
    assert errs["fixed"] < 0.3 * errs["raw"], errs


def test_frame_px_sets_the_camera_size_and_keeps_the_field_of_view() -> None:
    from tan_gis.wami.scenario import WamiSpec

    base = WamiSpec(altitude_m=5000.0, gsd_m=0.5).nominal_rig()
    small = WamiSpec(altitude_m=5000.0, gsd_m=0.5, frame_px=(2048, 1536)).nominal_rig()
    assert [(c.width, c.height) for c in small.cameras] == [(2048, 1536)] * 6
    assert base.cameras[0].width == 3600
    # the same field of view: the focal length scales with the width
    assert small.cameras[0].fx / base.cameras[0].fx == pytest.approx(2048 / 3600, rel=1e-3)
    with pytest.raises(ValidationError, match="frame_px"):
        WamiSpec(frame_px=(8, 8))
