"""Reference feature database: GeoPackage schema, builders, query API.

- :mod:`~tan_gis.refdb.schema` — layer and column names, :data:`SCHEMA_VERSION`;
- :mod:`~tan_gis.refdb.topology` and :mod:`~tan_gis.refdb.build` — pure builders (road
  topology from vectors, per-tile imagery layers and the seam merge, combining sources);
- :mod:`~tan_gis.refdb.build_io` — :func:`build_reference_db`, every source into one file;
- :mod:`~tan_gis.refdb.io` — atomic writes, :class:`ReferenceDB` (open, info, load a region);
- :mod:`~tan_gis.refdb.query` — :class:`Region`, the indexed in-memory area for registration.

See ``docs/reference-db.md``.
"""

from tan_gis.refdb.build import combine, layers_from_vectors, merge_tiles, tile_grid, tile_layers
from tan_gis.refdb.build_io import BuildResult, ImageryParams, build_reference_db
from tan_gis.refdb.io import ReferenceDB, write_db
from tan_gis.refdb.query import Region, TileModel
from tan_gis.refdb.schema import FEATURE_LAYERS, SCHEMA_VERSION
from tan_gis.refdb.topology import grid_north_offset_deg, road_network

__all__ = [
    "FEATURE_LAYERS",
    "SCHEMA_VERSION",
    "BuildResult",
    "ImageryParams",
    "ReferenceDB",
    "Region",
    "TileModel",
    "build_reference_db",
    "combine",
    "grid_north_offset_deg",
    "layers_from_vectors",
    "merge_tiles",
    "road_network",
    "tile_grid",
    "tile_layers",
    "write_db",
]
