"""Imagery: raster I/O (windows, nodata, bit depth), DEMs; classification and morphology follow."""

from tan_gis.imagery.dem import DEM
from tan_gis.imagery.io import FileRasterSource, open_raster, read_dem, read_image, write_dem
from tan_gis.imagery.raster import GeoImage, percentile_stretch
from tan_gis.imagery.source import ArraySource, RasterSource

__all__ = [
    "DEM",
    "ArraySource",
    "FileRasterSource",
    "GeoImage",
    "RasterSource",
    "open_raster",
    "percentile_stretch",
    "read_dem",
    "read_image",
    "write_dem",
]
