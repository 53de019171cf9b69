"""``tan wami calibrate``: the WAMI rig's mounts from map features (and optional GCPs).

Written against the CLI contract of issue 8: ``tan wami calibrate WAMI_DIR --db ref.gpkg
[--gcps gcps.csv] -o rig_corrected.json``.
"""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputString,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm, opt


class WamiCalibrate(TanAlgorithm):
    NAME, DISPLAY, GROUP = "wamicalibrate", "Calibrate WAMI rig", "wami"
    COMMAND = ("wami", "calibrate")
    HELP = (
        "Correct the camera mounts (and the aircraft pose bias) of a WAMI rig from features matched to a "
        "reference DB, optionally with ground control points (CSV camera,col,row,lat,lon[,h] or "
        "OpenDroneMap gcp_list.txt); writes the corrected rig JSON and reports residuals."
    )

    def define(self) -> None:
        self.addParameter(
            QgsProcessingParameterFile("INPUT", "WAMI folder", behavior=QgsProcessingParameterFile.Folder)
        )
        self.addParameter(QgsProcessingParameterFile("DB", "Reference DB", extension="gpkg"))
        self.addParameter(QgsProcessingParameterFile("GCPS", "Ground control points", optional=True))
        self.addParameter(
            QgsProcessingParameterNumber(
                "FRAMES",
                "Use only the first N frame sets",
                QgsProcessingParameterNumber.Integer,
                optional=True,
                minValue=1,
            )
        )
        self.addParameter(
            QgsProcessingParameterFileDestination("OUTPUT", "Corrected rig", "Rig JSON (*.json)")
        )
        self.addOutput(QgsProcessingOutputString("REPORT", "Residual report"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), "--db", run.file("DB"), *opt("--gcps", run.file("GCPS")),
                *(["--frames", str(run.integer("FRAMES"))] if run.is_set("FRAMES") else []),
            "-o", run.output_file("OUTPUT")]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "REPORT": tan.stdout}
