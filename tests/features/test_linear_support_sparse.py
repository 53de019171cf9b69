"""The sparse evaluation of the linear support (at the mask's cells only) equals the dense one."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from tan_gis.imagery import morphology


def _roads(shape: tuple[int, int], seed: int) -> np.ndarray:
    """A sparse seeded mask: random straight roads of 3–9 px (some leaving the image) and blobs."""
    rng = np.random.default_rng(seed)
    m = np.zeros(shape, np.uint8)
    h, w = shape
    for _ in range(8):
        x0, y0, x1, y1 = rng.integers(-40, max(h, w) + 40, 4)
        cv2.line(m, (int(x0), int(y0)), (int(x1), int(y1)), 1, int(rng.integers(3, 10)))
    for _ in range(5):
        cv2.circle(m, (int(rng.integers(0, w)), int(rng.integers(0, h))), int(rng.integers(4, 15)), 1, -1)
    return m.astype(bool)


@pytest.mark.parametrize(
    ("seed", "gsd_m", "cell_m"), [(0, 1.0, 1.0), (1, 0.5, 0.5), (2, 0.5, 1.0), (3, 0.3, 0.7)]
)
def test_sparse_support_equals_dense(
    monkeypatch: pytest.MonkeyPatch, seed: int, gsd_m: float, cell_m: float
) -> None:
    mask = _roads((240 + 17 * seed, 330 - 23 * seed), seed)
    kw = {"length_m": 20.0, "width_m": 30.0, "min_along": 0.8, "max_across": 0.6, "cell_m": cell_m}
    calls: list[int] = []
    real = morphology._support_at

    def counting(*args: object, **kwargs: object) -> np.ndarray:
        calls.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(morphology, "_support_at", counting)
    monkeypatch.setattr(morphology, "_SPARSE_MAX_FRACTION", 1.01)
    sparse, seeds = morphology.linear_support_with_seeds(mask, gsd_m, **kw)  # type: ignore[arg-type]
    assert calls, "the sparse path did not run"
    monkeypatch.setattr(morphology, "_SPARSE_MAX_FRACTION", -1.0)
    n_sparse = len(calls)
    dense, _ = morphology.linear_support_with_seeds(mask, gsd_m, **kw)  # type: ignore[arg-type]
    assert len(calls) == n_sparse  # the dense path does not use it
    assert dense.any() and not dense.all()
    np.testing.assert_array_equal(sparse, dense)
    np.testing.assert_array_equal(seeds, sparse)  # no hysteresis: the seeds are the kept pixels


def test_hysteresis_keeps_the_dense_path(monkeypatch: pytest.MonkeyPatch) -> None:
    # with hysteresis the cells between mask pixels matter (they connect weak runs to strong
    # ones), so the sparse path must not run
    monkeypatch.setattr(morphology, "_SPARSE_MAX_FRACTION", 1.01)
    monkeypatch.setattr(morphology, "_support_at", lambda *a, **k: pytest.fail("sparse path used"))
    morphology.linear_support_with_seeds(
        _roads((200, 200), 5),
        1.0,
        length_m=20.0,
        width_m=30.0,
        min_along=0.9,
        max_across=0.5,
        grow_min_along=0.8,
    )
