"""Imagery: raster I/O (windows, nodata, bit depth), DEMs; classification and morphology follow."""

from tan_gis.imagery.dem import DEM
from tan_gis.imagery.io import read_dem, write_dem

__all__ = ["DEM", "read_dem", "write_dem"]
