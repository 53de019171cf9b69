"""Water and vegetation outlines: the fast tracing (OpenCV contours, Douglas–Peucker, half a
pixel of growth) against the exact pixel-edge one (rasterio, topology-preserving
simplification), and the border cut."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import shapely
from affine import Affine
from pyproj import CRS

from tan_gis.features.extract import _image_border, _outline_lines, _polygons, _polygons_exact
from tan_gis.imagery import GeoImage


def _image(mask: np.ndarray, gsd_m: float = 0.5) -> GeoImage:
    h, w = mask.shape
    return GeoImage(
        np.zeros((h, w, 3), np.float32),
        np.ones((h, w), bool),
        Affine(gsd_m, 0, 400000, 0, -gsd_m, 5000000),
        CRS.from_epsg(32633),
        gsd_m,
    )


def _scene() -> np.ndarray:
    """A lake with an island and a bay, a rotated field, a small pond (below the area limit),
    a blob cut by the image's right edge; seeded ragged edges."""
    rng = np.random.default_rng(3)
    m = np.zeros((300, 400), np.uint8)
    cv2.ellipse(m, (120, 140), (90, 60), 15, 0, 360, 1, -1)
    cv2.circle(m, (110, 140), 18, 0, -1)  # island: a hole
    cv2.circle(m, (205, 150), 20, 0, -1)  # bay
    box = cv2.boxPoints(((300, 70), (80, 40), 30)).astype(np.int32)
    cv2.fillPoly(m, [box], 1)
    cv2.circle(m, (300, 240), 3, 1, -1)  # pond of ~29 px = 7 m² at 0.5 m
    cv2.circle(m, (395, 220), 30, 1, -1)  # leaves the image
    noise = cv2.GaussianBlur(rng.normal(0, 1, m.shape).astype(np.float32), (0, 0), 1.5) > 0.8
    m[noise & (cv2.dilate(m, np.ones((3, 3), np.uint8)) > 0)] = 1  # ragged shores
    return cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)).astype(bool)


@pytest.mark.parametrize("simplify_px", [1.0, 1.5])
def test_fast_outlines_match_the_exact_pixel_edge_ones(simplify_px: float) -> None:
    mask = _scene()
    img = _image(mask)
    exact = _polygons_exact(mask, img, 20.0, simplify_px)
    fast = _polygons(mask, img, 20.0, simplify_px)
    assert len(fast) == len(exact) == 3  # the pond is below 20 m²
    assert all(p.is_valid for p in fast)
    # the island survives as a hole, the same size to within a pixel of its perimeter
    holes = [len(p.interiors) for p in fast]
    assert sorted(holes) == sorted(len(p.interiors) for p in exact) and max(holes) == 1
    a, b = shapely.union_all(exact), shapely.union_all(fast)
    perimeter_px = a.boundary.length / img.gsd_m
    # mean displacement of the outline (symmetric difference per unit length), in pixels:
    # the growth puts the contours on the pixel edges, not half a pixel inside
    assert shapely.symmetric_difference(a, b).area / img.gsd_m**2 / perimeter_px < 0.35
    # each is within its tolerance of the traced outline, so they are within both of each other
    assert shapely.hausdorff_distance(a.boundary, b.boundary) / img.gsd_m <= 2 * simplify_px + 0.5
    assert abs(b.area - a.area) < 0.02 * a.area
    # and the pixel count: the region's own area
    assert abs(b.area / img.gsd_m**2 - mask.sum()) < 0.02 * mask.sum()


def test_without_growth_the_outlines_would_sit_half_a_pixel_inside() -> None:
    # guards the half-pixel growth: a 40 × 30 px rectangle's polygon is 40 × 30 px, not 39 × 29
    mask = np.zeros((60, 80), bool)
    mask[10:40, 20:60] = True
    img = _image(mask, gsd_m=1.0)
    (p,) = _polygons(mask, img, 0.0)
    x0, y0, x1, y1 = p.bounds
    assert (x1 - x0, y1 - y0) == pytest.approx((40.0, 30.0))
    assert (x0 - 400000, 5000000 - y1) == pytest.approx((20.0, 10.0))  # pixel-edge placement
    assert p.area == pytest.approx(1200.0)


def test_empty_and_tiny_masks() -> None:
    img = _image(np.zeros((20, 20), bool))
    assert _polygons(np.zeros((20, 20), bool), img, 0.0) == []
    one = np.zeros((20, 20), bool)
    one[5, 5] = True
    assert _polygons(one, img, 1.0) == []  # a pixel: no ring, and below any area limit


def test_outline_off_the_border_is_one_line_per_piece() -> None:
    # a field cut by the left edge: its boundary off the border is ONE line, wherever the
    # polygon's ring starts
    mask = np.zeros((100, 120), bool)
    cv2.circle(mask.view(np.uint8), (0, 50), 35, 1, -1)
    cv2.circle(mask.view(np.uint8), (80, 50), 20, 1, -1)  # and a closed one
    img = _image(mask, gsd_m=1.0)
    polys = _polygons(mask, img, 100.0)
    lines = _outline_lines(polys, _image_border(img), 5.0)
    assert len(lines) == 2
    # the half circle off the edge (less the 1.5 px cut along the border), the closed circle
    expected = [np.pi * 35.5 - 3.0, 2 * np.pi * 20.5]
    assert sorted(shapely.length(lines)) == pytest.approx(expected, rel=0.04)


def test_a_rings_start_vertex_does_not_split_its_outline() -> None:
    # a field against the left edge whose ring starts in the middle of its bottom side: the
    # boundary off the border (bottom, right, top: 90 m less the 1.5 m cut at each end) is
    # one line, not two pieces meeting at the start vertex
    img = _image(np.zeros((100, 120), bool), gsd_m=1.0)
    x0, y0 = 400000.0, 5000000.0
    ring = [(x0 + 15, y0 - 60), (x0 + 30, y0 - 60), (x0 + 30, y0 - 30), (x0, y0 - 30), (x0, y0 - 60)]
    (line,) = _outline_lines([shapely.Polygon(ring)], _image_border(img), 5.0)
    assert line.length == pytest.approx(87.0, abs=0.1)
