"""``tan db query``: intersections near a point, as a point layer."""

from __future__ import annotations

import json

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsFeature,
    QgsFeatureSink,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsPointXY,
    QgsProcessing,
    QgsProcessingOutputNumber,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFile,
    QgsProcessingParameterNumber,
    QgsProcessingParameterPoint,
    QgsVectorLayer,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QVariant

from .base import TanAlgorithm

WGS84 = QgsCoordinateReferenceSystem("EPSG:4326")


class DbQuery(TanAlgorithm):
    NAME, DISPLAY, GROUP = "dbquery", "Query reference DB around a point", "refdb"
    COMMAND = ("db", "query")
    HELP = "Intersections of a reference DB within a radius (m) of a point, with branch counts and azimuths."

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterFile("INPUT", "Reference DB", extension="gpkg"))
        self.addParameter(QgsProcessingParameterPoint("CENTER", "Centre point"))
        self.addParameter(
            QgsProcessingParameterNumber(
                "RADIUS_M", "Radius (m)", QgsProcessingParameterNumber.Double, 500.0, minValue=0.001
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "N_BRANCHES",
                "Only intersections with this many branches",
                QgsProcessingParameterNumber.Integer,
                optional=True,
                minValue=1,
            )
        )
        self.addParameter(
            QgsProcessingParameterFeatureSink("OUTPUT", "Intersections found", QgsProcessing.TypeVectorPoint)
        )
        self.addOutput(QgsProcessingOutputNumber("COUNT", "Intersections found"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        point = run.alg.parameterAsPoint(run.parameters, "CENTER", run.context, WGS84)
        args = [run.file("INPUT"), "--lat", repr(point.y()), "--lon", repr(point.x()),
                "--radius-m", repr(run.number("RADIUS_M")), "--json"]  # fmt: skip
        if run.is_set("N_BRANCHES"):
            args += ["--n-branches", str(run.integer("N_BRANCHES"))]
        return args

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        d = tan.json()
        fields = QgsFields()
        for name, kind in (("intersection_id", QVariant.LongLong), ("distance_m", QVariant.Double),
                           ("n_branches", QVariant.Int), ("branch_azimuths_deg", QVariant.String),
                           ("source", QVariant.String)):  # fmt: skip
            fields.append(QgsField(name, kind))
        # the report names the CRS ("WGS 84 / UTM zone 35N"); the DB's own layer gives the exact one
        crs = QgsVectorLayer(f"{run.file('INPUT')}|layername=intersections", "db", "ogr").crs()
        sink, dest = run.alg.parameterAsSink(
            run.parameters, "OUTPUT", run.context, fields, QgsWkbTypes.Point, crs
        )
        for row in d["intersections"]:
            f = QgsFeature(fields)
            f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(row["x"], row["y"])))
            f.setAttributes([row["intersection_id"], row["distance_m"], row["n_branches"],
                             json.dumps(row["branch_azimuths_deg"]), row["source"]])  # fmt: skip
            sink.addFeature(f, QgsFeatureSink.FastInsert)
        run.style_sink(dest, "intersections")
        return {"OUTPUT": dest, "COUNT": len(d["intersections"])}
