"""A winner whose place holds DB roads the frame does not show, against a rival that shows what
the frame shows: refused (``RegistrationParams.rival_explained_ratio``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from tan_gis._errors import ValidationError
from tan_gis.matching.register import RegistrationParams, register_features
from tan_gis.matching.result import FailedRegistration
from tests.matching.test_matching import TRUE, C, _frame_layers, _region

X = np.arange(-200.0, 200.1, 2.0)
NORTH = (
    120.0  # the second copy of the road, metres north of the first (the frame's view: ± 60 m across the road)
)


def _road(dx: float, dy: float, bump_m: float = 0.0) -> LineString:
    """A 400 m gently bent road about C + (dx, dy), with a ``bump_m`` bulge in its middle."""
    y = 0.0003 * X**2 + 8.0 * np.sin(X / 40.0) + bump_m * np.exp(-((X / 100.0) ** 2))
    return LineString(np.column_stack([C[0] + dx + X, C[1] + dy + y]))


def _case() -> tuple[dict, list[LineString], shapely.Geometry]:
    # the frame shows the road exactly; the truth's copy (at C) is mapped off in its
    # middle (1.8 m), so the frame fits the second copy, 120 m north, better — but that place has three
    # more roads in view, which the frame does not show
    frame = _frame_layers([LineString(TRUE.inverse().apply(np.asarray(_road(0.0, 0.0).coords)))])
    extra = [
        LineString([(C[0] - 200, C[1] + NORTH + y), (C[0] + 200, C[1] + NORTH + y)]) for y in (-35.0, 35.0)
    ] + [LineString([(C[0] + 80, C[1] + NORTH - 60), (C[0] + 80, C[1] + NORTH + 60)])]
    db = [_road(0.0, 0.0, bump_m=1.8), _road(0.0, NORTH), *extra]
    view = TRUE.inverse().apply(np.array([[C[0] - 200, C[1] - 60], [C[0] + 200, C[1] + 60]]))
    return frame, db, shapely.box(*view.min(axis=0), *view.max(axis=0))


KW = dict(sigma_h_m=50.0, sigma_yaw_deg=3.0)


def test_a_winner_that_shows_less_of_the_db_than_its_rival_is_refused() -> None:
    frame, db, view = _case()
    out = register_features(frame, _region(db), C, footprint=view, **KW)  # type: ignore[arg-type]
    assert isinstance(out, FailedRegistration), out
    assert "shows" in out.reason and "of the DB lines in its view" in out.reason
    shares = out.details["refine"]["rival_explained"]
    assert max(shares) >= 2 * out.details["refine"]["db_in_view_explained"]
    # switched off, the frame is fixed where its road fits best: the wrong copy, 120 m off
    off = replace(RegistrationParams(), rival_explained_ratio=0.0)
    got = register_features(frame, _region(db), C, footprint=view, params=off, **KW)  # type: ignore[arg-type]
    assert not isinstance(got, FailedRegistration), got
    moved = got[0].apply(np.array([C])) - TRUE.apply(np.array([C]))
    assert np.hypot(*moved[0]) == pytest.approx(NORTH, abs=3.0)


def test_without_the_extra_roads_the_better_fit_stands() -> None:
    # the same two copies, no other road: both places show all they hold, nothing to refuse for
    frame, db, view = _case()
    got = register_features(frame, _region(db[:2]), C, footprint=view, **KW)  # type: ignore[arg-type]
    assert not isinstance(got, FailedRegistration), got
    refine = got[1]["refine"]
    # the rival was measured, and shows no more than the winner (all of its DB lines, as both)
    assert refine["rival_explained"] and max(refine["rival_explained"]) < 2 * refine["db_in_view_explained"]


@pytest.mark.parametrize("value", [0.5, -1.0, np.nan, np.inf])
def test_bad_rival_explained_ratio_is_refused(value: float) -> None:
    with pytest.raises(ValidationError, match="rival_explained_ratio"):
        RegistrationParams(rival_explained_ratio=value)
