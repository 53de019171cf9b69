"""The dark-ridge fallback of ``register_frame``: when the colour classes give no fix, the road
from the frame's tone (``imagery.ridge_mask.shadow_robust_road_classification``) is associated,
under a stricter inlier fraction."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest
import rasterio.features
from affine import Affine

import tan_gis.matching.register as reg
from tan_gis.camera import PinholeCamera
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.imagery import ArraySource, GeoImage
from tan_gis.imagery.classify import OTHER, ROAD, Classification
from tan_gis.sim.render import render_frame
from tests.matching.test_matching import UTM, C, _curvy_roads, _region

CAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
GSD_M = 0.5
OFFSET_M = (14.0, -9.0)  # truth − prior, metres east and north


def _ortho() -> ArraySource:
    """The curvy test roads as 10 m dark asphalt (tone 0.25) on a mottled bright ground
    (0.55–0.7), colour, 0.5 m, ±450 m around ``C`` (seeded)."""
    n = int(900 / GSD_M)
    tr = Affine(GSD_M, 0, C[0] - 450, 0, -GSD_M, C[1] + 450)
    rng = np.random.default_rng(11)
    ground = 0.62 + cv2.GaussianBlur(rng.normal(0, 0.08, (n, n)).astype(np.float32), (0, 0), 12.0)
    road = rasterio.features.rasterize(
        [g.buffer(5.0) for g in _curvy_roads()], out_shape=(n, n), transform=tr
    )
    tone = np.where(road > 0, 0.25, ground) + rng.normal(0, 0.01, (n, n))
    rgb = np.stack([tone * 1.05, tone, tone * 0.9])
    return ArraySource(np.clip(255 * rgb, 0, 255).astype(np.uint8), tr, UTM)


def _frame_and_prior() -> tuple[GeoImage, Pose, tuple[float, float]]:
    truth_xy = (C[0] + 20.0, C[1] + 10.0)
    lat, lon = from_projected(*truth_xy, UTM)
    truth = Pose(float(lat), float(lon), 300.0, 0.0, 0.0, 12.0)
    fr = render_frame(_ortho(), CAM, truth, height_m=0.0)
    frame = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
    plat, plon = from_projected(truth_xy[0] - OFFSET_M[0], truth_xy[1] - OFFSET_M[1], UTM)
    return frame, Pose(float(plat), float(plon), 300.0, 0.0, 0.0, 13.5), truth_xy


def _colour_path_sees_no_road(monkeypatch: pytest.MonkeyPatch) -> list[Classification | None]:
    """The colour classes find no road (as under a strong photometric change): the frame's own
    classification is replaced by an all-"other" one. Returns the classifications each
    extraction was given (None: the frame's own classifier)."""
    seen: list[Classification | None] = []
    real = reg.extract_features

    def extract(image: GeoImage, **kw: Any) -> Any:
        seen.append(kw.get("classification"))
        if kw.get("classification") is None:
            work = reg.work_image(image, kw.pop("work_gsd_m", None))
            kw["classification"] = Classification.from_mask(np.zeros(work.valid.shape, bool), work.valid)
            return real(work, **kw)
        return real(image, **kw)

    monkeypatch.setattr(reg, "extract_features", extract)
    return seen


def test_ridge_road_classification_marks_the_asphalt_not_the_ground() -> None:
    from tan_gis.imagery.ridge_mask import ridge_road_classification

    src = _ortho()
    img = GeoImage(src.data.transpose(1, 2, 0).astype(np.float32) / 255.0, np.ones(src.data.shape[1:], bool),
                   src.transform, UTM, GSD_M)  # fmt: skip
    cls = ridge_road_classification(img)
    road = rasterio.features.rasterize([g.buffer(2.0) for g in _curvy_roads()], out_shape=img.valid.shape,
                                       transform=img.transform).astype(bool)  # fmt: skip
    far = ~rasterio.features.rasterize([g.buffer(15.0) for g in _curvy_roads()], out_shape=img.valid.shape,
                                       transform=img.transform).astype(bool)  # fmt: skip
    assert (cls.labels[road] == ROAD).mean() > 0.9
    assert (cls.labels[far] == ROAD).mean() < 0.01
    assert set(np.unique(cls.labels)) <= {ROAD, OTHER}


def test_a_frame_whose_colours_show_no_road_is_fixed_from_its_dark_ridges(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    frame, prior, truth_xy = _frame_and_prior()
    region = _region(_curvy_roads())
    seen = _colour_path_sees_no_road(monkeypatch)
    off = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0, ridge_fallback=False)
    assert not off and "dark-ridge" not in off.reason and "ridge" not in off.modules
    assert seen == [None]
    seen.clear()
    res = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0)
    assert res, res.reason
    assert len(seen) == 2 and seen[0] is None and seen[1] is not None  # colour, then the ridge
    assert res.details["evidence"] == "dark ridge" and "ridge" in res.modules
    x, y = to_projected(res.lat_deg, res.lon_deg, UTM)
    assert np.hypot(x - truth_xy[0], y - truth_xy[1]) < 1.0
    assert res.details["timing"]["features_ms"] > 0


def test_the_ridge_fix_must_fit_more_tightly(monkeypatch: pytest.MonkeyPatch) -> None:
    """The second association runs with ``ridge_min_inlier_fraction`` (or, backed by half of the
    DB lines in view, ``ridge_backed_min_inlier_fraction``); with both at 1.0 (every sample
    within 2 m of a DB line) the same frame is refused, and the reason says both paths'."""
    frame, prior, _ = _frame_and_prior()
    region = _region(_curvy_roads())
    _colour_path_sees_no_road(monkeypatch)
    params: list[reg.RegistrationParams] = []
    real = reg.register_features

    def capture(*a: Any, **kw: Any) -> Any:
        params.append(kw["params"])
        return real(*a, **kw)

    monkeypatch.setattr(reg, "register_features", capture)
    res = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0)
    assert res and [p is None or p.min_inlier_fraction for p in params] == [True, 0.65]
    assert params[1].backed_inlier_fraction == 0.75 and params[1].backed_db_explained == 0.5
    # and with one more line sample per metre of search radius than the colour pass needs
    assert params[1].min_samples_per_radius == 1.2
    # asking the ridge pass for more samples per metre of search than the frame has: refused
    many = reg.RegistrationParams(ridge_min_samples_per_radius=100.0)
    short = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0, params=many)
    assert not short and "too little line evidence" in short.reason.split("from the dark-ridge road: ")[-1]
    strict = reg.RegistrationParams(ridge_min_inlier_fraction=1.0, ridge_backed_min_inlier_fraction=1.0)
    refused = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0, params=strict)
    assert not refused and "; from the dark-ridge road: " in refused.reason
    assert refused.modules[-1] == "ridge" and "ridge" in refused.details
    # every sample asked for, but 65 % taken where the frame shows half of the DB lines in view:
    # this frame's road is all in the DB, so the fix stands
    backed = reg.RegistrationParams(ridge_min_inlier_fraction=1.0)
    got = reg.register_frame(frame, CAM, prior, region, sigma_h_m=20.0, height_m=0.0, params=backed)
    assert got, got.reason
    refine = got.details["refine"]
    assert 0.65 * refine["samples"] <= refine["inliers"] < refine["samples"]  # under 1.0: the band took it
    assert refine["db_in_view_explained"] >= 0.5 and "ridge" in got.modules
