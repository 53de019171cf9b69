"""``tan register`` (batch): frames registered to a reference DB → a fix point layer.

Written against the CLI contract of issue 6: ``tan register --frames frames.csv --db ref.gpkg
--camera camera.json [--sigma-h-m 50] [--sigma-yaw-deg 5] [--ground-alt-m H | --dem dem.tif]
[--anchor fallback] [--ridge-road] [--no-ridge-fallback] -o fixes.gpkg``.
"""

from __future__ import annotations

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputVectorLayer,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
)

from .base import TanAlgorithm, opt

#: ``tan register --anchor`` values, the CLI's default first.
ANCHOR = ["fallback", "fixed", "warm", "standardised", "off"]


class Register(TanAlgorithm):
    NAME, DISPLAY, GROUP = "register", "Register frames to a reference DB", "registration"
    COMMAND = ("register",)
    HELP = (
        "Absolute fixes of onboard frames by semantic association with a reference DB. The frames CSV "
        "has columns file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg (the prior pose; files relative "
        "to the CSV). Output: one point per frame with ok, sigma_h_m, n_matches, modules, time_ms, or the "
        "reason of a failure."
    )

    def define(self) -> None:
        num = QgsProcessingParameterNumber
        self.addParameter(
            QgsProcessingParameterFile("INPUT", "Frames CSV (file + prior pose)", extension="csv")
        )
        self.addParameter(QgsProcessingParameterFile("DB", "Reference DB", extension="gpkg"))
        self.addParameter(QgsProcessingParameterFile("CAMERA", "Camera file"))
        self.addParameter(num("SIGMA_H_M", "Prior horizontal σ (m)", num.Double, 50.0, minValue=0))
        self.addParameter(num("SIGMA_YAW_DEG", "Prior yaw σ (deg)", num.Double, 5.0, minValue=0))
        self.addParameter(
            num("GROUND_ALT_M", "Flat ground height (ellipsoidal, m)", num.Double, optional=True)
        )
        self.addParameter(
            QgsProcessingParameterRasterLayer("DEM", "DEM instead of flat ground", optional=True)
        )
        self.addParameter(num("SEED", "Seed", num.Integer, 0))
        self.addParameter(
            QgsProcessingParameterEnum(
                "ANCHOR",
                "Imagery DB: classify frames with its stored classifier",
                options=ANCHOR,
                defaultValue=0,
            )
        )
        self.addParameter(
            QgsProcessingParameterBoolean("RIDGE_ROAD", "Grey frames: add the ridge road (opt-in)", False)
        )
        self.addParameter(
            QgsProcessingParameterBoolean(
                "RIDGE_FALLBACK", "Frames the colour classes leave unfixed: try their dark-ridge roads", True
            )
        )
        self.addParameter(QgsProcessingParameterFileDestination("OUTPUT", "Fixes", "GeoPackage (*.gpkg)"))
        self.addOutput(QgsProcessingOutputVectorLayer("FIXES", "Fixes"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        ground, dem = run.optional_number("GROUND_ALT_M"), run.raster("DEM")
        if ground is not None and dem is not None:
            raise QgsProcessingException("give at most one of GROUND_ALT_M and DEM")
        return [
            "--frames", run.file("INPUT"), "--db", run.file("DB"), "--camera", run.file("CAMERA"),
            "--sigma-h-m", repr(run.number("SIGMA_H_M")), "--sigma-yaw-deg", repr(run.number("SIGMA_YAW_DEG")),
            *opt("--ground-alt-m", ground), *opt("--dem", dem), "--seed", str(run.integer("SEED")),
            "--anchor", run.choice("ANCHOR", ANCHOR), *(["--ridge-road"] if run.flag("RIDGE_ROAD") else []),
            *([] if run.flag("RIDGE_FALLBACK") else ["--no-ridge-fallback"]),
            "-o", run.output_file("OUTPUT"),
        ]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        out = run.final("OUTPUT")
        run.load(out, "registration fixes", "registration_fixes", "FIXES")
        return {"OUTPUT": out, "FIXES": out}
