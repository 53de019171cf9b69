from __future__ import annotations

import numpy as np
import pytest
import shapely

from tan_gis._errors import ValidationError
from tan_gis.sim.movers import draw_movers, movers_at, simulate_movers
from tan_gis.sim.ortho import world_transform
from tan_gis.sim.world import WorldLayout


def test_movers_drive_on_roads_at_their_speeds(default_layout: WorldLayout) -> None:
    roads = default_layout.roads_at(1)
    truth = simulate_movers(roads, n_movers=30, duration_s=90.0, seed=2)
    assert truth.mover_id.nunique() == 30 and len(truth) == 30 * 91
    pts = shapely.points(truth.x.to_numpy(), truth.y.to_numpy())
    dist = shapely.distance(pts, shapely.union_all(roads.geometry.values))
    assert dist.max() < 0.05  # on the centre lines
    assert truth.speed_mps.max() <= roads.speed_mps.max() * 1.15 + 0.5
    stopped = truth.groupby("mover_id").speed_mps.apply(lambda s: (s < 0.05).any())
    assert stopped.any()  # some stop at junctions
    again = simulate_movers(roads, n_movers=30, duration_s=90.0, seed=2)
    assert truth.equals(again)


def test_movers_at_interpolates(default_layout: WorldLayout) -> None:
    truth = simulate_movers(default_layout.roads_at(1), n_movers=3, duration_s=10.0, seed=0)
    at = movers_at(truth, 4.5)
    g = truth[truth.mover_id == 0]
    assert at.x.iloc[0] == pytest.approx(0.5 * (g.x.iloc[4] + g.x.iloc[5]))
    assert len(movers_at(truth, 99.0)) == 0


def test_draw_movers_puts_a_vehicle_where_it_is(default_layout: WorldLayout) -> None:
    import pandas as pd

    T = world_transform(default_layout)
    img = np.full((200, 200, 3), 100, np.uint8)
    x, y = T @ (100.5, 100.5)
    out = draw_movers(img, T, pd.DataFrame({"mover_id": [2], "x": [x], "y": [y], "heading_deg": [90.0]}))
    assert not np.array_equal(out[100, 100], img[100, 100])
    assert np.array_equal(out[10, 10], img[10, 10])
    # heading East: 4.6 m long along the columns at 0.5 m/px (with its shadow)
    changed = np.any(out != img, axis=2)
    cols = np.nonzero(changed[100])[0]
    assert 9 <= cols.size <= 14  # body 9.2 px, its shadow offset 1.2 px, anti-aliased edges


def test_bad_arguments() -> None:
    import geopandas as gpd

    with pytest.raises(ValidationError, match="empty"):
        simulate_movers(gpd.GeoDataFrame(geometry=[], crs=32754))
