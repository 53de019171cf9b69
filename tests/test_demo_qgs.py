"""The demo's QGIS project (``tan_demo.qgs``), checked as XML without QGIS.

The real-QGIS check (every layer valid, styled, rendered) is ``tests/qgis/test_qgis_demo_project.py``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from affine import Affine
from shapely.geometry import LineString, Point, Polygon

from tan_gis._errors import CRSError, ValidationError
from tan_gis.demo.qgs import (
    STYLE_NAMES,
    LayerSpec,
    style_path,
    write_demo_project,
    write_qgs_project,
)
from tan_gis.vector_io import write_layers

SHARED_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
UTM = "EPSG:32754"
X0, Y0 = 280_000.0, 6_135_000.0


def _tif(path: Path, bands: int, rng: np.random.Generator) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    dtype = "uint8" if bands >= 3 else "float32"
    data = (rng.random((bands, 20, 30)) * (255 if bands >= 3 else 90) + (0 if bands >= 3 else 10)).astype(
        dtype
    )
    profile = {"driver": "GTiff", "width": 30, "height": 20, "count": bands, "dtype": dtype, "crs": UTM,
               "transform": Affine(10.0, 0, X0, 0, -10.0, Y0 + 200.0)}  # fmt: skip
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(data)


@pytest.fixture
def demo_like(tmp_path: Path) -> Path:
    """A tiny stand-in for a ``tan demo`` output folder (a few of its files and layers)."""
    rng = np.random.default_rng(7)
    _tif(tmp_path / "world" / "ortho_epoch2.tif", 3, rng)
    _tif(tmp_path / "terrain.tif", 1, rng)
    line = LineString([(X0 + 10, Y0 + 10), (X0 + 290, Y0 + 190)])
    box = Polygon([(X0 + 50, Y0 + 50), (X0 + 90, Y0 + 50), (X0 + 90, Y0 + 90)])
    write_layers(
        tmp_path / "world" / "vectors.gpkg",
        {
            "roads": gpd.GeoDataFrame({"road_id": [1]}, geometry=[line], crs=UTM),
            "water": gpd.GeoDataFrame({"water_id": [1]}, geometry=[box], crs=UTM),
        },
    )
    write_layers(
        tmp_path / "reference_vectors.gpkg",
        {
            "intersections": gpd.GeoDataFrame(
                {"n_branches": [3, 4]}, geometry=[Point(X0 + 5, Y0 + 5)] * 2, crs=UTM
            )
        },
    )
    wgs = gpd.GeoDataFrame(
        {"sigma_h_m": [2.0, np.nan]}, geometry=[Point(138.6, -34.9), None], crs="EPSG:4326"
    )
    write_layers(tmp_path / "fixes_vector_db.gpkg", {"fixes": wgs})
    empty = gpd.GeoDataFrame({"status": []}, geometry=[], crs=UTM)
    traj = gpd.GeoDataFrame({"sigma_h_m": [1.0]}, geometry=[Point(X0 + 1, Y0 + 1)], crs=UTM)
    write_layers(tmp_path / "trajectory.gpkg", {"trajectory": traj, "fixes": empty})
    return tmp_path


def _shape(e: ET.Element) -> list[tuple[str, dict[str, str], str]]:
    """An element's content, whitespace between elements ignored (the project is re-indented)."""
    return [(x.tag, dict(x.attrib), (x.text or "").strip()) for x in e.iter()]


def _layers(root: ET.Element) -> dict[str, ET.Element]:
    return {ml.findtext("id", ""): ml for ml in root.iter("maplayer")}


