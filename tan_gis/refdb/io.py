"""Reference DB files: read sources, write the GeoPackage atomically, open and query it.

The only refdb module besides :mod:`tan_gis.refdb.build_io` that touches files.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
import pyogrio
import shapely
from pyproj import CRS

from tan_gis._atomic import atomic_path
from tan_gis._errors import CRSError, FileFormatError, ReferenceDBError, ValidationError
from tan_gis.frames.crs import transformer
from tan_gis.refdb.query import Region, TileModel, ridge_region
from tan_gis.refdb.schema import (
    CLASSIFIER_MODEL_COLUMNS,
    CLASSIFIER_MODELS,
    FEATURE_LAYERS,
    GEOMETRY_TYPES,
    INTERSECTIONS,
    METADATA,
    OPTIONAL_LAYERS,
    RIDGE_LAYERS,
    SCHEMA_VERSION,
)
from tan_gis.refdb.topology import empty_layer

__all__ = [
    "ReferenceDB",
    "file_checksum",
    "read_layers_file",
    "read_models_file",
    "read_osm_sources",
    "read_vector_file",
    "read_vectors_gpkg",
    "write_db",
]

#: Test hook: seconds to sleep after each layer is written to the temporary file (lets the kill
#: test stop a build mid-write deterministically). Unset in normal use.
_WRITE_DELAY_ENV = "TAN_GIS_REFDB_WRITE_DELAY_S"


def file_checksum(path: str | Path, *, chunk: int = 1 << 22) -> str:
    """SHA-256 of a file, hex (read in 4 MiB chunks: memory bounded for any size)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


# ------------------------------------------------------------------------------ source readers
def read_osm_sources(path: str | Path) -> dict[str, gpd.GeoDataFrame]:
    """Roads, water, forest, buildings and coastline of an OSM file (.osm.pbf or .osm XML),
    EPSG:4326.

    Roads, water, forest and buildings are those of :func:`tan_gis.features.io.read_osm` (its
    ``OSM_ROAD_CLASSES`` is the road class filter); ``coastline`` adds the natural=coastline
    ways (lines), whose land/sea sides OSM fixes (land on the left).
    """
    from tan_gis.features.io import read_osm

    layers = read_osm(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            coast = pyogrio.read_dataframe(
                path,
                layer="lines",
                columns=["osm_id", "other_tags"],
                where='other_tags LIKE \'%"natural"=>"coastline"%\'',
            )
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError, pyogrio.errors.FieldError) as e:
        raise FileFormatError(f"OSM file {path}: cannot read coastline ways ({e})") from e
    layers["coastline"] = coast[["osm_id", "geometry"]].set_crs(4326, allow_override=True)
    return {k: layers[k] for k in ("roads", "water", "forest", "buildings", "coastline")}


def _read(path: Path, layer: str | None, what: str) -> gpd.GeoDataFrame:
    if not path.exists():
        raise FileFormatError(f"{what} {path} does not exist")
    try:
        gdf = pyogrio.read_dataframe(path, layer=layer)
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError) as e:
        raise FileFormatError(f"{what} {path}: cannot be read as a vector file ({e})") from e
    if gdf.crs is None:
        raise CRSError(f"{what} {path}: no CRS; set one (e.g. with ogr2ogr -a_srs EPSG:4326)")
    return gdf[gdf.geometry.notna() & ~gdf.geometry.is_empty].reset_index(drop=True)


def read_vector_file(
    path: str | Path, *, kind: str, layer: str | None = None, field_map: Mapping[str, str] | None = None
) -> gpd.GeoDataFrame:
    """One OGR-readable vector file (Shapefile, GeoPackage, GeoJSON, ...) as a source layer.

    Parameters
    ----------
    path : path
        The file.
    kind : {"roads", "water", "forest", "buildings", "parcels"}
        What it holds: roads must be lines, water, forest, buildings and parcels polygons.
    layer : str, optional
        Layer of a multi-layer file (default: the first).
    field_map : mapping, optional
        ``{"road_class": "<the file's column>"}``: which column gives the road class. Without
        it ``road_class`` is used if present, else ``highway`` (OSM-like), else ``road_type``
        (SpaceNet labels), else the class is left empty.

    Returns
    -------
    GeoDataFrame
        In the file's CRS, with a ``road_class`` column for roads.
    """
    path = Path(path)
    gdf = _read(path, layer, f"{kind} file")
    want = ("LineString", "MultiLineString") if kind == "roads" else ("Polygon", "MultiPolygon")
    gdf = gdf[gdf.geom_type.isin(want)]
    if not len(gdf):
        raise FileFormatError(f"{kind} file {path}: no {' or '.join(want)} geometries")
    if kind == "roads":
        fm = dict(field_map or {})
        col = fm.get("road_class") or next(
            (c for c in ("road_class", "highway", "road_type") if c in gdf.columns), None
        )
        if col is not None and col not in gdf.columns:
            raise ValidationError(
                f"roads file {path}: field map names column {col!r}; the file has {list(gdf.columns)}"
            )
        gdf = gdf.assign(road_class=gdf[col].astype(str) if col else "")
    return gdf.reset_index(drop=True)


