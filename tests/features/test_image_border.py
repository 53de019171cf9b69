"""The image border's invalid polygons from row spans against rasterio's tracing, bit for bit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import shapely
from affine import Affine
from pyproj import CRS

from tan_gis.features.extract import _invalid_polygons, _polygons_exact, _span_rings
from tan_gis.imagery import GeoImage


def _image(valid: np.ndarray, rng: np.random.Generator) -> GeoImage:
    gsd = float(rng.choice([0.3, 0.5, 1.0, 0.2999]))
    x0, y0 = float(rng.uniform(3e5, 7e5)), float(rng.uniform(1e6, 7e6))
    data = np.zeros((*valid.shape, 1), np.float32)
    return GeoImage(data, valid, Affine(gsd, 0.0, x0, 0.0, -gsd, y0), CRS.from_epsg(32632), gsd, "t")


def _rotated_rectangle(rng: np.random.Generator) -> np.ndarray:
    rows, cols = (int(v) for v in rng.integers(40, 260, 2))
    valid = np.zeros((rows, cols), np.uint8)
    centre = (cols / 2 + rng.uniform(-3, 3), rows / 2 + rng.uniform(-3, 3))
    size = (float(rng.uniform(10, cols - 4)), float(rng.uniform(10, rows - 4)))
    box = cv2.boxPoints((centre, size, float(rng.uniform(0, 180))))
    cv2.fillConvexPoly(valid, np.round(box).astype(np.int32), 1)
    valid[[0, -1]] = 0
    valid[:, [0, -1]] = 0
    return valid.astype(bool)


def _same(a: list[shapely.Polygon], b: list[shapely.Polygon]) -> bool:
    return len(a) == len(b) and all(shapely.to_wkb(p) == shapely.to_wkb(q) for p, q in zip(a, b, strict=True))


@pytest.mark.parametrize("seed", range(25))
def test_spans_give_the_traced_polygons(seed: int) -> None:
    rng = np.random.default_rng(seed)
    valid = _rotated_rectangle(rng)
    img = _image(valid, rng)
    # (a few rasterisations have a corner-only contact: traced, the same by construction)
    assert _same(_invalid_polygons(img), _polygons_exact(~valid, img, 0.0))


def test_most_rotated_rectangles_take_the_span_path() -> None:
    hits = sum(
        _span_rings(v, Affine(1.0, 0, 0, 0, -1.0, 0)) is not None
        for v in (_rotated_rectangle(np.random.default_rng(s)) for s in range(25))
    )
    assert hits >= 15


def _cases_off_the_span_path() -> list[np.ndarray]:
    base = np.zeros((30, 40), bool)
    base[5:25, 5:35] = True
    hole = base.copy()
    hole[10:12, 10:14] = False  # an invalid island
    two_runs = base.copy()
    two_runs[12, 20] = False  # a row with two runs
    corner = np.zeros((30, 40), bool)
    corner[5:10, 5:10] = True
    corner[10:15, 10:15] = True  # touching at a corner only
    edge = base.copy()
    edge[0, 10] = True  # a valid pixel on the image's outer ring
    gap = np.zeros((30, 40), bool)
    gap[5:10, 5:10] = True
    gap[15:20, 5:10] = True  # two blocks, empty rows between
    return [hole, two_runs, corner, edge, gap]


@pytest.mark.parametrize("case", range(5))
def test_other_masks_are_traced(case: int) -> None:
    valid = _cases_off_the_span_path()[case]
    img = _image(valid, np.random.default_rng(case))
    assert _span_rings(valid, img.transform) is None
    assert _same(_invalid_polygons(img), _polygons_exact(~valid, img, 0.0))


def test_a_hand_checked_ring() -> None:
    valid = np.zeros((6, 7), bool)
    valid[1, 3] = True
    valid[2, 2:5] = True
    valid[3, 1:6] = True
    valid[4, 2:4] = True
    rings = _span_rings(valid, Affine.identity())
    assert rings is not None
    shell, hole = rings
    np.testing.assert_array_equal(shell, [[0, 0], [0, 6], [7, 6], [7, 0], [0, 0]])
    want = [[3, 1], [4, 1], [4, 2], [5, 2], [5, 3], [6, 3], [6, 4], [4, 4], [4, 5], [2, 5], [2, 4], [1, 4], [1, 3], [2, 3], [2, 2], [3, 2], [3, 1]]  # fmt: skip
    np.testing.assert_array_equal(hole, want)
