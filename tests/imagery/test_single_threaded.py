"""imagery.onboard.single_threaded: one OpenCV and one BLAS thread inside, the caller's after."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from threadpoolctl import threadpool_info

from tan_gis.imagery.onboard import single_threaded


def _blas_threads() -> list[int]:
    return [int(p["num_threads"]) for p in threadpool_info() if p["user_api"] == "blas"]


def test_one_thread_inside_and_the_callers_counts_after() -> None:
    before_cv, before_blas = cv2.getNumThreads(), _blas_threads()
    with single_threaded():
        assert cv2.getNumThreads() == 1
        assert _blas_threads() and all(n == 1 for n in _blas_threads())
        a = np.random.default_rng(0).random((64, 64))
        inside = a @ a
    assert cv2.getNumThreads() == before_cv
    assert _blas_threads() == before_blas
    np.testing.assert_array_equal(inside, a @ a)  # the same product (these shapes: one thread anyway)


def test_counts_restored_when_the_block_raises() -> None:
    orig = cv2.getNumThreads()
    cv2.setNumThreads(2)
    try:
        with pytest.raises(RuntimeError, match="boom"), single_threaded():
            assert cv2.getNumThreads() == 1
            raise RuntimeError("boom")
        assert cv2.getNumThreads() == 2
    finally:
        cv2.setNumThreads(orig)
