"""``tan db info``: layers, counts, extent and sources of a reference DB."""

from __future__ import annotations

import json

from qgis.core import QgsProcessingOutputNumber, QgsProcessingOutputString, QgsProcessingParameterFile

from .base import TanAlgorithm
from .extract_features import LAYERS


class DbInfo(TanAlgorithm):
    NAME, DISPLAY, GROUP = "dbinfo", "Reference DB info", "refdb"
    COMMAND = ("db", "info")
    HELP = "Schema version, CRS, layers with feature counts and R-tree status, extent and sources of a reference DB."

    def define(self) -> None:
        self.addParameter(QgsProcessingParameterFile("INPUT", "Reference DB", extension="gpkg"))
        self.addOutput(QgsProcessingOutputString("CRS", "CRS"))
        self.addOutput(QgsProcessingOutputString("JSON", "Info as JSON"))
        for key in LAYERS:
            self.addOutput(QgsProcessingOutputNumber(f"N_{key}", f"Number of {LAYERS[key]}"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        return [run.file("INPUT"), "--json"]

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        d = tan.json()
        counts = {f"N_{k}": d["layers"].get(v, {}).get("features", 0) for k, v in LAYERS.items()}
        return {"CRS": d["crs"], "JSON": json.dumps(d), **counts}
