"""The direct FITPACK path of the centreline splines against splprep/splev, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import splev, splprep

from tan_gis.features.roads import _parametric_fit


def _reference(p: np.ndarray, s: float, n: int) -> list[np.ndarray]:
    tck, _ = splprep([p[:, 0], p[:, 1]], k=3, s=s)
    u = np.linspace(0, 1, n)
    return [*splev(u, tck), *splev(u, tck, der=1), *splev(u, tck, der=2)]


@pytest.mark.parametrize("m", [4, 5, 9, 40, 333])
@pytest.mark.parametrize("s_per_point", [0.0, 0.3, 1.0])
def test_parametric_fit_equals_splprep_splev(m: int, s_per_point: float) -> None:
    rng = np.random.default_rng(m)
    # a wandering path of pixel-sized steps, in metres at 0.3 m per pixel
    steps = rng.integers(-1, 2, size=(m, 2)) + np.array([2, 0])  # x always advances: no repeats
    p = np.cumsum(steps, axis=0).astype(float) * 0.3 + rng.uniform(0, 500, 2)
    n = max(int(m * 0.3), 8)
    got = _parametric_fit(p, m * s_per_point, n)
    want = _reference(p, m * s_per_point, n)
    assert len(got) == 6
    for g, w in zip(got, want, strict=True):
        assert g.shape == (n,)
        np.testing.assert_array_equal(g, w)


def test_parametric_fit_differs_with_smoothing() -> None:
    """The smoothing reaches the fit (the comparison above could not tell a fit that ignores it)."""
    rng = np.random.default_rng(3)
    p = np.column_stack([np.arange(60.0), rng.normal(0, 1.0, 60)])
    a = _parametric_fit(p, 0.0, 30)
    b = _parametric_fit(p, 60.0, 30)
    assert not np.array_equal(a[1], b[1])


def test_centreline_attributes_are_the_per_line_reference() -> None:
    """The layer's curvature statistics and node JSON, computed over all lines at once, are
    what np.mean, np.max and json.dumps give line by line."""
    import json

    import cv2
    from affine import Affine

    from tan_gis.features.extract import _centrelines
    from tan_gis.features.roads import centreline_splines, road_graph_from_mask
    from tan_gis.imagery.raster import GeoImage

    mask = np.zeros((200, 240), np.uint8)
    cv2.line(mask, (5, 100), (235, 100), 1, 5)
    cv2.line(mask, (120, 5), (120, 195), 1, 5)
    cv2.ellipse(mask, (60, 50), (40, 25), 20, 0, 300, 1, 4)
    cv2.line(mask, (150, 150), (230, 185), 1, 4)
    image = GeoImage(
        np.zeros((200, 240, 1), np.float32),
        np.ones((200, 240), bool),
        Affine(0.5, 0, 1e5, 0, -0.5, 5e5),
        None,
        0.5,
        "t",
    )
    sg = road_graph_from_mask(mask.astype(bool), 0.5)
    layer = _centrelines(sg, image, {"source": "s", "epoch": ""})
    paths = [d["path"] for *_, d in sg.graph.edges(data=True)]
    xy = [np.column_stack(image.pixel_to_xy(p[:, 0], p[:, 1])) for p in paths]
    ref = [r for r in centreline_splines(xy) if len(r[0]) >= 2]
    assert len(layer) == len(ref) >= 4
    for (_, nodes, curv), (_, row) in zip(ref, layer.iterrows(), strict=True):
        assert row["curvature_mean"] == float(np.mean(np.abs(curv)))
        assert row["curvature_max"] == float(np.max(np.abs(curv)))
        assert row["spline_nodes"] == json.dumps(np.round(nodes, 3).tolist())


def test_a_broken_private_fitpack_falls_back_to_the_public_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    """A SciPy whose private FITPACK signatures changed: the self-check refuses the fast path and
    the public calls give the same spline, instead of a TypeError from deep inside SciPy."""
    from tan_gis.features import roads

    class _Broken:
        def _parcur(self, *args: object) -> None:
            raise TypeError("changed signature")

    monkeypatch.setattr(roads, "_fitpack", _Broken())
    monkeypatch.setattr(roads, "_FAST_FITPACK", [])
    assert not roads._fast_fitpack_ok()
    p = np.column_stack([np.arange(30.0), np.sin(np.arange(30.0) / 5)])
    for g, w in zip(_parametric_fit(p, 3.0, 12), _reference(p, 3.0, 12), strict=True):
        np.testing.assert_array_equal(g, w)
