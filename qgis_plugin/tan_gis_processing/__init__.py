"""tan_gis Processing provider for QGIS (``hasProcessingProvider=yes``).

Imports only ``qgis.*`` and the standard library: the toolkit runs as its own ``tan`` process.
"""


def classFactory(iface):  # type: ignore[no-untyped-def]
    """QGIS plugin entry point (``iface`` is None under ``qgis_process``)."""
    from .plugin import TanGisPlugin

    return TanGisPlugin(iface)
