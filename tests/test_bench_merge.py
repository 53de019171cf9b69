"""benchmarks/run.py --merge: rows replaced per benchmark, notes of superseded rows dropped."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("bench_run", ROOT / "benchmarks" / "run.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


RESULTS = """# Benchmark results

Written by `make bench` on 2026-01-01 10:00 UTC; x86_64.

Rows of roads, SpaceNet Vegas, wami re-measured by a separate run on 2026-01-01 11:00 UTC.

Rows of navigation re-measured by a separate run on 2026-01-01 12:00 UTC.

| benchmark | metric | value | unit | data |
|---|---|---|---|---|
| roads, SpaceNet Vegas | quality | 0.5 |  | tile |
| wami | error | 20 | m | sim |
| wami | time | 3 | s | sim |
| navigation | rmse | 2 | m | sim |
"""


def test_merge_replaces_rows_and_drops_superseded_notes(tmp_path: Path) -> None:
    run = _run_module()
    results = tmp_path / "results.md"
    results.write_text(RESULTS, encoding="utf-8")
    table = tmp_path / "t.md"
    table.write_text(
        "Written by `make bench` on 2026-02-02 09:00 UTC; x86_64.\n\n"
        "| benchmark | metric | value | unit | data |\n|---|---|---|---|---|\n"
        "| wami | error | 0.5 | m | sim |\n| roads, SpaceNet Vegas | quality | 0.6 |  | tile |\n",
        encoding="utf-8",
    )
    run.merge_rows(table, results)
    text = results.read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| ") and "benchmark |" not in line]
    assert rows == [
        "| navigation | rmse | 2 | m | sim |",
        "| wami | error | 0.5 | m | sim |",
        "| roads, SpaceNet Vegas | quality | 0.6 |  | tile |",
    ]
    assert "11:00 UTC" not in text  # its rows are all replaced now
    assert "Rows of navigation re-measured by a separate run on 2026-01-01 12:00 UTC." in text
    assert (
        "Rows of roads, SpaceNet Vegas, wami re-measured by a separate run on 2026-02-02 09:00 UTC (x86_64)."
        in text
    )


def test_merge_refuses_an_undated_table(tmp_path: Path) -> None:
    run = _run_module()
    results = tmp_path / "results.md"
    results.write_text(RESULTS, encoding="utf-8")
    table = tmp_path / "t.md"
    table.write_text("| wami | error | 0.5 | m | sim |\n", encoding="utf-8")
    with pytest.raises(SystemExit, match="no 'Written by"):
        run.merge_rows(table, results)
    assert results.read_text(encoding="utf-8") == RESULTS
