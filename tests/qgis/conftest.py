"""Headless QGIS for the provider tests (run with the system Python: ``make test-qgis``).

Under the project's venv Python ``qgis`` is not importable: every test here skips with that reason.
``tan`` comes from the project's ``.venv`` (or ``TAN_EXECUTABLE``), a separate process.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PLUGIN_DIR = ROOT / "qgis_plugin"
SHARED_DATA = ROOT.parent / "shared" / "data"
TAN = os.environ.get("TAN_EXECUTABLE") or str(ROOT / ".venv" / "bin" / "tan")

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
for extra in ("/usr/share/qgis/python/plugins", "/usr/share/qgis/python"):
    if os.path.isdir(extra) and extra not in sys.path:
        sys.path.append(extra)
try:
    import qgis.core  # noqa: F401

    QGIS_SKIP = ""
except ImportError as e:  # the venv Python, or a machine without QGIS
    QGIS_SKIP = (
        f"qgis is not importable from {sys.executable} ({e}); the QGIS tests run with the system "
        "Python: 'make test-qgis' (Debian: apt-get install qgis python3-qgis qgis-providers)"
    )


def shared_file(relative: str) -> Path:
    """Path of a file under ../shared/data, skipping the test when it is not there."""
    path = SHARED_DATA / relative
    if not path.exists():
        pytest.skip(f"real data {relative} not found under {SHARED_DATA} (only on developer machines and CI)")
    return path


@pytest.fixture(scope="session")
def qgis_app():  # type: ignore[no-untyped-def]
    """One QgsApplication with Processing and the tan provider for the whole session.

    ``exitQgis()`` is deliberately not called: with layers still referenced it crashes (exit 139).
    """
    if QGIS_SKIP:
        pytest.skip(QGIS_SKIP)
    if not os.access(TAN, os.X_OK):
        pytest.skip(f"tan executable {TAN} not found: create the venv first (make .venv/.tan_gis-installed)")
    os.environ["TAN_EXECUTABLE"] = TAN
    from qgis.core import QgsApplication

    app = QgsApplication.instance() or QgsApplication([], False)
    app.initQgis()
    from processing.core.Processing import Processing

    Processing.initialize()
    sys.path.insert(0, str(PLUGIN_DIR))
    from tan_gis_processing.provider import TanProvider

    registry = QgsApplication.processingRegistry()
    if registry.providerById("tan") is None:
        provider = TanProvider()
        assert registry.addProvider(provider)
        app._tan_provider = provider  # keep a reference
    return app


def layer_fields(uri: str) -> tuple[int, set[str]]:
    """(feature count, field names) of an OGR layer URI, asserting that it is valid."""
    from qgis.core import QgsVectorLayer

    layer = QgsVectorLayer(uri, "check", "ogr")
    assert layer.isValid(), f"not a valid layer: {uri}"
    return layer.featureCount(), {f.name() for f in layer.fields()}
