from __future__ import annotations

import collections

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from tan_gis._errors import ValidationError
from tan_gis.sim.movers import road_graph
from tan_gis.sim.world import WorldLayout, WorldSpec, generate_layout, layout_from_osm
from tests.conftest import shared_file


def test_deterministic_for_a_seed() -> None:
    a, b = generate_layout(WorldSpec(size_m=1500, seed=3)), generate_layout(WorldSpec(size_m=1500, seed=3))
    c = generate_layout(WorldSpec(size_m=1500, seed=4))
    assert list(shapely.to_wkb(a.roads.geometry.values)) == list(shapely.to_wkb(b.roads.geometry.values))
    assert a.buildings.geometry.area.sum() == b.buildings.geometry.area.sum()
    assert list(shapely.to_wkb(a.roads.geometry.values)) != list(shapely.to_wkb(c.roads.geometry.values))


def test_default_world_has_every_kind_of_feature(default_layout: WorldLayout) -> None:
    L = default_layout
    minx, miny, maxx, maxy = L.spec.bounds
    assert maxx - minx == 3000 and L.crs.to_epsg() == 32754
    world = box(minx, miny, maxx, maxy).buffer(1e-6)
    for layer in (L.roads, L.water, L.forest, L.buildings, L.fields):
        assert len(layer) and layer.geometry.within(world).all()
    assert {"primary", "tertiary", "residential", "unclassified"} <= set(L.roads.highway)
    assert set(L.water.kind) == {"sea", "river", "lake"}
    assert len(L.forest) >= 4 and len(L.buildings) > 500
    assert {"grass", "crop", "bare", "sand"} <= set(L.fields.cover_1)
    assert (L.fields.cover_1 != L.fields.cover_2).mean() > 0.2  # fields change between epochs
    assert (L.roads.width_m > 0).all() and L.roads.speed_mps.between(5, 20).all()


def test_junctions_of_three_to_five_branches(default_layout: WorldLayout) -> None:
    G = road_graph(default_layout.roads_at(1))
    degrees = collections.Counter(d for _, d in G.degree())
    assert degrees[3] >= 10 and degrees[4] >= 50  # T-junctions and the grid's crossings
    assert max(degrees) >= 4 and default_layout.notes["star_branches"] >= 4


def test_grid_is_self_similar(default_layout: WorldLayout) -> None:
    # The suburban grid's blocks are all alike: that is what makes it hard to match.
    grid = default_layout.roads[default_layout.roads.highway == "residential"]
    lengths = grid.geometry.length.to_numpy()
    assert default_layout.notes["grid_spacing_m"] == 100.0
    assert np.median(lengths) > 500  # long straight streets across the district


def test_epoch_two_changes_roads(default_layout: WorldLayout) -> None:
    e1, e2 = default_layout.roads_at(1), default_layout.roads_at(2)
    ids1, ids2 = set(e1.road_id), set(e2.road_id)
    assert len(ids1 - ids2) >= 1 and len(ids2 - ids1) >= 1


def test_features_do_not_collide(default_layout: WorldLayout) -> None:
    L = default_layout
    lakes = L.water[L.water.kind == "lake"]
    road_buf = shapely.union_all([r.geometry.buffer(r.width_m / 2) for r in L.roads.itertuples()])
    assert not any(lk.intersects(road_buf) for lk in lakes.geometry)
    assert not shapely.union_all(L.buildings.geometry.values).intersects(road_buf)


def test_spec_validation() -> None:
    with pytest.raises(ValidationError, match="size_m"):
        WorldSpec(size_m=50)
    with pytest.raises(ValidationError, match="gsd_m"):
        WorldSpec(gsd_m=0.0)
    with pytest.raises(ValidationError, match="epochs"):
        WorldSpec(epochs=3)


@pytest.mark.realdata
def test_layout_from_real_osm() -> None:
    L = layout_from_osm(shared_file("osm/Helsinki.osm.pbf"), WorldSpec(size_m=800.0, gsd_m=1.0))
    assert L.crs.to_epsg() == 32635 and L.spec.size_m == 800.0
    assert len(L.roads) > 50 and len(L.buildings) > 20 and len(L.water) >= 1
    assert {"primary", "secondary"} <= set(L.roads.highway)
