"""Flight folders, waypoint files, trajectory GeoPackages and plots (the navigation I/O).

A flight folder (written by :func:`write_flight`, read by :func:`read_flight`)::

    flight.json   origin of the local NED frame, rates, IMU model, initial state, camera
    imu.csv       time_s, gyro_{x,y,z}_rad_s, accel_{x,y,z}_m_s2 (body axes, mean over each interval)
    truth.csv     per frame: file, time_s, lat_deg, lon_deg, alt_m, roll/pitch/yaw_deg,
                  valid_fraction, vn/ve/vd_m_s (simulated flights only)
    frames/       frame_NNNNN.png

A waypoint CSV has the header ``lat_deg,lon_deg,alt_agl_m,speed_m_s`` (WGS84 degrees, metres
above the ground, ground speed towards that waypoint in m/s); ``#`` starts a comment line.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
from numpy.typing import NDArray
from shapely import LineString, Point

from tan_gis._atomic import atomic_path, atomic_write_text
from tan_gis._errors import FileFormatError, ValidationError
from tan_gis.camera.io import camera_from_dict, camera_to_dict
from tan_gis.camera.pinhole import PinholeCamera
from tan_gis.frames.crs import metric_crs_for
from tan_gis.frames.pose import Pose
from tan_gis.frames.rotations import euler_321_to_dcm
from tan_gis.navigation.ekf import InitialSigma
from tan_gis.navigation.flight import TruthTrajectory, Waypoint, fly_waypoints, ideal_imu
from tan_gis.navigation.flow import frame_motion
from tan_gis.navigation.imu import ImuData, ImuErrorModel, corrupt_imu
from tan_gis.navigation.ins import NavState
from tan_gis.navigation.local import LocalNED
from tan_gis.navigation.navigator import NavResult, navigate, nees, position_errors
from tan_gis.navigation.sources import (
    Displacement,
    Failure,
    FixSource,
    FlightFrame,
    FlowSource,
    HeightSource,
    NavPrior,
    SimulatedBaro,
    SimulatedFixSource,
    SimulatedFlowSource,
)
from tan_gis.progress import ProgressCallback, report
from tan_gis.vector_io import write_layers

__all__ = [
    "IMU_COLUMNS",
    "WAYPOINT_COLUMNS",
    "Flight",
    "FrameFlowSource",
    "navigate_flight",
    "read_flight",
    "read_imu_csv",
    "read_waypoints",
    "trajectory_layers",
    "write_error_plot",
    "write_flight",
    "write_imu_csv",
]

logger = logging.getLogger(__name__)
Array = NDArray[np.float64]

WAYPOINT_COLUMNS = ("lat_deg", "lon_deg", "alt_agl_m", "speed_m_s")
IMU_COLUMNS = (
    "time_s",
    "gyro_x_rad_s",
    "gyro_y_rad_s",
    "gyro_z_rad_s",
    "accel_x_m_s2",
    "accel_y_m_s2",
    "accel_z_m_s2",
)


def read_waypoints(path: str | Path) -> list[Waypoint]:
    """Read a waypoint CSV (see the module docstring); every bad line is reported at once."""
    from tan_gis._csvio import raise_problems, read_table

    rows, problems = read_table(path, "waypoints", WAYPOINT_COLUMNS, WAYPOINT_COLUMNS, comment="#")
    out = []
    for lineno, _, values in rows:
        try:
            out.append(Waypoint(*(values[c] for c in WAYPOINT_COLUMNS)))
        except ValidationError as e:
            problems.append(f"line {lineno}: {e}")
    raise_problems(path, "waypoints", problems, n_rows=len(out))
    if len(out) < 2:
        raise FileFormatError(f"waypoints file {path}: need at least 2 waypoints, got {len(out)}")
    return out


def write_imu_csv(path: str | Path, imu: ImuData) -> Path:
    """Write IMU samples as CSV with :data:`IMU_COLUMNS`, atomically."""
    df = pd.DataFrame(
        np.column_stack([imu.time_s, imu.gyro_rad_s, imu.accel_m_s2]), columns=list(IMU_COLUMNS)
    )
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")
    return Path(path)


def read_imu_csv(path: str | Path) -> ImuData:
    """Read an IMU CSV written by :func:`write_imu_csv` (or any CSV with :data:`IMU_COLUMNS`)."""
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise FileFormatError(f"IMU file {path} does not exist") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise FileFormatError(f"IMU file {path} is not a CSV: {e}") from e
    missing = [c for c in IMU_COLUMNS if c not in df.columns]
    if missing:
        raise FileFormatError(f"IMU file {path}: missing column(s) {', '.join(missing)}")
    try:
        a = df[list(IMU_COLUMNS)].to_numpy(dtype=float)
        return ImuData(a[:, 0], a[:, 1:4], a[:, 4:7])
    except (ValueError, ValidationError) as e:
        raise FileFormatError(f"IMU file {path}: {e}") from e


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight folder in memory.

    Attributes
    ----------
    directory : Path
    frame : LocalNED
    imu : ImuData
    frames : list of FlightFrame
    initial : NavState
        Initial state (for simulated flights: the truth at the first IMU sample).
    imu_model : ImuErrorModel
        The IMU's error model (the filter's process noise).
    camera : PinholeCamera or None
    truth : TruthTrajectory or None
        Truth at the frame times (simulated flights).
    """

    directory: Path
    frame: LocalNED
    imu: ImuData
    frames: list[FlightFrame]
    initial: NavState
    imu_model: ImuErrorModel
    camera: PinholeCamera | None
    truth: TruthTrajectory | None


