"""The QGIS plugin object: registers the Processing provider, nothing else."""

from __future__ import annotations

from qgis.core import QgsApplication

from .provider import TanProvider


class TanGisPlugin:
    """Adds :class:`TanProvider` to the Processing registry (works with and without a GUI)."""

    def __init__(self, iface) -> None:  # type: ignore[no-untyped-def]
        self.iface = iface
        self.provider: TanProvider | None = None

    def initProcessing(self) -> None:
        """Called by ``qgis_process`` (and by :meth:`initGui`)."""
        if self.provider is None:
            self.provider = TanProvider()
            QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self) -> None:
        self.initProcessing()

    def unload(self) -> None:
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
