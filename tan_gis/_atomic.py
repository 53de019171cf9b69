"""Atomic file writes: write beside the target, then rename over it (private)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from tan_gis._errors import TanGisError

__all__ = ["atomic_path", "atomic_write_text"]


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``target`` (same suffix); rename it to ``target`` on success.

    On any exception — KeyboardInterrupt included — the temporary file is removed and
    ``target`` is left as it was (previous content, or absent).
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.stem}.", suffix=f".tmp{target.suffix}", dir=target.parent
        )
    except OSError as e:  # named by the path asked for, not by the temporary one
        raise OSError(f"cannot write {target}: {e.strerror or e}") from e
    os.close(fd)
    tmp = Path(tmp_name)
    tmp.unlink()  # let the writer create it (GDAL refuses to overwrite some formats)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException as e:
        for leftover in (tmp, *tmp.parent.glob(tmp.name + "-*")):  # SQLite -journal/-wal too
            with contextlib.suppress(FileNotFoundError):
                leftover.unlink()
        if isinstance(e, Exception) and not isinstance(e, TanGisError) and str(tmp) in str(e):
            # a writer's own error (the OS's, GDAL's through pyogrio or rasterio, whatever its
            # type) names the temporary file: one OSError that names the target
            if isinstance(e, OSError) and e.strerror and e.filename:
                why = e.strerror
            else:
                why = str(e).replace(str(tmp), str(target))
            raise OSError(f"cannot write {target}: {why}") from e
        raise


def atomic_write_text(target: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
