"""A simulated WAMI scenario: a 6-camera rig orbiting over a procedural world, with seeded errors.

No public WAMI data set fits here, so the scenario is simulated (and documented as such in
``docs/wami.md``). The aircraft flies a circular orbit (as WAMI aircraft do) at ``altitude_m``
above flat ground at 0 m ellipsoidal height. The recorded pose is that of a stabilised, level
sensor platform (roll = pitch = 0), heading along the orbit.

Errors (all seeded by ``spec.seed``):

- per camera, a mount rotation of ``mount_error_deg`` (uniform in the range) about a random axis;
- the recorded attitude off by a constant bias (each angle uniform in ±``attitude_error_deg``)
  plus white noise ``attitude_noise_deg`` per frame;
- the recorded position off by a constant bias (North, East uniform in ±``position_error_m``,
  Down in ±``position_error_m / 3``) plus white noise ``position_noise_m`` per frame.

This module is pure: :mod:`tan_gis.wami.io` writes a scenario to disk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from tan_gis._errors import ValidationError
from tan_gis.camera.rig import CameraRig, tiled_rig
from tan_gis.frames.crs import from_projected
from tan_gis.frames.pose import Pose
from tan_gis.frames.rotations import dcm_to_euler_321
from tan_gis.sim.world import WorldSpec
from tan_gis.wami.model import RigCorrection, apply_to_pose, apply_to_rig

__all__ = ["Scenario", "WamiSpec", "simulate_scenario"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WamiSpec:
    """Parameters of a simulated WAMI scenario.

    Attributes
    ----------
    seed : int
        Seeds the world, the errors and the movers.
    n_frames : int
        Frame sets (one frame per camera each).
    frame_interval_s : float
        Time between frame sets, seconds.
    altitude_m : float
        Height of the aircraft above the (flat, 0 m) ground. The rig's field of view is fixed
        (3.5 × 4 km from 5 km); its footprint scales with the altitude.
    gsd_m : float
        Ground sample distance at the centre of the rig's inner cameras, m/px: sets the pixel
        count (3600 × 2700 per camera at 0.5 m from 5 km). Coarser values give small frames
        with the same geometry (tests).
    world_gsd_m : float or None
        Orthophoto GSD of the world (default: ``gsd_m``).
    orbit_radius_m, speed_mps : float or None
        Orbit (default 10 % of the altitude, speed 1 % of the altitude per second).
    mount_error_deg : (float, float)
        Range of the per-camera mount error magnitudes.
    attitude_error_deg, position_error_m : float
        Bias ranges of the recorded navigation.
    attitude_noise_deg, position_noise_m : float
        Per-frame white noise of the recorded navigation (1 sigma).
    n_movers : int
        Vehicles driving on the roads.
    frame_px : (int, int) or None
        Camera size (width, height) in pixels, overriding the size derived from ``gsd_m``; the
        field of view is kept, so the GSD follows from it (2048 × 2048 from 5 km: ~0.89 m
        across, the along-track coverage grows). ``gsd_m`` then only sets the world's GSD.
        Used to time the pipeline at a given frame size.
    """

    seed: int = 0
    n_frames: int = 20
    frame_interval_s: float = 1.0
    altitude_m: float = 5000.0
    gsd_m: float = 0.5
    world_gsd_m: float | None = None
    orbit_radius_m: float | None = None
    speed_mps: float | None = None
    mount_error_deg: tuple[float, float] = (0.1, 0.5)
    attitude_error_deg: float = 0.3
    position_error_m: float = 30.0
    attitude_noise_deg: float = 0.002
    position_noise_m: float = 0.3
    n_movers: int = 60
    frame_px: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        if self.n_frames < 1 or self.frame_interval_s <= 0:
            raise ValidationError(
                f"need n_frames ≥ 1 and frame_interval_s > 0, got {self.n_frames}, {self.frame_interval_s}"
            )
        if not (200.0 <= self.altitude_m <= 20_000.0):
            raise ValidationError(f"altitude_m must be within 200 m and 20 km, got {self.altitude_m}")
        if not (0.05 <= self.gsd_m <= 20.0):
            raise ValidationError(f"gsd_m must be within 0.05 and 20 m/px, got {self.gsd_m}")
        lo, hi = self.mount_error_deg
        if not (0 <= lo <= hi <= 5):
            raise ValidationError(f"mount_error_deg must be 0 ≤ lo ≤ hi ≤ 5, got {self.mount_error_deg}")
        if self.frame_px is not None and not (
            len(self.frame_px) == 2 and all(16 <= int(v) <= 20_000 for v in self.frame_px)
        ):
            raise ValidationError(
                f"frame_px must be (width, height) within 16 and 20000 px, got {self.frame_px}"
            )

    @property
    def scale(self) -> float:
        """Altitude relative to the 5 km design altitude."""
        return self.altitude_m / 5000.0

    @property
    def radius_m(self) -> float:
        return 0.1 * self.altitude_m if self.orbit_radius_m is None else self.orbit_radius_m

    @property
    def orbit_speed_mps(self) -> float:
        return 0.01 * self.altitude_m if self.speed_mps is None else self.speed_mps

    def nominal_rig(self) -> CameraRig:
        """The 6-camera tiled rig for this altitude and GSD (what the user believes)."""
        k = self.scale * 0.5 / self.gsd_m
        w, h = (
            (max(32, round(3600 * k)), max(24, round(2700 * k))) if self.frame_px is None else self.frame_px
        )
        return tiled_rig(
            width=int(w),
            height=int(h),
            altitude_m=self.altitude_m,
            extent_m=(3500.0 * self.scale, 4000.0 * self.scale),
        )

    def world(self) -> WorldSpec:
        """The procedural world under the orbit: large enough for every footprint, seeded."""
        half = math.hypot(1750.0, 2000.0) * 1.12 * self.scale + self.radius_m + 100.0 * self.scale
        gsd = self.gsd_m if self.world_gsd_m is None else self.world_gsd_m
        size = math.ceil(2 * half / 100.0) * 100.0
        return WorldSpec(size_m=size, gsd_m=gsd, seed=self.seed, epochs=1)


@dataclass(frozen=True, eq=False)
class Scenario:
    """The truth and what is recorded of a simulated WAMI flight.

    Attributes
    ----------
    spec : WamiSpec
    nominal_rig, true_rig : CameraRig
        What the user believes and what the cameras really are (mount errors).
    times_s : (n_frames,) ndarray
    true_poses, recorded_poses : list of Pose
        Per frame; recorded = true with the navigation bias and noise.
    true_correction : RigCorrection
        The correction that maps the nominal rig and the recorded *bias* to the truth
        (mount errors, attitude bias, position bias; the per-frame noise is not in it).
    """

    spec: WamiSpec
    nominal_rig: CameraRig
    true_rig: CameraRig
    times_s: Array
    true_poses: list[Pose]
    recorded_poses: list[Pose]
    true_correction: RigCorrection


def _random_axis(rng: np.random.Generator, n: int) -> Array:
    v = rng.normal(size=(n, 3))
    return np.asarray(v / np.linalg.norm(v, axis=1, keepdims=True), dtype=float)


def simulate_scenario(spec: WamiSpec) -> Scenario:
    """Nominal and true rig, true and recorded poses of an orbit, from the spec's seed."""
    rng = np.random.default_rng(spec.seed + 8_000)
    rig = spec.nominal_rig()
    n = len(rig)
    lo, hi = spec.mount_error_deg
    mount_err = _random_axis(rng, n) * np.radians(rng.uniform(lo, hi, n))[:, None]
    att_bias = np.radians(rng.uniform(-spec.attitude_error_deg, spec.attitude_error_deg, 3))
    pe = spec.position_error_m
    pos_bias = np.array([rng.uniform(-pe, pe), rng.uniform(-pe, pe), rng.uniform(-pe / 3, pe / 3)])
    names = tuple(c.name for c in rig.cameras)
    true_rig = apply_to_rig(rig, RigCorrection(names, mount_err), include_attitude=False)
    world = spec.world()
    minx, miny, maxx, maxy = world.bounds
    cx, cy = 0.5 * (minx + maxx), 0.5 * (miny + maxy)
    times = np.arange(spec.n_frames, dtype=np.float64) * float(spec.frame_interval_s)
    theta = rng.uniform(0, 2 * math.pi) + spec.orbit_speed_mps * times / spec.radius_m
    # Clockwise orbit seen from above: position angle theta from North, heading theta + 90°.
    x = cx + spec.radius_m * np.sin(theta)
    y = cy + spec.radius_m * np.cos(theta)
    lat, lon = from_projected(x, y, world.crs)
    yaw = (np.degrees(theta) + 90.0 + 180.0) % 360.0 - 180.0
    true_poses = [
        Pose(float(a), float(o), spec.altitude_m, 0.0, 0.0, float(h))
        for a, o, h in zip(lat, lon, yaw, strict=True)
    ]
    att_noise = rng.normal(0, np.radians(spec.attitude_noise_deg), (spec.n_frames, 3))
    pos_noise = rng.normal(0, spec.position_noise_m, (spec.n_frames, 3))
    recorded = []
    for k, p in enumerate(true_poses):
        # R_ned_body_true = R_rec @ Exp(beta + noise)  =>  R_rec = R_true @ Exp(beta + noise)^T
        R_rec = p.R_ned_body @ Rotation.from_rotvec(att_bias + att_noise[k]).as_matrix().T
        yw, pt, rl = dcm_to_euler_321(R_rec)
        moved = apply_to_pose(p, -(pos_bias + pos_noise[k]))
        recorded.append(
            Pose(
                moved.lat_deg,
                moved.lon_deg,
                moved.alt_m,
                float(np.degrees(rl)),
                float(np.degrees(pt)),
                float(np.degrees(yw)),
            )
        )
    # Gauge of the reported truth: Σ ω_i = 0, the common part goes into the attitude bias.
    # (Exact to first order; compare corrections by the composite pointing, see model.py.)
    truth = RigCorrection(names, mount_err, att_bias, pos_bias)
    return Scenario(spec, rig, true_rig, times, true_poses, recorded, truth)
