"""Classification containers: hard labels as memberships."""

from __future__ import annotations

import numpy as np
import pytest

from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import CLASSES, ROAD, Classification


def test_labels_become_one_hot_memberships_and_bad_labels_are_refused() -> None:
    ok = np.array([[ROAD, -1]], np.int8)
    m = Classification.from_labels(ok, np.array([ROAD])).memberships
    assert m.shape == (1, 2, len(CLASSES)) and m.dtype == np.float32
    assert m[0, 0, ROAD] == 1.0 and m[0, 0].sum() == 1.0 and m[0, 1].sum() == 0.0
    for bad in (np.array([[-2]], np.int8), np.array([[len(CLASSES)]], np.int8), np.array([[0.5]])):
        with pytest.raises(ValidationError, match="class indices"):
            Classification.from_labels(bad, np.array([ROAD]))
