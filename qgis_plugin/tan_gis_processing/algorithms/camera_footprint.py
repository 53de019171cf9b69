"""``tan camera footprint``: the ground footprint of a camera (or of every camera of a rig)."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
)

from .base import TanAlgorithm, opt


class CameraFootprint(TanAlgorithm):
    NAME, DISPLAY, GROUP = "camerafootprint", "Camera footprint on the ground", "camera"
    COMMAND = ("camera", "footprint")
    HELP = (
        "Project the image border of a camera, or of each camera of a rig JSON, onto flat ground "
        "(ellipsoidal height) or a DEM, at a pose JSON (lat_deg, lon_deg, alt_m, roll/pitch/yaw_deg)."
    )

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterFile("INPUT", "Camera or rig file"))
        self.addParameter(QgsProcessingParameterFile("POSE", "Pose JSON", extension="json"))
        self.addParameter(QgsProcessingParameterBoolean("RIG", "Input is a rig JSON", defaultValue=False))
        self.addParameter(
            QgsProcessingParameterNumber(
                "GROUND_ALT_M",
                "Flat ground height (ellipsoidal, m)",
                QgsProcessingParameterNumber.Double,
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterRasterLayer("DEM", "DEM instead of flat ground", optional=True)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "GEOID_OFFSET_M",
                "Geoid offset added to DEM heights (m)",
                QgsProcessingParameterNumber.Double,
                0.0,
            )
        )
        self.addParameter(
            QgsProcessingParameterFileDestination("OUTPUT", "Footprints", "GeoPackage (*.gpkg)")
        )
        self.addOutput(QgsProcessingOutputVectorLayer("FOOTPRINTS", "Footprints layer"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [
            run.file("INPUT"),
            "--pose", run.file("POSE"),
            *(["--rig"] if run.flag("RIG") else []),
            *opt("--ground-alt-m", run.optional_number("GROUND_ALT_M")),
            *opt("--dem", run.raster("DEM")),
            "--geoid-offset-m", repr(run.number("GEOID_OFFSET_M")),
            "-o", run.output_file("OUTPUT"),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        out = run.final("OUTPUT")
        return {"OUTPUT": out, **run.load_layers(out, {"FOOTPRINTS": "footprints"})}
