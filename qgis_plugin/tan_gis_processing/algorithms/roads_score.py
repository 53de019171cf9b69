"""``tan roads score``: completeness, correctness, quality and APLS-style of predicted road lines."""

from __future__ import annotations

import json

from qgis.core import (
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingOutputString,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm

METRICS = ("completeness", "correctness", "quality", "apls")


class RoadsScore(TanAlgorithm):
    NAME, DISPLAY, GROUP = "roadsscore", "Road extraction metrics", "features"
    COMMAND = ("roads", "score")
    HELP = (
        "Length-based completeness, correctness and quality of predicted road centrelines against "
        "reference lines within a buffer (metres), and an APLS-style path score."
    )

    def define(self) -> None:
        lines = [QgsProcessing.TypeVectorLine]
        self.addParameter(QgsProcessingParameterFeatureSource("INPUT", "Predicted centrelines", lines))
        self.addParameter(QgsProcessingParameterFeatureSource("TRUTH", "Reference centrelines", lines))
        self.addParameter(
            QgsProcessingParameterNumber(
                "BUFFER_M", "Buffer (m)", QgsProcessingParameterNumber.Double, 2.0, minValue=0
            )
        )
        for m in METRICS:
            self.addOutput(QgsProcessingOutputNumber(m.upper(), m))
        self.addOutput(QgsProcessingOutputString("JSON", "All metrics as JSON"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [
            "--pred", run.vector("INPUT", "road_centrelines"),
            "--truth", run.vector("TRUTH", "road_centrelines"),
            "--buffer-m", repr(run.number("BUFFER_M")),
            "--json",
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        d = tan.json()
        return {**{m.upper(): d[m] for m in METRICS}, "JSON": json.dumps(d)}
