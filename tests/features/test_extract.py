from __future__ import annotations

import json

import geopandas as gpd
import networkx as nx
import numpy as np
import pytest
from affine import Affine
from pyproj import CRS
from skimage.morphology import skeletonize

from tan_gis.features.extract import LAYERS, extract_features
from tan_gis.features.roads import centreline_spline, road_graph_from_mask
from tan_gis.features.skeleton import prune_spurs, skeleton_graph
from tan_gis.imagery import GeoImage, read_image
from tan_gis.metrics import score_roads
from tests.conftest import shared_file
from tests.imagery.test_read_classify import _synthetic_scene


def test_skeleton_graph_of_a_cross_with_a_spur() -> None:
    m = np.zeros((200, 300), bool)
    m[95:105, :] = True
    m[:, 145:155] = True
    m[60:95, 60:64] = True  # a 35 px spur
    sg = skeleton_graph(skeletonize(m))
    degrees = sorted(d for _, d in sg.graph.degree())
    assert degrees.count(4) == 1 and degrees.count(3) == 1
    prune_spurs(sg, 40)
    degrees = sorted(d for _, d in sg.graph.degree())
    assert degrees == [1, 1, 1, 1, 4]  # the spur is gone, its junction merged away


def test_split_x_junction_is_merged_and_re_placed() -> None:
    # Two roads crossing at 60°: the skeleton often splits the crossing into two close nodes.
    m = np.zeros((300, 300), np.uint8)
    import cv2

    cv2.line(m, (0, 150), (299, 150), 1, 16)
    cv2.line(m, (75, 280), (225, 20), 1, 16)
    sg = road_graph_from_mask(m.astype(bool), 0.5, spur_m=5.0)
    junctions = [n for n in sg.graph.nodes if sg.graph.degree(n) >= 3]
    assert len(junctions) == 1 and sg.graph.degree(junctions[0]) == 4
    x, y = sg.graph.nodes[junctions[0]]["xy"]
    assert abs(x - 150) < 1.5 and abs(y - 150) < 1.5  # where the road axes cross


def test_spline_nodes_follow_curvature() -> None:
    t = np.linspace(0, np.pi / 2, 300)
    arc = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])  # quarter circle, r = 100 m
    line = np.column_stack([np.linspace(0, 157, 300), np.zeros(300)])
    _, n_arc, k_arc = centreline_spline(arc)
    _, n_line, _ = centreline_spline(line)
    assert len(n_arc) >= 10 and len(n_line) <= 5
    assert np.median(np.abs(k_arc)) == pytest.approx(0.01, rel=0.1)


def test_chain_on_a_synthetic_scene() -> None:
    img = _synthetic_scene()
    fs = extract_features(img)
    assert set(fs.layers) == set(LAYERS)
    inter = fs.layers["intersections"]
    assert len(inter) == 1 and inter.n_branches.iloc[0] == 4
    az = json.loads(inter.branch_azimuths_deg.iloc[0])
    np.testing.assert_allclose(sorted(az), [0, 90, 180, 270], atol=3)
    x0, y0 = img.pixel_to_xy(np.array([156.5]), np.array([107.5]))
    assert inter.geometry.iloc[0].distance(gpd.points_from_xy(x0, y0)[0]) < 1.5
    assert len(fs.layers["water_bodies"]) == 1
    pond = fs.layers["water_bodies"].iloc[0]
    assert pond.area_m2 == pytest.approx(np.pi * 15**2, rel=0.15) and pond.compactness > 0.8
    assert len(fs.layers["shorelines"]) >= 1
    for layer in fs.layers.values():
        assert layer.crs.to_epsg() == 32633 and {"class", "source", "epoch", "confidence"} <= set(
            layer.columns
        )


def test_featureless_image_gives_empty_layers() -> None:
    img = GeoImage(
        np.full((100, 100, 3), 0.4, np.float32),
        np.ones((100, 100), bool),
        Affine(1, 0, 0, 0, -1, 0),
        CRS.from_epsg(32633),
        1.0,
    )
    fs = extract_features(img)
    assert all(len(v) == 0 for k, v in fs.layers.items() if k != "vegetation_edges")


@pytest.mark.realdata
def test_vegas_tile_roads_are_found() -> None:
    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    fs = extract_features(img)
    truth = gpd.read_file(shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")).to_crs(img.crs)
    s = score_roads(fs.layers["road_centrelines"], truth, buffer_m=2.0)
    # Measured, not the target: see benchmarks/results.md. This guards against regressions.
    # measured 0.51 and 0.91 (quality 0.49) with linear support filtering in an urban context;
    # 0.63 and 0.84 (quality 0.57) with the support's hysteresis (streets broken by tree crowns
    # and darker asphalt continue: the top street's east half, the middle street's west half)
    assert s.quality > 0.53 and s.correctness > 0.78 and s.completeness > 0.58


def test_gap_in_a_road_is_joined() -> None:
    # A straight road interrupted for 10 m (a tree): two dead ends facing each other.
    m = np.zeros((100, 400), bool)
    m[45:55, 0:180] = True
    m[45:55, 200:400] = True
    sg = road_graph_from_mask(m, 0.5, gap_m=15.0)
    assert nx.number_connected_components(sg.graph) == 1
    apart = road_graph_from_mask(m, 0.5, gap_m=5.0)  # a 5 m search does not bridge 10 m
    assert nx.number_connected_components(apart.graph) == 2
    # Two parallel roads side by side are not joined: their ends do not face each other.
    p = np.zeros((100, 400), bool)
    p[20:28, 0:200] = True
    p[60:68, 210:400] = True
    assert nx.number_connected_components(road_graph_from_mask(p, 0.5, gap_m=30.0).graph) == 2
