"""Build the QGIS plugin zip (``make plugin-zip``): the ``tan_gis_processing`` package plus the
QML styles of ``tan_gis/styles`` under ``tan_gis_processing/styles/``.

The styles live once, in ``tan_gis/styles`` (the demo's QGIS project embeds them too); the zip is
the only place they are copied to. Standard library only, so any Python can run it:
``python qgis_plugin/tools/make_zip.py dist/tan_gis_processing.zip``.
"""

from __future__ import annotations

import os
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "qgis_plugin" / "tan_gis_processing"
STYLES = ROOT / "tan_gis" / "styles"


def members() -> list[tuple[Path, str]]:
    """``(source file, name in the zip)`` for every file of the plugin zip, sorted by name."""
    files = [
        (p, p.relative_to(PLUGIN.parent).as_posix())
        for p in PLUGIN.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"
    ]
    files += [(q, f"tan_gis_processing/styles/{q.name}") for q in STYLES.glob("*.qml")]
    return sorted(files, key=lambda m: m[1])


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: make_zip.py OUTPUT.zip", file=sys.stderr)
        return 2
    out = Path(argv[0])
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for src, name in members():
                z.write(src, name)
        os.replace(tmp, out)  # atomic: no half-written zip under the final name
    finally:
        tmp.unlink(missing_ok=True)
    print(f"wrote {out} ({len(members())} files)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
