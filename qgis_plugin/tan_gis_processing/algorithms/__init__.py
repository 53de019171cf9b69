"""One module per ``tan`` command; add a new algorithm by adding a module and a line here."""

from .camera_convert import CameraConvert
from .camera_footprint import CameraFootprint
from .camera_info import CameraInfo
from .classify_train import ClassifyTrain
from .db_build import DbBuild
from .db_info import DbInfo
from .db_query import DbQuery
from .demo import Demo
from .extract_features import ExtractFeatures
from .motion import Motion
from .navigate import Navigate
from .register import Register
from .roads_score import RoadsScore
from .simulate_flight import SimulateFlight
from .simulate_frames import SimulateFrames
from .simulate_wami import SimulateWami
from .simulate_world import SimulateWorld
from .wami_calibrate import WamiCalibrate
from .wami_correct import WamiCorrect

ALGORITHMS = (
    DbBuild, DbInfo, DbQuery,
    ExtractFeatures, RoadsScore, ClassifyTrain,
    Register,
    SimulateWorld, SimulateFrames, SimulateFlight, SimulateWami, Demo,
    Navigate, Motion,
    WamiCalibrate, WamiCorrect,
    CameraInfo, CameraConvert, CameraFootprint,
)  # fmt: skip
