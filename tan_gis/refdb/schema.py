"""The reference DB schema: layer names, columns, geometry types and the schema version.

Every module that reads or writes a reference DB takes its names from here, so a rename is one
edit. Layer names and column meanings are those of the image chain
(:data:`tan_gis.features.extract.LAYERS`), so features extracted from a frame and features read
from the DB compare column by column. The one difference is documented on
:data:`AZIMUTH_REFERENCE`: DB azimuths are from *true* North.
"""

from __future__ import annotations

from dataclasses import dataclass

from tan_gis.features.extract import LAYERS as _IMAGE_LAYERS

__all__ = [
    "AZIMUTH_REFERENCE",
    "BUILDINGS",
    "CLASSIFIER_MODELS",
    "CLASSIFIER_MODEL_COLUMNS",
    "COLUMNS",
    "COMMON_COLUMNS",
    "FEATURE_LAYERS",
    "GEOMETRY_TYPES",
    "INTERSECTIONS",
    "METADATA",
    "METADATA_KEYS",
    "NO_INTERSECTION",
    "OPTIONAL_LAYERS",
    "PARCELS",
    "RIDGE_CENTRELINES",
    "RIDGE_INTERSECTIONS",
    "RIDGE_LAYERS",
    "ROAD_CENTRELINES",
    "SCHEMA_VERSION",
    "SHORELINES",
    "VEGETATION_EDGES",
    "WATER_BODIES",
    "LayerSpec",
]

#: Version of the layout below. A DB written with another version is refused on open. Bump it
#: when a layer or column is added, renamed or changes meaning.
SCHEMA_VERSION: int = 1

INTERSECTIONS = "intersections"
ROAD_CENTRELINES = "road_centrelines"
WATER_BODIES = "water_bodies"
SHORELINES = "shorelines"
VEGETATION_EDGES = "vegetation_edges"
#: The non-spatial table of ``key`` / ``value`` rows, every value JSON text.
METADATA = "metadata"

#: The non-spatial table of the imagery builder's fitted classifiers, one row per tile (see
#: :data:`CLASSIFIER_MODEL_COLUMNS`). Optional: a DB built from vectors only has none, and a DB
#: without it is read as one without models (so :data:`SCHEMA_VERSION` stays 1).
CLASSIFIER_MODELS = "classifier_models"

#: Columns of :data:`CLASSIFIER_MODELS`: ``tile`` (the tile's ``"col,row"`` in its mosaic's
#: grid), ``source`` (as the features' ``source``, e.g. ``imagery:ortho.tif``), ``epoch``,
#: ``core_wkt`` (the tile's core as a WKT polygon in the DB CRS: the ground the model was
#: extracted for) and ``model`` (JSON text of
#: :meth:`tan_gis.imagery.model.ClassifierModel.to_json`: feature names, standardisation,
#: FCM centres, fuzzifier, cluster → class table, scene context).
CLASSIFIER_MODEL_COLUMNS: tuple[str, ...] = ("tile", "source", "epoch", "core_wkt", "model")

#: The spatial layers, in the image chain's order.
FEATURE_LAYERS: tuple[str, ...] = (
    INTERSECTIONS,
    ROAD_CENTRELINES,
    WATER_BODIES,
    SHORELINES,
    VEGETATION_EDGES,
)
assert FEATURE_LAYERS == tuple(_IMAGE_LAYERS), "refdb layer names must be the image chain's"

#: Optional layers of an imagery DB: the roads as the imagery's tone alone gives them — dark
#: bars of road width (:func:`tan_gis.imagery.ridge_mask.ridge_road_classification`), extracted
#: by the same chain as the features above — what a frame's dark-ridge fallback is matched
#: against (:func:`tan_gis.matching.register.register_frame`), since the colour classes of the
#: imagery may miss the very roads the tone shows (SpaceNet Vegas: dark asphalt in no road
#: cluster). Absent from a vector DB and from DBs built before them; a DB without them is read
#: as one without (so :data:`SCHEMA_VERSION` stays 1). Each maps to the feature layer whose
#: columns and meaning it shares.
RIDGE_INTERSECTIONS = "ridge_intersections"
RIDGE_CENTRELINES = "ridge_centrelines"
RIDGE_LAYERS: dict[str, str] = {RIDGE_INTERSECTIONS: INTERSECTIONS, RIDGE_CENTRELINES: ROAD_CENTRELINES}

#: Optional layer of a vector DB: building footprints (Polygon; ``height_m``, NaN where the
#: source does not say), from OSM ``building=*`` or any polygon file. They do not repeat from
#: block to block as a town's street grid does, so the registration takes them into the frame
#: to break a grid ambiguity (:mod:`tan_gis.matching.edges`). Absent from imagery DBs and from
#: DBs built before it; a DB without it is read as one without (so :data:`SCHEMA_VERSION`
#: stays 1).
BUILDINGS = "buildings"

#: Optional layer of a vector DB: land parcels (Polygon), the fields of a land-parcel register
#: (the EU's LPIS, a cadastre) or any polygon file of field boundaries. Where a frame's DB
#: lines all run one way (a road beside a river), the registration scans their outlines along
#: the lines to place the frame along them (:mod:`tan_gis.matching.register`, the outline
#: resolver). Absent from imagery DBs and from DBs built before it (:data:`SCHEMA_VERSION`
#: stays 1).
PARCELS = "parcels"

