"""The optimised chain gives the features it gave before (a guard for speed work).

The expected numbers were measured on :func:`regression_scene` with the chain at commit
40596eb, before the extraction was vectorised for speed (float64 FCM, square rotation canvases,
per-pixel graph walks). A change that alters results beyond these tolerances is a change of
behaviour, to be measured in ``benchmarks/bench_extract.py`` and against registration, and then
these numbers updated on purpose.
"""

from __future__ import annotations

import cv2
import numpy as np
from affine import Affine
from pyproj import CRS

from tan_gis.features.extract import extract_features
from tan_gis.imagery import GeoImage
from tan_gis.imagery.classify import FuzzyCMeans

#: (x, y) of the intersections, metres from the scene's top-left corner (x east, y north).
BEFORE_INTERSECTIONS = np.array(
    [
        [294.1, -174.4],
        [289.4, -220.3],
        [99.6, -223.3],
        [272.9, -233.0],
        [300.0, -234.2],
        [288.8, -246.0],
        [284.7, -380.7],
    ]
)
BEFORE = {
    "road_centrelines": (14, 1832.6),  # count, total length (m)
    "shorelines": (1, 361.5),
    "vegetation_edges": (9, 4104.2),
}
BEFORE_MASK_PX = 13878


def regression_scene() -> GeoImage:
    """A 640 × 480 px, 1 m rural scene (seeded): a road network with a curve and a dead end,
    two fields, a forest, a pond, a few roofs, sensor noise."""
    rng = np.random.default_rng(7)
    h, w = 480, 640
    img = np.empty((h, w, 3), np.float32)
    img[:] = (0.36, 0.52, 0.24)
    img[:, 330:] = (0.42, 0.50, 0.30)
    tex = cv2.GaussianBlur(rng.normal(0, 0.05, (h, w)).astype(np.float32), (0, 0), 2.0)
    img += tex[..., None]
    img[300:420, 40:200] = (0.16, 0.32, 0.12)  # forest
    yy, xx = np.mgrid[0:h, 0:w]
    img[((yy - 110) / 45.0) ** 2 + ((xx - 520) / 70.0) ** 2 < 1] = (0.12, 0.2, 0.36)  # pond
    for x0, y0 in ((420, 300), (470, 330), (560, 280)):  # roofs
        img[y0 : y0 + 14, x0 : x0 + 20] = (0.72, 0.36, 0.30)
    road = np.zeros((h, w), np.uint8)
    cv2.line(road, (0, 220), (639, 250), 1, 8)
    cv2.line(road, (300, 0), (280, 479), 1, 7)
    cv2.line(road, (100, 221), (120, 40), 1, 6)  # a dead end
    cv2.ellipse(road, (430, 250), (150, 150), 0, 180, 270, 1, 6)  # a curve
    cv2.line(road, (290, 380), (639, 420), 1, 6)
    img[road > 0] = (0.46, 0.46, 0.47)
    img += rng.normal(0, 0.02, img.shape).astype(np.float32)
    return GeoImage(
        np.clip(img, 0, 1),
        np.ones((h, w), bool),
        Affine(1.0, 0, 500000, 0, -1.0, 6000000),
        CRS.from_epsg(32633),
        1.0,
    )


def test_features_are_the_same_as_before_the_speed_work() -> None:
    fs = extract_features(regression_scene())
    inter = fs.layers["intersections"]
    # every junction found before is found again within 1 m, and no other
    xy = np.column_stack([inter.geometry.x - 500000, inter.geometry.y - 6000000])
    assert len(xy) == len(BEFORE_INTERSECTIONS)
    d = np.hypot(*(xy[:, None, :] - BEFORE_INTERSECTIONS[None, :, :]).transpose(2, 0, 1))
    assert d.min(axis=0).max() < 1.0 and d.min(axis=1).max() < 1.0
    assert (inter.n_branches == 3).all()
    for layer, (count, length_m) in BEFORE.items():
        got = fs.layers[layer]
        assert abs(len(got) - count) <= max(1, round(0.1 * count)), layer
        assert abs(got.length.sum() - length_m) <= 0.02 * length_m, layer  # within 2 %
    assert len(fs.layers["water_bodies"]) == 1
    assert abs(int(fs.road_mask.sum()) - BEFORE_MASK_PX) <= 0.01 * BEFORE_MASK_PX  # within 1 %


def test_fcm_memberships_match_the_textbook_formula() -> None:
    # u_ik = 1 / Σ_j (d_ik / d_jk)^(2/(m−1)), in float64 over an (N, k, F) broadcast
    rng = np.random.default_rng(1)
    X = np.vstack([rng.normal(c, 1.0, (300, 3)) for c in ((0, 0, 0), (5, 1, 0), (0, 6, 2))])
    for m in (2.0, 1.7):
        fcm = FuzzyCMeans(n_clusters=3, m=m, seed=0).fit(X)
        mu, sd = fcm.scale_  # type: ignore[misc]
        Z = (X - mu) / sd
        d2 = ((Z[:, None, :] - fcm.centres_[None]) ** 2).sum(-1)  # type: ignore[index]
        ref = 1.0 / ((d2[:, :, None] / d2[:, None, :]) ** (1.0 / (m - 1.0))).sum(-1)
        np.testing.assert_allclose(fcm.memberships(X), ref, atol=1e-4)
        groups = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
        np.testing.assert_allclose(fcm.memberships(X, groups=groups), ref @ groups, atol=1e-4)
        # the centres are a fixed point of the FCM update (converged on well-separated blobs)
        w = ref**m
        np.testing.assert_allclose((w.T @ Z) / w.sum(0)[:, None], fcm.centres_, atol=1e-3)  # type: ignore[arg-type]


def test_fit_on_valid_rows_is_fit_on_those_rows() -> None:
    rng = np.random.default_rng(2)
    X = rng.normal(0, 1, (5000, 3))
    valid = rng.random(5000) > 0.3
    a = FuzzyCMeans(n_clusters=4, seed=3, sample=1000).fit(X, valid=valid)
    b = FuzzyCMeans(n_clusters=4, seed=3, sample=1000).fit(X[valid])
    np.testing.assert_array_equal(a.centres, b.centres)
