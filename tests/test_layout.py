"""Architecture rules that the code must keep (see docs/design.md)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "tan_gis"


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_core_never_imports_qgis() -> None:
    offenders = [
        p
        for p in PACKAGE.rglob("*.py")
        if any(m.split(".")[0] in ("qgis", "PyQt5", "processing") for m in imported_modules(p))
    ]
    assert offenders == []


def test_only_cli_prints() -> None:
    offenders = []
    for p in PACKAGE.rglob("*.py"):
        if "cli" in p.relative_to(PACKAGE).parts:
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                offenders.append(f"{p}:{node.lineno}")
    assert offenders == []


def test_no_unpickling() -> None:
    for p in PACKAGE.rglob("*.py"):
        text = p.read_text(encoding="utf-8")
        assert "pickle.load" not in text and "joblib.load" not in text, p