#: Every optional spatial layer, in the order they are written and listed.
OPTIONAL_LAYERS: tuple[str, ...] = (*RIDGE_LAYERS, BUILDINGS, PARCELS)

#: ``start_intersection`` / ``end_intersection`` of a centreline that ends elsewhere (dead end,
#: edge of the data).
NO_INTERSECTION: int = -1

#: Branch azimuths in the DB are degrees clockwise from *true* North at the intersection,
#: whatever the DB's projected CRS (the image chain gives grid azimuths of its CRS; the builders
#: correct them by the local grid convergence, see :func:`tan_gis.refdb.topology.grid_north_offset_deg`).
AZIMUTH_REFERENCE: str = "true_north"

#: Columns every feature layer has: where a feature came from and how much it is trusted.
#: ``class`` is ``road`` / ``water`` / ``vegetation``; ``source`` a short label of the input
#: (e.g. ``osm:Helsinki.osm.pbf``), ``epoch`` free text (a year, a survey id), ``confidence``
#: in [0, 1].
COMMON_COLUMNS: tuple[str, ...] = ("class", "source", "epoch", "confidence")


@dataclass(frozen=True)
class LayerSpec:
    """One layer of the schema: geometry type and columns (besides the geometry) with dtypes."""

    name: str
    geometry_type: str
    columns: tuple[tuple[str, str], ...]

    @property
    def column_names(self) -> tuple[str, ...]:
        return tuple(c for c, _ in self.columns)


_COMMON = (("class", "str"), ("source", "str"), ("epoch", "str"), ("confidence", "float64"))

#: The layers: geometry type and columns. Units: metres, square metres, 1/m, degrees.
#:
#: - ``intersections`` (Point): ``intersection_id`` (unique in the DB), ``n_branches``,
#:   ``branch_azimuths_deg`` (JSON list, sorted, true North, clockwise),
#:   ``branch_angles_deg`` (JSON list: angle from each sorted azimuth to the next),
#:   ``sigma_m`` (1-sigma position uncertainty).
#: - ``road_centrelines`` (LineString, the fitted spline sampled every ~1 m):
#:   ``centreline_id``, ``start_intersection`` / ``end_intersection`` (an ``intersection_id``
#:   or :data:`NO_INTERSECTION`), ``length_m``, ``curvature_mean`` / ``curvature_max``
#:   (|curvature|, 1/m), ``spline_nodes`` (JSON list of [x, y] nodes placed by curvature, as
#:   :func:`tan_gis.features.roads.centreline_spline` places them), ``road_class`` (OSM-derived
#:   class where known, else empty).
#: - ``water_bodies`` (Polygon): ``area_m2``, ``perimeter_m``, ``compactness`` (4πA/P²).
#: - ``shorelines``, ``vegetation_edges`` (LineString): ``length_m``.
COLUMNS: dict[str, LayerSpec] = {
    INTERSECTIONS: LayerSpec(
        INTERSECTIONS,
        "Point",
        (
            ("intersection_id", "int64"),
            ("n_branches", "int64"),
            ("branch_azimuths_deg", "str"),
            ("branch_angles_deg", "str"),
            ("sigma_m", "float64"),
            *_COMMON,
        ),
    ),
    ROAD_CENTRELINES: LayerSpec(
        ROAD_CENTRELINES,
        "LineString",
        (
            ("centreline_id", "int64"),
            ("start_intersection", "int64"),
            ("end_intersection", "int64"),
            ("length_m", "float64"),
            ("curvature_mean", "float64"),
            ("curvature_max", "float64"),
            ("spline_nodes", "str"),
            ("road_class", "str"),
            *_COMMON,
        ),
    ),
    WATER_BODIES: LayerSpec(
        WATER_BODIES,
        "Polygon",
        (("area_m2", "float64"), ("perimeter_m", "float64"), ("compactness", "float64"), *_COMMON),
    ),
    SHORELINES: LayerSpec(SHORELINES, "LineString", (("length_m", "float64"), *_COMMON)),
    VEGETATION_EDGES: LayerSpec(VEGETATION_EDGES, "LineString", (("length_m", "float64"), *_COMMON)),
}
COLUMNS.update(
    {r: LayerSpec(r, COLUMNS[base].geometry_type, COLUMNS[base].columns) for r, base in RIDGE_LAYERS.items()}
)
COLUMNS[BUILDINGS] = LayerSpec(BUILDINGS, "Polygon", (("height_m", "float64"), *_COMMON))
COLUMNS[PARCELS] = LayerSpec(PARCELS, "Polygon", _COMMON)

#: Geometry type of each spatial layer.
GEOMETRY_TYPES: dict[str, str] = {name: spec.geometry_type for name, spec in COLUMNS.items()}

#: Keys of the metadata table. ``sources`` is a list of ``{"kind", "path", "name", "sha256",
#: "size_bytes", "epoch"}``; ``build_parameters`` a dict; ``extent`` ``[xmin, ymin, xmax, ymax]``
#: in the DB CRS and ``extent_wgs84`` ``[west, south, east, north]`` degrees; ``crs`` the WKT
#: and ``crs_name`` its name; ``built_utc`` ISO 8601.
METADATA_KEYS: tuple[str, ...] = (
    "schema_version",
    "crs",
    "crs_name",
    "azimuth_reference",
    "sources",
    "build_parameters",
    "tool_version",
    "built_utc",
    "extent",
    "extent_wgs84",
    "counts",
)
