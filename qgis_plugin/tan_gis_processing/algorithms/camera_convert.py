"""``tan camera convert``: pinhole ↔ CAHVOR(E) with the conversion residual in pixels."""

from __future__ import annotations

import re

from qgis.core import (
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
)

from .base import TanAlgorithm

TARGETS = ["pinhole", "cahvor", "cahv"]


class CameraConvert(TanAlgorithm):
    NAME, DISPLAY, GROUP = "cameraconvert", "Convert camera model", "camera"
    COMMAND = ("camera", "convert")
    HELP = "Convert a pinhole camera to CAHVOR/CAHV or a CAHVOR camera to pinhole; reports the residual (px)."

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterFile("INPUT", "Camera file (JSON or .cahvor)"))
        self.addParameter(QgsProcessingParameterEnum("TO", "Target model", options=TARGETS, defaultValue=1))
        self.addParameter(
            QgsProcessingParameterFileDestination(
                "OUTPUT", "Converted camera", "Camera files (*.json *.cahvor)"
            )
        )
        self.addOutput(QgsProcessingOutputNumber("RMS_PX", "Residual RMS (px)"))
        self.addOutput(QgsProcessingOutputNumber("MAX_PX", "Residual max (px)"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), "--to", run.choice("TO", TARGETS), "-o", run.output_file("OUTPUT")]

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        m = re.search(r"residual RMS (\S+) px, max (\S+) px", tan.stdout)
        rms, mx = (float(m.group(1)), float(m.group(2))) if m else (float("nan"), float("nan"))
        return {"OUTPUT": run.final("OUTPUT"), "RMS_PX": rms, "MAX_PX": mx}
