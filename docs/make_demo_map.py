"""Regenerate ``docs/images/demo_map.png``: ``tan demo --quick``'s QGIS project, rendered headless.

Run with the system Python, which has PyQGIS (the venv has not, by design)::

    QT_QPA_PLATFORM=offscreen /usr/bin/python3 docs/make_demo_map.py            # runs tan demo --quick
    QT_QPA_PLATFORM=offscreen /usr/bin/python3 docs/make_demo_map.py --demo-dir /tmp/demo_q

The same :func:`render_project` is used by ``tests/qgis/test_qgis_demo_project.py``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PNG = ROOT / "docs" / "images" / "demo_map.png"
TAN = os.environ.get("TAN_EXECUTABLE") or str(ROOT / ".venv" / "bin" / "tan")


def render_project(
    qgs: Path,
    png: Path,
    *,
    width_px: int = 1200,
    extent: tuple[float, float, float, float] | None = None,
) -> Path:
    """Read a QGIS project and render its checked layers to a PNG (QgsMapRendererParallelJob).

    Parameters
    ----------
    qgs : Path
        The project file.
    png : Path
        Output image.
    width_px : int
        Image width; the height follows the extent's aspect ratio.
    extent : (xmin, ymin, xmax, ymax), optional
        In the project CRS; default the project's default view extent.

    Returns
    -------
    Path
        ``png``. Needs a running QgsApplication.
    """
    from qgis.core import QgsMapRendererParallelJob, QgsMapSettings, QgsProject, QgsRectangle
    from qgis.PyQt.QtCore import QSize
    from qgis.PyQt.QtGui import QColor

    project = QgsProject.instance()
    if not project.read(str(qgs)):
        raise RuntimeError(f"QGIS could not read {qgs}: {project.error()}")
    rect = QgsRectangle(*extent) if extent else QgsRectangle(project.viewSettings().defaultViewExtent())
    settings = QgsMapSettings()
    settings.setDestinationCrs(project.crs())
    settings.setLayers(project.layerTreeRoot().checkedLayers())  # tree order: top is drawn last
    settings.setBackgroundColor(QColor(255, 255, 255))
    settings.setOutputSize(QSize(width_px, round(width_px * rect.height() / rect.width())))
    settings.setExtent(rect)
    settings.setOutputDpi(110)
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    errors = [f"{e.layerID}: {e.message}" for e in job.errors()]
    if errors:
        raise RuntimeError(f"rendering {qgs} failed: {errors}")
    png.parent.mkdir(parents=True, exist_ok=True)
    if not job.renderedImage().save(str(png), "PNG"):
        raise RuntimeError(f"could not write {png}")
    return png


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demo-dir", type=Path, help="an existing 'tan demo' output (default: run it)")
    parser.add_argument("--out", type=Path, default=DEFAULT_PNG)
    parser.add_argument("--width", type=int, default=800)
    args = parser.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from qgis.core import QgsApplication

    app = QgsApplication([], False)
    app.initQgis()
    with tempfile.TemporaryDirectory() as tmp:
        demo = args.demo_dir
        if demo is None:
            demo = Path(tmp) / "demo"
            subprocess.run([TAN, "demo", "--quick", "--out", str(demo)], check=True)
        print(render_project(demo / "tan_demo.qgs", args.out, width_px=args.width))
    return 0  # exitQgis() is not called: with layers still referenced it crashes (exit 139)


if __name__ == "__main__":
    sys.exit(main())
