"""binary_morphology (decomposed kernels) gives OpenCV's pixels for the chain's kernels."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis._errors import ValidationError
from tan_gis.imagery.morphology import _plan, binary_morphology, disk, line_kernel

OPS = (cv2.MORPH_ERODE, cv2.MORPH_DILATE, cv2.MORPH_OPEN, cv2.MORPH_CLOSE)


def _mask(shape: tuple[int, int], density: float, seed: int) -> np.ndarray:
    """A seeded 0/1 mask: noise of the given density, plus a few thick lines to the border."""
    rng = np.random.default_rng(seed)
    m = (rng.random(shape) < density).astype(np.uint8)
    for _ in range(4):
        x0, y0, x1, y1 = (int(v) for v in rng.integers(-20, max(shape) + 20, 4))
        cv2.line(m, (x0, y0), (x1, y1), 1, int(rng.integers(3, 12)))
    return m


KERNELS = [line_kernel(28.0, a, 0.3) for a in range(0, 180, 15)] + [
    line_kernel(18.0, 40.0, 0.3),
    disk(1.5, 0.3),
    disk(2.0, 0.3),
    disk(1.0, 0.3),
    line_kernel(18.0, 30.0, 1.0),
]


@pytest.mark.parametrize("k", range(len(KERNELS)))
@pytest.mark.parametrize(("shape", "density", "seed"), [((97, 131), 0.6, 0), ((160, 121), 0.93, 1)])
def test_equals_opencv(k: int, shape: tuple[int, int], density: float, seed: int) -> None:
    kernel = KERNELS[k]
    m = _mask(shape, density, seed)
    for op in OPS:
        want = np.asarray(cv2.morphologyEx(m, op, kernel)) > 0
        got = binary_morphology(m, op, kernel) > 0
        assert got.shape == want.shape
        assert np.array_equal(got, want), (kernel.shape, int(kernel.sum()), op, int((got != want).sum()))


def test_long_lines_are_decomposed() -> None:
    # a 93-pixel line: far fewer modelled passes than its points (the point of the function)
    kernel = line_kernel(28.0, 15.0, 0.3)
    pts = tuple((int(r) - 46, int(c) - 46) for r, c in zip(*np.nonzero(kernel), strict=True))
    plan, cost = _plan(pts)
    assert plan[1] is not None
    assert cost < 0.5 * len(pts)


def test_rejects_bad_input() -> None:
    m = np.zeros((8, 8), np.uint8)
    with pytest.raises(ValidationError, match="op"):
        binary_morphology(m, cv2.MORPH_GRADIENT, disk(1.0, 1.0))
    with pytest.raises(ValidationError, match="non-zero"):
        binary_morphology(m, cv2.MORPH_OPEN, np.zeros((3, 3), np.uint8))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_component_skeletons_are_the_whole_masks(seed: int) -> None:
    # thinning each candidate component on its bounding box = thinning the whole mask
    from skimage.morphology import skeletonize

    from tan_gis.imagery.morphology import RoadMaskParams, filter_components_with_skeleton

    rng = np.random.default_rng(seed)
    m = np.zeros((200, 260), np.uint8)
    for _ in range(6):
        x0, y0, x1, y1 = (int(v) for v in rng.integers(-20, 280, 4))
        cv2.line(m, (x0, y0), (x1, y1), 1, int(rng.integers(2, 7)))
    for _ in range(6):
        cv2.circle(m, (int(rng.integers(0, 260)), int(rng.integers(0, 200))), int(rng.integers(3, 25)), 1, -1)
    mask = m.astype(bool)
    params = RoadMaskParams(min_area_m2=40.0, max_width_m=8.0)
    kept, skel = filter_components_with_skeleton(mask, 1.0, params)
    n_kept = cv2.connectedComponents(kept.view(np.uint8), connectivity=8)[0] - 1
    assert n_kept >= 1 and kept.sum() < mask.sum()  # some components kept, some dropped
    np.testing.assert_array_equal(skel, skeletonize(mask) & kept)
    # kept is a union of whole components of the mask (each all in or all out)
    n, lab = cv2.connectedComponents(m, connectivity=8)
    inside = np.bincount(lab[kept], minlength=n)
    sizes = np.bincount(lab.ravel(), minlength=n)
    assert not kept[~mask].any()
    assert ((inside == 0) | (inside == sizes))[1:].all()


@pytest.mark.parametrize(
    ("seed", "length_m", "gsd_m"), [(0, 28.0, 0.3), (1, 18.0, 0.3), (2, 18.0, 1.0), (3, 28.0, 1.0)]
)
def test_directional_opening_is_the_union_of_opencv_openings(
    seed: int, length_m: float, gsd_m: float
) -> None:
    from tan_gis.imagery.morphology import directional_opening

    m = _mask((200, 260), 0.0, seed)
    m |= (np.random.default_rng(seed + 10).random(m.shape) < 0.15).astype(np.uint8)  # blobs and noise
    want = np.zeros_like(m)
    for i in range(12):
        want |= np.asarray(cv2.morphologyEx(m, cv2.MORPH_OPEN, line_kernel(length_m, 15.0 * i, gsd_m)))
    got = directional_opening(m.astype(bool), length_m, gsd_m)
    assert got.any() and not got.all()
    np.testing.assert_array_equal(got, want > 0)
