from __future__ import annotations

import pytest

from tan_gis.sim.world import WorldLayout, WorldSpec, generate_layout


@pytest.fixture(scope="session")
def small_layout() -> WorldLayout:
    """A 1.2 km world at 1 m: every kind of feature, fast to render."""
    return generate_layout(WorldSpec(size_m=1200.0, gsd_m=1.0, seed=5))


@pytest.fixture(scope="session")
def default_layout() -> WorldLayout:
    return generate_layout(WorldSpec())
