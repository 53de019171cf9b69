"""Prior arbitration of ambiguous line fits: a periodic street grid that the prior resolves, one
it must not (the prior centred between two repeats), and the parameters' validation."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import pytest
import shapely
from pyproj import CRS
from shapely.geometry import LineString, Point

from tan_gis._errors import ValidationError
from tan_gis.matching.lines import LineFit
from tan_gis.matching.register import RegistrationParams, _posterior_log_odds, register_features
from tan_gis.matching.result import FailedRegistration, Rigid2D
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.query import Region

UTM = CRS.from_epsg(32754)
C = (280_000.0, 6_135_000.0)
PERIOD_M = 100.0
# A search of 4 σ: with the default 3 σ a repeat inside the search lies at most 3 σ from the
# prior, where the prior alone gives odds of at most e^4.5 ≈ 90 against it, below 100:1.
WIDE = RegistrationParams(search_sigmas=4.0, min_samples_per_radius=0.0, prior_arbitration=False)
PRIOR = RegistrationParams(search_sigmas=4.0, min_samples_per_radius=0.0, prior_arbitration=True)  # 100:1


def _grid(stubs: tuple[tuple[float, float], ...] = ()) -> list[LineString]:
    """A square street grid of period ``PERIOD_M`` around ``C``, 1.2 km across (every
    period-shifted placement of a frame inside it fits exactly as well), with a 12 m dead end
    east of each point of ``stubs`` (east, north of ``C``, metres): a repeat without it fits
    slightly worse (12 m of the frame's road unexplained), not clearly enough to be decided."""
    k = np.arange(-6, 7) * PERIOD_M
    ext = 6 * PERIOD_M
    return (
        [LineString([(C[0] + x, C[1] - ext), (C[0] + x, C[1] + ext)]) for x in k]
        + [LineString([(C[0] - ext, C[1] + y), (C[0] + ext, C[1] + y)]) for y in k]
        + [LineString([(C[0] + x, C[1] + y), (C[0] + x + 12.0, C[1] + y)]) for x, y in stubs]
    )


def _frame(truth: Rigid2D, db: list[LineString], radius_m: float = 140.0) -> dict[str, gpd.GeoDataFrame]:
    """The ``db`` streets within ``radius_m`` of where the camera truly looks (``truth`` applied
    to ``C``), placed where the prior puts them (``truth`` undone), their vertices every 5 m
    jittered by 0.3 m (seeded) as an extraction would leave them."""
    rng = np.random.default_rng(6)
    seen = Point(truth.apply(np.array([C]))[0]).buffer(radius_m)
    parts = [p for g in db for p in shapely.get_parts(g.intersection(seen)) if p.length > 8]
    lines = []
    for p in parts:
        xy = np.asarray(shapely.segmentize(p, 5.0).coords)
        lines.append(LineString(truth.inverse().apply(xy + rng.normal(0.0, 0.3, xy.shape))))
    empty = gpd.GeoDataFrame({"branch_azimuths_deg": []}, geometry=[], crs=UTM)
    return {"intersections": empty, "road_centrelines": gpd.GeoDataFrame(geometry=lines, crs=UTM)}


def _region(db: list[LineString]) -> Region:
    roads = gpd.GeoDataFrame(geometry=db, crs=UTM)
    return Region.from_layers(layers_from_vectors(crs=UTM, source="test", roads=roads))


def _error_m(corr: Rigid2D, truth: Rigid2D) -> float:
    return float(np.hypot(*(corr.apply(np.array([C]))[0] - truth.apply(np.array([C]))[0])))


def test_the_prior_resolves_a_repeat_it_makes_unlikely() -> None:
    # The prior is 5 m off (σ 30 m): the repeats 100 m away lie at 3.3 σ, odds of e^5 ≈ 200:1;
    # the dead end makes the truth the data's winner, by too little to decide without the prior
    truth = Rigid2D(np.radians(1.0), 4.0, -3.0, *C)
    db = _grid(stubs=((0.0, 50.0),))
    frame, region = _frame(truth, db), _region(db)
    out = register_features(frame, region, C, sigma_h_m=30.0, sigma_yaw_deg=3.0, params=WIDE)
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    out = register_features(frame, region, C, sigma_h_m=30.0, sigma_yaw_deg=3.0, params=PRIOR)
    assert not isinstance(out, FailedRegistration), out
    corr, details = out
    assert _error_m(corr, truth) < 0.5
    arb = details["prior_arbitration"]
    assert arb["accepted"] and arb["rivals"] >= 1
    assert arb["log_posterior_odds"] >= np.log(100.0)
    assert arb["log_prior_odds"] > 4.0  # the prior decided
    assert 0.0 < arb["log_likelihood_ratio"] < np.log(100.0)  # the data alone did not


def test_a_prior_centred_between_two_repeats_does_not_decide() -> None:
    # The camera looks 50 m east of the prior: the truth and the repeat 100 m west of it (every
    # east-west repeat with its dead end) are equally far from the prior and fit equally: the
    # frame must still be refused.
    truth = Rigid2D(0.0, PERIOD_M / 2, 2.0, *C)
    db = _grid(stubs=tuple((x + PERIOD_M / 2, 50.0) for x in np.arange(-6, 6) * PERIOD_M))
    out = register_features(
        _frame(truth, db), _region(db), C, sigma_h_m=30.0, sigma_yaw_deg=3.0, params=PRIOR
    )
    assert isinstance(out, FailedRegistration) and "ambiguous" in out.reason, out
    arb = out.details["prior_arbitration"]
    assert not arb["accepted"]
    assert arb["log_posterior_odds"] < np.log(100.0)
    assert abs(arb["log_prior_odds"]) < 1.0
    assert abs(arb["log_likelihood_ratio"]) < 1.0


def test_a_tighter_prior_only_raises_the_odds() -> None:
    fit = LineFit(Rigid2D(0.0, 5.0, 0.0, *C), np.eye(3), 0.3, 400, 500, 100.0)
    rival = LineFit(Rigid2D(0.0, 105.0, 0.0, *C), np.eye(3), 0.3, 400, 500, 110.0)
    p = RegistrationParams(prior_arbitration=True)
    odds = [
        _posterior_log_odds(fit, rival, C, sigma_h_m=s, sigma_yaw_deg=5.0, floor=125.0, p=p)
        for s in (80, 40, 20)
    ]
    assert odds[0][0] < odds[1][0] < odds[2][0]
    assert odds[0][1] == odds[2][1] > 0  # the costlier rival loses likelihood, whatever the prior
    # the likelihood counts stretches of line: a longer correlation length weighs it less
    longer = RegistrationParams(prior_arbitration=True, residual_corr_m=200.0)
    lo = _posterior_log_odds(fit, rival, C, sigma_h_m=40.0, sigma_yaw_deg=5.0, floor=125.0, p=longer)
    assert 0 < lo[1] < odds[1][1]


def test_the_prior_arbitration_is_opt_in_at_100_to_1() -> None:
    p = RegistrationParams()
    assert not p.prior_arbitration and p.min_posterior_odds == 100.0


@pytest.mark.parametrize(
    "kw",
    [
        {"min_posterior_odds": 0.5},
        {"min_posterior_odds": float("nan")},
        {"min_posterior_odds": float("inf")},
        {"residual_corr_m": 0.0},
        {"residual_corr_m": -5.0},
        {"residual_corr_m": float("nan")},
        {"min_inlier_fraction": 1.5},
        {"vegetation_min_inlier_fraction": -0.1},
        {"ridge_min_inlier_fraction": float("nan")},
        {"ridge_min_samples_per_radius": -1.0},
        {"ridge_min_samples_per_radius": float("inf")},
    ],
)
def test_prior_parameters_are_validated(kw: dict[str, float]) -> None:
    with pytest.raises(ValidationError, match=next(iter(kw))):
        RegistrationParams(**kw)
