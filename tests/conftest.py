"""Shared fixtures: the real data folder (skipped when absent) and tiny rasters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"

settings.register_profile("tan", deadline=None, max_examples=200, derandomize=True)
settings.load_profile("tan")


def shared_file(relative: str) -> Path:
    """Path of a file under ../shared/data, skipping the test when it is not there."""
    path = SHARED_DATA / relative
    if not path.exists():
        pytest.skip(f"real data {relative} not found under {SHARED_DATA} (only on developer machines and CI)")
    return path


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
