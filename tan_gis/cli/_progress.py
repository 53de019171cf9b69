"""Render :class:`~tan_gis.progress.ProgressEvent` as a rich progress bar or JSON lines.

``rich`` is imported only when a bar is drawn, so that ``tan --help`` and ``--progress json``
runs (the QGIS provider) do not pay for it.
"""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING

from tan_gis.progress import ProgressCallback, ProgressEvent

if TYPE_CHECKING:
    from rich.progress import TaskID

MODES = ("bar", "json", "none")


@contextlib.contextmanager
def progress_renderer(mode: str) -> Iterator[ProgressCallback | None]:
    """A progress callback for the CLI's ``--progress`` mode, active inside the block."""
    if mode == "none":
        yield None
        return
    if mode == "json":

        def emit(event: ProgressEvent) -> None:
            record = {"stage": event.stage, "fraction": round(event.fraction, 4), "message": event.message}
            sys.stderr.write(json.dumps(record) + "\n")
            sys.stderr.flush()

        yield emit
        return
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    bar = Progress(
        TextColumn("[bold]{task.fields[stage]:<10}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
        console=console,
        transient=False,
        disable=not console.is_terminal,
    )
    tasks: dict[str, TaskID] = {}

    def update(event: ProgressEvent) -> None:
        if event.stage not in tasks:
            tasks[event.stage] = bar.add_task(event.message, total=1.0, stage=event.stage)
        bar.update(tasks[event.stage], completed=event.fraction, description=event.message)
        if not console.is_terminal and event.fraction >= 1.0:
            console.print(f"{event.stage}: {event.message}")

    with bar:
        yield update
