"""Exceptions and warnings of tan_gis.

Every error the library raises on purpose derives from :class:`TanGisError` *and* from the
builtin that fits, so callers can catch either (``except ValueError`` keeps working).
Messages name the input, the value received and what was expected.
"""

from __future__ import annotations

__all__ = [
    "CRSError",
    "CameraModelError",
    "FileFormatError",
    "RasterError",
    "ReferenceDBError",
    "TanGisError",
    "TanGisWarning",
    "ValidationError",
]


class TanGisError(Exception):
    """Root of every error raised on purpose by tan_gis."""


class ValidationError(TanGisError, ValueError):
    """An argument or a file value is out of its allowed domain."""


class CameraModelError(ValidationError):
    """A camera model is impossible (zero focal length, skewed axes, folding distortion, ...)."""


class CRSError(TanGisError, ValueError):
    """A coordinate reference system is missing, unknown, or of the wrong kind."""


class FileFormatError(TanGisError, ValueError):
    """A file is malformed: bad JSON/CSV, missing key, wrong type. The message names the file."""


class RasterError(TanGisError, OSError):
    """A raster cannot be read or is unusable (no georeferencing, all nodata, corrupt)."""


class ReferenceDBError(TanGisError, OSError):
    """A reference database is missing, corrupt, or of another schema version."""


class TanGisWarning(UserWarning):
    """Root of the warnings tan_gis emits (for example a DEM height datum assumption)."""
