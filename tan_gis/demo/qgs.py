"""A QGIS project file (``.qgs``) over the demo's outputs, written without QGIS.

The core library must not import QGIS, so the project is plain XML (:mod:`xml.etree`) in the
format QGIS 3.22 writes and reads: ``<projectCrs>``, a ``<layer-tree-group>`` with one group per
stage, ``<projectlayers>`` with one ``<maplayer>`` per layer, ``<ProjectViewSettings>`` (the
default view extent), and ``Paths/Absolute = false`` so that data sources are relative to the
project file (``./reference_vectors.gpkg|layername=intersections``) and the folder can be moved.

Styles are the QML files of ``tan_gis/styles`` (the one copy; the QGIS plugin zip carries them too):
QGIS reads a vector layer's symbology (``renderer-v2``, ``labeling``, blend mode, ...) from the
children of its ``<maplayer>`` element, which are the same elements as the children of a QML's
``<qgis>`` root, so each QML's children are embedded as they are. Rasters get a
``multibandcolor`` (RGB orthophotos) or a stretched ``singlebandgray`` renderer.

Hand-written because no maintained Python library writes QGIS projects without QGIS itself
(PyQGIS is not importable from the venv, by design).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

from tan_gis._atomic import atomic_write_text
from tan_gis._errors import CRSError, FileFormatError, ValidationError

__all__ = [
    "QGIS_VERSION",
    "STYLE_NAMES",
    "LayerSpec",
    "demo_layers",
    "style_path",
    "write_demo_project",
    "write_qgs_project",
]

log = logging.getLogger(__name__)

#: The QGIS version the project declares (the oldest we test with: Debian's 3.22 LTR).
QGIS_VERSION = "3.22.16-Białowieża"

_STYLES = "tan_gis.styles"

#: Names of the shipped QML styles (``<name>.qml`` in ``tan_gis/styles``).
STYLE_NAMES: tuple[str, ...] = tuple(
    sorted(p.name[:-4] for p in resources.files(_STYLES).iterdir() if p.name.endswith(".qml"))
)

_GEOMETRY = {  # OGR geometry type name -> (QGIS maplayer "geometry", QGIS wkbType name)
    "Point": ("Point", "Point"),
    "MultiPoint": ("Point", "MultiPoint"),
    "LineString": ("Line", "LineString"),
    "MultiLineString": ("Line", "MultiLineString"),
    "Polygon": ("Polygon", "Polygon"),
    "MultiPolygon": ("Polygon", "MultiPolygon"),
}
_GEOMETRY.update({f"{k} Z": (g, f"{w}Z") for k, (g, w) in list(_GEOMETRY.items())})  # OGR "Point Z"


@dataclass(frozen=True)
class LayerSpec:
    """One layer of a QGIS project.

    Parameters
    ----------
    source : str
        Data file relative to the project file, with ``/`` separators
        (``"reference_vectors.gpkg"``, ``"world/ortho_epoch2.tif"``).
    name : str
        Name shown in the layer tree.
    group : str
        Layer-tree group; ``/`` nests (``"Reference DB/vector DB"``).
    kind : {"vector", "raster"}
    crs : str or int
        CRS of the data: EPSG code, ``"EPSG:32754"`` or WKT.
    layer : str, optional
        Layer name inside a GeoPackage (vector layers).
    geometry : str, optional
        OGR geometry type of a vector layer: Point, LineString, Polygon, their Multi variants,
        each optionally with `` Z`` (as :func:`pyogrio.read_info` names them).
    style : str, optional
        Name of a shipped QML style (one of :data:`STYLE_NAMES`) for a vector layer.
    bands : int
        Number of bands of a raster: 3 or more are drawn as RGB (bands 1, 2, 3; band 4 of four
        as alpha).
    value_range : (float, float), optional
        Stretch of a single-band raster (data units, e.g. metres of a DEM).
    visible : bool
        Whether the layer is checked (drawn) when the project opens.
    """

    source: str
    name: str
    group: str
    kind: Literal["vector", "raster"]
    crs: str | int
    layer: str | None = None
    geometry: str | None = None
    style: str | None = None
    bands: int = 1
    value_range: tuple[float, float] | None = None
    visible: bool = True

    def __post_init__(self) -> None:
        if self.kind not in ("vector", "raster"):
            raise ValidationError(
                f"LayerSpec {self.name!r}: kind={self.kind!r}, expected 'vector' or 'raster'"
            )
        if Path(self.source).is_absolute() or "\\" in self.source:
            raise ValidationError(
                f"LayerSpec {self.name!r}: source={self.source!r}, expected a path relative to the "
                "project file with '/' separators"
            )
        if self.kind == "vector" and self.geometry not in _GEOMETRY:
            raise ValidationError(
                f"LayerSpec {self.name!r}: geometry={self.geometry!r}, expected one of {sorted(_GEOMETRY)}"
            )
        if self.style is not None and self.style not in STYLE_NAMES:
            raise ValidationError(
                f"LayerSpec {self.name!r}: style={self.style!r}, expected one of {list(STYLE_NAMES)}"
            )

    @property
    def datasource(self) -> str:
        """The relative QGIS data source (``./file.gpkg|layername=name`` or ``./file.tif``).

        >>> LayerSpec("refdb.gpkg", "nodes", "DB", "vector", 32754, layer="intersections",
        ...           geometry="Point").datasource
        './refdb.gpkg|layername=intersections'
        >>> LayerSpec("world/ortho.tif", "ortho", "Map", "raster", "EPSG:32754").datasource
        './world/ortho.tif'
        """
        src = self.source.removeprefix("./")
        path = src if src.startswith("../") else f"./{src}"
        return f"{path}|layername={self.layer}" if self.layer else path


def style_path(name: str) -> Path:
    """Path of a shipped QML style, e.g. ``style_path("intersections")``.

    Raises
    ------
    ValidationError
        When there is no style of that name.
    """
    if name not in STYLE_NAMES:
        raise ValidationError(f"style {name!r} is not shipped; expected one of {list(STYLE_NAMES)}")
    return Path(str(resources.files(_STYLES) / f"{name}.qml"))


def _spatialrefsys(parent: ET.Element, crs: str | int) -> None:
    from pyproj import CRS
    from pyproj.exceptions import CRSError as ProjCRSError

    try:
        c = CRS.from_user_input(crs)
    except ProjCRSError as e:
        raise CRSError(
            f"CRS {str(crs)[:80]!r} is not understood by PROJ ({e}); expected an EPSG code or WKT"
        ) from e
    auth = c.to_authority()
    srs = ET.SubElement(parent, "spatialrefsys", nativeFormat="Wkt")
    # QGIS prefers <wkt> (lossless) when no internal srsid is given; authid is for display.
    ET.SubElement(srs, "wkt").text = c.to_wkt()
    ET.SubElement(srs, "srsid").text = "0"
    ET.SubElement(srs, "srid").text = auth[1] if auth else "0"
    ET.SubElement(srs, "authid").text = f"{auth[0]}:{auth[1]}" if auth else ""
    ET.SubElement(srs, "description").text = c.name
    ET.SubElement(srs, "projectionacronym").text = ""
    ET.SubElement(srs, "ellipsoidacronym").text = ""
    ET.SubElement(srs, "geographicflag").text = "true" if c.is_geographic else "false"


def _embed_qml(maplayer: ET.Element, name: str) -> None:
    path = style_path(name)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise FileFormatError(f"style {path} is not valid XML ({e})") from e
    if root.tag != "qgis" or root.find("renderer-v2") is None:
        raise FileFormatError(f"style {path}: expected a QGIS vector QML with a <renderer-v2> element")
    for key, value in root.attrib.items():  # scale visibility, simplification, labelsEnabled, ...
        if key not in ("version", "styleCategories"):
            maplayer.set(key, value)
    maplayer.extend(list(root))


def _raster_pipe(maplayer: ET.Element, spec: LayerSpec) -> None:
    pipe = ET.SubElement(maplayer, "pipe")
    if spec.bands >= 3:
        alpha = "4" if spec.bands == 4 else "-1"  # RGBA: the 4th band is transparency
        r = ET.SubElement(pipe, "rasterrenderer", type="multibandcolor", opacity="1", alphaBand=alpha,
                          redBand="1", greenBand="2", blueBand="3", nodataColor="")  # fmt: skip
        ET.SubElement(r, "rasterTransparency")
        for colour in ("red", "green", "blue"):  # 8-bit orthophotos: drawn as they are
            ce = ET.SubElement(r, f"{colour}ContrastEnhancement")
            ET.SubElement(ce, "minValue").text = "0"
            ET.SubElement(ce, "maxValue").text = "255"
            ET.SubElement(ce, "algorithm").text = "NoEnhancement"
    else:
        lo, hi = spec.value_range if spec.value_range is not None else (0.0, 255.0)
        r = ET.SubElement(pipe, "rasterrenderer", type="singlebandgray", opacity="1", alphaBand="-1",
                          grayBand="1", gradient="BlackToWhite", nodataColor="")  # fmt: skip
        ET.SubElement(r, "rasterTransparency")
        ce = ET.SubElement(r, "contrastEnhancement")
        ET.SubElement(ce, "minValue").text = repr(float(lo))
        ET.SubElement(ce, "maxValue").text = repr(float(hi))
        ET.SubElement(ce, "algorithm").text = "StretchToMinimumMaximum"
    ET.SubElement(pipe, "brightnesscontrast", brightness="0", contrast="0", gamma="1")
    ET.SubElement(pipe, "huesaturation", saturation="0", grayscaleMode="0", colorizeOn="0",
                  colorizeRed="255", colorizeGreen="128", colorizeBlue="128", colorizeStrength="100")  # fmt: skip
    ET.SubElement(pipe, "rasterresampler", maxOversampling="2")
    ET.SubElement(maplayer, "blendMode").text = "0"


def _maplayer(parent: ET.Element, spec: LayerSpec, layer_id: str) -> None:
    if spec.kind == "vector":
        assert spec.geometry is not None  # checked in LayerSpec
        geometry, wkb = _GEOMETRY[spec.geometry]
        ml = ET.SubElement(parent, "maplayer", type="vector", geometry=geometry, wkbType=wkb)
    else:
        ml = ET.SubElement(parent, "maplayer", type="raster")
    ET.SubElement(ml, "id").text = layer_id
    ET.SubElement(ml, "datasource").text = spec.datasource
    ET.SubElement(ml, "layername").text = spec.name
    _spatialrefsys(ET.SubElement(ml, "srs"), spec.crs)
    if spec.kind == "vector":
        ET.SubElement(ml, "provider", encoding="UTF-8").text = "ogr"
        if spec.style is not None:
            _embed_qml(ml, spec.style)
    else:
        ET.SubElement(ml, "provider").text = "gdal"
        _raster_pipe(ml, spec)


def _tree_group(root: ET.Element, path: str, cache: dict[str, ET.Element]) -> ET.Element:
    node, key = root, ""
    for part in path.split("/"):
        key = f"{key}/{part}"
        if key not in cache:
            cache[key] = ET.SubElement(
                node, "layer-tree-group", name=part, checked="Qt::Checked", expanded="1"
            )
            ET.SubElement(cache[key], "customproperties")
        node = cache[key]
    return node


def write_qgs_project(
    path: str | Path,
    layers: list[LayerSpec],
    *,
    crs_wkt_or_epsg: str | int,
    extent: tuple[float, float, float, float],
    title: str,
) -> Path:
    """Write a QGIS 3.22 project (``.qgs``) over existing data files, atomically.

    Parameters
    ----------
    path : path
        The ``.qgs`` file; data sources are relative to its folder.
    layers : list of LayerSpec
        Layers, top of the layer tree (drawn last) first. Groups appear in order of first use.
    crs_wkt_or_epsg : str or int
        Project CRS: EPSG code, ``"EPSG:32754"`` or WKT.
    extent : (xmin, ymin, xmax, ymax) float
        Default view extent in the project CRS (metres for a projected CRS).
    title : str
        Project title.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValidationError
        No layers, a bad extent, or two layers with the same group and name.
    CRSError
        A CRS PROJ does not understand.
    """
    path = Path(path)
    if path.suffix.lower() != ".qgs":
        raise ValidationError(f"QGIS project path {str(path)!r}: expected a '.qgs' file")
    if not layers:
        raise ValidationError(f"QGIS project {path}: layers is empty, expected at least one LayerSpec")
    xmin, ymin, xmax, ymax = (float(v) for v in extent)
    if not (xmin < xmax and ymin < ymax):
        raise ValidationError(
            f"QGIS project {path}: extent={extent!r}, expected (xmin, ymin, xmax, ymax) with min < max"
        )
    seen = [(s.group, s.name) for s in layers]
    if len(set(seen)) != len(seen):
        raise ValidationError(f"QGIS project {path}: duplicate (group, name) among layers: {seen}")

    root = ET.Element("qgis", projectname=title, version=QGIS_VERSION)
    ET.SubElement(root, "homePath", path="")
    ET.SubElement(root, "title").text = title
    _spatialrefsys(ET.SubElement(root, "projectCrs"), crs_wkt_or_epsg)

    ids = [
        f"{''.join(c if c.isalnum() else '_' for c in f'{s.group}_{s.name}')}_{i:02d}"
        for i, s in enumerate(layers)
    ]
    tree = ET.SubElement(root, "layer-tree-group")
    ET.SubElement(tree, "customproperties")
    groups: dict[str, ET.Element] = {}
    for spec, layer_id in zip(layers, ids, strict=True):
        node = _tree_group(tree, spec.group, groups)
        ET.SubElement(node, "layer-tree-layer", id=layer_id, name=spec.name, source=spec.datasource,
                      providerKey="ogr" if spec.kind == "vector" else "gdal",
                      checked="Qt::Checked" if spec.visible else "Qt::Unchecked", expanded="0")  # fmt: skip

    canvas = ET.SubElement(root, "mapcanvas", name="theMapCanvas", annotationsVisible="1")
    ET.SubElement(canvas, "units").text = "degrees" if _is_geographic(crs_wkt_or_epsg) else "meters"
    ext = ET.SubElement(canvas, "extent")
    for key, value in zip(("xmin", "ymin", "xmax", "ymax"), (xmin, ymin, xmax, ymax), strict=True):
        ET.SubElement(ext, key).text = repr(value)
    ET.SubElement(canvas, "rotation").text = "0"
    _spatialrefsys(ET.SubElement(canvas, "destinationsrs"), crs_wkt_or_epsg)

    project_layers = ET.SubElement(root, "projectlayers")
    for spec, layer_id in zip(layers, ids, strict=True):
        _maplayer(project_layers, spec, layer_id)

    props = ET.SubElement(root, "properties")
    paths = ET.SubElement(ET.SubElement(props, "Paths"), "Absolute", type="bool")
    paths.text = "false"
    # QGIS reads <projectCrs> only when SpatialRefSys/ProjectionsEnabled is set (a 2.x leftover).
    srs_props = ET.SubElement(props, "SpatialRefSys")
    ET.SubElement(srs_props, "ProjectionsEnabled", type="int").text = "1"
    view = ET.SubElement(root, "ProjectViewSettings", UseProjectScales="0", rotation="0")
    ET.SubElement(view, "Scales")
    dve = ET.SubElement(
        view, "DefaultViewExtent", xmin=repr(xmin), ymin=repr(ymin), xmax=repr(xmax), ymax=repr(ymax)
    )
    _spatialrefsys(dve, crs_wkt_or_epsg)

    ET.indent(root, space=" ")
    text = "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(
        root, encoding="unicode"
    )
    atomic_write_text(path, text + "\n")
    log.info("wrote QGIS project %s (%d layers)", path, len(layers))
    return path


def _is_geographic(crs: str | int) -> bool:
    from pyproj import CRS

    return bool(CRS.from_user_input(crs).is_geographic)


# ---- the demo's layers -------------------------------------------------------------------------
_DB_LAYERS = ("intersections", "road_centrelines", "water_bodies", "shorelines", "vegetation_edges")

#: (file, layer, name in the tree, group, style, visible); rasters have layer None.
_DEMO: tuple[tuple[str, str | None, str, str, str | None, bool], ...] = (
    ("wami/movers.gpkg", "tracks", "tracks (geo-corrected)", "WAMI", "tracks", True),
    ("wami/movers.gpkg", "movers", "movers (geo-corrected)", "WAMI", "movers", True),
    ("wami/movers_uncorrected.gpkg", "tracks", "tracks (uncorrected)", "WAMI", "tracks", False),
    ("wami/movers_uncorrected.gpkg", "movers", "movers (uncorrected)", "WAMI", "movers", False),
    ("trajectory.gpkg", "fixes", "EKF fixes", "Navigation", "fixes", True),
    ("trajectory.gpkg", "trajectory", "trajectory (EKF)", "Navigation", "trajectory", True),
    ("trajectory.gpkg", "trajectory_line", "trajectory line (EKF)", "Navigation", "trajectory_line", True),
    ("trajectory_ins_only.gpkg", "trajectory", "trajectory (INS only)", "Navigation", "trajectory", False),
    ("trajectory_ins_only.gpkg", "trajectory_line", "trajectory line (INS only)", "Navigation", "trajectory_line", False),
    ("fixes_vector_db.gpkg", "fixes", "registration fixes (vector DB)", "Registration", "registration_fixes", True),
    ("fixes_imagery_db.gpkg", "fixes", "registration fixes (imagery DB)", "Registration", "registration_fixes", False),
    ("footprints.gpkg", "footprints", "camera footprints", "Registration", "footprints", False),
    *(("reference_vectors.gpkg", n, n, "Reference DB/from vectors (OSM-like)", n, True) for n in _DB_LAYERS),
    # the vector DB's building footprints (refdb.schema.BUILDINGS), the registration's tie-break
    ("reference_vectors.gpkg", "buildings", "buildings", "Reference DB/from vectors (OSM-like)", "buildings", False),
    *(("reference_imagery.gpkg", n, n, "Reference DB/from imagery", n, False) for n in _DB_LAYERS),
    # the imagery DB's dark-ridge roads (refdb.schema.RIDGE_LAYERS), styled as the layers they mirror
    ("reference_imagery.gpkg", "ridge_intersections", "ridge_intersections (tone only)", "Reference DB/from imagery", "intersections", False),
    ("reference_imagery.gpkg", "ridge_centrelines", "ridge_centrelines (tone only)", "Reference DB/from imagery", "road_centrelines", False),
    *(("features.gpkg", n, n, "Reference DB/extracted features (epoch-1 ortho)", n, False) for n in _DB_LAYERS),
    ("world/vectors.gpkg", "roads", "roads", "Map", "roads", False),
    ("world/vectors.gpkg", "buildings", "buildings", "Map", "buildings", False),
    ("world/vectors.gpkg", "water", "water", "Map", "water", False),
    ("world/vectors.gpkg", "forest", "forest", "Map", "forest", False),
    ("world/ortho_epoch2.tif", None, "orthophoto epoch 2 (autumn)", "Map", None, True),
    ("world/ortho_epoch1.tif", None, "orthophoto epoch 1 (summer)", "Map", None, False),
    ("terrain.tif", None, "terrain (fractal DEM)", "Map", None, False),
)  # fmt: skip


def demo_layers(out_dir: str | Path) -> list[LayerSpec]:
    """The layers of ``tan demo``'s outputs in ``out_dir`` that exist and have features.

    Missing files and empty layers (e.g. the INS-only run's fixes) are left out, with a log line.

    Parameters
    ----------
    out_dir : path
        The demo output folder.

    Returns
    -------
    list of LayerSpec
        Top of the layer tree first: WAMI, Navigation, Registration, Reference DB, Map.
    """
    import pyogrio
    import rasterio
    from pyogrio.errors import DataLayerError, DataSourceError

    out = Path(out_dir)
    specs: list[LayerSpec] = []
    for file, layer, name, group, style, visible in _DEMO:
        path = out / file
        if not path.exists():
            log.info("QGIS project: %s not found, left out", path)
            continue
        if layer is None:
            with rasterio.open(path) as ds:
                value_range = None
                if ds.count < 3:
                    stats = ds.stats(approx=True)[0]
                    value_range = (float(stats.min), float(stats.max))
                crs = ds.crs.to_wkt() if ds.crs is not None else None
                bands = ds.count
            if crs is None:
                log.info("QGIS project: %s has no CRS, left out", path)
                continue
            specs.append(LayerSpec(file, name, group, "raster", crs, bands=bands, value_range=value_range,
                                   visible=visible))  # fmt: skip
            continue
        try:
            info = pyogrio.read_info(path, layer=layer)
        except (DataLayerError, DataSourceError) as e:
            log.info("QGIS project: %s|%s not readable (%s), left out", path, layer, e)
            continue
        geometry = info["geometry_type"]
        if not info["features"] or geometry not in _GEOMETRY or not info["crs"]:
            log.info("QGIS project: %s|%s is empty or has no geometry type/CRS, left out", path, layer)
            continue
        specs.append(LayerSpec(file, name, group, "vector", info["crs"], layer=layer, geometry=geometry,
                               style=style, visible=visible))  # fmt: skip
    return specs


def write_demo_project(out_dir: str | Path, *, title: str = "tan_gis demo") -> Path:
    """Write ``out_dir/tan_demo.qgs`` over the demo outputs found in ``out_dir``.

    The project CRS and the default view are those of the epoch-2 orthophoto (the world's UTM
    zone, its full extent); without it, of the first layer found.

    Parameters
    ----------
    out_dir : path
        The demo output folder (``tan demo --out``).
    title : str
        Project title.

    Returns
    -------
    Path
        ``out_dir/tan_demo.qgs``.

    Raises
    ------
    ValidationError
        When ``out_dir`` holds none of the demo's layers.
    """
    import pyogrio
    import rasterio

    out = Path(out_dir)
    layers = demo_layers(out)
    if not layers:
        raise ValidationError(
            f"demo output folder {out}: none of the demo's layers found, expected 'tan demo' outputs"
        )
    anchor = next((s for s in layers if s.kind == "raster" and s.bands >= 3), layers[0])
    if anchor.kind == "raster":
        with rasterio.open(out / anchor.source) as ds:
            extent = tuple(float(v) for v in ds.bounds)
    else:
        extent = tuple(float(v) for v in pyogrio.read_info(out / anchor.source, layer=anchor.layer,
                                                          force_total_bounds=True)["total_bounds"])  # fmt: skip
    xmin, ymin, xmax, ymax = extent
    return write_qgs_project(out / "tan_demo.qgs", layers, crs_wkt_or_epsg=anchor.crs,
                             extent=(xmin, ymin, xmax, ymax), title=title)  # fmt: skip
