"""A fix whose frame lines fit the DB only in part (dark bars that are not roads) is taken when
the frame shows what the DB has in view, and refused when it does not
(``RegistrationParams.backed_inlier_fraction``, the dark-ridge pass's
``ridge_backed_min_inlier_fraction``)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from tan_gis._errors import ValidationError
from tan_gis.matching.register import RegistrationParams, register_features
from tan_gis.matching.result import FailedRegistration
from tests.matching.test_matching import TRUE, C, _frame_layers, _region

#: the band as the dark-ridge pass sets it: 75 % of the samples on DB lines, or 65 % backed
BAND = RegistrationParams(min_inlier_fraction=0.65, backed_inlier_fraction=0.75)
KW = dict(sigma_h_m=30.0, sigma_yaw_deg=3.0)


def _roads() -> list[LineString]:
    """Two crossing roads with a bend (DB metres about C): they pin both axes and the heading."""
    x = np.arange(-150.0, 150.1, 2.0)
    bent = LineString(np.column_stack([C[0] + x, C[1] + 10.0 * np.sin(x / 35.0)]))
    cross = LineString([(C[0] + 20.0, C[1] - 110.0), (C[0] + 35.0, C[1] + 110.0)])
    return [bent, cross]


def _case(extra_db: bool) -> tuple[dict, list[LineString], shapely.Geometry]:
    """The frame shows the two roads, placed by the prior, plus 336 m of dark bars that are on
    no DB line (the frame: ~70 % of its samples on DB lines). With ``extra_db`` the DB holds
    twelve more roads in view that the frame does not show (it shows under half of the DB there)."""
    roads = _roads()
    bars = [
        LineString([(C[0] + x0, C[1] + y), (C[0] + x0 + 42.0, C[1] + y)])
        for x0 in (-140.0, -80.0)
        for y in (50.0, 70.0, 90.0, 110.0)
    ]  # short east-west bars in the north-west, 20 m apart: far from every DB line
    frame = _frame_layers([LineString(TRUE.inverse().apply(np.asarray(g.coords))) for g in roads + bars])
    db = list(roads)
    if extra_db:
        db += [
            LineString([(C[0] + 60.0 + k * 15.0, C[1] - 110.0), (C[0] + 60.0 + k * 15.0, C[1] - 25.0)])
            for k in range(6)
        ] + [
            LineString([(C[0] - 140.0 + k * 20.0, C[1] - 105.0), (C[0] - 140.0 + k * 20.0, C[1] - 30.0)])
            for k in range(6)
        ]  # streets in the south the frame does not show
    view = TRUE.inverse().apply(np.array([[C[0] - 150.0, C[1] - 115.0], [C[0] + 150.0, C[1] + 115.0]]))
    return frame, db, shapely.box(*view.min(axis=0), *view.max(axis=0))


def _error_m(out: tuple) -> float:
    moved = out[0].apply(np.array([C])) - TRUE.apply(np.array([C]))
    return float(np.hypot(*moved[0]))


def test_a_partial_fit_backed_by_the_db_side_is_taken() -> None:
    frame, db, view = _case(extra_db=False)
    got = register_features(frame, _region(db), C, footprint=view, params=BAND, **KW)  # type: ignore[arg-type]
    assert not isinstance(got, FailedRegistration), got
    refine = got[1]["refine"]
    assert 0.65 <= refine["inliers"] / refine["samples"] < 0.75  # inside the band
    assert refine["db_in_view_explained"] >= 0.5 and refine["db_in_view_samples"] >= 75
    assert _error_m(got) < 0.5


def test_a_partial_fit_the_db_side_does_not_back_is_refused() -> None:
    frame, db, view = _case(extra_db=True)
    out = register_features(frame, _region(db), C, footprint=view, params=BAND, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out
    assert (
        "75% needed, or 65% where the frame shows 50% of at least 75 DB line samples in its view"
        in out.reason
    )
    refine = out.details["refine"]
    assert 0.65 <= refine["inliers"] / refine["samples"] < 0.75
    assert refine["db_in_view_explained"] < 0.5
    # without the band (65 % flat) the same fit is taken: the band, not another check, refused it
    flat = RegistrationParams(min_inlier_fraction=0.65)
    got = register_features(frame, _region(db), C, footprint=view, params=flat, **KW)  # type: ignore[arg-type]
    assert not isinstance(got, FailedRegistration), got
    assert _error_m(got) < 0.5


def test_a_view_with_too_few_db_lines_backs_nothing() -> None:
    # a 16 m footprint holds next to no DB line: its share shown (1 when there are none) is no
    # backing, and the same partial fit is refused
    frame, db, _ = _case(extra_db=False)
    tiny = shapely.box(C[0] - 8.0, C[1] - 8.0, C[0] + 8.0, C[1] + 8.0)
    out = register_features(frame, _region(db), C, footprint=tiny, params=BAND, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out
    assert out.details["refine"]["db_in_view_samples"] < 75 and "at least 75 DB line samples" in out.reason


def test_the_band_is_off_with_the_default_params() -> None:
    # the defaults (the colour pass's): 30 % of the samples on DB lines, no backing asked for
    assert RegistrationParams().backed_inlier_fraction == 0.0
    frame, db, view = _case(extra_db=True)
    got = register_features(frame, _region(db), C, footprint=view, **KW)  # type: ignore[arg-type]
    assert not isinstance(got, FailedRegistration), got


@pytest.mark.parametrize(
    "name", ["backed_inlier_fraction", "backed_db_explained", "ridge_backed_min_inlier_fraction"]
)
@pytest.mark.parametrize("value", [-0.1, 1.5, np.nan])
def test_bad_band_fractions_are_refused(name: str, value: float) -> None:
    with pytest.raises(ValidationError, match=name):
        RegistrationParams(**{name: value})  # type: ignore[arg-type]


def test_the_outline_resolver_is_not_run_for_a_fit_of_the_band(monkeypatch: pytest.MonkeyPatch) -> None:
    # the resolver's scan is the association's dearest step: a fit of the backed band does not
    # get it (it placed none of the band on the eight world seeds; 48 → 221 ms on a frame)
    import geopandas as gpd
    from affine import Affine

    from tan_gis.imagery.raster import GeoImage
    from tan_gis.matching import register as reg
    from tan_gis.refdb import Region, layers_from_vectors
    from tests.matching.test_matching import UTM

    frame, db, view = _case(extra_db=False)
    houses = gpd.GeoDataFrame(
        geometry=[
            shapely.box(C[0] + x, C[1] + 30.0, C[0] + x + 12.0, C[1] + 42.0) for x in range(-120, 121, 30)
        ],
        crs=UTM,
    )
    region = Region.from_layers(
        layers_from_vectors(
            crs=UTM, source="test", roads=gpd.GeoDataFrame(geometry=db, crs=UTM), buildings=houses
        )
    )
    # the frame's image (the resolver measures the outlines' contrast on it): blank will do,
    # only whether the resolver is asked matters here
    image = GeoImage(
        np.zeros((400, 400, 1), np.float32), np.ones((400, 400), bool),
        Affine(1.0, 0.0, C[0] - 200.0, 0.0, -1.0, C[1] + 200.0), UTM, 1.0, "blank",
    )  # fmt: skip
    calls: list[int] = []
    real = reg._resolve_along
    monkeypatch.setattr(reg, "_resolve_along", lambda *a, **k: calls.append(1) or real(*a, **k))
    # a search wide enough (3 σ = 900 m) that the frame's samples are too few alone: the
    # outlines would be needed to verify any fix
    wide = dict(sigma_h_m=300.0, sigma_yaw_deg=3.0)
    out = register_features(frame, region, C, footprint=view, params=BAND, image=image, **wide)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration) and not calls, out
    flat = RegistrationParams(min_inlier_fraction=0.65)  # no band: the same fit goes to the resolver
    register_features(frame, region, C, footprint=view, params=flat, image=image, **wide)  # type: ignore[arg-type]
    assert calls
