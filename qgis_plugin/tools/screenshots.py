"""Render the documentation screenshots headless: the toolbox group and a styled result map.

Run: ``QT_QPA_PLATFORM=offscreen TAN_EXECUTABLE=.venv/bin/tan /usr/bin/python3 qgis_plugin/tools/screenshots.py``
(needs ../shared/data). Writes ``docs/images/qgis_toolbox.png`` and ``docs/images/qgis_extract_map.png``.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"
OUT = ROOT / "docs" / "images"
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
sys.path += ["/usr/share/qgis/python/plugins", str(ROOT / "qgis_plugin")]

from qgis.core import (  # noqa: E402
    QgsApplication,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProcessingContext,
    QgsProcessingFeedback,
    QgsProject,
    QgsRasterLayer,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QSize  # noqa: E402
from qgis.PyQt.QtGui import QColor  # noqa: E402


def toolbox(app) -> None:  # type: ignore[no-untyped-def]
    from qgis.gui import QgsProcessingToolboxProxyModel, QgsProcessingToolboxTreeView

    view = QgsProcessingToolboxTreeView(None, QgsApplication.processingRegistry())
    view.setFilters(QgsProcessingToolboxProxyModel.FilterToolbox)
    proxy = view.model()
    rows = (proxy.index(r, 0) for r in range(proxy.rowCount()))
    root = next(i for i in rows if proxy.data(i) == "tan_gis")
    view.setRootIndex(root)  # show the provider's node as the toolbox shows it, expanded
    view.expandAll()
    view.resize(400, 640)
    view.show()
    for _ in range(5):
        app.processEvents()
    view.grab().save(str(OUT / "qgis_toolbox.png"))


def result_map() -> None:
    import processing

    image = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
    mask = DATA / "spacenet_vegas_gray" / "sample_road_raster_mask.tif"  # features from the labelled mask
    out = Path(tempfile.mkdtemp()) / "vegas_features.gpkg"
    context = QgsProcessingContext()
    project = QgsProject.instance()
    context.setProject(project)
    feedback = QgsProcessingFeedback()
    res = processing.run(
        "tan:extractfeatures", {"INPUT": str(mask), "OUTPUT": str(out)}, feedback=feedback, context=context
    )
    raster = QgsRasterLayer(str(image), "Vegas tile")
    raster.setOpacity(0.8)
    layers = []
    for uri, details in context.layersToLoadOnCompletion().items():
        layer = QgsVectorLayer(uri, details.name, "ogr")
        details.postProcessor().postProcessLayer(layer, context, feedback)
        layers.append(layer)
    order = {"intersections": 0, "road_centrelines": 1}
    layers.sort(key=lambda lyr: order.get(lyr.name(), 2))
    settings = QgsMapSettings()
    settings.setLayers([*layers, raster])
    settings.setDestinationCrs(raster.crs())
    settings.setExtent(raster.extent())
    settings.setOutputSize(QSize(900, 900))
    settings.setBackgroundColor(QColor("white"))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    job.renderedImage().save(str(OUT / "qgis_extract_map.png"))
    print(res["OUTPUT"], [(lyr.name(), lyr.featureCount()) for lyr in layers])


def main() -> None:
    app = QgsApplication([], True)
    app.initQgis()
    from processing.core.Processing import Processing
    from tan_gis_processing.provider import TanProvider

    Processing.initialize()
    provider = TanProvider()
    QgsApplication.processingRegistry().addProvider(provider)
    OUT.mkdir(parents=True, exist_ok=True)
    toolbox(app)
    result_map()


if __name__ == "__main__":
    main()
