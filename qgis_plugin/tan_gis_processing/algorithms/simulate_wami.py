"""``tan simulate wami``: a 6-camera WAMI scenario (issue 8's contract: ``-o DIR [--seed] [--frames]``)."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputFolder,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm


class SimulateWami(TanAlgorithm):
    NAME, DISPLAY, GROUP = "simulatewami", "Simulate a WAMI scenario", "simulation"
    COMMAND = ("simulate", "wami")
    HELP = (
        "Simulated WAMI data: world/ (vectors and orthophoto for the reference DB), rig.json (nominal rig), "
        "nav.csv (recorded aircraft poses, errors included), frames/ and movers_truth.csv."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(
            num("FRAMES", "Frames (default: the CLI's)", num.Integer, optional=True, minValue=1)
        )
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "WAMI folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "WAMI folder"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        frames = ["--frames", str(run.integer("FRAMES"))] if run.is_set("FRAMES") else []
        return ["-o", run.output_folder("OUTPUT"), "--seed", str(run.integer("SEED")), *frames]

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "FOLDER": run.final("OUTPUT")}
