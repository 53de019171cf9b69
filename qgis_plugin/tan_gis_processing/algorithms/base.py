"""The pattern every algorithm follows: declare parameters, build the ``tan`` argv, load outputs.

An algorithm is one small subclass of :class:`TanAlgorithm`::

    class RoadsScore(TanAlgorithm):
        NAME, DISPLAY, GROUP = "roadsscore", "Road extraction metrics", "features"
        COMMAND = ("roads", "score")

        def define(self):
            self.addParameter(QgsProcessingParameterFeatureSource("INPUT", "Predicted centrelines"))

        def arguments(self, run):
            return ["--pred", run.vector("INPUT", "road_centrelines"), "--json"]

        def results(self, run, tan):
            return dict(tan.json())

:meth:`TanAlgorithm.processAlgorithm` does the rest: a private work folder, inputs written to
temporary GeoPackage/GeoTIFF files where QGIS layers are not plain files, ``tan --progress json``
run as a separate process (see :mod:`..tan_runner`), outputs written first into the work folder and
moved to their destinations only when the command succeeded (so a cancelled or failed run leaves
no partial output), and output layers queued for loading with the QML style shipped in
``styles/``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from qgis.core import (
    QgsFeatureSink,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingContext,
    QgsProcessingException,
    QgsProcessingFeedback,
    QgsProcessingLayerPostProcessorInterface,
    QgsProcessingUtils,
    QgsRasterFileWriter,
    QgsRasterPipe,
    QgsVectorFileWriter,
)

from ..tan_runner import TanRun, checked_executable, run_tan


def _styles_dir() -> Path:
    """The QML styles: ``styles/`` inside the installed plugin (``make plugin-zip`` puts them
    there), else ``tan_gis/styles`` of the source checkout the plugin is run from (one copy of
    every style, shared with ``tan demo``'s QGIS project)."""
    plugin = Path(__file__).resolve().parent.parent
    shipped = plugin / "styles"
    return shipped if shipped.is_dir() else plugin.parents[1] / "tan_gis" / "styles"


STYLES = _styles_dir()
"""QML styles, one per output layer name (``<layer>.qml``)."""

GROUPS = {
    "refdb": "Reference DB",
    "features": "Features",
    "registration": "Registration",
    "simulation": "Simulation",
    "navigation": "Navigation",
    "wami": "WAMI",
    "camera": "Camera",
}
"""Toolbox group id → display name."""

_POST_PROCESSORS: list[QgsProcessingLayerPostProcessorInterface] = []
# Processing holds post-processors by raw pointer: keep the Python objects alive (a known PyQGIS
# pitfall; otherwise they are garbage-collected before the layer is loaded).


class StylePostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Applies a shipped QML style to an output layer once Processing has loaded it."""

    def __init__(self, qml: Path) -> None:
        super().__init__()
        self.qml = qml

    def postProcessLayer(self, layer, context, feedback) -> None:  # type: ignore[no-untyped-def]
        message, ok = layer.loadNamedStyle(str(self.qml))
        if not ok and feedback is not None:
            feedback.pushWarning(f"style {self.qml.name} not applied to {layer.name()}: {message}")
        layer.triggerRepaint()


def style_path(layer_name: str) -> Path | None:
    """The shipped style of an output layer, or None."""
    path = STYLES / f"{layer_name}.qml"
    return path if path.exists() else None


class Run:
    """One execution of an algorithm: parameter access, staged outputs, layers to load.

    Parameters
    ----------
    alg : TanAlgorithm
    parameters : dict
        The Processing parameter values.
    context : QgsProcessingContext
    feedback : QgsProcessingFeedback
    workdir : str
        Private folder of this run (removed afterwards).
    """

    def __init__(
        self,
        alg: TanAlgorithm,
        parameters: dict[str, Any],
        context: QgsProcessingContext,
        feedback: QgsProcessingFeedback,
        workdir: str,
    ) -> None:
        self.alg, self.parameters, self.context, self.feedback = alg, parameters, context, feedback
        self.workdir = workdir
        self._staged: dict[str, tuple[str, str]] = {}  # name -> (staged path, final path)
        self._n = 0

    # ---- plain values ------------------------------------------------------------------------
    def string(self, name: str) -> str:
        return str(self.alg.parameterAsString(self.parameters, name, self.context) or "")

    def number(self, name: str) -> float:
        return float(self.alg.parameterAsDouble(self.parameters, name, self.context))

    def integer(self, name: str) -> int:
        return int(self.alg.parameterAsInt(self.parameters, name, self.context))

    def flag(self, name: str) -> bool:
        return bool(self.alg.parameterAsBool(self.parameters, name, self.context))

    def choice(self, name: str, options: list[str]) -> str:
        """The selected option of an enum parameter, as the CLI spells it."""
        return options[self.alg.parameterAsEnum(self.parameters, name, self.context)]

    def is_set(self, name: str) -> bool:
        value = self.parameters.get(name)
        return value is not None and value != ""

    def optional_number(self, name: str) -> float | None:
        return self.number(name) if self.is_set(name) else None

    # ---- inputs ------------------------------------------------------------------------------
    def file(self, name: str) -> str | None:
        """A file parameter's path (None when optional and empty)."""
        value = self.alg.parameterAsFile(self.parameters, name, self.context)
        if not value:
            return None
        if not os.path.exists(value):
            raise QgsProcessingException(f"{name}: file {value!r} does not exist")
        return str(value)

    def files(self, name: str) -> list[str]:
        """A multiple-file/layer parameter as a list of file paths (layers are exported if needed)."""
        layers = self.alg.parameterAsLayerList(self.parameters, name, self.context)
        if layers:
            out = []
            for layer in layers:
                path = _plain_file(layer.source())
                out.append(path if path else self._export_layer(layer, name))
            return out
        values = self.parameters.get(name) or []
        if isinstance(values, str):
            values = [values]
        return [str(v) for v in values if v]

    def raster(self, name: str) -> str | None:
        """A raster layer parameter as a GDAL-readable file (a GeoTIFF copy if it is not a file)."""
        layer = self.alg.parameterAsRasterLayer(self.parameters, name, self.context)
        if layer is None:
            return None
        path = _plain_file(layer.source()) if layer.providerType() == "gdal" else None
        return path if path else self._export_layer(layer, name)

    def vector(self, name: str, layer_name: str) -> str | None:
        """A feature-source parameter written to a one-layer GeoPackage in the work folder.

        The features are always copied (selection and subset honoured) and the GeoPackage's
        layer is called ``layer_name``, the name the CLI looks for.
        """
        source = self.alg.parameterAsSource(self.parameters, name, self.context)
        if source is None:
            return None
        path = self._new_path(name, ".gpkg")
        options = QgsVectorFileWriter.SaveVectorOptions()
        options.driverName = "GPKG"
        options.layerName = layer_name
        writer = QgsVectorFileWriter.create(
            path,
            source.fields(),
            source.wkbType(),
            source.sourceCrs(),
            self.context.transformContext(),
            options,
        )
        if writer.hasError() != QgsVectorFileWriter.NoError:
            raise QgsProcessingException(
                f"{name}: cannot write a temporary GeoPackage: {writer.errorMessage()}"
            )
        for feature in source.getFeatures():
            if self.feedback.isCanceled():
                break
            writer.addFeature(feature, QgsFeatureSink.FastInsert)
        del writer
        return path

    def _export_layer(self, layer, name: str) -> str:  # type: ignore[no-untyped-def]
        if layer.type() == layer.RasterLayer:
            path = self._new_path(name, ".tif")
            writer = QgsRasterFileWriter(path)
            pipe = QgsRasterPipe()
            pipe.set(layer.dataProvider().clone())
            err = writer.writeRaster(pipe, layer.width(), layer.height(), layer.extent(), layer.crs())
            if err != QgsRasterFileWriter.NoError:
                raise QgsProcessingException(
                    f"{name}: cannot write layer {layer.name()!r} as GeoTIFF (error {err})"
                )
            return path
        path = self._new_path(name, ".gpkg")
        options = QgsVectorFileWriter.SaveVectorOptions()
        options.driverName = "GPKG"
        err = QgsVectorFileWriter.writeAsVectorFormatV3(layer, path, self.context.transformContext(), options)
        if err[0] != QgsVectorFileWriter.NoError:
            raise QgsProcessingException(
                f"{name}: cannot write layer {layer.name()!r} as GeoPackage: {err[1]}"
            )
        return path

    def _new_path(self, name: str, suffix: str) -> str:
        self._n += 1
        folder = os.path.join(self.workdir, "in")
        os.makedirs(folder, exist_ok=True)
        return os.path.join(folder, f"{name.lower()}_{self._n}{suffix}")

    # ---- outputs -----------------------------------------------------------------------------
    def output_file(self, name: str) -> str | None:
        """Where ``tan`` writes a file output: a staged path, moved to the destination on success."""
        final = self.alg.parameterAsFileOutput(self.parameters, name, self.context)
        if not final:
            return None
        staged = os.path.join(self.workdir, "out", name.lower(), os.path.basename(final))
        os.makedirs(os.path.dirname(staged), exist_ok=True)
        self._staged[name] = (staged, final)
        return staged

    def output_folder(self, name: str) -> str:
        """Where ``tan`` writes a folder output: a staged folder, moved to the destination on success."""
        final = self.alg.parameterAsFileOutput(self.parameters, name, self.context)
        if not final:
            raise QgsProcessingException(f"{name}: no output folder given")
        staged = os.path.join(self.workdir, "out", name.lower(), "folder")
        os.makedirs(os.path.dirname(staged), exist_ok=True)
        self._staged[name] = (staged, final)
        return staged

    def final(self, name: str) -> str:
        """Destination of a staged output."""
        return self._staged[name][1]

    def to_final(self, path: str) -> str:
        """Translate a path the command reported (inside a staged output) to its destination."""
        for staged, final in self._staged.values():
            if path == staged:
                return final
            if path.startswith(staged + os.sep):
                return final + path[len(staged) :]
        return path

    def reported_paths(self, stdout: str) -> dict[str, str]:
        """``name path`` lines of a command's report, as destination paths."""
        out = {}
        for line in stdout.splitlines():
            name, _, path = line.strip().partition(" ")
            if name and path.strip():
                out[name] = self.to_final(path.strip())
        return out

    def commit(self) -> None:
        """Move every staged output that the command wrote to its destination."""
        for staged, final in self._staged.values():
            if not os.path.exists(staged):
                continue
            os.makedirs(os.path.dirname(os.path.abspath(final)) or ".", exist_ok=True)
            if os.path.isdir(staged):
                os.makedirs(final, exist_ok=True)
                for entry in os.listdir(staged):
                    target = os.path.join(final, entry)
                    if os.path.isdir(target) and not os.path.islink(target):
                        shutil.rmtree(target)
                    elif os.path.lexists(target):
                        os.remove(target)
                    shutil.move(os.path.join(staged, entry), target)
            else:
                if os.path.lexists(final):
                    os.remove(final)
                shutil.move(staged, final)

    def load(
        self, uri: str, display_name: str, style: str | None, output_name: str, raster: bool = False
    ) -> None:
        """Queue a layer for loading when the algorithm finishes, styled by ``styles/<style>.qml``."""
        details = QgsProcessingContext.LayerDetails(display_name, self.context.project(), output_name)
        qml = style_path(style) if style else None
        if qml is not None:
            post = StylePostProcessor(qml)
            _POST_PROCESSORS.append(post)
            details.setPostProcessor(post)
        details.layerTypeHint = (
            QgsProcessingUtils.LayerHint.Raster if raster else QgsProcessingUtils.LayerHint.Vector
        )
        self.context.addLayerToLoadOnCompletion(uri, details)

    def style_sink(self, dest: str, style: str) -> None:
        """Style a feature-sink output that Processing loads itself (when the user asked to)."""
        qml = style_path(style)
        if qml is not None and self.context.willLoadLayerOnCompletion(dest):
            post = StylePostProcessor(qml)
            _POST_PROCESSORS.append(post)
            self.context.layerToLoadOnCompletionDetails(dest).setPostProcessor(post)

    def load_layers(self, gpkg: str, layers: dict[str, str], prefix: str = "") -> dict[str, str]:
        """Queue GeoPackage layers ``{OUTPUT_NAME: layer_name}``; returns ``{OUTPUT_NAME: uri}``."""
        out = {}
        for output_name, layer_name in layers.items():
            uri = f"{gpkg}|layername={layer_name}"
            self.load(uri, f"{prefix}{layer_name}", layer_name, output_name)
            out[output_name] = uri
        return out


def opt(flag: str, value: object) -> list[str]:
    """``[flag, str(value)]``, or ``[]`` when value is None or empty."""
    if value is None or value == "":
        return []
    if isinstance(value, float):
        return [flag, repr(value)]
    return [flag, str(value)]


def _plain_file(source: str) -> str | None:
    """The file behind a layer source when it is a plain file (no sub-layer, no options)."""
    if "|" in source or "?" in source:
        return None
    return source if os.path.isfile(source) else None


class TanAlgorithm(QgsProcessingAlgorithm):
    """Base of every tan_gis Processing algorithm (see the module docstring for the pattern).

    Subclasses set ``NAME`` (algorithm id, lower case), ``DISPLAY``, ``GROUP`` (a key of
    :data:`GROUPS`), ``COMMAND`` (the ``tan`` sub-command words) and ``HELP``, and implement
    :meth:`define`, :meth:`arguments` and :meth:`results`.
    """

    NAME = ""
    DISPLAY = ""
    GROUP = ""
    COMMAND: tuple[str, ...] = ()
    HELP = ""
    OK_EXIT_CODES: tuple[int, ...] = (0,)

    # ---- what subclasses write ---------------------------------------------------------------
    def define(self) -> None:
        """Add the parameters and outputs (``self.addParameter``, ``self.addOutput``)."""
        raise NotImplementedError

    def arguments(self, run: Run) -> list[str]:
        """The ``tan`` arguments after ``COMMAND`` (options and paths, as strings)."""
        raise NotImplementedError

    def results(self, run: Run, tan: TanRun) -> dict[str, Any]:
        """The output values once the command succeeded and outputs were moved; queue layers here."""
        return {}

    # ---- QgsProcessingAlgorithm ---------------------------------------------------------------
    def name(self) -> str:
        return self.NAME

    def displayName(self) -> str:
        return self.DISPLAY

    def group(self) -> str:
        return GROUPS[self.GROUP]

    def groupId(self) -> str:
        return self.GROUP

    def shortHelpString(self) -> str:
        return f"{self.HELP}\n\nRuns: tan {' '.join(self.COMMAND)} (the tan_gis command line, as a separate process)."

    def createInstance(self) -> TanAlgorithm:
        return type(self)()

    def initAlgorithm(self, config: Any = None) -> None:
        self.define()

    def canExecute(self) -> tuple[bool, str]:
        try:
            checked_executable()
        except QgsProcessingException as e:
            return False, str(e)
        return True, ""

    def processAlgorithm(self, parameters, context, feedback):  # type: ignore[no-untyped-def]
        workdir = tempfile.mkdtemp(prefix=f"tan_{self.NAME}_", dir=QgsProcessingUtils.tempFolder())
        try:
            run = Run(self, parameters, context, feedback, workdir)
            args = [*self.COMMAND, *self.arguments(run)]
            if feedback.isCanceled():
                raise QgsProcessingException("cancelled before tan started")
            tan = run_tan(args, feedback, workdir=workdir, ok_codes=self.OK_EXIT_CODES)
            run.commit()
            feedback.setProgress(100)
            return self.results(run, tan)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)


def temporary_output() -> str:
    """Default value of a destination parameter: a temporary file (``TEMPORARY_OUTPUT``)."""
    return QgsProcessing.TEMPORARY_OUTPUT