def test_every_referenced_file_exists_relative_to_the_project(demo_like: Path) -> None:
    qgs = write_demo_project(demo_like)
    assert qgs == demo_like / "tan_demo.qgs"
    root = ET.parse(qgs).getroot()
    assert root.tag == "qgis" and root.get("version", "").startswith("3.22")
    layers = _layers(root)
    sources = {ml.findtext("datasource", "") for ml in layers.values()}
    assert sources == {
        "./world/ortho_epoch2.tif",
        "./terrain.tif",
        "./world/vectors.gpkg|layername=roads",
        "./world/vectors.gpkg|layername=water",
        "./reference_vectors.gpkg|layername=intersections",
        "./fixes_vector_db.gpkg|layername=fixes",
        "./trajectory.gpkg|layername=trajectory",
    }, "the empty trajectory fixes layer is left out, every existing one is in"
    for source in sources:
        assert source.startswith("./")
        path = qgs.parent / source.split("|")[0]
        assert path.is_file(), source
        if "|layername=" in source:
            import pyogrio

            assert source.split("=")[1] in {n for n, _ in pyogrio.list_layers(path)}
    assert root.findtext("properties/Paths/Absolute") == "false"
    assert root.findtext("properties/SpatialRefSys/ProjectionsEnabled") == "1"
    assert not list(demo_like.glob(".*tmp*")), "atomic write leaves no temporary file"


def test_layer_tree_groups_crs_and_geometry(demo_like: Path) -> None:
    root = ET.parse(write_demo_project(demo_like)).getroot()
    assert root.findtext("projectCrs/spatialrefsys/authid") == UTM
    layers = _layers(root)
    tree = root.find("layer-tree-group")
    assert tree is not None
    groups = [g.get("name") for g in tree.findall("layer-tree-group")]
    assert groups == ["Navigation", "Registration", "Reference DB", "Map"]
    tree_ids = [n.get("id", "") for n in tree.iter("layer-tree-layer")]
    assert sorted(tree_ids) == sorted(layers), "every tree node has its map layer and vice versa"
    by_source = {ml.findtext("datasource"): ml for ml in layers.values()}
    fixes = by_source["./fixes_vector_db.gpkg|layername=fixes"]
    assert fixes.findtext("srs/spatialrefsys/authid") == "EPSG:4326"
    assert (fixes.get("type"), fixes.get("geometry"), fixes.get("wkbType")) == ("vector", "Point", "Point")
    roads = by_source["./world/vectors.gpkg|layername=roads"]
    assert (roads.get("geometry"), roads.findtext("srs/spatialrefsys/authid")) == ("Line", UTM)
    assert by_source["./world/vectors.gpkg|layername=water"].get("geometry") == "Polygon"
    ortho = by_source["./world/ortho_epoch2.tif"]
    assert ortho.get("type") == "raster" and ortho.findtext("provider") == "gdal"
    renderer = ortho.find("pipe/rasterrenderer")
    assert renderer is not None and renderer.get("type") == "multibandcolor"
    dem = by_source["./terrain.tif"].find("pipe/rasterrenderer")
    assert dem is not None and dem.get("type") == "singlebandgray"
    lo, hi = (
        float(dem.findtext("contrastEnhancement/minValue", "nan")),
        float(dem.findtext("contrastEnhancement/maxValue", "nan")),
    )
    assert 10.0 <= lo < hi <= 100.0, (lo, hi)  # the synthetic DEM's 10..100 m
    view = root.find("ProjectViewSettings/DefaultViewExtent")
    assert view is not None
    extent = [float(view.get(k, "nan")) for k in ("xmin", "ymin", "xmax", "ymax")]
    np.testing.assert_allclose(extent, [X0, Y0, X0 + 300.0, Y0 + 200.0])  # the epoch-2 ortho


