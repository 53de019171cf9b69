"""WAMI mapping: 6-camera rig calibration from map features, mover detection, tracking, geo-correction.

- :mod:`tan_gis.wami.model`: the correction (per-camera mounts, shared navigation bias, gauge);
- :mod:`tan_gis.wami.calibrate`: least-squares solver (phase 1 manual GCPs, phase 2 automatic);
- :mod:`tan_gis.wami.gcps`: CSV and ODM ``gcp_list.txt`` parsing with per-line reports;
- :mod:`tan_gis.wami.correspond`: DB road intersections found in camera frames;
- :mod:`tan_gis.wami.movers`: three-frame differencing, Kalman + Hungarian tracking, layers;
- :mod:`tan_gis.wami.scenario` / :mod:`tan_gis.wami.io`: the simulated scenario and files;
- :mod:`tan_gis.wami.pipeline`: what ``tan wami calibrate`` / ``tan wami correct`` run.
"""

from tan_gis.wami.calibrate import Correspondences, Solution, solve_rig
from tan_gis.wami.model import RigCorrection, apply_to_pose, apply_to_rig, geocode
from tan_gis.wami.scenario import Scenario, WamiSpec, simulate_scenario

__all__ = [
    "Correspondences",
    "RigCorrection",
    "Scenario",
    "Solution",
    "WamiSpec",
    "apply_to_pose",
    "apply_to_rig",
    "geocode",
    "simulate_scenario",
    "solve_rig",
]
