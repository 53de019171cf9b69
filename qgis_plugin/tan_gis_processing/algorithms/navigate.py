"""``tan navigate``: INS/EKF navigation of a flight folder into trajectory layers."""

from __future__ import annotations

import json

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm

FIXES = ["simulated", "none"]
FLOW = ["frames", "simulated", "none"]
LAYERS = {"TRAJECTORY": "trajectory", "TRAJECTORY_LINE": "trajectory_line", "FIXES": "fixes"}


class Navigate(TanAlgorithm):
    NAME, DISPLAY, GROUP = "navigate", "Navigate a flight", "navigation"
    COMMAND = ("navigate",)
    HELP = (
        "Fuse the IMU, optical flow between the frames and absolute fixes in an error-state EKF. "
        "'simulated' fixes are drawn from the flight's truth (noise, dropouts, optional false fixes), "
        "not from image registration. Writes layers trajectory (points with σ and error), "
        "trajectory_line and fixes (accepted / rejected / failed)."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(
            QgsProcessingParameterFile("INPUT", "Flight folder", behavior=QgsProcessingParameterFile.Folder)
        )
        self.addParameter(
            QgsProcessingParameterEnum("FIXES", "Absolute fixes", options=FIXES, defaultValue=0)
        )
        self.addParameter(QgsProcessingParameterEnum("FLOW", "Velocity from", options=FLOW, defaultValue=0))
        self.addParameter(QgsProcessingParameterBoolean("NO_BARO", "Do not use barometric height", False))
        self.addParameter(num("FIX_SIGMA_M", "Simulated fix σ per axis (m)", num.Double, 4.0, minValue=0))
        self.addParameter(
            num("FIX_AVAILABILITY", "Simulated fix availability", num.Double, 0.8, minValue=0, maxValue=1)
        )
        self.addParameter(
            num("FALSE_FIXES", "Fraction of false fixes", num.Double, 0.0, minValue=0, maxValue=1)
        )
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(
            QgsProcessingParameterFileDestination(
                "PLOT", "Error and σ plot", "PNG (*.png)", optional=True, createByDefault=False
            )
        )
        self.addParameter(
            QgsProcessingParameterFileDestination("OUTPUT", "Trajectory", "GeoPackage (*.gpkg)")
        )
        for key, name in LAYERS.items():
            self.addOutput(QgsProcessingOutputVectorLayer(key, name))
        self.addOutput(QgsProcessingOutputNumber("RMSE_H_M", "Horizontal RMSE (m)"))
        self.addOutput(QgsProcessingOutputString("JSON", "Summary as JSON"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        plot = run.output_file("PLOT") if run.is_set("PLOT") else None
        return [
            "--flight", run.file("INPUT"), "--fixes", run.choice("FIXES", FIXES), "--flow", run.choice("FLOW", FLOW),
            *(["--no-baro"] if run.flag("NO_BARO") else []),
            "--fix-sigma-m", repr(run.number("FIX_SIGMA_M")), "--fix-availability", repr(run.number("FIX_AVAILABILITY")),
            "--false-fixes", repr(run.number("FALSE_FIXES")), "--seed", str(run.integer("SEED")),
            *(["--plot", plot] if plot else []), "--json", "-o", run.output_file("OUTPUT"),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        summary = dict(tan.json())
        summary.pop("paths", None)
        out = run.final("OUTPUT")
        res = {"OUTPUT": out, "JSON": json.dumps(summary), "RMSE_H_M": summary.get("rmse_h_m")}
        if run.is_set("PLOT"):
            res["PLOT"] = run.final("PLOT")
        return {**res, **run.load_layers(out, LAYERS)}
