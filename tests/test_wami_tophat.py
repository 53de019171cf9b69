"""WAMI correspondences: ``MatchParams.tophat_m`` is applied, and sized in metres on the ground."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import gsd_at_pixel, pixel_to_ground
from tan_gis.frames.crs import from_projected, metric_crs_for, to_projected
from tan_gis.frames.pose import Pose
from tan_gis.wami import correspond
from tan_gis.wami.correspond import MapFeatures, MatchParams, frame_correspondences, road_mask, road_response
from tan_gis.wami.scenario import WamiSpec


def _scene(gsd_m: float) -> tuple[np.ndarray, int, int]:
    """A 12 m dark road across a bright field, next to a 30 m dark block (forest); (image, road col, block col)."""
    n = round(200 / gsd_m)
    img = np.full((n, n), 200, np.uint8)
    road_c, block_c = n // 4, 3 * n // 4
    half_road, half_block = round(6 / gsd_m), round(15 / gsd_m)
    img[:, road_c - half_road : road_c + half_road] = 80
    img[:, block_c - half_block : block_c + half_block] = 80
    return img, road_c, block_c


@pytest.mark.parametrize("gsd_m", [0.5, 2.0])
def test_tophat_keeps_roads_narrower_than_the_element_and_drops_wider_areas(gsd_m):
    # 20 m element: the 12 m road keeps its contrast, the 30 m block none. Both at 0.5 m and
    # 2 m GSD, so a size taken in pixels instead of metres fails one of them (20 px is 10 m at
    # 0.5 m: the road vanishes; 40 m at 2 m: the block stays).
    img, road_c, block_c = _scene(gsd_m)
    r = road_response(img, gsd_m, 20.0)
    row = r.shape[0] // 2
    assert r[row, road_c] > 100  # 200 − 80 = 120 grey levels of contrast
    assert r[row, block_c] < 5
    assert r[row, 5] < 5  # the open field


def test_tophat_leaves_no_data_at_zero_and_validates():
    img, road_c, _ = _scene(1.0)
    img[:, road_c:] = 0
    assert np.all(road_response(img, 1.0, 20.0)[:, road_c:] == 0)
    with pytest.raises(ValidationError, match="tophat_m"):
        road_response(img, 1.0, 0.0)


def _features(cam, pose):
    """Five straight roads at different angles through the frame, and their intersections."""
    c = pixel_to_ground(cam, pose, [[(cam.width - 1) / 2, (cam.height - 1) / 2]], height_m=0.0)[0]
    crs = metric_crs_for(c[0], c[1])
    x0, y0 = (float(v) for v in to_projected(c[0], c[1], crs))
    rng = np.random.default_rng(5)
    lines = []
    for ang in np.radians([10.0, 55.0, 100.0, 140.0, 170.0]):
        ox, oy = x0 + rng.uniform(-120, 120), y0 + rng.uniform(-120, 120)
        t = np.linspace(-900, 900, 361)
        lines.append(shapely.LineString(np.column_stack([ox + t * np.cos(ang), oy + t * np.sin(ang)])))
    pts = []
    for i in range(len(lines)):
        for j in range(i + 1, len(lines)):
            p = lines[i].intersection(lines[j])
            if isinstance(p, shapely.Point):
                pts.append((p.x, p.y))
    xy = np.asarray(pts)

    def lla(a: np.ndarray) -> np.ndarray:
        lat, lon = from_projected(a[:, 0], a[:, 1], crs)
        return np.column_stack([lat, lon, np.zeros(len(a))])

    return MapFeatures(lla(xy), [lla(np.asarray(line.coords)) for line in lines], np.full(len(lines), 10.0))


def test_frame_correspondences_match_the_tophat_of_the_frame(monkeypatch):
    cam = WamiSpec(altitude_m=1500.0, gsd_m=0.6).nominal_rig().cameras[2]
    pose = Pose(-34.9, 138.6, 1500.0, 0.0, 0.0, 30.0)
    feats = _features(cam, pose)
    gsd = gsd_at_pixel(cam, pose, height_m=0.0)
    mask = road_mask(cam, pose, feats, gsd).astype(float)
    # Dark roads over land cover with a strong large-scale contrast: bright and dark fields
    # 300 m across (forest / water), as in the 5 km frames.
    rows, cols = np.mgrid[: cam.height, : cam.width]
    fields = np.where(((rows * gsd // 300) + (cols * gsd // 300)) % 2 == 0, 210.0, 60.0)
    gray = np.clip(fields * (1 - 0.5 * mask / 255), 1, 255).astype(np.uint8)  # roads 50 % darker
    seen = []
    real = correspond.road_response

    def spy(g, gsd_m, tophat_m):
        seen.append((gsd_m, tophat_m))
        return real(g, gsd_m, tophat_m)

    monkeypatch.setattr(correspond, "road_response", spy)
    got = frame_correspondences(gray, cam, 0, 0, pose, feats, MatchParams(tophat_m=20.0))
    assert seen == [(pytest.approx(gsd), 20.0)]  # applied once, with the frame's GSD and the metres given
    assert len(got) >= 3
    from tan_gis.camera.ground import world_to_pixel

    err = np.linalg.norm(got.pixels - world_to_pixel(cam, pose, got.lla), axis=1)
    assert np.median(err) < 0.5
    seen.clear()
    plain = frame_correspondences(gray, cam, 0, 0, pose, feats, MatchParams(tophat_m=0.0))
    assert seen == []  # 0 keeps the grey levels
    assert len(plain) < len(got)  # and the field contrast defeats them here
