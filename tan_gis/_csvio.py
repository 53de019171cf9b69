"""Reading small CSV tables of numbers with every bad line reported at once (private I/O helper).

The poses CSV, the batch frames CSV and other row-per-item inputs share one contract: a header
with required columns (extra columns ignored), numbers that must be finite, and a single
:class:`~tan_gis._errors.FileFormatError` listing the bad lines (line number, column, value)
rather than stopping at the first.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

from tan_gis._errors import FileFormatError

__all__ = ["CsvRow", "raise_problems", "read_table"]

#: (line number in the file, text of every required column, value of every numeric column)
CsvRow = tuple[int, dict[str, str], dict[str, float]]


def read_table(
    path: str | Path, what: str, columns: Sequence[str], numeric: Sequence[str], *, comment: str | None = None
) -> tuple[list[CsvRow], list[str]]:
    """Rows of a CSV with a header holding ``columns``; ``numeric`` of them parsed as finite floats.

    Lines starting with ``comment`` (after spaces) are skipped; line numbers stay those of the file.

    Returns
    -------
    rows, problems
        The good rows, and one message per bad line (``"line 7: alt_m = 'x' is not a number"``);
        pass the problems to :func:`raise_problems` after any checks of your own.

    Raises
    ------
    FileFormatError
        Missing or unreadable file, empty file, or required columns missing from the header.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(f"{what} file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"{what} file {path} cannot be read: {e}") from e
    numbered = [
        (k, line)
        for k, line in enumerate(text.splitlines(), 1)
        if not (comment and line.lstrip().startswith(comment))
    ]
    # each line parsed on its own: a quote left open is that line's problem (one csv.reader over
    # the whole text would read on into the next lines, and the rows would no longer be the lines)
    lines: list[list[str] | None] = [_fields(line) for _, line in numbered]
    if lines and lines[0] is None:
        raise FileFormatError(f"{what} file {path}: line {numbered[0][0]} (the header) has an unclosed quote")
    if not lines:
        raise FileFormatError(f"{what} file {path} is empty; expected a header {','.join(columns)}")
    header = [h.strip() for h in lines[0] or []]
    missing = [c for c in columns if c not in header]
    if missing:
        raise FileFormatError(f"{what} file {path}: column(s) {missing} missing from the header {header}")
    idx = {c: header.index(c) for c in columns}
    rows: list[CsvRow] = []
    problems: list[str] = []
    for (lineno, _), row in zip(numbered[1:], lines[1:], strict=True):
        if row is None:
            problems.append(f"line {lineno}: a quote is not closed")
            continue
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(header):
            problems.append(f"line {lineno}: {len(row)} fields, expected {len(header)}")
            continue
        values: dict[str, float] = {}
        for c in numeric:
            raw = row[idx[c]]
            try:
                values[c] = float(raw)
            except ValueError:
                problems.append(f"line {lineno}: {c} = {raw!r} is not a number")
                break
            if not math.isfinite(values[c]):
                problems.append(f"line {lineno}: {c} = {raw!r} is not finite")
                break
        else:
            rows.append((lineno, {c: row[i].strip() for c, i in idx.items()}, values))
    return rows, problems


def _fields(line: str) -> list[str] | None:
    """The stripped fields of one CSV line, or None when a quote is left open (the lenient
    reader would take the rest of the line into that field; other quirks, such as a space
    after a closing quote, read as they always did)."""
    try:
        next(csv.reader([line], strict=True), [])
    except csv.Error as e:
        if "unexpected end of data" in str(e):
            return None
    return [c.strip() for c in next(csv.reader([line]), [])]


def raise_problems(path: str | Path, what: str, problems: list[str], *, n_rows: int) -> None:
    """Raise one :class:`FileFormatError` listing ``problems`` (the first ten), or when there
    were no good rows."""
    if problems:
        shown = "; ".join(problems[:10]) + (f"; and {len(problems) - 10} more" if len(problems) > 10 else "")
        raise FileFormatError(f"{what} file {path}: {len(problems)} bad line(s): {shown}")
    if n_rows == 0:
        raise FileFormatError(f"{what} file {path} has a header but no data lines")
