"""``tan db build``: the reference feature DB from imagery, OSM extracts and vector layers."""

from __future__ import annotations

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterCrs,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
    QgsProcessingParameterString,
)

from .base import TanAlgorithm
from .extract_features import LAYERS


class DbBuild(TanAlgorithm):
    NAME, DISPLAY, GROUP = "dbbuild", "Build reference DB", "refdb"
    COMMAND = ("db", "build")
    HELP = (
        "Build the reference GeoPackage (intersections with branch azimuths, road centreline splines, "
        "water bodies, shorelines, vegetation edges; R-tree indexed; written atomically) from "
        "georeferenced imagery, OSM extracts (.osm.pbf/.osm), GeoPackages with layers "
        "roads/water/forest/buildings, and road, water, forest and building layers. Building footprints "
        "(from OSM or a layer) are kept in a 'buildings' layer: they let registration tell one block of "
        "a street grid from the next."
    )

    def define(self) -> None:
        opt_layers = dict(optional=True)
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "IMAGERY", "Imagery (rasters)", QgsProcessing.TypeRaster, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "OSM", "OSM extracts (.osm.pbf, .osm)", QgsProcessing.TypeFile, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "VECTORS",
                "GeoPackages with layers roads, water, forest, buildings",
                QgsProcessing.TypeFile,
                **opt_layers,
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "ROADS", "Road lines", QgsProcessing.TypeVectorLine, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "WATER", "Water polygons", QgsProcessing.TypeVectorPolygon, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "FOREST", "Forest polygons", QgsProcessing.TypeVectorPolygon, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "BUILDINGS", "Building footprints", QgsProcessing.TypeVectorPolygon, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "PARCELS", "Land parcels (field polygons)", QgsProcessing.TypeVectorPolygon, **opt_layers
            )
        )
        self.addParameter(
            QgsProcessingParameterString(
                "FIELD", "Road class column of the road layers (road_class=COLUMN)", optional=True
            )
        )
        self.addParameter(
            QgsProcessingParameterCrs(
                "CRS", "Projected CRS of the DB (default: UTM of the inputs)", optional=True
            )
        )
        self.addParameter(
            QgsProcessingParameterString("EPOCH", "Value of the 'epoch' column", "", optional=True)
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "TILE_SIZE_M",
                "Imagery tile size (m)",
                QgsProcessingParameterNumber.Double,
                1000.0,
                minValue=1,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "OVERLAP_M", "Imagery tile overlap (m)", QgsProcessingParameterNumber.Double, 60.0, minValue=0
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "WORKERS", "Processes for imagery tiles", QgsProcessingParameterNumber.Integer, 1, minValue=1
            )
        )
        self.addParameter(
            QgsProcessingParameterBoolean(
                "RIDGE_LAYERS", "Imagery: also store the roads of the tone alone (dark-ridge layers)", True
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0)
        )
        self.addParameter(
            QgsProcessingParameterFileDestination("OUTPUT", "Reference DB", "GeoPackage (*.gpkg)")
        )
        for key, name in LAYERS.items():
            self.addOutput(QgsProcessingOutputVectorLayer(key, name))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        args: list[str] = ["-o", run.output_file("OUTPUT")]
        for flag, name in (("--imagery", "IMAGERY"), ("--osm", "OSM"), ("--vectors", "VECTORS"),
                           ("--roads", "ROADS"), ("--water", "WATER"), ("--forest", "FOREST"),
                           ("--buildings", "BUILDINGS"), ("--parcels", "PARCELS")):  # fmt: skip
            for path in run.files(name):
                args += [flag, path]
        if len(args) == 2:
            raise QgsProcessingException(
                "give at least one input: imagery, OSM, vectors, roads, water, forest, buildings or parcels"
            )
        if run.string("FIELD"):
            args += ["--field", run.string("FIELD")]
        crs = run.alg.parameterAsCrs(run.parameters, "CRS", run.context)
        if crs.isValid():
            args += ["--crs", crs.authid() or crs.toWkt()]
        if run.string("EPOCH"):
            args += ["--epoch", run.string("EPOCH")]
        return [*args, "--tile-size-m", repr(run.number("TILE_SIZE_M")), "--overlap-m", repr(run.number("OVERLAP_M")),
                "--workers", str(run.integer("WORKERS")), "--seed", str(run.integer("SEED")),
                *([] if run.flag("RIDGE_LAYERS") else ["--no-ridge-layers"])]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        out = run.final("OUTPUT")
        return {"OUTPUT": out, **run.load_layers(out, LAYERS, prefix="ref ")}
