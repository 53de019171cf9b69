"""Imagery: raster I/O (windows, nodata, bit depth), DEMs; classification and morphology follow."""

from tan_gis.imagery.dem import DEM
from tan_gis.imagery.io import FileRasterSource, open_raster, read_dem, write_dem
from tan_gis.imagery.source import ArraySource, RasterSource

__all__ = ["DEM", "ArraySource", "FileRasterSource", "RasterSource", "open_raster", "read_dem", "write_dem"]