def write_flight(
    out_dir: str | Path,
    waypoints: list[Waypoint],
    *,
    ortho: Any = None,
    camera: PinholeCamera | None = None,
    ground_alt_m: float = 0.0,
    imu_rate_hz: float = 100.0,
    frame_interval_s: float = 1.0,
    imu_model: ImuErrorModel | None = None,
    effects: str | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
) -> dict[str, Path]:
    """Simulate a flight over waypoints and write its folder (frames rendered over ``ortho``).

    Parameters
    ----------
    out_dir : path
    waypoints : list of Waypoint
    ortho : RasterSource, optional
        Open georeferenced orthophoto (:func:`tan_gis.imagery.open_raster`); without it (or
        without ``camera``) no frames are rendered and ``truth.csv`` lists the frame times only.
    camera : PinholeCamera, optional
        Nadir-mounted camera of the frames.
    ground_alt_m : float
        Ellipsoidal height of the flat ground, metres.
    imu_rate_hz : float
    frame_interval_s : float
        Time between frames, seconds (rounded to IMU steps).
    imu_model : ImuErrorModel, optional
        Defaults to :class:`ImuErrorModel` ().
    effects : str, optional
        Photometric effects of the frames (``tan_gis.sim.effects``).
    seed : int
        Seeds the IMU errors and the frame effects.

    Returns
    -------
    dict
        Paths ``flight``, ``imu``, ``truth`` and ``frames`` (when rendered).
    """
    from tan_gis.sim.io import write_frames

    if not math.isfinite(ground_alt_m):
        raise ValidationError(
            f"ground_alt_m (--ground-alt-m) must be a finite height in metres, got {ground_alt_m}"
        )
    for name, value in (
        ("frame_interval_s (--frame-interval-s)", frame_interval_s),
        ("imu_rate_hz", imu_rate_hz),
    ):
        if not (math.isfinite(value) and value > 0):
            raise ValidationError(f"{name} must be a finite number > 0, got {value}")
    if frame_interval_s * imu_rate_hz < 1:
        raise ValidationError(
            f"frame_interval_s (--frame-interval-s) = {frame_interval_s} s is shorter than one IMU sample "
            f"(1/{imu_rate_hz:g} s)"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = imu_model or ImuErrorModel()
    report(progress, "flight", 0.0, "flying the waypoints")
    truth = fly_waypoints(waypoints, ground_alt_m=ground_alt_m, imu_rate_hz=imu_rate_hz)
    imu, _ = corrupt_imu(ideal_imu(truth), model, seed=seed)
    step = max(1, round(frame_interval_s * imu_rate_hz))
    idx = np.arange(0, truth.time_s.size - 1, step)
    times = truth.time_s[idx].tolist()
    lat, lon, alt = truth.frame.to_geodetic(truth.position_ned_m[idx])
    eul = truth.euler_deg[idx]
    poses = [
        Pose(float(a), float(o), float(h), float(r), float(p), float(y))
        for a, o, h, (r, p, y) in zip(lat, lon, alt, eul, strict=True)
    ]
    files: dict[str, Path] = {}
    report(progress, "flight", 0.2, f"{len(times)} frames over {truth.time_s[-1]:.0f} s")
    if ortho is not None and camera is not None:
        got = write_frames(
            ortho,
            camera,
            times,
            poses,
            out,
            height_m=ground_alt_m,
            effects=effects,
            seed=seed,
            progress=progress,
        )
        files["frames"] = got["frames"]
        truth_df = pd.read_csv(got["truth"])
    else:
        truth_df = pd.DataFrame(
            {
                "time_s": times,
                "lat_deg": lat,
                "lon_deg": lon,
                "alt_m": alt,
                "roll_deg": eul[:, 0],
                "pitch_deg": eul[:, 1],
                "yaw_deg": eul[:, 2],
            }
        )
    v = truth.velocity_ned_m_s[idx]
    truth_df["vn_m_s"], truth_df["ve_m_s"], truth_df["vd_m_s"] = v[:, 0], v[:, 1], v[:, 2]
    with atomic_path(out / "truth.csv") as tmp:
        truth_df.to_csv(tmp, index=False, float_format="%.10g")
    files["truth"] = out / "truth.csv"
    files["imu"] = write_imu_csv(out / "imu.csv", imu)
    e0 = truth.euler_deg[0]
    meta = {
        "simulated": True,
        "origin": asdict(truth.frame),
        "imu_rate_hz": imu_rate_hz,
        "frame_interval_s": step / imu_rate_hz,
        "imu_model": asdict(model),
        "seed": seed,
        "initial": {
            "time_s": 0.0,
            "position_ned_m": truth.position_ned_m[0].tolist(),
            "velocity_ned_m_s": truth.velocity_ned_m_s[0].tolist(),
            "roll_deg": float(e0[0]),
            "pitch_deg": float(e0[1]),
            "yaw_deg": float(e0[2]),
        },
        "camera": camera_to_dict(camera) if camera is not None else None,
        "waypoints": [asdict(w) for w in waypoints],
    }
    atomic_write_text(out / "flight.json", json.dumps(meta, indent=2))
    files["flight"] = out / "flight.json"
    report(progress, "flight", 1.0, f"wrote {out}")
    return files


def read_flight(directory: str | Path) -> Flight:
    """Read a flight folder (see the module docstring)."""
    d = Path(directory)
    meta_path = d / "flight.json"
    if not meta_path.is_file():
        raise FileFormatError(
            f"{d} is not a flight folder: no flight.json (write one with 'tan simulate flight')"
        )
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        frame = LocalNED(**meta["origin"])
        ini = meta["initial"]
        initial = NavState.from_euler(
            float(ini["time_s"]),
            np.array(ini["position_ned_m"], dtype=float),
            np.array(ini["velocity_ned_m_s"], dtype=float),
            float(ini["roll_deg"]),
            float(ini["pitch_deg"]),
            float(ini["yaw_deg"]),
        )
        model = ImuErrorModel(**meta.get("imu_model", {}))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise FileFormatError(f"{meta_path}: not a valid flight description ({type(e).__name__}: {e})") from e
    cam = None
    if meta.get("camera"):
        c = camera_from_dict(meta["camera"], source=f"{meta_path} camera")
        if not isinstance(c, PinholeCamera):
            raise FileFormatError(f"{meta_path}: the flight camera must be a pinhole model for optical flow")
        cam = c
    imu = read_imu_csv(d / "imu.csv")
    truth_path = d / "truth.csv"
    try:
        truth_df = pd.read_csv(truth_path, skip_blank_lines=False)
    except FileNotFoundError:
        raise FileFormatError(f"flight folder {d} has no truth.csv (frame times)") from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as e:
        raise FileFormatError(
            f"{truth_path}: not a readable CSV table of frames ({e})".replace("\n", " ")
        ) from e
    truth_df = truth_df.dropna(how="all")  # blank lines: the index stays the line number − 2
    if "time_s" not in truth_df.columns or truth_df.empty:
        raise FileFormatError(f"{truth_path}: needs a time_s column and at least one frame")
    times = pd.to_numeric(truth_df["time_s"], errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(times))
    if bad.size:
        shown = ", ".join(
            f"line {truth_df.index[k] + 2}: {str(truth_df['time_s'].iloc[k])!r}" for k in bad[:5]
        )
        raise FileFormatError(f"{truth_path}: time_s must be a finite number of seconds ({shown})")
    if np.any(np.diff(times) <= 0):
        k = int(np.flatnonzero(np.diff(times) <= 0)[0]) + 1
        raise FileFormatError(
            f"{truth_path}: frame times must increase; line {truth_df.index[k] + 2} has {times[k]} s "
            f"after {times[k - 1]} s"
        )
    files = truth_df["file"].tolist() if "file" in truth_df.columns else [None] * len(truth_df)
    frames = [
        FlightFrame(i, float(t), (d / f) if isinstance(f, str) else None)
        for i, (t, f) in enumerate(zip(times, files, strict=True))
    ]
    truth = None
    if meta.get("simulated") and {"vn_m_s", "lat_deg"} <= set(truth_df.columns):
        cols = [
            "lat_deg",
            "lon_deg",
            "alt_m",
            "roll_deg",
            "pitch_deg",
            "yaw_deg",
            "vn_m_s",
            "ve_m_s",
            "vd_m_s",
        ]
        try:
            truth_df = truth_df.astype({c: float for c in cols})
        except (KeyError, ValueError) as e:
            raise FileFormatError(
                f"{truth_path}: the true trajectory's columns {cols} must be numbers ({e})"
            ) from e
        pos = frame.from_geodetic(
            truth_df.lat_deg.to_numpy(), truth_df.lon_deg.to_numpy(), truth_df.alt_m.to_numpy()
        )
        R = euler_321_to_dcm(
            np.radians(truth_df.yaw_deg.to_numpy()),
            np.radians(truth_df.pitch_deg.to_numpy()),
            np.radians(truth_df.roll_deg.to_numpy()),
        )
        vel = truth_df[["vn_m_s", "ve_m_s", "vd_m_s"]].to_numpy(dtype=float)
        truth = TruthTrajectory(frame, times, pos, vel, R)
    return Flight(d, frame, imu, frames, initial, model, cam, truth)


@dataclass
class FrameFlowSource:
    """Ground displacement between consecutive frame files by :func:`~tan_gis.navigation.flow.frame_motion`.

    The image shift is turned into a NED displacement with the navigator's attitudes at both
    frames (so roll and pitch in turns do not read as motion) and its height above the flat
    ground. The reported 1-σ per axis is ``sigma_m + scale_sigma · |d|``.
    """

    camera: PinholeCamera
    sigma_m: float = 0.5
    scale_sigma: float = 0.02
    max_side_px: int = 1200

    def __post_init__(self) -> None:
        self._cache: dict[Path, NDArray[np.uint8]] = {}

    def _image(self, frame: FlightFrame) -> NDArray[np.uint8] | str:
        """The frame's grey image, or why there is none (the file named)."""
        import cv2

        if frame.path is None:
            return f"frame {frame.index} has no image file"
        if frame.path not in self._cache:
            if not frame.path.is_file():  # (OpenCV would only print a warning)
                return f"frame image {frame.path} does not exist"
            img = cv2.imread(str(frame.path), cv2.IMREAD_GRAYSCALE)
            if img is None:
                return f"frame image {frame.path} is not a readable image"
            # Keep the last two frames only: consecutive pairs share one.
            self._cache = {k: v for k, v in list(self._cache.items())[-1:]}
            self._cache[frame.path] = np.asarray(img, dtype=np.uint8)
        return self._cache[frame.path]

    def _ground(self, prior: NavPrior, pixel: Array) -> Array:
        ray = prior.R_ned_body @ self.camera.mount.R_body_ref @ self.camera.unproject(pixel[None, :])[0]
        out: Array = prior.height_agl_m * ray[:2] / ray[2]
        return out

    def displacement(
        self, frame_a: FlightFrame, frame_b: FlightFrame, prior_a: NavPrior, prior_b: NavPrior
    ) -> Displacement | Failure:
        """Displacement from A to B (North, East metres), or why not."""
        a, b = self._image(frame_a), self._image(frame_b)
        if isinstance(a, str) or isinstance(b, str):
            return Failure(a if isinstance(a, str) else str(b))
        m = frame_motion(a, b, self.camera, prior_a.height_agl_m, max_side_px=self.max_side_px)
        if not m:
            return Failure(f"optical flow: {m.reason}")  # type: ignore[union-attr]
        c = np.array([self.camera.cx, self.camera.cy])
        # B's principal point images the ground point below-and-ahead of B along its boresight,
        # seen at pixel c + shift in A: p_B + g_B(c) = p_A + g_A(c + shift).
        d = self._ground(prior_a, c + np.array(m.shift_px)) - self._ground(prior_b, c)  # type: ignore[union-attr]
        s = self.sigma_m + self.scale_sigma * float(np.hypot(*d))
        return Displacement(d, np.eye(2) * s * s, m.n_inliers)  # type: ignore[union-attr]


def navigate_flight(
    flight_dir: str | Path,
    out_gpkg: str | Path,
    *,
    fixes: str | FixSource | None = "simulated",
    flow: str | FlowSource | None = "frames",
    baro: bool = True,
    fix_sigma_m: float = 4.0,
    fix_availability: float = 0.8,
    outlier_fraction: float = 0.0,
    plot: str | Path | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
) -> dict[str, Any]:
    """Navigate a flight folder and write the trajectory GeoPackage (and plot).

    Parameters
    ----------
    flight_dir : path
        A flight folder (:func:`write_flight`).
    out_gpkg : path
        Output GeoPackage with layers ``trajectory``, ``trajectory_line`` and ``fixes``.
    fixes : "simulated", a FixSource, or None
        ``"simulated"``: SIMULATED fixes drawn from the flight's truth (σ ``fix_sigma_m``,
        availability ``fix_availability``, ``outlier_fraction`` false fixes of 20–300 m) — not
        a registration against a reference DB.
    flow : "frames", "simulated", a FlowSource, or None
        ``"frames"``: optical flow between the frame images (needs the camera in flight.json);
        ``"simulated"``: displacement from truth with noise.
    baro : bool
        Simulated barometric height from truth (σ 1.5 m); needs truth.
    plot : path, optional
        PNG of the error and 3-σ over time (needs truth).
    seed : int

    Returns
    -------
    dict
        ``paths`` and headline numbers (``rmse_h_m``, ``max_h_m``, fix counts, …).
    """
    fl = read_flight(flight_dir)
    truth = fl.truth
    needs_truth = [
        n for n, on in (("fixes", fixes == "simulated"), ("flow", flow == "simulated"), ("baro", baro)) if on
    ]
    if needs_truth and truth is None:
        raise ValidationError(
            f"{flight_dir} has no truth, so simulated {', '.join(needs_truth)} cannot be made; "
            "pass real sources (--fixes registration with --db, --flow frames, --no-baro)"
        )
    fix_src: FixSource | None
    if fixes == "simulated":
        assert truth is not None
        fix_src = SimulatedFixSource(
            truth,
            sigma_m=fix_sigma_m,
            availability=fix_availability,
            outlier_fraction=outlier_fraction,
            seed=seed + 1,
        )
    elif isinstance(fixes, str):
        raise ValidationError(f"fixes must be 'simulated', a FixSource or None, got {fixes!r}")
    else:
        fix_src = fixes
    flow_src: FlowSource | None
    if flow == "frames":
        if fl.camera is None:
            raise ValidationError(
                f"{flight_dir}/flight.json has no camera: optical flow from frames needs one"
            )
        flow_src = FrameFlowSource(fl.camera)
    elif flow == "simulated":
        assert truth is not None
        flow_src = SimulatedFlowSource(truth, seed=seed + 2)
    elif isinstance(flow, str):
        raise ValidationError(f"flow must be 'frames', 'simulated', a FlowSource or None, got {flow!r}")
    else:
        flow_src = flow
    height_src: HeightSource | None = (
        SimulatedBaro(truth, seed=seed + 3) if baro and truth is not None else None
    )
    initial = fl.initial
    if truth is not None:  # the last GNSS-aided solution: truth plus its uncertainty
        initial = InitialSigma().sample(fl.initial, seed=seed + 4)
    result = navigate(
        fl.imu,
        initial,
        fl.frames,
        fl.frame,
        imu_model=fl.imu_model,
        fixes=fix_src,
        flow=flow_src,
        height=height_src,
        progress=progress,
    )
    layers = trajectory_layers(result, truth)
    paths = {"trajectory": write_layers(out_gpkg, layers)}
    summary: dict[str, Any] = {
        "frames": len(fl.frames),
        "duration_s": float(result.time_s[-1] - result.time_s[0]),
        "fixes_simulated": fixes == "simulated",
        "flow": flow if isinstance(flow, str) or flow is None else type(flow).__name__,
        "fixes_accepted": result.count("fix", True),
        "fixes_rejected": result.count("fix", False),
        "fix_failures": sum(1 for u in result.updates if u.kind == "fix" and not math.isfinite(u.nis)),
        "flow_accepted": result.count("flow", True),
        "flow_rejected": result.count("flow", False),
        "flow_failures": sum(1 for u in result.updates if u.kind == "flow" and not math.isfinite(u.nis)),
        "final_sigma_h_m": float(np.hypot(*result.sigma_ned_m[-1, :2])),
    }
    if truth is not None:
        e = position_errors(result, truth)
        h = np.hypot(e[:, 0], e[:, 1])
        summary.update(
            rmse_h_m=float(np.sqrt(np.mean(h**2))),
            max_h_m=float(h.max()),
            final_h_m=float(h[-1]),
            mean_nees_h=float(np.mean(nees(result, truth))),
        )
        if plot is not None:
            paths["plot"] = write_error_plot(result, truth, plot)
    return {"paths": paths, "summary": summary, "result": result}


def trajectory_layers(result: NavResult, truth: TruthTrajectory | None = None) -> dict[str, gpd.GeoDataFrame]:
    """GeoDataFrames ``trajectory`` (points), ``trajectory_line`` and ``fixes`` in a metric CRS.

    The CRS is the UTM (or UPS) zone of the flight's origin (:func:`~tan_gis.frames.metric_crs_for`).
    """
    from tan_gis.frames.crs import to_projected

    fr = result.frame
    crs = metric_crs_for(fr.lat0_deg, fr.lon0_deg)
    lat, lon, alt = fr.to_geodetic(result.position_ned_m)
    x, y = to_projected(lat, lon, crs)
    sig = result.sigma_ned_m
    cols: dict[str, Any] = {
        "time_s": result.time_s,
        "lat_deg": lat,
        "lon_deg": lon,
        "alt_m": alt,
        "sigma_n_m": sig[:, 0],
        "sigma_e_m": sig[:, 1],
        "sigma_d_m": sig[:, 2],
        "sigma_h_m": np.hypot(sig[:, 0], sig[:, 1]),
        "vn_m_s": result.velocity_ned_m_s[:, 0],
        "ve_m_s": result.velocity_ned_m_s[:, 1],
        "vd_m_s": result.velocity_ned_m_s[:, 2],
        "roll_deg": result.euler_deg[:, 0],
        "pitch_deg": result.euler_deg[:, 1],
        "yaw_deg": result.euler_deg[:, 2],
    }
    if truth is not None:
        e = position_errors(result, truth)
        cols["error_h_m"] = np.hypot(e[:, 0], e[:, 1])
        cols["error_d_m"] = e[:, 2]
    pts = gpd.GeoDataFrame(cols, geometry=gpd.points_from_xy(x, y), crs=crs)
    line = gpd.GeoDataFrame(
        {"t_start_s": [float(result.time_s[0])], "t_end_s": [float(result.time_s[-1])], "n_points": [len(x)]},
        geometry=[LineString(np.column_stack([x, y])) if len(x) > 1 else Point(x[0], y[0])],
        crs=crs,
    )
    ups = [u for u in result.updates if u.kind == "fix"]
    fx, fy = to_projected(
        np.array([u.lat_deg for u in ups], dtype=float), np.array([u.lon_deg for u in ups], dtype=float), crs
    )
    geoms = [
        Point(a, b) if math.isfinite(a) and math.isfinite(b) else None
        for a, b in zip(np.atleast_1d(fx), np.atleast_1d(fy), strict=True)
    ]
    fixes = gpd.GeoDataFrame(
        {
            "time_s": [u.time_s for u in ups],
            "frame_index": [u.frame_index for u in ups],
            "accepted": [u.accepted for u in ups],
            "status": [
                "accepted" if u.accepted else ("rejected" if math.isfinite(u.nis) else "failed") for u in ups
            ],
            "reason": [u.reason for u in ups],
            "nis": [u.nis for u in ups],
        },
        geometry=gpd.GeoSeries(geoms, crs=crs),
        crs=crs,
    )
    return {"trajectory": pts, "trajectory_line": line, "fixes": fixes}


def write_error_plot(result: NavResult, truth: TruthTrajectory, path: str | Path) -> Path:
    """PNG of horizontal and vertical error with the filter's 3-σ over time, rejected fixes marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e = position_errors(result, truth)
    sig = result.sigma_ned_m
    t = result.time_s
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax1.plot(t, np.hypot(e[:, 0], e[:, 1]), label="horizontal error", color="C0")
    ax1.plot(t, 3 * np.hypot(sig[:, 0], sig[:, 1]), "--", label="3σ (horizontal)", color="C1")
    rej = [u.time_s for u in result.updates if u.kind == "fix" and not u.accepted and math.isfinite(u.nis)]
    if rej:
        ax1.plot(rej, np.zeros(len(rej)), "x", color="C3", label=f"rejected fixes ({len(rej)})")
    ax1.set_ylabel("m")
    ax1.legend(loc="upper left")
    ax1.grid(alpha=0.3)
    ax2.plot(t, e[:, 2], label="down error", color="C0")
    ax2.plot(t, 3 * sig[:, 2], "--", color="C1", label="±3σ (down)")
    ax2.plot(t, -3 * sig[:, 2], "--", color="C1")
    ax2.set_xlabel("time, s")
    ax2.set_ylabel("m")
    ax2.legend(loc="upper left")
    ax2.grid(alpha=0.3)
    fig.suptitle("navigation error against truth")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return Path(path)
