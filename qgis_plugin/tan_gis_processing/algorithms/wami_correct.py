"""``tan wami correct``: geo-corrected movers and tracks layers (MovingPandas-compatible).

Written against the CLI contract of issue 8: ``tan wami correct WAMI_DIR --rig rig.json
[--detections det.csv] -o movers.gpkg`` with layers ``movers`` and ``tracks``.
"""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm, opt

LAYERS = {"MOVERS": "movers", "TRACKS": "tracks"}


class WamiCorrect(TanAlgorithm):
    NAME, DISPLAY, GROUP = "wamicorrect", "Geo-correct WAMI movers", "wami"
    COMMAND = ("wami", "correct")
    HELP = (
        "Detect and track movers in a WAMI folder (or take detections from a CSV: frame,camera,col,row,time) "
        "and map them to the ground through a (corrected) rig: layers movers (points, time, track_id, "
        "sigma_m, raw_x/raw_y) and tracks (lines with mean speed). With the nominal rig.json this is the "
        "uncorrected baseline."
    )

    def define(self) -> None:
        self.addParameter(
            QgsProcessingParameterFile("INPUT", "WAMI folder", behavior=QgsProcessingParameterFile.Folder)
        )
        self.addParameter(QgsProcessingParameterFile("RIG", "Rig JSON (corrected)", extension="json"))
        self.addParameter(QgsProcessingParameterFile("DETECTIONS", "Detections CSV", optional=True))
        self.addParameter(
            QgsProcessingParameterNumber(
                "FRAMES",
                "Use only the first N frame sets",
                QgsProcessingParameterNumber.Integer,
                optional=True,
                minValue=1,
            )
        )
        self.addParameter(QgsProcessingParameterFileDestination("OUTPUT", "Movers", "GeoPackage (*.gpkg)"))
        for key, name in LAYERS.items():
            self.addOutput(QgsProcessingOutputVectorLayer(key, name))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), "--rig", run.file("RIG"), *opt("--detections", run.file("DETECTIONS")),
                *(["--frames", str(run.integer("FRAMES"))] if run.is_set("FRAMES") else []),
            "-o", run.output_file("OUTPUT")]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        out = run.final("OUTPUT")
        return {"OUTPUT": out, **run.load_layers(out, LAYERS)}
