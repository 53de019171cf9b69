"""``tan classify train``: a supervised road / not-road random forest from image + mask pairs."""

from __future__ import annotations

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterMultipleLayers,
    QgsProcessingParameterNumber,
)

from .base import TanAlgorithm, opt


class ClassifyTrain(TanAlgorithm):
    NAME, DISPLAY, GROUP = "classifytrain", "Train a road classifier", "features"
    COMMAND = ("classify", "train")
    HELP = (
        "Train a road / not-road random forest on image + road mask pairs (same size, non-zero = road) "
        "and save it in skops' safe format, for 'Extract features' (Supervised road model). Plain, not "
        "georeferenced images need their GSD."
    )

    def define(self) -> None:
        self.addParameter(
            QgsProcessingParameterMultipleLayers("INPUT", "Training images", QgsProcessing.TypeFile)
        )
        self.addParameter(
            QgsProcessingParameterMultipleLayers(
                "MASKS", "Road masks (one per image, same order)", QgsProcessing.TypeFile
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber(
                "GSD_M",
                "GSD of plain images (m/px)",
                QgsProcessingParameterNumber.Double,
                optional=True,
                minValue=0,
            )
        )
        self.addParameter(
            QgsProcessingParameterNumber("SEED", "Seed", QgsProcessingParameterNumber.Integer, 0)
        )
        self.addParameter(QgsProcessingParameterFileDestination("OUTPUT", "Model", "skops model (*.skops)"))

    def arguments(self, run):  # type: ignore[no-untyped-def]
        images = run.alg.parameterAsFileList(run.parameters, "INPUT", run.context)
        masks = run.alg.parameterAsFileList(run.parameters, "MASKS", run.context)
        if len(images) != len(masks):
            raise QgsProcessingException(
                f"give one mask per image (got {len(images)} images, {len(masks)} masks)"
            )
        args: list[str] = []
        for image, mask in zip(images, masks, strict=False):
            args += ["--image", image, "--mask", mask]
        return [*args, *opt("--gsd-m", run.optional_number("GSD_M")), "--seed", str(run.integer("SEED")),
                "-o", run.output_file("OUTPUT")]  # fmt: skip

    def results(self, run, tan):  # type: ignore[no-untyped-def]
        return {"OUTPUT": run.final("OUTPUT")}
