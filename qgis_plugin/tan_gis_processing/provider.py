"""The ``tan`` Processing provider: one algorithm per ``tan`` command, found in ``algorithms/``."""

from __future__ import annotations

import os

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .algorithms import ALGORITHMS
from .tan_runner import SETTING_EXECUTABLE

ICON = os.path.join(os.path.dirname(__file__), "icon.svg")


def _processing_config():  # type: ignore[no-untyped-def]
    """Processing's settings registry (part of QGIS's own 'processing' plugin), or None."""
    try:
        from processing.core.ProcessingConfig import ProcessingConfig, Setting
    except ImportError:  # Processing plugin absent: the setting falls back to TAN_EXECUTABLE / PATH
        return None, None
    return ProcessingConfig, Setting


class TanProvider(QgsProcessingProvider):
    """Provider id ``tan``: algorithms are ``tan:<name>``, e.g. ``tan:extractfeatures``."""

    def id(self) -> str:
        return "tan"

    def name(self) -> str:
        return "tan_gis"

    def longName(self) -> str:
        return "tan_gis: terrain-aided navigation and mapping (external 'tan' executable)"

    def icon(self) -> QIcon:
        return QIcon(ICON)

    def svgIconPath(self) -> str:
        return ICON

    def load(self) -> bool:
        config, setting = _processing_config()
        if config is not None:
            config.settingIcons[self.name()] = self.icon()
            config.addSetting(
                setting(
                    self.name(),
                    SETTING_EXECUTABLE,
                    "tan executable (the toolkit's own environment, e.g. ~/.tan_gis/bin/tan)",
                    "",
                    valuetype=setting.FILE,
                )
            )
            config.readSettings()
        self.refreshAlgorithms()
        return True

    def unload(self) -> None:
        config, _ = _processing_config()
        if config is not None:
            config.removeSetting(SETTING_EXECUTABLE)

    def loadAlgorithms(self) -> None:
        for alg in ALGORITHMS:
            self.addAlgorithm(alg())
