"""``tan motion``: ground displacement between two overlapping nadir frames."""

from __future__ import annotations

import json

from qgis.core import (
    QgsProcessingOutputBoolean,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterFile,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm


class Motion(TanAlgorithm):
    NAME, DISPLAY, GROUP = "motion", "Frame-to-frame motion", "navigation"
    COMMAND = ("motion",)
    HELP = (
        "Ground displacement (m, in frame A's camera axes) and rotation from frame A to frame B "
        "(SIFT + RANSAC similarity); OK is false with a REASON when the frames do not overlap enough."
    )
    OK_EXIT_CODES = (0, 1)  # exit 1 with {"ok": false, "reason": ...} is an answer

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(QgsProcessingParameterFile("INPUT", "Frame A"))
        self.addParameter(QgsProcessingParameterFile("FRAME_B", "Frame B"))
        self.addParameter(QgsProcessingParameterFile("CAMERA", "Pinhole camera JSON", extension="json"))
        self.addParameter(num("ALT_AGL_M", "Camera height above ground at A (m)", num.Double, minValue=0.001))
        self.addParameter(
            num("MAX_SIDE_PX", "Downscale to this side (0: full size)", num.Integer, 1200, minValue=0)
        )
        self.addOutput(QgsProcessingOutputBoolean("OK", "Motion found"))
        self.addOutput(QgsProcessingOutputNumber("DISPLACEMENT_M", "Displacement (m)"))
        self.addOutput(QgsProcessingOutputString("REASON", "Why not"))
        self.addOutput(QgsProcessingOutputString("JSON", "Result as JSON"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), run.file("FRAME_B"), "--camera", run.file("CAMERA"),
                "--alt-agl-m", repr(run.number("ALT_AGL_M")), "--max-side-px", str(run.integer("MAX_SIDE_PX")), "--json"]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        d = tan.json()
        return {"OK": bool(d.get("ok")), "DISPLACEMENT_M": d.get("displacement_m"), "REASON": d.get("reason", ""),
                "JSON": json.dumps(d), **{k.upper(): v for k, v in d.items() if isinstance(v, (int, float))}}  # fmt: skip
