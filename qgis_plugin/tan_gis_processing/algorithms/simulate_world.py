"""``tan simulate world``: a georeferenced procedural (or OSM-laid-out) world."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingOutputFolder,
    QgsProcessingOutputRasterLayer,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm, opt

DEFAULT_LAT, DEFAULT_LON = -34.90, 138.60  # the CLI's defaults (tan simulate world --help)


class SimulateWorld(TanAlgorithm):
    NAME, DISPLAY, GROUP = "simulateworld", "Simulate a world", "simulation"
    COMMAND = ("simulate", "world")
    HELP = (
        "Generate a georeferenced world: vectors.gpkg (roads, water, forest, buildings), an orthophoto "
        "per epoch (the second with seasonal changes), landcover.gpkg and driving movers."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(num("SIZE_KM", "Side of the square world (km)", num.Double, 3.0, minValue=0.1))
        self.addParameter(num("GSD_M", "Orthophoto GSD (m/px)", num.Double, 0.5, minValue=0.01))
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(
            num("EPOCHS", "Epochs (1, or 2 with changes)", num.Integer, 2, minValue=1, maxValue=2)
        )
        self.addParameter(
            QgsProcessingParameterFile("OSM", "Lay out from an OSM extract instead", optional=True)
        )
        self.addParameter(
            num("LAT", "Centre latitude (deg)", num.Double, DEFAULT_LAT, minValue=-90, maxValue=90)
        )
        self.addParameter(
            num("LON", "Centre longitude (deg)", num.Double, DEFAULT_LON, minValue=-180, maxValue=180)
        )
        self.addParameter(num("MOVERS", "Vehicles to drive", num.Integer, 40, minValue=0))
        self.addParameter(
            num("WORKERS", "Rendering processes (default: CPU count)", num.Integer, optional=True, minValue=1)
        )
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", "World folder"))
        self.addOutput(QgsProcessingOutputFolder("FOLDER", "World folder"))
        self.addOutput(QgsProcessingOutputRasterLayer("ORTHO", "Orthophoto, epoch 1"))
        self.addOutput(QgsProcessingOutputVectorLayer("ROADS", "Roads"))
        self.addOutput(QgsProcessingOutputVectorLayer("WATER", "Water"))
        self.addOutput(QgsProcessingOutputVectorLayer("MOVERS_LAYER", "Movers"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [
            "-o", run.output_folder("OUTPUT"),
            "--size-km", repr(run.number("SIZE_KM")), "--gsd-m", repr(run.number("GSD_M")),
            "--seed", str(run.integer("SEED")), "--epochs", str(run.integer("EPOCHS")),
            *opt("--osm", run.file("OSM")),
            "--lat", repr(run.number("LAT")), "--lon", repr(run.number("LON")),
            "--movers", str(run.integer("MOVERS")),
            *(["--workers", str(run.integer("WORKERS"))] if run.is_set("WORKERS") else []),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        files = run.reported_paths(tan.stdout)
        out = {
            "OUTPUT": run.final("OUTPUT"),
            "FOLDER": run.final("OUTPUT"),
            **{f"FILE_{k.upper()}": v for k, v in files.items()},
        }
        if "ortho_epoch1" in files:
            run.load(files["ortho_epoch1"], "ortho epoch 1", None, "ORTHO", raster=True)
            out["ORTHO"] = files["ortho_epoch1"]
        if "vectors_epoch1" in files:
            out.update(
                run.load_layers(
                    files["vectors_epoch1"], {"ROADS": "roads", "WATER": "water"}, prefix="world "
                )
            )
        if "movers" in files:
            out.update(run.load_layers(files["movers"], {"MOVERS_LAYER": "movers"}, prefix="world "))
        return out
