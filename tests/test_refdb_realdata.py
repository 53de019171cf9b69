"""Reference DB builders on the real data under ../shared/data (skipped when absent)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.spatial import cKDTree

from tan_gis.refdb import ImageryParams, ReferenceDB, build_reference_db
from tests.conftest import shared_file

pytestmark = pytest.mark.realdata


def test_helsinki_osm_pbf(tmp_path: Path) -> None:
    pbf = shared_file("osm/Helsinki.osm.pbf")
    result = build_reference_db(tmp_path / "hel.gpkg", osm=[pbf], epoch="osm")
    db = ReferenceDB.open(result.path)
    info = db.info()
    assert db.crs.to_epsg() == 32635  # Helsinki (24.9° E) is in UTM 35N
    c = {k: v["features"] for k, v in info["layers"].items()}
    assert c["intersections"] > 150 and c["road_centrelines"] > c["intersections"]
    assert c["water_bodies"] > 0 and c["shorelines"] > 0
    assert c["buildings"] > 400  # OSM building=* polygons (497 in this extract), some with heights
    assert all(v["rtree"] for v in info["layers"].values())
    region = db.load_region()
    inter = region.layers["intersections"]
    assert (inter.n_branches >= 3).all()
    for s in inter.branch_angles_deg:
        assert sum(json.loads(s)) == pytest.approx(360.0, abs=0.1)
    # every centreline end linked to an intersection lies on it (same node in OSM)
    pos = dict(zip(inter.intersection_id, inter.geometry, strict=True))
    cl = region.layers["road_centrelines"]
    linked = cl[cl.start_intersection >= 0]
    d = [
        pos[i].distance(shapely.Point(g.coords[0]))
        for i, g in zip(linked.start_intersection, linked.geometry, strict=True)
    ]
    assert np.median(d) < 1.0
    assert info["sources"][0]["sha256"] and info["sources"][0]["kind"] == "osm"


def test_osm_xml(tmp_path: Path) -> None:
    xml = shared_file("osm/West-Oakland.osm")
    result = build_reference_db(tmp_path / "oak.gpkg", osm=[xml])
    assert result.counts["intersections"] > 10
    assert ReferenceDB.open(result.path).crs.to_epsg() == 32610


def test_vegas_labels_vs_imagery(tmp_path: Path) -> None:
    """The two sources in one DB; the label intersections are the grid's (T-junctions at ~90°)."""
    labels = shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")
    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    result = build_reference_db(tmp_path / "vegas.gpkg", roads=[labels], imagery=[tif])
    region = ReferenceDB.open(result.path).load_region()
    inter = region.layers["intersections"]
    lab = inter[inter.source.str.startswith("roads:")]
    img = inter[inter.source.str.startswith("imagery:")]
    assert len(lab) == 4 and len(img) > 0
    for s in lab.branch_angles_deg:
        assert sorted(json.loads(s))[:2] == pytest.approx([90.0, 90.0], abs=6.0)
    assert set(region.layers["road_centrelines"].source) == {
        "roads:sample_roads_for_masking.geojson",
        "imagery:road_mask_input.tif",
    }


def test_orthophoto_tiles_have_no_duplicate_intersections(tmp_path: Path) -> None:
    tif = shared_file("orthophotos/bali_pix4d_0p35m.tif")
    params = ImageryParams(tile_size_m=60.0, overlap_m=30.0)
    result = build_reference_db(tmp_path / "bali.gpkg", imagery=[tif], params=params, keep_work=True)
    tiles = result.metadata["build_parameters"]["imagery_tiles"]["bali_pix4d_0p35m.tif"]["tiles"]
    assert tiles > 1
    inter = ReferenceDB.open(result.path).load_region().layers["intersections"]
    if len(inter) > 1:
        xy = shapely.get_coordinates(inter.geometry.values)
        assert not cKDTree(xy).query_pairs(1.0)  # no intersection kept twice by two tiles
    # resumable: the cache is reused and gives the same DB content
    again = build_reference_db(
        tmp_path / "bali2.gpkg", imagery=[tif], params=params, work_dir=tmp_path / ".bali.gpkg.work"
    )
    info2 = again.metadata["build_parameters"]["imagery_tiles"]["bali_pix4d_0p35m.tif"]
    assert info2["tiles_cached"] == tiles
    assert again.counts == result.counts


def _vegas_ortho(tmp_path: Path) -> Path:
    """The SpaceNet Vegas tile as the registration benchmark's imagery-DB source: read and
    stretched by ``read_image`` (UTM), 8-bit grey in three bands, nodata 0 outside."""
    from tan_gis.imagery.io import read_image, write_rgb8

    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    return write_rgb8(img.to_rgb8(), img.valid, img.transform, img.crs, tmp_path / "vegas.tif")


def test_vegas_imagery_db_keeps_what_the_chain_finds(tmp_path: Path) -> None:
    """One tile-sized image: the DB holds what extract_features finds on the image (it kept
    263 of 838 m when the stretch came from a 1024-pixel overview); cut into 200 m tiles it
    keeps most of it with the mosaic-wide classifier fit (414 m with per-tile fits)."""
    import geopandas as gpd

    from tan_gis.features.extract import extract_features
    from tan_gis.imagery.io import read_image

    ortho = _vegas_ortho(tmp_path)
    direct = extract_features(read_image(ortho)).layers["road_centrelines"].length.sum()
    one = build_reference_db(tmp_path / "one.gpkg", imagery=[ortho])
    assert one.metadata["build_parameters"]["imagery_tiles"]["vegas.tif"]["tiles"] == 1
    one_m = gpd.read_file(one.path, layer="road_centrelines").length.sum()
    assert one_m >= 0.9 * direct, (one_m, direct)
    four = build_reference_db(
        tmp_path / "four.gpkg", imagery=[ortho], params=ImageryParams(tile_size_m=200.0, classifier="mosaic")
    )
    four_m = gpd.read_file(four.path, layer="road_centrelines").length.sum()
    assert four_m >= 0.65 * direct, (four_m, direct)


def test_vegas_geographic_tile_db_keeps_what_the_chain_finds(tmp_path: Path) -> None:
    """The EPSG:4326 11-bit tile itself, warped to UTM by the builder (float32, alpha
    footprint): ≥ 85 % of the direct extraction's road length."""
    import geopandas as gpd

    from tan_gis.features.extract import extract_features
    from tan_gis.imagery.io import read_image

    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    direct = extract_features(read_image(tif)).layers["road_centrelines"].length.sum()
    r = build_reference_db(tmp_path / "geo.gpkg", imagery=[tif])
    built = gpd.read_file(r.path, layer="road_centrelines").length.sum()
    assert built >= 0.85 * direct, (built, direct)
