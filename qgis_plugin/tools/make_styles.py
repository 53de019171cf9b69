"""Regenerate the QML styles in ``tan_gis/styles/`` with PyQGIS (system Python).

Run: ``QT_QPA_PLATFORM=offscreen /usr/bin/python3 qgis_plugin/tools/make_styles.py``. The styles
are made by code rather than by hand so that every renderer is valid QGIS XML.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from qgis.core import (
    QgsApplication,
    QgsCategorizedSymbolRenderer,
    QgsFillSymbol,
    QgsGraduatedSymbolRenderer,
    QgsLineSymbol,
    QgsMarkerSymbol,
    QgsRendererCategory,
    QgsRendererRange,
    QgsSingleSymbolRenderer,
    QgsVectorLayer,
)

STYLES = Path(__file__).resolve().parents[2] / "tan_gis" / "styles"


def _graduated(field, ranges, make):  # type: ignore[no-untyped-def]
    items = [
        QgsRendererRange(lo, hi, make(i, len(ranges)), label) for i, (lo, hi, label) in enumerate(ranges)
    ]
    renderer = QgsGraduatedSymbolRenderer(field, items)
    return renderer


def _ramp(i: int, n: int) -> str:
    """Green → yellow → red."""
    colours = ["#1a9641", "#a6d96a", "#ffffbf", "#fdae61", "#d7191c"]
    return colours[round(i * (len(colours) - 1) / max(n - 1, 1))]


def _save(name: str, geometry: str, renderer, opacity: float = 1.0) -> None:  # type: ignore[no-untyped-def]
    layer = QgsVectorLayer(f"{geometry}?crs=EPSG:4326", name, "memory")
    layer.setRenderer(renderer)
    layer.setOpacity(opacity)
    message, ok = layer.saveNamedStyle(str(STYLES / f"{name}.qml"))
    if not ok:
        raise SystemExit(f"{name}: {message}")


def main() -> None:
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    app = QgsApplication([], False)
    app.initQgis()
    STYLES.mkdir(exist_ok=True)
    # intersections: sized (and coloured) by branch count
    branches = [
        (0, 2.5, "≤ 2 branches"),
        (2.5, 3.5, "3 branches"),
        (3.5, 4.5, "4 branches"),
        (4.5, 99, "5+ branches"),
    ]
    sizes = [2.2, 3.2, 4.4, 5.6]
    _save("intersections", "Point", _graduated("n_branches", branches, lambda i, n: QgsMarkerSymbol.createSimple(
        {"name": "circle", "color": ["#ffd92f", "#fc8d62", "#e41a1c", "#984ea3"][i], "size": str(sizes[i]),
         "outline_color": "#000000", "outline_width": "0.3"})))  # fmt: skip
    _save(
        "road_centrelines",
        "LineString",
        QgsSingleSymbolRenderer(
            QgsLineSymbol.createSimple({"line_color": "#ff7f00", "line_width": "0.8", "capstyle": "round"})
        ),
    )
    _save(
        "roads",
        "LineString",
        QgsSingleSymbolRenderer(QgsLineSymbol.createSimple({"line_color": "#636363", "line_width": "0.6"})),
    )
    _save(
        "water_bodies",
        "Polygon",
        QgsSingleSymbolRenderer(
            QgsFillSymbol.createSimple(
                {"color": "#6baed6", "outline_color": "#08519c", "outline_width": "0.4"}
            )
        ),
        0.8,
    )
    _save(
        "water",
        "Polygon",
        QgsSingleSymbolRenderer(
            QgsFillSymbol.createSimple(
                {"color": "#9ecae1", "outline_color": "#3182bd", "outline_width": "0.3"}
            )
        ),
        0.7,
    )
    _save(
        "shorelines",
        "LineString",
        QgsSingleSymbolRenderer(
            QgsLineSymbol.createSimple({"line_color": "#08306b", "line_width": "0.5", "line_style": "dash"})
        ),
    )
    _save(
        "vegetation_edges",
        "LineString",
        QgsSingleSymbolRenderer(QgsLineSymbol.createSimple({"line_color": "#238b45", "line_width": "0.5"})),
    )
    _save(
        "footprints",
        "Polygon",
        QgsSingleSymbolRenderer(
            QgsFillSymbol.createSimple(
                {"color": "255,255,0,40", "outline_color": "#e6550d", "outline_width": "0.6"}
            )
        ),
    )
    sigma = [(0, 2, "σ < 2 m"), (2, 5, "2–5 m"), (5, 10, "5–10 m"), (10, 25, "10–25 m"), (25, 1e9, "≥ 25 m")]
    _save(
        "trajectory",
        "Point",
        _graduated(
            "sigma_h_m",
            sigma,
            lambda i, n: QgsMarkerSymbol.createSimple(
                {"name": "circle", "color": _ramp(i, n), "size": "1.6", "outline_style": "no"}
            ),
        ),
    )
    _save(
        "registration_fixes",
        "Point",
        _graduated(
            "sigma_h_m",
            sigma,
            lambda i, n: QgsMarkerSymbol.createSimple(
                {
                    "name": "cross2",
                    "color": _ramp(i, n),
                    "size": "3",
                    "outline_color": _ramp(i, n),
                    "outline_width": "0.6",
                }
            ),
        ),
    )
    _save(
        "trajectory_line",
        "LineString",
        QgsSingleSymbolRenderer(QgsLineSymbol.createSimple({"line_color": "#2b8cbe", "line_width": "0.5"})),
    )
    status = {"accepted": "#1a9641", "rejected": "#d7191c", "failed": "#969696"}
    _save("fixes", "Point", QgsCategorizedSymbolRenderer("status", [
        QgsRendererCategory(k, QgsMarkerSymbol.createSimple({"name": "cross2", "color": c, "outline_color": c,
                                                              "size": "2.6", "outline_width": "0.5"}), k)
        for k, c in status.items()]))  # fmt: skip
    _save(
        "movers",
        "Point",
        QgsSingleSymbolRenderer(
            QgsMarkerSymbol.createSimple(
                {"name": "square", "color": "#e7298a", "size": "1.6", "outline_style": "no"}
            )
        ),
    )
    speed = [
        (0, 5, "< 5 m/s"),
        (5, 10, "5–10 m/s"),
        (10, 15, "10–15 m/s"),
        (15, 20, "15–20 m/s"),
        (20, 1e9, "≥ 20 m/s"),
    ]
    _save(
        "tracks",
        "LineString",
        _graduated(
            "mean_speed_mps",
            speed,
            lambda i, n: QgsLineSymbol.createSimple({"line_color": _ramp(n - 1 - i, n), "line_width": "0.7"}),
        ),
    )
    print(f"wrote {len(list(STYLES.glob('*.qml')))} styles to {STYLES}", file=sys.stderr)


if __name__ == "__main__":
    main()
