"""The classification's work on bands around the valid pixels against the whole raster, bit
for bit: :func:`tan_gis.imagery.morphology.valid_boxes` covers what it must, the colour feature
planes are the same at every valid pixel, memberships and labels the same everywhere."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from affine import Affine

import tan_gis.imagery.classify as classify
from tan_gis._errors import ValidationError
from tan_gis.imagery.classify import FuzzyCMeans, _classification, _feature_planes, label_clusters
from tan_gis.imagery.morphology import valid_boxes
from tan_gis.imagery.raster import GeoImage


def _footprint(rng: np.random.Generator, shape: tuple[int, int], specks: bool = True) -> np.ndarray:
    """A rectified frame's kind of validity: a random convex quadrilateral in its box, with a
    few random holes and (``specks``) valid pixels outside it besides."""
    rows, cols = shape
    centre = np.array([cols / 2, rows / 2])
    ang = np.sort(rng.uniform(0, 2 * np.pi, 4))
    rad = rng.uniform(0.3, 0.75, 4) * np.array([cols, rows]).min()
    pts = centre + np.column_stack([np.cos(ang), np.sin(ang)]) * rad[:, None]
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(pts).astype(np.int32)], 1)
    out = mask.astype(bool)
    if specks:
        out[rng.random(shape) < 0.002] = True  # isolated valid pixels outside the footprint
    out[rng.random(shape) < 0.01] = False  # and invalid ones inside
    return out


def _masks(seed: int, shape: tuple[int, int]) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    one = np.zeros(shape, bool)
    one[rng.integers(shape[0]), rng.integers(shape[1])] = True
    corner = np.zeros(shape, bool)
    corner[-3:, -5:] = True
    return [_footprint(rng, shape), rng.random(shape) > 0.7, np.ones(shape, bool), one, corner]


def _covered(boxes: list[tuple[int, ...]], shape: tuple[int, int], margin: tuple[int, int]) -> np.ndarray:
    """The cores as a mask; checks on the way that cores are disjoint, in row order and that
    each crop is its core grown by the margin (clipped)."""
    rows, cols = shape
    core = np.zeros(shape, np.int32)
    last = 0
    for r0, r1, c0, c1, y0, y1, x0, x1 in boxes:
        assert last <= r0 < r1 <= rows and 0 <= c0 < c1 <= cols
        assert (y0, y1, x0, x1) == (
            max(r0 - margin[0], 0),
            min(r1 + margin[0], rows),
            max(c0 - margin[1], 0),
            min(c1 + margin[1], cols),
        )
        core[r0:r1, c0:c1] += 1
        last = r1
    assert core.max(initial=0) <= 1
    return core > 0


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("grow", [0, 1, 7, 20])
def test_the_cores_cover_the_grown_valid_pixels(seed: int, grow: int) -> None:
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(1, 300)), int(rng.integers(1, 300)))
    margin = (int(rng.integers(0, 30)), int(rng.integers(0, 30)))
    for valid in _masks(seed, shape):
        boxes = valid_boxes(valid, grow=grow, margin=margin, box_px=int(rng.integers(0, 5000)))
        if boxes is None:  # not worth it: only when the crops would cover most of the raster
            full = valid_boxes(valid, grow=grow, margin=margin)
            assert full is None or sum((b[5] - b[4]) * (b[7] - b[6]) for b in full) > 0.5 * valid.size
            continue
        need = cv2.dilate(valid.view(np.uint8), np.ones((2 * grow + 1, 2 * grow + 1), np.uint8)) > 0
        assert not (need & ~_covered(boxes, shape, margin)).any()
        if not valid.any():
            assert boxes == []


def test_bands_leave_out_a_rectified_frames_empty_half() -> None:
    rng = np.random.default_rng(3)
    valid = _footprint(rng, (1200, 1100), specks=False)
    boxes = valid_boxes(valid, box_px=2048)
    assert boxes is not None
    area = sum((r1 - r0) * (c1 - c0) for r0, r1, c0, c1, *_ in boxes)
    assert area < valid.mean() * valid.size * 1.25  # far less than the raster
    assert valid_boxes(np.ones((50, 60), bool)) is None  # nothing to leave out


def test_valid_boxes_rejects_bad_arguments() -> None:
    with pytest.raises(ValidationError, match="grow"):
        valid_boxes(np.ones((4, 4), bool), grow=-1)
    with pytest.raises(ValidationError, match="mask"):
        valid_boxes(np.ones(4, bool))


def _image(data: np.ndarray, valid: np.ndarray) -> GeoImage:
    return GeoImage(data, valid, Affine(0.3, 0, 0, 0, -0.3, 0), None, 0.3, "t")


def _colour(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    data = rng.random((*shape, 3), dtype=np.float32) ** np.float32(rng.uniform(0.5, 3.0))
    data[rng.random(shape) < 0.05] = 0.0
    return np.asarray(cv2.GaussianBlur(data, (5, 5), 1.0), dtype=np.float32)


@pytest.mark.parametrize("seed", range(5))
def test_valid_only_planes_are_the_planes_at_every_valid_pixel(seed: int) -> None:
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(40, 260)), int(rng.integers(40, 260)))
    data = _colour(rng, shape)
    for valid in _masks(seed, shape):
        img = _image(data, valid)
        full, names = _feature_planes(img)
        fast, names_fast = _feature_planes(img, valid_only=True)
        assert names == names_fast
        np.testing.assert_array_equal(fast[:, valid], full[:, valid])
        np.testing.assert_array_equal(fast[4], full[4])  # the texture stays whole
    # grey images are unaffected
    grey = _image(data[..., :1].copy(), _masks(seed, shape)[0])
    np.testing.assert_array_equal(_feature_planes(grey, valid_only=True)[0], _feature_planes(grey)[0])


@pytest.mark.parametrize("seed", range(4))
def test_banded_classification_is_the_whole_rasters(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(60, 240)), int(rng.integers(60, 240)))
    data = _colour(rng, shape)
    planes, names = _feature_planes(_image(data, np.ones(shape, bool)))
    P = planes.reshape(planes.shape[0], -1)
    fcm = FuzzyCMeans(n_clusters=6, seed=seed).fit(P.T)
    classes = label_clusters(fcm.centres, names)
    for valid in _masks(seed, shape):
        fast = _classification(fcm, classes, P, valid.reshape(-1), *shape)
        with monkeypatch.context() as m:
            m.setattr(classify, "valid_boxes", lambda *a, **k: None)  # the whole-raster path
            ref = _classification(fcm, classes, P, valid.reshape(-1), *shape)
        np.testing.assert_array_equal(fast.memberships, ref.memberships)
        np.testing.assert_array_equal(fast.labels, ref.labels)
        # and what the whole-raster path means: argmax, −1 and 0 where invalid
        want = np.argmax(ref.memberships, axis=-1).astype(np.int8)
        want[~valid] = -1
        np.testing.assert_array_equal(fast.labels, want)
        assert not fast.memberships[~valid].any()
        if valid.sum() > 100:
            assert len(np.unique(fast.labels[valid])) > 1
