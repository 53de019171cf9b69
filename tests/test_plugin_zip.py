"""The QGIS plugin zip carries the plugin and the one copy of the QML styles."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "qgis_plugin" / "tan_gis_processing"


def test_zip_holds_the_plugin_and_every_style(tmp_path: Path) -> None:
    out = tmp_path / "dist" / "plugin.zip"
    done = subprocess.run(
        [sys.executable, str(ROOT / "qgis_plugin" / "tools" / "make_zip.py"), str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    names = set(zipfile.ZipFile(out).namelist())
    sources = {p.relative_to(PLUGIN.parent).as_posix() for p in PLUGIN.rglob("*.py")}
    assert sources and sources <= names
    styles = {f"tan_gis_processing/styles/{q.name}" for q in (ROOT / "tan_gis" / "styles").glob("*.qml")}
    assert {"tan_gis_processing/styles/intersections.qml", "tan_gis_processing/styles/movers.qml"} <= styles
    assert styles <= names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    assert not list(tmp_path.glob("dist/.*part")), "a temporary file was left behind"


def test_styles_exist_once() -> None:
    """The checkout has no second copy of the styles for the plugin to drift from."""
    assert not (PLUGIN / "styles").exists()
