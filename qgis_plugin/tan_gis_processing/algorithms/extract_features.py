"""``tan extract``: semantic features of a raster layer (or an onboard frame) as five layers."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
)

from .base import TanAlgorithm, opt

LAYERS = {
    "INTERSECTIONS": "intersections",
    "ROAD_CENTRELINES": "road_centrelines",
    "WATER_BODIES": "water_bodies",
    "SHORELINES": "shorelines",
    "VEGETATION_EDGES": "vegetation_edges",
}


class ExtractFeatures(TanAlgorithm):
    NAME, DISPLAY, GROUP = "extractfeatures", "Extract features from a raster", "features"
    COMMAND = ("extract",)
    HELP = (
        "Road intersections (with branch azimuths), road centrelines (B-splines), water bodies, "
        "shorelines and vegetation edges from a georeferenced image; a 0/1 or 0/255 single-band raster "
        "is taken as a road mask. An onboard frame (plain JPEG/PNG as a file) needs a camera, a pose "
        "and a ground height or DEM: it is rectified onto the ground first."
    )

    def define(self) -> None:
        self.addParameter(
            QgsProcessingParameterRasterLayer("INPUT", "Image (georeferenced raster)", optional=True)
        )
        self.addParameter(
            QgsProcessingParameterFile("FRAME", "Onboard frame instead (plain image file)", optional=True)
        )
        self.addParameter(QgsProcessingParameterString("SOURCE", "Value of the 'source' column", "imagery"))
        self.addParameter(
            QgsProcessingParameterString("EPOCH", "Value of the 'epoch' column", "", optional=True)
        )
        self.addParameter(
            QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0)
        )
        self.addParameter(
            QgsProcessingParameterFile("MODEL", "Supervised road model (.skops)", optional=True)
        )
        self.addParameter(QgsProcessingParameterFile("CAMERA", "Onboard frame: camera file", optional=True))
        self.addParameter(QgsProcessingParameterFile("POSE", "Onboard frame: pose JSON", optional=True))
        self.addParameter(
            QgsProcessingParameterNumber(
                "GROUND_ALT_M",
                "Onboard frame: flat ground height (m)",
                QgsProcessingParameterNumber.Double,
                optional=True,
            )
        )
        self.addParameter(QgsProcessingParameterRasterLayer("DEM", "Onboard frame: DEM", optional=True))
        self.addParameter(
            QgsProcessingParameterNumber(
                "GSD_M",
                "Onboard frame: GSD of the rectified image (m/px)",
                QgsProcessingParameterNumber.Double,
                optional=True,
            )
        )
        self.addParameter(
            QgsProcessingParameterBoolean(
                "TREAT_AS_IMAGE", "Extract from a float/elevation raster anyway", False
            )
        )
        self.addParameter(QgsProcessingParameterFileDestination("OUTPUT", "Features", "GeoPackage (*.gpkg)"))
        for key, name in LAYERS.items():
            self.addOutput(QgsProcessingOutputVectorLayer(key, name))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        image = run.file("FRAME") or run.raster("INPUT")
        if not image:
            raise_missing()
        return [
            image,
            "-o", run.output_file("OUTPUT"),
            "--source", run.string("SOURCE") or "imagery",
            *opt("--epoch", run.string("EPOCH")),
            "--seed", str(run.integer("SEED")),
            *opt("--model", run.file("MODEL")),
            *opt("--camera", run.file("CAMERA")),
            *opt("--pose", run.file("POSE")),
            *opt("--ground-alt-m", run.optional_number("GROUND_ALT_M")),
            *opt("--dem", run.raster("DEM")),
            *opt("--gsd-m", run.optional_number("GSD_M")),
            *(["--treat-as-image"] if run.flag("TREAT_AS_IMAGE") else []),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        out = run.final("OUTPUT")
        return {"OUTPUT": out, **run.load_layers(out, LAYERS)}


def raise_missing() -> None:
    from qgis.core import QgsProcessingException

    raise QgsProcessingException("give an image (INPUT) or an onboard frame file (FRAME)")