def test_styles_are_embedded_from_the_shipped_qml(demo_like: Path) -> None:
    root = ET.parse(write_demo_project(demo_like)).getroot()
    by_source = {ml.findtext("datasource"): ml for ml in root.iter("maplayer")}
    expected = {
        "./reference_vectors.gpkg|layername=intersections": "intersections",
        "./fixes_vector_db.gpkg|layername=fixes": "registration_fixes",
        "./trajectory.gpkg|layername=trajectory": "trajectory",
        "./world/vectors.gpkg|layername=water": "water",
    }
    for source, style in expected.items():
        qml = ET.parse(style_path(style)).getroot().find("renderer-v2")
        got = by_source[source].find("renderer-v2")
        assert qml is not None and got is not None, source
        assert _shape(got) == _shape(qml), f"{source}: renderer differs from {style}.qml"
    assert by_source["./reference_vectors.gpkg|layername=intersections"].find("renderer-v2").get("type") == (  # type: ignore[union-attr]
        "graduatedSymbol"
    )
    assert {"intersections", "roads", "forest", "buildings", "fixes", "tracks"} <= set(STYLE_NAMES)


def test_write_qgs_project_validates_its_inputs(tmp_path: Path) -> None:
    ok = LayerSpec("a.gpkg", "a", "G", "vector", UTM, layer="a", geometry="Point")
    with pytest.raises(ValidationError, match="expected a path relative"):
        LayerSpec("/abs/a.gpkg", "a", "G", "vector", UTM, layer="a", geometry="Point")
    with pytest.raises(ValidationError, match="geometry='Curve'"):
        LayerSpec("a.gpkg", "a", "G", "vector", UTM, layer="a", geometry="Curve")
    with pytest.raises(ValidationError, match="style='nope'"):
        LayerSpec("a.gpkg", "a", "G", "vector", UTM, layer="a", geometry="Point", style="nope")
    kw = {"crs_wkt_or_epsg": 32754, "title": "t"}
    with pytest.raises(ValidationError, match="layers is empty"):
        write_qgs_project(tmp_path / "p.qgs", [], extent=(0, 0, 1, 1), **kw)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="min < max"):
        write_qgs_project(tmp_path / "p.qgs", [ok], extent=(1, 0, 0, 1), **kw)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="duplicate"):
        write_qgs_project(tmp_path / "p.qgs", [ok, ok], extent=(0, 0, 1, 1), **kw)  # type: ignore[arg-type]
    with pytest.raises(CRSError, match="not understood"):
        write_qgs_project(
            tmp_path / "p.qgs", [ok], crs_wkt_or_epsg="EPSG:nope", extent=(0, 0, 1, 1), title="t"
        )
    with pytest.raises(ValidationError, match="none of the demo's layers"):
        write_demo_project(tmp_path)
    assert not list(tmp_path.iterdir()), "nothing written on error"


@pytest.mark.realdata
def test_project_over_real_files_read_in_place(tmp_path: Path) -> None:
    ortho = SHARED_DATA / "orthophotos" / "duluth_odm_orthophoto.tif"
    shots = SHARED_DATA / "orthophotos" / "duluth_odm_shots.geojson"
    if not (ortho.exists() and shots.exists()):
        pytest.skip(f"real data not found under {SHARED_DATA} (only on developer machines and CI)")
    rel = [Path(os.path.relpath(p, tmp_path)).as_posix() for p in (ortho, shots)]
    layers = [
        LayerSpec(
            rel[1], "ODM shots", "Survey", "vector", "EPSG:4979", geometry="Point Z", style="trajectory"
        ),
        LayerSpec(rel[0], "Duluth orthophoto", "Map", "raster", "EPSG:32615", bands=4),
    ]
    qgs = write_qgs_project(tmp_path / "duluth.qgs", layers, crs_wkt_or_epsg=32615,
                            extent=(576667.0, 5188117.0, 576774.0, 5188224.0), title="Duluth")  # fmt: skip
    root = ET.parse(qgs).getroot()
    for ml in root.iter("maplayer"):
        assert (qgs.parent / ml.findtext("datasource", "").split("|")[0]).resolve().is_file()
    shot_layer, ortho_layer = list(root.iter("maplayer"))
    assert shot_layer.get("wkbType") == "PointZ"
    assert ortho_layer.find("pipe/rasterrenderer").get("alphaBand") == "4"  # type: ignore[union-attr]
