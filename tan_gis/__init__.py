"""tan_gis: terrain-aided visual navigation and mapping.

Semantic map features (road intersections, centreline splines, water and forest outlines) are
extracted from georeferenced imagery and vectors into a reference GeoPackage, matched against
onboard frames for absolute fixes, fused with an INS, and used to calibrate WAMI camera arrays.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tan_gis")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
