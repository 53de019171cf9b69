"""``tan camera info``: a camera file and its derived quantities (field of view, CAHVOR terms)."""

from __future__ import annotations

import json

from qgis.core import QgsProcessingOutputString, QgsProcessingParameterFile

from .base import TanAlgorithm


class CameraInfo(TanAlgorithm):
    NAME, DISPLAY, GROUP = "camerainfo", "Camera model info", "camera"
    COMMAND = ("camera", "info")
    HELP = "Show a camera file (pinhole JSON or .cahvor): size, intrinsics, field of view or CAHVOR terms."

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterFile("INPUT", "Camera file (JSON or .cahvor)"))
        self.addOutput(QgsProcessingOutputString("MODEL", "Camera model"))
        self.addOutput(QgsProcessingOutputString("JSON", "Camera as JSON"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), "--json"]

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        d = tan.json()
        return {"MODEL": d["model"], "JSON": json.dumps(d), "WIDTH": d["width"], "HEIGHT": d["height"]}
