"""A region of the reference DB held in memory with spatial indexes (pure; no file access).

:class:`Region` is what registration works against: the DB features around a predicted
position, with a ``scipy.spatial.cKDTree`` over the intersections and a ``shapely.STRtree``
over each line/polygon layer, so a query costs O(log N + k) for N features and k answers.
Load one with :meth:`tan_gis.refdb.io.ReferenceDB.load_region`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import geopandas as gpd
import numpy as np
import shapely
from numpy.typing import NDArray
from pyproj import CRS
from scipy.spatial import cKDTree

from tan_gis._errors import ValidationError
from tan_gis.frames.crs import transformer
from tan_gis.imagery.model import ClassifierModel
from tan_gis.refdb.schema import FEATURE_LAYERS, INTERSECTIONS, RIDGE_LAYERS

__all__ = ["Region", "TileModel", "ridge_region"]


@dataclass(frozen=True, eq=False)
class TileModel:
    """The classifier an imagery-DB tile was extracted with, and the ground it covers.

    Attributes
    ----------
    core : shapely Polygon
        The tile's core, in the region's CRS (metres).
    model : ClassifierModel
        The fitted classifier with the tile's scene context
        (:class:`tan_gis.imagery.model.ClassifierModel`).
    tile, source, epoch : str
        The tile's ``"col,row"``, its mosaic's source label and epoch.
    """

    core: shapely.Geometry
    model: ClassifierModel
    tile: str = ""
    source: str = ""
    epoch: str = ""


@dataclass(frozen=True, eq=False)
class Region:
    """DB layers of an area, indexed in memory.

    Attributes
    ----------
    layers : dict of str to GeoDataFrame
        Every schema layer (possibly empty), in ``crs``.
    crs : pyproj.CRS
        The DB's projected CRS; query coordinates are in it unless ``crs=`` says otherwise.
    area : shapely geometry
        The area that was loaded (in ``crs``). Features are those whose bounding box meets it.
    models : tuple of TileModel
        Classifiers of the imagery-DB tiles whose cores meet ``area`` (empty for a vector DB).
    ridge : Region or None
        The DB's dark-ridge roads of the area (:data:`~tan_gis.refdb.schema.RIDGE_LAYERS`) as a
        region of their own: its ``intersections`` and ``road_centrelines`` are the ridge
        layers, its other layers empty. None when the DB has none (a vector DB, or an imagery
        DB built before them).
    """

    layers: dict[str, gpd.GeoDataFrame]
    crs: CRS
    area: shapely.Geometry
    models: tuple[TileModel, ...] = ()
    ridge: Region | None = None
    _kdtree: cKDTree | None = field(init=False, repr=False)
    _xy: NDArray[np.float64] = field(init=False, repr=False)
    _n_branches: NDArray[np.int64] = field(init=False, repr=False)
    _strtrees: dict[str, shapely.STRtree] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        missing = [n for n in FEATURE_LAYERS if n not in self.layers]
        if missing:
            raise ValidationError(f"Region: layers {missing} missing; expected all of {list(FEATURE_LAYERS)}")
        pts = self.layers[INTERSECTIONS]
        if len(pts) and "n_branches" not in pts.columns:
            raise ValidationError(
                f"Region: the intersections layer has no 'n_branches' column (columns {list(pts.columns)}); "
                "expected the reference DB schema's (rebuild the DB with 'tan db build')"
            )
        xy = (
            shapely.get_coordinates(np.asarray(pts.geometry.array, dtype=object))
            if len(pts)
            else np.empty((0, 2))
        )
        object.__setattr__(self, "_xy", xy)
        object.__setattr__(self, "_kdtree", cKDTree(xy) if len(xy) else None)
        object.__setattr__(
            self,
            "_n_branches",
            pts["n_branches"].to_numpy(dtype=np.int64) if len(pts) else np.empty(0, np.int64),
        )
        trees = {
            n: shapely.STRtree(np.asarray(self.layers[n].geometry.array, dtype=object))
            for n in FEATURE_LAYERS
            if n != INTERSECTIONS
        }
        object.__setattr__(self, "_strtrees", trees)

    @classmethod
    def from_layers(
        cls,
        layers: Mapping[str, gpd.GeoDataFrame],
        area: shapely.Geometry | None = None,
        models: tuple[TileModel, ...] = (),
    ) -> Region:
        """A region over in-memory layers (all in one CRS), e.g. a synthetic DB, with the tile
        classifiers ``models`` (cores in the same CRS). Ridge layers among ``layers``
        (:data:`~tan_gis.refdb.schema.RIDGE_LAYERS`) become the region's :attr:`ridge`."""
        crs = next(iter(layers.values())).crs
        if area is None:
            bounds = np.array([g.total_bounds for g in layers.values() if len(g)])
            area = (
                shapely.box(*bounds[:, :2].min(axis=0), *bounds[:, 2:].max(axis=0))
                if len(bounds)
                else shapely.Polygon()
            )
        base = {n: g for n, g in layers.items() if n not in RIDGE_LAYERS}
        found = {n: g for n, g in layers.items() if n in RIDGE_LAYERS}
        crs = CRS.from_user_input(crs)
        return cls(base, crs, area, tuple(models), ridge_region(found, crs, area))

    def model_for(self, footprint: shapely.Geometry) -> TileModel | None:
        """The tile classifier whose core covers most of ``footprint`` (region CRS), None when
        the region has no models or none meets it (first in order on a tie)."""
        if not self.models or footprint is None or footprint.is_empty:
            return None
        cores = np.asarray([t.core for t in self.models], dtype=object)
        overlap = shapely.area(shapely.intersection(cores, footprint))
        best = int(np.argmax(overlap))
        return self.models[best] if overlap[best] > 0 else None

    def __len__(self) -> int:
        return sum(len(g) for g in self.layers.values())

    def _to_db(self, x: Any, y: Any, crs: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if crs is None:
            return x, y
        tx, ty = transformer(crs, self.crs).transform(x, y)
        return np.asarray(tx, dtype=float), np.asarray(ty, dtype=float)

    def intersections_near(
        self,
        x: float,
        y: float,
        radius_m: float,
        *,
        n_branches: int | None = None,
        crs: Any = None,
    ) -> gpd.GeoDataFrame:
        """Intersections within ``radius_m`` of a position, nearest first.

        Parameters
        ----------
        x, y : float
            Position in ``crs`` (default: the region's CRS, metres). With ``crs="EPSG:4326"``
            give ``x`` = longitude and ``y`` = latitude (always_xy).
        radius_m : float
            Search radius, metres (> 0).
        n_branches : int, optional
            Keep only intersections with this many branches (the descriptor query).
        crs : CRS-like, optional
            CRS of ``x, y``.

        Returns
        -------
        GeoDataFrame
            The matching rows of the ``intersections`` layer plus ``distance_m``, nearest first.

        Examples
        --------
        >>> import geopandas as gpd
        >>> from shapely import Point
        >>> from tan_gis.refdb.topology import empty_layer
        >>> from tan_gis.refdb.schema import FEATURE_LAYERS
        >>> layers = {n: empty_layer(n, 32633) for n in FEATURE_LAYERS}
        >>> layers["intersections"] = gpd.GeoDataFrame({"n_branches": [3, 4]},
        ...     geometry=[Point(0, 0), Point(30, 0)], crs=32633)
        >>> r = Region.from_layers(layers)
        >>> r.intersections_near(1, 0, 50).distance_m.round(1).tolist()
        [1.0, 29.0]
        >>> len(r.intersections_near(1, 0, 50, n_branches=4))
        1
        >>> len(r.intersections_near(1, 0, 0.5))
        0
        """
        if not (np.isfinite(radius_m) and radius_m > 0):
            raise ValidationError(f"radius_m must be a finite number > 0, got {radius_m}")
        pts = self.layers[INTERSECTIONS]
        if self._kdtree is None:
            return pts.assign(distance_m=np.empty(0))
        qx, qy = self._to_db(x, y, crs)
        idx = np.asarray(self._kdtree.query_ball_point([float(qx), float(qy)], radius_m), dtype=np.int64)
        if n_branches is not None and len(idx):
            idx = idx[self._n_branches[idx] == int(n_branches)]
        d = np.hypot(self._xy[idx, 0] - qx, self._xy[idx, 1] - qy)
        order = np.argsort(d, kind="stable")
        return pts.iloc[idx[order]].assign(distance_m=d[order])

    def nearest_intersections(self, x: float, y: float, k: int = 1, *, crs: Any = None) -> gpd.GeoDataFrame:
        """The ``k`` intersections nearest to a position (``distance_m`` added), nearest first."""
        pts = self.layers[INTERSECTIONS]
        if self._kdtree is None or k < 1:
            return pts.iloc[:0].assign(distance_m=np.empty(0))
        qx, qy = self._to_db(x, y, crs)
        d, i = self._kdtree.query([float(qx), float(qy)], k=min(int(k), len(pts)))
        d, i = np.atleast_1d(d), np.atleast_1d(i)
        return pts.iloc[i].assign(distance_m=d)

    def features_in(
        self, layer: str, bbox: tuple[float, float, float, float], *, crs: Any = None
    ) -> gpd.GeoDataFrame:
        """Features of ``layer`` that intersect a box ``(xmin, ymin, xmax, ymax)``.

        The box is in ``crs`` (default the region's); a box in another CRS is transformed
        with densified edges.
        """
        if layer not in FEATURE_LAYERS:
            raise ValidationError(
                f"layer {layer!r} is not a reference DB layer; expected one of {list(FEATURE_LAYERS)}"
            )
        box = shapely.box(*bbox)
        if crs is not None:
            box = shapely.box(*transformer(crs, self.crs).transform_bounds(*bbox, densify_pts=21))
        gdf = self.layers[layer]
        if layer == INTERSECTIONS:
            if self._kdtree is None:
                return gdf
            xmin, ymin, xmax, ymax = box.bounds
            inside = (
                (self._xy[:, 0] >= xmin)
                & (self._xy[:, 0] <= xmax)
                & (self._xy[:, 1] >= ymin)
                & (self._xy[:, 1] <= ymax)
            )
            return gdf.iloc[np.flatnonzero(inside)]
        idx = self._strtrees[layer].query(box, predicate="intersects")
        return gdf.iloc[np.sort(idx)]

    def lines_in(
        self, bbox: tuple[float, float, float, float], *, layer: str = "road_centrelines", crs: Any = None
    ) -> gpd.GeoDataFrame:
        """Lines of ``layer`` (default the road centrelines) intersecting a box; see :meth:`features_in`."""
        return self.features_in(layer, bbox, crs=crs)

    def branch_azimuths(self, rows: gpd.GeoDataFrame) -> list[list[float]]:
        """The JSON ``branch_azimuths_deg`` of intersection rows as lists of floats (degrees, true North)."""
        return [json.loads(s) for s in rows["branch_azimuths_deg"]]


def ridge_region(ridge: Mapping[str, gpd.GeoDataFrame], crs: CRS, area: shapely.Geometry) -> Region | None:
    """The :attr:`Region.ridge` of the ridge layers ``ridge`` (names of
    :data:`~tan_gis.refdb.schema.RIDGE_LAYERS`, in ``crs``): a region whose ``intersections``
    and ``road_centrelines`` are them, its other layers empty; None without ridge layers."""
    from tan_gis.refdb.topology import empty_layer

    if not ridge:
        return None
    layers = {n: empty_layer(n, crs) for n in FEATURE_LAYERS}
    for name, base in RIDGE_LAYERS.items():
        if name in ridge:
            layers[base] = ridge[name]
    return Region(layers, crs, area)
