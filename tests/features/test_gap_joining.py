"""Gap joining in the road graph: dangling ends onto other ends and onto the side of a road."""

from __future__ import annotations

import cv2
import networkx as nx
import numpy as np
import pytest

from tan_gis.features.roads import join_gaps, road_graph_from_mask


def _t_gap(gap_px: int, *, angle_deg: float = 90.0) -> np.ndarray:
    """A horizontal road (rows 95–104) and a side road coming down at ``angle_deg`` from the
    horizontal that stops ``gap_px`` pixels short of the road's upper edge (0.5 m pixels)."""
    m = np.zeros((200, 400), np.uint8)
    m[95:105, :] = 1
    a = np.radians(angle_deg)
    end = np.array([200.0, 95.0 - gap_px])
    start = end - 150.0 * np.array([np.cos(a), np.sin(a)]) * np.array([1, 1])
    cv2.line(m, tuple(int(round(v)) for v in start), tuple(int(round(v)) for v in end), 1, 8)
    return m.astype(bool)


def test_a_side_road_stopping_short_is_joined_onto_the_road() -> None:
    m = _t_gap(20)  # 10 m of gap (a shadow, a car) between the side road and the road
    apart = road_graph_from_mask(m, 0.5, gap_m=30.0, gap_to_side=False)
    assert nx.number_connected_components(apart.graph) == 2  # ends join ends only
    sg = road_graph_from_mask(m, 0.5, gap_m=30.0, gap_to_side=True)
    G = sg.graph
    assert nx.number_connected_components(G) == 1
    junctions = [n for n in G.nodes if G.degree(n) == 3]
    assert len(junctions) == 1
    x, y = G.nodes[junctions[0]]["xy"]
    # the new T sits on the road's axis (row 99.5), under the side road (col ≈ 200)
    assert x == pytest.approx(200.0, abs=2.0) and y == pytest.approx(99.5, abs=1.5)


def test_side_joining_respects_distance_cone_and_angle() -> None:
    m = _t_gap(20)
    # a 5 m search does not reach 10 m
    assert (
        nx.number_connected_components(road_graph_from_mask(m, 0.5, gap_m=5.0, gap_to_side=True).graph) == 2
    )
    # nor does a side search of 8 m (the end-to-end search of 30 m has no end to meet)
    short = road_graph_from_mask(m, 0.5, gap_m=30.0, gap_to_side=True, gap_side_m=8.0)
    assert nx.number_connected_components(short.graph) == 2
    # a road running alongside: the end's cone meets it only at a glancing angle
    p = np.zeros((200, 500), bool)
    p[95:105, :] = True
    q = np.zeros((200, 500), np.uint8)
    cv2.line(q, (0, 60), (250, 84), 1, 8)  # ends 11 px above the road, heading at 5.5°
    p |= q.astype(bool)
    assert (
        nx.number_connected_components(road_graph_from_mask(p, 0.5, gap_m=30.0, gap_to_side=True).graph) == 2
    )


def test_an_end_is_joined_onto_its_own_road_only_after_a_long_detour() -> None:
    # a hook: the road bends back and its end stops 12 px short of its own first stretch; the
    # network already links the two by a detour of about 80 px
    m = np.zeros((200, 300), np.uint8)
    cv2.line(m, (20, 150), (200, 150), 1, 8)
    cv2.line(m, (200, 150), (200, 110), 1, 8)
    cv2.line(m, (200, 110), (160, 110), 1, 8)
    cv2.line(m, (160, 110), (160, 130), 1, 8)
    hook = m.astype(bool)

    def joins(min_detour: float) -> int:
        sg = road_graph_from_mask(hook, 1.0, spur_m=5.0, gap_m=0.0)
        assert not any(sg.graph.degree(n) >= 3 for n in sg.graph.nodes)
        return join_gaps(sg, 30.0, fit_px=12.0, to_side=True, side_min_detour=min_detour)

    assert joins(4.0) == 1  # 80 px > 4 × ~16 px: a loop worth closing
    assert joins(10.0) == 0  # 80 px < 10 × ~16 px: the end's own road, left alone
