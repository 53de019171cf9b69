"""Navigation: flight simulation, strapdown INS, error-state EKF, gating, simulated sources."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from tan_gis._errors import ValidationError
from tan_gis.navigation import (
    GRAVITY_M_S2,
    Fix,
    FlightFrame,
    ImuData,
    ImuErrorModel,
    InitialSigma,
    LocalNED,
    NavState,
    SimulatedBaro,
    SimulatedFixSource,
    SimulatedFlowSource,
    Waypoint,
    corrupt_imu,
    fly_waypoints,
    ideal_imu,
    navigate,
    nees,
    position_errors,
    strapdown,
)

LAT0, LON0 = -34.9, 138.6


def _square(side_deg: float = 0.01, alt: float = 350.0, speed: float = 30.0) -> list[Waypoint]:
    d = side_deg
    return [
        Waypoint(LAT0, LON0, alt, speed),
        Waypoint(LAT0 + d, LON0, alt, speed),
        Waypoint(LAT0 + d, LON0 + d, alt + 50, speed),
        Waypoint(LAT0, LON0 + d, alt, speed),
        Waypoint(LAT0, LON0 + 0.2 * d, alt, speed),
    ]


@pytest.fixture(scope="module")
def truth():  # type: ignore[no-untyped-def]
    return fly_waypoints(_square(), imu_rate_hz=50.0)


def test_local_frame_round_trip() -> None:
    fr = LocalNED(LAT0, LON0, 30.0)
    p = np.array([[2500.0, -4000.0, -420.0], [0.0, 0.0, 0.0], [-9000.0, 100.0, 5.0]])
    lat, lon, alt = fr.to_geodetic(p)
    np.testing.assert_allclose(alt, 30.0 - p[:, 2])
    np.testing.assert_allclose(fr.from_geodetic(lat, lon, alt), p, atol=1e-6)
    assert lat[0] > LAT0 and lon[0] < LON0  # North and West of the origin


def test_flight_turns_are_coordinated_and_reach_every_waypoint(truth) -> None:  # type: ignore[no-untyped-def]
    eul = truth.euler_deg
    assert np.abs(eul[:, 0]).max() == pytest.approx(25.0, abs=1.0)  # banked to the limit in the turns
    speed = np.linalg.norm(truth.velocity_ned_m_s, axis=1)
    assert np.all(np.abs(speed - 30.0) < 0.5)
    # The lateral specific force (nearly) vanishes in a coordinated turn: the body feels lift;
    # what is left (climb and roll transients) is under 3 % of the centripetal acceleration.
    imu = ideal_imu(truth)
    assert np.abs(imu.accel_m_s2[:, 1]).max() < 0.03 * GRAVITY_M_S2 * math.tan(math.radians(25.0))
    assert imu.accel_m_s2[:, 2].min() < -GRAVITY_M_S2 / math.cos(math.radians(24.0))
    wp = truth.frame.from_geodetic(*np.array([[w.lat_deg, w.lon_deg, 0.0] for w in _square()]).T)
    for p in wp[1:]:
        assert np.min(np.hypot(*(truth.position_ned_m[:, :2] - p[:2]).T)) < 250.0


def test_perfect_imu_reproduces_the_truth(truth) -> None:  # type: ignore[no-untyped-def]
    _, P, V, _ = strapdown(NavState.from_truth(truth), ideal_imu(truth))
    assert np.abs(P - truth.position_ned_m).max() < 1e-3
    assert np.abs(V - truth.velocity_ned_m_s).max() < 1e-5


def test_stationary_accelerometer_bias_drifts_half_b_t_squared() -> None:
    n, dt, b = 6000, 0.01, np.array([2e-3, -1e-3, 5e-4])
    imu = ImuData(np.arange(n) * dt, np.zeros((n, 3)), np.tile([0.0, 0.0, -GRAVITY_M_S2], (n, 1)) + b)
    _, P, _, _ = strapdown(NavState(0.0, np.zeros(3), np.zeros(3), np.eye(3)), imu)
    t = n * dt
    np.testing.assert_allclose(P[-1], 0.5 * b * t * t, rtol=1e-3)


def test_stationary_gyro_bias_tilts_and_drifts_g_b_t_cubed_over_six() -> None:
    n, dt, bg = 6000, 0.01, 1e-4  # rad/s about body x (roll)
    gyro = np.tile([bg, 0.0, 0.0], (n, 1))
    imu = ImuData(np.arange(n) * dt, gyro, np.tile([0.0, 0.0, -GRAVITY_M_S2], (n, 1)))
    _, P, _, _ = strapdown(NavState(0.0, np.zeros(3), np.zeros(3), np.eye(3)), imu)
    t = n * dt
    # The INS believes the body rolled right by bg·t, so the reaction to gravity it measures
    # (body -z) appears tilted towards East: East error g·bg·t³/6.
    assert P[-1, 1] == pytest.approx(GRAVITY_M_S2 * bg * t**3 / 6, rel=1e-2)
    assert abs(P[-1, 0]) < 1e-6


def test_imu_errors_are_seeded_and_have_the_model_statistics(truth) -> None:  # type: ignore[no-untyped-def]
    ideal = ideal_imu(truth)
    model = ImuErrorModel()
    a, _ = corrupt_imu(ideal, model, seed=3)
    b, _ = corrupt_imu(ideal, model, seed=3)
    c, err = corrupt_imu(
        ideal, ImuErrorModel(gyro_bias_rad_s=0, gyro_bias_rw_rad_s_sqrt_s=0, gyro_scale_ppm=0), seed=4
    )
    np.testing.assert_array_equal(a.gyro_rad_s, b.gyro_rad_s)
    assert not np.array_equal(a.gyro_rad_s, c.gyro_rad_s)
    noise = c.gyro_rad_s - ideal.gyro_rad_s
    assert noise.std() == pytest.approx(model.gyro_noise_rad_sqrt_s / math.sqrt(ideal.dt_s), rel=0.05)
    assert np.all(err.gyro_bias_rad_s == 0)


def test_free_inertial_drift_grows_with_time(truth) -> None:  # type: ignore[no-untyped-def]
    """Two minutes without updates: metres and growing (the 10-minute figure is in the benchmark)."""
    imu, _ = corrupt_imu(ideal_imu(truth), ImuErrorModel(), seed=1)
    frames = [FlightFrame(i, t) for i, t in enumerate(np.arange(0.0, truth.time_s[-2], 2.0))]
    r = navigate(imu, NavState.from_truth(truth), frames, truth.frame)
    h = np.hypot(*position_errors(r, truth)[:, :2].T)
    assert h[-1] > 5.0
    assert h[-1] > 5 * h[len(h) // 4]  # grows, not merely noisy


def _run(truth, seed: int, **sources):  # type: ignore[no-untyped-def]
    imu, _ = corrupt_imu(ideal_imu(truth), ImuErrorModel(), seed=seed)
    init = InitialSigma().sample(NavState.from_truth(truth), seed=seed + 100)
    frames = [FlightFrame(i, t) for i, t in enumerate(np.arange(0.0, truth.time_s[-2], 1.0))]
    return navigate(imu, init, frames, truth.frame, **sources)


def test_fixes_bound_the_error_and_nis_nees_are_consistent(truth) -> None:  # type: ignore[no-untyped-def]
    """Monte-Carlo NEES (Bar-Shalom): averaged over runs, it must lie in the χ² band."""
    runs = 6
    nees_runs, nis = [], []
    for s in range(runs):
        r = _run(
            truth,
            s,
            fixes=SimulatedFixSource(truth, sigma_m=4.0, availability=0.7, seed=s),
            flow=SimulatedFlowSource(truth, seed=s),
            height=SimulatedBaro(truth, seed=s),
        )
        nees_runs.append(nees(r, truth))
        nis += [u.nis for u in r.updates if u.kind == "fix" and u.accepted]
        h = np.hypot(*position_errors(r, truth)[:, :2].T)
        assert np.sqrt(np.mean(h**2)) < 5.0
    avg = np.mean(nees_runs, axis=0)[10:]  # after the first seconds
    lo, hi = chi2.ppf([0.005, 0.995], 2 * runs) / runs
    assert np.mean((avg >= lo) & (avg <= hi)) > 0.9
    # NIS of the accepted fixes: mean close to the 2 degrees of freedom.
    n = len(nis)
    lo, hi = chi2.ppf([0.005, 0.995], 2 * n) / n
    assert lo * 0.8 < np.mean(nis) < hi * 1.25


def test_false_fixes_are_rejected_and_reported(truth) -> None:  # type: ignore[no-untyped-def]
    src = SimulatedFixSource(truth, sigma_m=4.0, availability=0.9, outlier_fraction=0.3, seed=7)
    r = _run(
        truth, 7, fixes=src, flow=SimulatedFlowSource(truth, seed=7), height=SimulatedBaro(truth, seed=7)
    )
    fixes = [u for u in r.updates if u.kind == "fix"]
    bad = set(src.outlier_times_s)
    assert len(bad) > 20
    rejected_bad = [u for u in fixes if u.time_s in bad and not u.accepted]
    accepted_bad = [u for u in fixes if u.time_s in bad and u.accepted]
    assert len(rejected_bad) >= 0.9 * len(bad)
    assert all("NIS" in u.reason for u in rejected_bad)
    # The rare small false fix that passes does little harm.
    assert len(accepted_bad) <= 0.1 * len(bad)
    h = np.hypot(*position_errors(r, truth)[:, :2].T)
    assert np.sqrt(np.mean(h**2)) < 6.0


def test_filter_re_anchors_after_consistent_rejections(truth) -> None:  # type: ignore[no-untyped-def]
    """A filter started 200 m off with a falsely small σ rejects good fixes at first, then recovers."""
    imu, _ = corrupt_imu(ideal_imu(truth), ImuErrorModel(), seed=2)
    s0 = NavState.from_truth(truth)
    init = NavState(0.0, s0.position_ned_m + np.array([200.0, 0.0, 0.0]), s0.velocity_ned_m_s, s0.R_ned_body)
    frames = [FlightFrame(i, t) for i, t in enumerate(np.arange(0.0, 100.0, 1.0))]
    r = navigate(
        imu,
        init,
        frames,
        truth.frame,
        fixes=SimulatedFixSource(truth, availability=1.0, seed=2),
        recover_after=4,
    )
    reasons = [u.reason for u in r.updates if u.kind == "fix"]
    assert any("re-anchored" in x for x in reasons)
    h = np.hypot(*position_errors(r, truth)[:, :2].T)
    assert h[0] > 150 and h[-1] < 10


def test_fix_validation() -> None:
    with pytest.raises(ValidationError, match="2×2"):
        Fix(LAT0, LON0, None, np.eye(3))
    with pytest.raises(ValidationError, match="positive definite"):
        Fix(LAT0, LON0, None, -np.eye(2))
    with pytest.raises(ValidationError, match="at least 2 waypoints"):
        fly_waypoints([Waypoint(LAT0, LON0, 100, 20)])
    with pytest.raises(ValidationError, match="outside the IMU span"):
        t = fly_waypoints(_square(0.004), imu_rate_hz=20.0)
        navigate(ideal_imu(t), NavState.from_truth(t), [FlightFrame(0, 1e6)], t.frame)


@pytest.mark.parametrize(
    ("value", "message"),
    [(float("nan"), "finite"), (0.0, "finite"), (-1.0, "finite"), (0.001, "shorter than one IMU sample")],
)
def test_write_flight_refuses_a_bad_frame_interval(tmp_path, value: float, message: str) -> None:  # type: ignore[no-untyped-def]
    from tan_gis._errors import ValidationError
    from tan_gis.navigation.io import write_flight

    with pytest.raises(ValidationError, match=r"frame_interval_s \(--frame-interval-s\)") as e:
        write_flight(tmp_path / "f", [], frame_interval_s=value)
    assert message in str(e.value) and not (tmp_path / "f").exists()


def test_simulated_fix_options_are_named_in_their_errors() -> None:
    from tan_gis._errors import ValidationError
    from tan_gis.navigation.sources import SimulatedFixSource

    with pytest.raises(ValidationError, match=r"availability \(--fix-availability\) must be a fraction"):
        SimulatedFixSource(None, availability=float("nan"))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"outlier_fraction \(--false-fixes\)"):
        SimulatedFixSource(None, outlier_fraction=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match=r"sigma_m .*--fix-sigma-m\) must be a finite number"):
        SimulatedFixSource(None, sigma_m=float("inf"))  # type: ignore[arg-type]


def test_a_missing_or_corrupt_frame_is_a_named_flow_failure(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # it was "frame image missing or unreadable", and OpenCV's own warning for a missing file
    import cv2

    from tan_gis.camera import PinholeCamera
    from tan_gis.navigation.io import FrameFlowSource
    from tan_gis.navigation.sources import FlightFrame

    good = tmp_path / "a.png"
    cv2.imwrite(str(good), np.zeros((48, 64), np.uint8))
    bad = tmp_path / "b.png"
    bad.write_bytes(b"not a png")
    src = FrameFlowSource(PinholeCamera(64, 48, 60.0, 60.0, 31.5, 23.5, name="tiny"))
    out = src.displacement(FlightFrame(0, 0.0, good), FlightFrame(1, 1.0, tmp_path / "gone.png"), None, None)  # type: ignore[arg-type]
    assert not out and "gone.png does not exist" in out.reason  # type: ignore[union-attr]
    out = src.displacement(FlightFrame(0, 0.0, good), FlightFrame(1, 1.0, bad), None, None)  # type: ignore[arg-type]
    assert not out and "b.png is not a readable image" in out.reason  # type: ignore[union-attr]
