"""``tan simulate frames``: camera frames rendered over an orthophoto at given poses."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFolder,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
)

from .base import TanAlgorithm, opt

FORMATS = ["png", "jpg"]


class SimulateFrames(TanAlgorithm):
    NAME, DISPLAY, GROUP = "simulateframes", "Simulate camera frames", "simulation"
    COMMAND = ("simulate", "frames")
    HELP = (
        "Render frames of a camera (or of each camera of a rig) over a georeferenced orthophoto at the "
        "poses of a CSV (time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg), with truth.csv; "
        "optional photometric effects (e.g. season=autumn,blur=1.2,jpeg=80) and movers."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(QgsProcessingParameterRasterLayer("INPUT", "Orthophoto"))
        self.addParameter(QgsProcessingParameterFile("CAMERA", "Camera file", optional=True))
        self.addParameter(QgsProcessingParameterFile("RIG", "Rig JSON instead", optional=True))
        self.addParameter(QgsProcessingParameterFile("POSES", "Poses CSV", extension="csv"))
        self.addParameter(
            num("GROUND_ALT_M", "Flat ground height (ellipsoidal, m)", num.Double, optional=True)
        )
        self.addParameter(
            QgsProcessingParameterRasterLayer("DEM", "DEM instead of flat ground", optional=True)
        )
        self.addParameter(QgsProcessingParameterString("EFFECTS", "Photometric effects", optional=True))
        self.addParameter(QgsProcessingParameterFile("MOVERS", "movers.gpkg of a world", optional=True))
        self.addParameter(
            QgsProcessingParameterEnum("FORMAT", "Image format", options=FORMATS, defaultValue=0)
        )
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "Frames folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "Frames folder"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        if (run.file("CAMERA") is None) == (run.file("RIG") is None):
            raise QgsProcessingException("give exactly one of CAMERA or RIG")
        return [
            "--ortho", run.raster("INPUT"),
            *opt("--camera", run.file("CAMERA")), *opt("--rig", run.file("RIG")),
            "--poses", run.file("POSES"),
            *opt("--ground-alt-m", run.optional_number("GROUND_ALT_M")), *opt("--dem", run.raster("DEM")),
            *opt("--effects", run.string("EFFECTS")), *opt("--movers", run.file("MOVERS")),
            "--format", run.choice("FORMAT", FORMATS), "--seed", str(run.integer("SEED")),
            "-o", run.output_folder("OUTPUT"),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT"), "FOLDER": run.final("OUTPUT")}
