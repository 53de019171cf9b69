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
        self.addParameter(num("FRAMES", "Frame sets", num.Integer, 20, minValue=1, maxValue=10000))
        self.addParameter(
            num("ALTITUDE_M", "Altitude above the flat ground (m)", num.Double, 5000.0, minValue=1)
        )
        self.addParameter(
            num("GSD_M", "Frame GSD (m/px; 0.5 = full-size cameras at 5 km)", num.Double, 4.0, minValue=0.01)
        )
        self.addParameter(num("MOVERS", "Vehicles", num.Integer, 60, minValue=0))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "WAMI folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "WAMI folder"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [
            "-o", run.output_folder("OUTPUT"), "--seed", str(run.integer("SEED")),
            "--frames", str(run.integer("FRAMES")), "--altitude-m", repr(run.number("ALTITUDE_M")),
            "--gsd-m", repr(run.number("GSD_M")), "--movers", str(run.integer("MOVERS")),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "FOLDER": run.final("OUTPUT")}
