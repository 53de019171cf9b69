"""One progress interface for long work.

Library functions that take time accept ``progress: ProgressCallback | None`` and call it with
a :class:`ProgressEvent`. The CLI renders events as a progress bar (``--progress bar``), as JSON
lines on stderr (``--progress json``, for the QGIS plugin) or not at all (``--progress none``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["ProgressCallback", "ProgressEvent", "report"]


@dataclass(frozen=True)
class ProgressEvent:
    """Where a long job stands.

    Attributes
    ----------
    stage : str
        Short machine-friendly name of the current stage, e.g. ``"footprints"``.
    fraction : float
        Completed fraction of the stage in [0, 1].
    message : str
        Human-readable detail.
    """

    stage: str
    fraction: float
    message: str = ""


ProgressCallback = Callable[[ProgressEvent], None]


def report(progress: ProgressCallback | None, stage: str, fraction: float, message: str = "") -> None:
    """Send an event to ``progress`` if there is one; ``fraction`` is clipped to [0, 1]."""
    if progress is not None:
        progress(ProgressEvent(stage, min(max(float(fraction), 0.0), 1.0), message))
