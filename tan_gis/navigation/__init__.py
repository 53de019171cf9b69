"""Navigation: IMU model, strapdown INS, error-state EKF, measurement sources, flight simulation.

See ``docs/navigation.md``. The pieces:

- :mod:`~tan_gis.navigation.flight` — waypoint flights with coordinated turns and their ideal IMU;
- :mod:`~tan_gis.navigation.imu` — IMU samples and a MEMS error model;
- :mod:`~tan_gis.navigation.ins` — flat-Earth NED strapdown mechanisation;
- :mod:`~tan_gis.navigation.ekf` — the 15-state error-state EKF on filterpy with NIS gating;
- :mod:`~tan_gis.navigation.sources` — the fix / flow / height source protocols and simulated sources;
- :mod:`~tan_gis.navigation.flow` — frame-to-frame ground motion from image features;
- :mod:`~tan_gis.navigation.navigator` — the loop that runs them over a flight;
- :mod:`~tan_gis.navigation.io` — flight folders, trajectory GeoPackages and plots.
"""

from tan_gis.navigation.ekf import InitialSigma, NavFilter, UpdateOutcome
from tan_gis.navigation.flight import GRAVITY_M_S2, TruthTrajectory, Waypoint, fly_waypoints, ideal_imu
from tan_gis.navigation.imu import ImuData, ImuErrorModel, ImuErrors, corrupt_imu
from tan_gis.navigation.ins import NavState, strapdown, strapdown_step
from tan_gis.navigation.local import LocalNED
from tan_gis.navigation.navigator import NavResult, UpdateRecord, navigate, nees, position_errors
from tan_gis.navigation.sources import (
    Displacement,
    Failure,
    Fix,
    FixSource,
    FlightFrame,
    FlowSource,
    HeightMeasurement,
    HeightSource,
    NavPrior,
    SimulatedBaro,
    SimulatedFixSource,
    SimulatedFlowSource,
)

__all__ = [
    "GRAVITY_M_S2",
    "Displacement",
    "Failure",
    "Fix",
    "FixSource",
    "FlightFrame",
    "FlowSource",
    "HeightMeasurement",
    "HeightSource",
    "ImuData",
    "ImuErrorModel",
    "ImuErrors",
    "InitialSigma",
    "LocalNED",
    "NavFilter",
    "NavPrior",
    "NavResult",
    "NavState",
    "SimulatedBaro",
    "SimulatedFixSource",
    "SimulatedFlowSource",
    "TruthTrajectory",
    "UpdateOutcome",
    "UpdateRecord",
    "Waypoint",
    "corrupt_imu",
    "fly_waypoints",
    "ideal_imu",
    "navigate",
    "nees",
    "position_errors",
    "strapdown",
    "strapdown_step",
]
