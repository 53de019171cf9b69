"""FuzzyCMeans reports how many iterations its fit ran (what the speed work budgets)."""

from __future__ import annotations

import numpy as np

from tan_gis.imagery.classify import FuzzyCMeans


def test_n_iter_counts_the_fit_iterations() -> None:
    rng = np.random.default_rng(4)
    X = np.vstack([rng.normal(c, 1.0, (400, 2)) for c in ((0, 0), (3, 0), (0, 3))])
    # tol = 0 never stops early: every allowed iteration runs
    assert FuzzyCMeans(n_clusters=3, seed=0, max_iter=7, tol=0.0).fit(X).n_iter_ == 7
    # a looser stopping rule stops no later, and both stop before the cap
    loose = FuzzyCMeans(n_clusters=3, seed=0, max_iter=500, tol=1e-2).fit(X).n_iter_
    tight = FuzzyCMeans(n_clusters=3, seed=0, max_iter=500, tol=1e-5).fit(X).n_iter_
    assert 1 <= loose <= tight < 500
    assert loose < tight
