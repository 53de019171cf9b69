from __future__ import annotations

import numpy as np
import pytest

from tan_gis._errors import CRSError, ValidationError
from tan_gis.frames import as_crs, from_projected, to_projected, utm_crs_for, utm_zone


@pytest.mark.parametrize(
    ("lat", "lon", "epsg"),
    [
        (60.17, 24.94, 32635),  # Helsinki
        (-8.5, 115.2, 32750),  # Bali
        (41.6, -83.6, 32617),  # Toledo
        (60.39, 5.32, 32632),  # Bergen: Norway exception
        (78.22, 15.65, 32633),  # Longyearbyen: Svalbard exception
        (0.0, -180.0, 32601),
        (0.0, 179.99, 32660),
        (41.6, 276.4, 32617),  # Toledo's longitude wrapped, as a Pose allows (within ±360°)
    ],
)
def test_utm_zone(lat: float, lon: float, epsg: int) -> None:
    assert utm_crs_for(lat, lon).to_epsg() == epsg


def test_utm_refuses_poles() -> None:
    with pytest.raises(ValidationError, match="latitude"):
        utm_zone(89.0, 0.0)


def test_projected_round_trip(rng: np.random.Generator) -> None:
    lat, lon = 60.17 + rng.uniform(-0.1, 0.1, 100), 24.94 + rng.uniform(-0.1, 0.1, 100)
    x, y = to_projected(lat, lon, 32635)
    la, lo = from_projected(x, y, "EPSG:32635")
    np.testing.assert_allclose(la, lat, atol=1e-10)
    np.testing.assert_allclose(lo, lon, atol=1e-10)
    assert 380_000 < x.mean() < 400_000


def test_as_crs_errors() -> None:
    with pytest.raises(CRSError, match="missing"):
        as_crs(None, name="roads layer CRS")
    with pytest.raises(CRSError, match="not a coordinate reference system"):
        as_crs("EPSG:999999999")