def read_vectors_gpkg(path: str | Path) -> dict[str, gpd.GeoDataFrame]:
    """A GeoPackage with layers ``roads``, ``water``, ``forest``, ``buildings``, ``parcels`` (any
    present), as the simulated world writes them (``tan_gis.sim.io.write_world``)."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"vectors file {path} does not exist")
    try:
        names = [str(n) for n, _ in pyogrio.list_layers(path)]
    except pyogrio.errors.DataSourceError as e:
        raise FileFormatError(f"vectors file {path}: cannot be read ({e})") from e
    found: dict[str, gpd.GeoDataFrame] = {
        k: read_vector_file(path, kind=k, layer=k)
        for k in ("roads", "water", "forest", "buildings", "parcels")
        if k in names
    }
    if not found:
        raise FileFormatError(f"vectors file {path}: none of the layers roads, water, forest; it has {names}")
    return found


def read_layers_file(path: str | Path) -> dict[str, gpd.GeoDataFrame]:
    """The schema layers of a GeoPackage (a DB or a cached tile), each present layer (the
    optional layers too)."""
    names = [str(n) for n, _ in pyogrio.list_layers(path)]
    out = {}
    for n in (*FEATURE_LAYERS, *OPTIONAL_LAYERS):
        if n in names:
            gdf = pyogrio.read_dataframe(path, layer=n)
            out[n] = gdf.rename_geometry("geometry") if gdf.geometry.name != "geometry" else gdf
    return out


def read_models_file(path: str | Path) -> pd.DataFrame:
    """The :data:`~tan_gis.refdb.schema.CLASSIFIER_MODELS` table of a GeoPackage (a DB or a
    cached tile) as text columns :data:`~tan_gis.refdb.schema.CLASSIFIER_MODEL_COLUMNS`; an
    empty frame when it has none (a vector DB, or one built before the models were stored).

    Raises
    ------
    ReferenceDBError
        The table exists but lacks a column.
    """
    names = [str(n) for n, _ in pyogrio.list_layers(path)]
    if CLASSIFIER_MODELS not in names:
        return pd.DataFrame({c: pd.Series([], dtype=object) for c in CLASSIFIER_MODEL_COLUMNS})
    table = pyogrio.read_dataframe(path, layer=CLASSIFIER_MODELS, read_geometry=False)
    missing = [c for c in CLASSIFIER_MODEL_COLUMNS if c not in table.columns]
    if missing:
        raise ReferenceDBError(
            f"reference DB {path}: the '{CLASSIFIER_MODELS}' table lacks columns {missing}; "
            f"expected {list(CLASSIFIER_MODEL_COLUMNS)} (rebuild it with 'tan db build')"
        )
    return table[list(CLASSIFIER_MODEL_COLUMNS)]


def _tile_models(path: Path, table: pd.DataFrame, area: shapely.Geometry | None) -> tuple[TileModel, ...]:
    """Decode and validate the rows of a models table whose core meets ``area`` (all when
    None); every error names the DB and the tile."""
    from tan_gis.imagery.model import ClassifierModel

    out = []
    for row in table.itertuples(index=False):
        where = f"reference DB {path}, classifier model of tile {row.tile!r} ({row.source})"
        try:
            core = shapely.from_wkt(str(row.core_wkt))
        except shapely.errors.GEOSException as e:
            raise ReferenceDBError(f"{where}: core_wkt is not a WKT polygon ({e})") from e
        if area is not None and not core.intersects(area):
            continue
        try:
            model = ClassifierModel.from_json(json.loads(str(row.model)), where=where)
        except json.JSONDecodeError as e:
            raise ReferenceDBError(f"{where}: the model is not JSON ({e})") from e
        except ValidationError as e:
            raise ReferenceDBError(str(e)) from e
        out.append(TileModel(core, model, str(row.tile), str(row.source), str(row.epoch)))
    return tuple(out)


# ------------------------------------------------------------------------------------- writing
def _write_gpkg(
    path: Path,
    layers: Mapping[str, gpd.GeoDataFrame],
    metadata: Mapping[str, Any] | None,
    models: pd.DataFrame | None = None,
) -> None:
    delay = float(os.environ.get(_WRITE_DELAY_ENV, "0") or 0)
    for name in (*FEATURE_LAYERS, *(r for r in OPTIONAL_LAYERS if r in layers)):
        gdf = layers[name]
        pyogrio.write_dataframe(
            gdf,
            path,
            layer=name,
            driver="GPKG",
            geometry_type=GEOMETRY_TYPES[name],
            promote_to_multi=False,
            layer_options={"SPATIAL_INDEX": "YES"},
        )
        if delay:
            time.sleep(delay)
    if metadata is not None:
        table = pd.DataFrame({"key": list(metadata), "value": [json.dumps(v) for v in metadata.values()]})
        pyogrio.write_dataframe(table, path, layer=METADATA, driver="GPKG")
    if models is not None and len(models):
        missing = [c for c in CLASSIFIER_MODEL_COLUMNS if c not in models.columns]
        if missing:
            raise ValidationError(f"{path}: classifier models table lacks columns {missing}")
        table = pd.DataFrame({c: models[c].astype(str).to_numpy() for c in CLASSIFIER_MODEL_COLUMNS})
        pyogrio.write_dataframe(table, path, layer=CLASSIFIER_MODELS, driver="GPKG")


def write_db(
    path: str | Path,
    layers: Mapping[str, gpd.GeoDataFrame],
    metadata: Mapping[str, Any] | None,
    models: pd.DataFrame | None = None,
) -> Path:
    """Write the schema layers (and the metadata table) as one GeoPackage, atomically.

    The file is built beside ``path`` and renamed over it at the end, so an interrupted write
    leaves the previous file, or nothing. Every layer gets the GeoPackage R-tree index
    (``rtree_<layer>_geom``), empty layers included.

    Parameters
    ----------
    path : path
        Target GeoPackage.
    layers : mapping
        Every layer of :data:`~tan_gis.refdb.schema.FEATURE_LAYERS`, and any of the optional
        :data:`~tan_gis.refdb.schema.OPTIONAL_LAYERS` (ridge layers, buildings), one projected
        CRS.
    metadata : mapping or None
        Key → JSON-serialisable value for the ``metadata`` table; None writes no table (the
        imagery builder's tile cache).
    models : DataFrame, optional
        Rows of the non-spatial :data:`~tan_gis.refdb.schema.CLASSIFIER_MODELS` table (columns
        :data:`~tan_gis.refdb.schema.CLASSIFIER_MODEL_COLUMNS`, the model as JSON text); none
        or empty writes no table.
    """
    path = Path(path)
    missing = [n for n in FEATURE_LAYERS if n not in layers]
    if missing:
        raise ValidationError(
            f"{path}: layers {missing} missing; a reference DB has all of {list(FEATURE_LAYERS)}"
        )
    crss = {str(layers[n].crs) for n in (*FEATURE_LAYERS, *(r for r in OPTIONAL_LAYERS if r in layers))}
    if len(crss) != 1 or layers[FEATURE_LAYERS[0]].crs is None:
        raise CRSError(f"{path}: the layers must share one projected CRS, got {sorted(crss)}")
    with atomic_path(path) as tmp:
        _write_gpkg(tmp, layers, metadata, models)
    return path


# ----------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class ReferenceDB:
    """An opened, validated reference DB file.

    Attributes
    ----------
    path : Path
        The GeoPackage.
    crs : pyproj.CRS
        Its projected CRS.
    metadata : dict
        The metadata table, values decoded from JSON.
    """

    path: Path
    crs: CRS
    metadata: dict[str, Any]

    @classmethod
    def open(cls, path: str | Path) -> ReferenceDB:
        """Open and validate a reference DB.

        Raises
        ------
        ReferenceDBError
            Missing file, not a GeoPackage, no ``metadata`` table, another schema version,
            or a layer missing; the message names the file and what was expected.
        """
        path = Path(path)
        if not path.exists():
            raise ReferenceDBError(f"reference DB {path} does not exist")
        try:
            names = {str(n) for n, _ in pyogrio.list_layers(path)}
        except pyogrio.errors.DataSourceError as e:
            raise ReferenceDBError(f"reference DB {path}: not a readable GeoPackage ({e})") from e
        if METADATA not in names:
            raise ReferenceDBError(f"reference DB {path}: no '{METADATA}' table; not built by 'tan db build'")
        table = pyogrio.read_dataframe(path, layer=METADATA, read_geometry=False)
        try:
            meta = {str(k): json.loads(v) for k, v in zip(table["key"], table["value"], strict=True)}
        except (KeyError, json.JSONDecodeError) as e:
            raise ReferenceDBError(f"reference DB {path}: the metadata table is corrupt ({e})") from e
        version = meta.get("schema_version")
        if version != SCHEMA_VERSION:
            raise ReferenceDBError(
                f"reference DB {path}: schema version {version!r}, this tan_gis reads version {SCHEMA_VERSION}; "
                "rebuild it with 'tan db build'"
            )
        missing = [n for n in FEATURE_LAYERS if n not in names]
        if missing:
            raise ReferenceDBError(f"reference DB {path}: layers {missing} missing")
        try:
            crs = CRS.from_user_input(meta["crs"])
        except Exception as e:  # pyproj raises its own CRSError on bad WKT
            raise ReferenceDBError(f"reference DB {path}: metadata 'crs' is not a CRS ({e})") from e
        return cls(path, crs, meta)

    def layer_names(self) -> tuple[str, ...]:
        """The DB's spatial layers: every one of :data:`~tan_gis.refdb.schema.FEATURE_LAYERS`,
        then the optional :data:`~tan_gis.refdb.schema.OPTIONAL_LAYERS` it has (the ridge
        layers, the buildings)."""
        names = {str(n) for n, _ in pyogrio.list_layers(self.path)}
        return (*FEATURE_LAYERS, *(r for r in OPTIONAL_LAYERS if r in names))

    def counts(self) -> dict[str, int]:
        """Features per layer (from the GeoPackage's feature counts, without reading them)."""
        return {n: int(pyogrio.read_info(self.path, layer=n)["features"]) for n in self.layer_names()}

    def spatial_indexes(self) -> dict[str, bool]:
        """Whether each layer has its R-tree table ``rtree_<layer>_geom``."""
        con = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        finally:
            con.close()
        return {n: f"rtree_{n}_geom" in tables for n in self.layer_names()}

    def info(self) -> dict[str, Any]:
        """Summary for ``tan db info``: layers with counts and geometry types, CRS, extent, sources."""
        m = self.metadata
        counts = self.counts()
        idx = self.spatial_indexes()
        return {
            "path": str(self.path),
            "size_bytes": self.path.stat().st_size,
            "schema_version": m["schema_version"],
            "crs": m.get("crs_name", self.crs.name),
            "epsg": self.crs.to_epsg(),
            "layers": {
                n: {"geometry_type": GEOMETRY_TYPES[n], "features": counts[n], "rtree": idx[n]}
                for n in counts
            },
            "extent": m.get("extent"),
            "extent_wgs84": m.get("extent_wgs84"),
            "sources": m.get("sources", []),
            "build_parameters": m.get("build_parameters", {}),
            "tool_version": m.get("tool_version"),
            "built_utc": m.get("built_utc"),
        }

    def load_region(
        self,
        *,
        bbox: tuple[float, float, float, float] | None = None,
        polygon: shapely.Geometry | None = None,
        center: tuple[float, float] | None = None,
        radius_m: float | None = None,
        crs: Any = None,
    ) -> Region:
        """Load the features of an area into an indexed :class:`~tan_gis.refdb.query.Region`.

        Give exactly one of ``bbox`` (``xmin, ymin, xmax, ymax``), ``polygon``, or ``center``
        (``x, y``) with ``radius_m`` (metres); all in ``crs`` (default: the DB's CRS; for
        ``EPSG:4326`` give lon, lat). Nothing given loads the whole DB. Reads use the R-tree
        (only features whose box meets the area's box are read). The region carries the tile
        classifiers whose cores meet the area (:attr:`~tan_gis.refdb.query.Region.models`) and
        the DB's ridge layers of the area, if it has them
        (:attr:`~tan_gis.refdb.query.Region.ridge`).

        Raises
        ------
        ReferenceDBError
            A stored classifier model of the area is corrupt (names the DB and the tile).
        """
        given = sum(v is not None for v in (bbox, polygon, center))
        if given > 1:
            raise ValidationError("load_region: give one of bbox, polygon, or center with radius_m")
        area: shapely.Geometry | None = None
        if center is not None:
            if radius_m is None or not (np.isfinite(radius_m) and radius_m > 0):
                raise ValidationError(f"load_region: radius_m must be > 0 with center, got {radius_m}")
            cx, cy = center
            if crs is not None:
                cx, cy = transformer(crs, self.crs).transform(float(cx), float(cy))
            area = shapely.Point(cx, cy).buffer(float(radius_m), quad_segs=16)
        elif bbox is not None or polygon is not None:
            geom = shapely.box(*bbox) if bbox is not None else polygon
            if crs is not None:
                t = transformer(crs, self.crs)
                dense = shapely.segmentize(geom, max(shapely.length(geom) / 400, 1e-9))
                geom = shapely.transform(dense, lambda c: np.column_stack(t.transform(c[:, 0], c[:, 1])))
            area = geom
        if area is not None and not np.isfinite(shapely.bounds(area)).all():
            raise ValidationError(
                f"load_region: the area does not map into the DB's CRS {self.crs.name} "
                f"(centre {center}, bbox {bbox}, CRS {crs}); give coordinates inside its domain"
            )
        layers = {}
        for n in self.layer_names():
            gdf = pyogrio.read_dataframe(
                self.path, layer=n, bbox=tuple(area.bounds) if area is not None else None, fid_as_index=True
            )
            gdf = gdf.rename_geometry("geometry") if gdf.geometry.name != "geometry" else gdf
            if area is not None and len(gdf):
                gdf = gdf[gdf.geometry.intersects(area)]
            if RIDGE_LAYERS.get(n, n) == INTERSECTIONS:
                _check_intersections(gdf, self.path, n)
            layers[n] = gdf.reset_index(drop=True) if len(gdf) else empty_layer(n, self.crs)
        models = _tile_models(self.path, read_models_file(self.path), area)
        if area is None:
            b = self.metadata.get("extent")
            area = shapely.box(*b) if b else shapely.Polygon()
        ridge = {n: layers.pop(n) for n in RIDGE_LAYERS if n in layers}
        return Region(layers, self.crs, area, models, ridge_region(ridge, self.crs, area))

    def models(self) -> tuple[TileModel, ...]:
        """Every tile classifier stored in the DB (empty for a vector DB), validated.

        Raises
        ------
        ReferenceDBError
            A stored model that is not JSON, of another format, or inconsistent (the message
            names the DB and the tile).
        """
        return _tile_models(self.path, read_models_file(self.path), None)


def _check_intersections(gdf: pd.DataFrame, path: Path, layer: str) -> None:
    """Refuse an intersections layer (indexed by fid) whose branch attributes the association
    cannot read: ``n_branches`` not a whole number >= 1, ``branch_azimuths_deg`` not a JSON list
    of finite degrees of that length. The message names the DB, the layer, the fid and the
    value. (A layer without those columns is left to :class:`~tan_gis.refdb.query.Region`,
    which names the missing column.)"""
    if not len(gdf) or not {"n_branches", "branch_azimuths_deg"} <= set(gdf.columns):
        return
    n = pd.to_numeric(gdf["n_branches"], errors="coerce").to_numpy(dtype=float)
    az = gdf["branch_azimuths_deg"].to_numpy(dtype=object)
    ok = np.isfinite(n) & (n >= 1) & (n == np.round(n))
    ok &= np.array([isinstance(a, str) for a in az])
    lists: list[Any] = []
    if ok.all():
        try:  # one parse of the whole column (a Python loop of json.loads costs ~2× the read)
            lists = json.loads("[" + ",".join(az) + "]")
        except json.JSONDecodeError:
            lists = []
    if len(lists) == len(az):
        lengths = np.array([len(v) if isinstance(v, list) else -1 for v in lists])
        flat = [x for v in lists if isinstance(v, list) for x in v]
        numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in flat)
        if numbers and (lengths == n).all() and np.isfinite(np.asarray(flat, dtype=float)).all():
            return
    for fid, k, a in zip(gdf.index, gdf["n_branches"], az, strict=True):  # name the first bad row
        where = f"reference DB {path}: layer {layer}, fid {fid}"
        kf = pd.to_numeric(pd.Series([k]), errors="coerce").iloc[0]
        if not (np.isfinite(kf) and kf >= 1 and kf == round(kf)):
            raise ReferenceDBError(f"{where}: n_branches = {k!r}; expected a whole number >= 1")
        try:
            values = json.loads(a) if isinstance(a, str) else None
        except json.JSONDecodeError:
            values = None
        if not (
            isinstance(values, list)
            and len(values) == int(kf)
            and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in values
            )
        ):
            raise ReferenceDBError(
                f"{where}: branch_azimuths_deg = {a!r}; expected a JSON list of {int(kf)} finite "
                "azimuths in degrees (n_branches)"
            )
