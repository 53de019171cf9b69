"""Stability of the FCM initialisation under tiny radiometric changes (issue 4).

k-means++ by inverse-CDF sampling over a randomly ordered subsample jumps to an unrelated
sample when the data move by a hair; the exponential race (``init_sampling="race"``) draws
from the same distribution but keeps its picks. These fixtures fail for the inverse-CDF draw.
"""

from __future__ import annotations

import numpy as np
import pytest

from tan_gis.imagery.classify import FuzzyCMeans, _feature_planes
from tan_gis.imagery.raster import GeoImage
from tests.conftest import shared_file


def _blobs(rng: np.random.Generator) -> np.ndarray:
    """6 Gaussian blobs in 3 features, 6000 samples (N, 3)."""
    centres = rng.uniform(-10, 10, size=(6, 3))
    return (centres[rng.integers(6, size=6000)] + rng.normal(size=(6000, 3))).astype(np.float32)


def _centre_shift(X: np.ndarray, Y: np.ndarray, sampling: str, seed: int, max_iter: int = 1) -> float:
    """Largest move of a centre (sorted by the first feature) between fits to X and Y."""
    a = FuzzyCMeans(n_clusters=6, seed=seed, max_iter=max_iter, init_sampling=sampling).fit(X).centres
    b = FuzzyCMeans(n_clusters=6, seed=seed, max_iter=max_iter, init_sampling=sampling).fit(Y).centres
    return float(np.abs(a[np.argsort(a[:, 0])] - b[np.argsort(b[:, 0])]).max())


def test_race_init_is_continuous_in_the_data(rng: np.random.Generator) -> None:
    X = _blobs(rng)
    # a hair's change, as one level less of an 8-bit stretch: the brightest 0.5 % clipped
    Y = X.copy()
    Y[:, 0] = np.minimum(X[:, 0], np.percentile(X[:, 0], 99.5))
    race = [_centre_shift(X, Y, "race", s) for s in range(5)]
    cdf = [_centre_shift(X, Y, "inverse_cdf", s) for s in range(5)]
    assert max(race) < 0.05, race  # the clipped samples' own move is ~0.01
    # the fixture is sensitive: the inverse-CDF draw picks other samples for some seeds
    assert max(cdf) > 1.0, cdf


def test_race_draws_proportional_to_squared_distance() -> None:
    # 2 clusters, 3 points: after the first pick, the second is drawn ∝ d²
    X = np.array([[0.0], [1.0], [3.0]], dtype=np.float32)
    picks = []
    for s in range(400):
        f = FuzzyCMeans(n_clusters=2, seed=s, max_iter=1, init_sampling="race").fit(X)
        picks.append(np.sort(np.round(f.centres[:, 0]).astype(int)).tolist())
    # pairs containing the far point (3) must dominate: from 0, p(3) = 9/10; from 1, 4/5
    far = np.mean([3 in p for p in picks])
    assert 0.75 < far < 0.97, far


def test_unknown_init_sampling_is_rejected() -> None:
    from tan_gis._errors import ValidationError

    with pytest.raises(ValidationError, match="init_sampling"):
        FuzzyCMeans(init_sampling="nope").fit(np.zeros((20, 2), dtype=np.float32))


@pytest.mark.realdata
def test_vegas_centres_keep_under_one_stretch_level() -> None:
    from tan_gis.imagery import read_image

    img = read_image(shared_file("spacenet_vegas_gray/road_mask_input.tif"))
    grey = np.clip(img.grey * 255, 0, 255).astype(np.uint8)[:600, :600]
    valid = img.valid[:600, :600]
    lo = float(np.percentile(grey[valid], 2))
    shifts = {"race": 0.0, "inverse_cdf": 0.0}
    for seed in (0, 1):
        for sampling in shifts:
            cs = []
            for hi in (254.0, 255.0):  # the 98th percentile is 254.4 on this tile
                s = np.clip((grey.astype(np.float32) - lo) / (hi - lo), 0, 1)
                P, _ = _feature_planes(GeoImage(s[..., None], valid, img.transform, img.crs, img.gsd_m))
                X = P.reshape(P.shape[0], -1).T
                c = FuzzyCMeans(n_clusters=8, seed=seed, max_iter=5, init_sampling=sampling)
                c = c.fit(X, valid=valid.reshape(-1)).centres
                cs.append(c[np.argsort(c[:, 0])])
            shifts[sampling] = max(shifts[sampling], float(np.abs(cs[0][:, 0] - cs[1][:, 0]).max()))
    assert shifts["race"] < 1.5, shifts  # tone L in 0–100: the stretch itself moves L by ≤ 0.4
    assert shifts["inverse_cdf"] > 3.0, shifts  # the fixture catches the jump
