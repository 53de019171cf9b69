"""``tan simulate flight``: a UAV flight over waypoints with IMU, truth and rendered frames."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputFolder,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
)

from .base import TanAlgorithm, opt


class SimulateFlight(TanAlgorithm):
    NAME, DISPLAY, GROUP = "simulateflight", "Simulate a UAV flight", "simulation"
    COMMAND = ("simulate", "flight")
    HELP = (
        "Fly waypoints (CSV: lat_deg,lon_deg,alt_agl_m,speed_m_s) with coordinated turns over an "
        "orthophoto; writes frames/, truth.csv, imu.csv (seeded MEMS errors) and flight.json, the "
        "input of 'Navigate a flight'."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(QgsProcessingParameterRasterLayer("INPUT", "Orthophoto"))
        self.addParameter(QgsProcessingParameterFile("WAYPOINTS", "Waypoints CSV", extension="csv"))
        self.addParameter(QgsProcessingParameterFile("CAMERA", "Nadir pinhole camera JSON", extension="json"))
        self.addParameter(num("GROUND_ALT_M", "Flat ground height (ellipsoidal, m)", num.Double, 0.0))
        self.addParameter(num("IMU_RATE_HZ", "IMU rate (Hz)", num.Double, 100.0, minValue=1))
        self.addParameter(num("FRAME_INTERVAL_S", "Time between frames (s)", num.Double, 1.0, minValue=0.01))
        self.addParameter(
            QgsProcessingParameterString("EFFECTS", "Photometric effects of the frames", optional=True)
        )
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Flight folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "Flight folder"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [
            "--ortho", run.raster("INPUT"), "--waypoints", run.file("WAYPOINTS"), "--camera", run.file("CAMERA"),
            "--ground-alt-m", repr(run.number("GROUND_ALT_M")), "--imu-rate-hz", repr(run.number("IMU_RATE_HZ")),
            "--frame-interval-s", repr(run.number("FRAME_INTERVAL_S")), *opt("--effects", run.string("EFFECTS")),
            "--seed", str(run.integer("SEED")), "-o", run.output_folder("OUTPUT"),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "FOLDER": run.final("OUTPUT")}
