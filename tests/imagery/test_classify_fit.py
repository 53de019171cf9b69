"""FCM fitting: the k-means++ initialisation and the stopping rule of the unsupervised classifier."""

from __future__ import annotations

import numpy as np

from tan_gis.imagery.classify import FuzzyCMeans, classify_unsupervised
from tests.imagery.test_read_classify import _synthetic_scene


def test_kmeans_plus_plus_picks_the_textbook_centres() -> None:
    # D² sampling against ALL centres chosen so far, recomputed each step, with the same draws
    rng_data = np.random.default_rng(4)
    X = np.vstack([rng_data.normal(c, 1.0, (400, 3)) for c in ((0, 0, 0), (6, 0, 1), (0, 7, 3), (5, 5, 5))])
    fcm = FuzzyCMeans(n_clusters=6, seed=9, max_iter=0).fit(X)  # no iteration: the initial centres
    mu, sd = fcm.scale_  # type: ignore[misc]
    Z = (X - mu) / sd
    rng = np.random.default_rng(9)
    centres = [Z[rng.integers(Z.shape[0])]]
    for _ in range(1, 6):
        d2 = np.min(((Z[:, None, :] - np.asarray(centres)[None]) ** 2).sum(-1), axis=1)
        centres.append(Z[rng.choice(Z.shape[0], p=d2 / d2.sum())])
    np.testing.assert_allclose(fcm.centres_, np.asarray(centres), atol=1e-6)  # type: ignore[arg-type]


def test_the_stopping_rule_reaches_the_fit() -> None:
    img = _synthetic_scene()
    strict = classify_unsupervised(img)
    one_step = classify_unsupervised(img, tol=1e9)  # stops after the first update
    loose = classify_unsupervised(img, tol=1e-2)
    assert not np.array_equal(strict.memberships, one_step.memberships)
    assert (loose.labels == strict.labels).mean() > 0.99
