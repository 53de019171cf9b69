"""``tan demo``: every stage on the embedded default world."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputFolder,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm


class Demo(TanAlgorithm):
    NAME, DISPLAY, GROUP = "demo", "Run the demo", "simulation"
    COMMAND = ("demo",)
    HELP = (
        "Run every stage of the toolkit on the embedded default world and write the outputs and summary.json."
    )

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterBoolean("QUICK", "Quick (coarser, faster)", False))
        self.addParameter(
            QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0)
        )
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Output folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "Output folder"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return ["--out", run.output_folder("OUTPUT"), *(["--quick"] if run.flag("QUICK") else []),
                "--seed", str(run.integer("SEED"))]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "FOLDER": run.final("OUTPUT")}
