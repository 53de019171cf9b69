"""The outline cleaning on the mask's bounding box gives OpenCV's full-image opening and closing."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis.features.extract import _clean
from tan_gis.imagery.morphology import disk


@pytest.mark.parametrize(
    ("seed", "gsd_m", "radius_m"), [(0, 0.3, 1.0), (1, 0.3, 1.5), (2, 1.0, 1.5), (3, 0.3, 2.0)]
)
def test_clean_equals_full_image_morphology(seed: int, gsd_m: float, radius_m: float) -> None:
    rng = np.random.default_rng(seed)
    m = np.zeros((240, 300), np.uint8)
    # a pond and specks in one corner region, one blob touching the image edge
    cx, cy = int(rng.integers(60, 140)), int(rng.integers(60, 120))
    cv2.ellipse(m, (cx, cy), (int(rng.integers(10, 40)), int(rng.integers(8, 30))), 20, 0, 360, 1, -1)
    ys, xs = rng.integers(cy - 40, cy + 40, 30), rng.integers(cx - 40, cx + 40, 30)
    m[np.clip(ys, 0, 239), np.clip(xs, 0, 299)] = 1
    cv2.circle(m, (299, int(rng.integers(0, 240))), 12, 1, -1)
    k = disk(radius_m, gsd_m)
    want = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_OPEN, k), cv2.MORPH_CLOSE, k) > 0
    got = _clean(m.astype(bool), gsd_m, radius_m)
    assert want.any()
    np.testing.assert_array_equal(got, want)


def test_clean_of_a_small_mask_away_from_the_edges() -> None:
    m = np.zeros((300, 400), bool)
    m[140:160, 180:230] = True  # a bounding box far inside the image
    m[150, 175] = True  # a speck the opening removes
    got = _clean(m, 0.3, 1.0)
    k = disk(1.0, 0.3)
    want = cv2.morphologyEx(cv2.morphologyEx(m.view(np.uint8), cv2.MORPH_OPEN, k), cv2.MORPH_CLOSE, k) > 0
    np.testing.assert_array_equal(got, want)
    assert not got[150, 175] and got[150, 200]
