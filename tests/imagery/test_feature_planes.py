"""The colour feature planes and the label argmax of the classification against their
straightforward references, bit for bit."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from affine import Affine

from tan_gis.imagery.classify import _feature_planes, classify_unsupervised
from tan_gis.imagery.raster import GeoImage


def _image(data: np.ndarray, valid: np.ndarray | None = None) -> GeoImage:
    v = np.ones(data.shape[:2], bool) if valid is None else valid
    return GeoImage(data, v, Affine(1.0, 0, 0, 0, -1.0, 0), None, 1.0, "t")


def _colour(seed: int, shape: tuple[int, int] = (97, 131)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = rng.random((*shape, 3), dtype=np.float32) ** np.float32(rng.uniform(0.5, 4.0))
    base[rng.random(shape) < 0.05] = 0.0  # black pixels: the denominator's 1e-6 alone
    return np.asarray(cv2.GaussianBlur(base, (5, 5), 1.0) if seed % 2 else base, dtype=np.float32)


@pytest.mark.parametrize("seed", range(6))
def test_excess_green_is_the_two_output_transforms(seed: int) -> None:
    data = _colour(seed)
    planes, _ = _feature_planes(_image(data))
    # the reference: one 3 → 2 transform of numerator and denominator, split, divided
    nd = cv2.transform(data, np.array([[-1, 2, -1, 0], [1, 1, 1, 1e-6]], dtype=np.float32))
    num, den = cv2.split(nd)
    np.testing.assert_array_equal(planes[3], cv2.divide(num, den))
    # the other planes are still Lab and texture (not all the same plane)
    lab = cv2.cvtColor(data, cv2.COLOR_RGB2Lab)
    np.testing.assert_array_equal(planes[0], lab[..., 0])
    assert not np.array_equal(planes[3], planes[4])


@pytest.mark.parametrize("seed", range(4))
def test_labels_are_the_first_maximum_of_the_memberships(seed: int) -> None:
    rng = np.random.default_rng(seed)
    data = _colour(seed + 10)
    valid = rng.random(data.shape[:2]) > 0.1
    cls = classify_unsupervised(_image(data, valid), n_clusters=6, seed=seed)
    ref = np.argmax(cls.memberships, axis=-1).astype(np.int8)
    ref[~valid] = -1
    np.testing.assert_array_equal(cls.labels, ref)
    assert len(np.unique(cls.labels[valid])) > 1


@pytest.mark.parametrize("bands", [1, 3])
def test_a_window_view_gives_the_planes_of_its_copy(bands: int) -> None:
    big = _colour(21, (120, 150))[..., :bands]
    for view in (big[10:90, 20:140], big[::-1][5:70, 3:99], big[:, ::2][:50]):
        a, names_a = _feature_planes(_image(view))
        b, names_b = _feature_planes(_image(np.ascontiguousarray(view)))
        assert names_a == names_b
        np.testing.assert_array_equal(a, b)
