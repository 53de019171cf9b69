from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS

from tan_gis._errors import CameraModelError, ValidationError
from tan_gis.camera import PinholeCamera
from tan_gis.frames.crs import to_projected
from tan_gis.frames.pose import Pose
from tan_gis.imagery import ArraySource, GeoImage
from tan_gis.imagery.onboard import rectify_frame
from tan_gis.sim.render import render_frame

UTM = CRS.from_epsg(32754)
LAT, LON = -34.9, 138.6


def _ortho() -> ArraySource:
    """A 600 m square of smooth texture (0.5 m) centred on (LAT, LON)."""
    x0, y0 = to_projected(LAT, LON, UTM)
    rng = np.random.default_rng(3)
    small = rng.integers(0, 255, (3, 60, 60)).astype(np.float32)
    import cv2

    big = np.stack([cv2.resize(b, (1200, 1200), interpolation=cv2.INTER_CUBIC) for b in small])
    data = np.clip(big, 0, 255).astype(np.uint8)
    return ArraySource(data, Affine(0.5, 0, float(x0) - 300, 0, -0.5, float(y0) + 300), UTM)


def test_rectified_frame_matches_the_ortho_it_was_rendered_from() -> None:
    ortho = _ortho()
    cam = PinholeCamera(640, 480, 800.0, 800.0, 319.5, 239.5, name="test")
    pose = Pose(LAT, LON, 300.0, 2.0, -3.0, 35.0)  # tilted and yawed
    frame = render_frame(ortho, cam, pose, height_m=0.0)
    img = GeoImage(frame.image.astype(np.float32) / 255.0, frame.valid, Affine.identity(), None, 1.0, "f")
    out = rectify_frame(img, cam, pose, height_m=0.0, gsd_m=0.5, crs=UTM)
    assert out.crs == UTM and out.gsd_m == 0.5
    assert 0.3 < out.valid.mean() < 0.95  # a rotated frame inside its north-up bounding box
    # Compare with the ortho on the same cells.
    inv = ~ortho.transform
    c0, r0 = inv @ (out.transform.c, out.transform.f)
    c0, r0 = int(round(c0)), int(round(r0))
    ref = ortho.data[:, r0 : r0 + out.shape[0], c0 : c0 + out.shape[1]].transpose(1, 2, 0) / 255.0
    v = out.valid[: ref.shape[0], : ref.shape[1]]
    err = np.abs(out.data[: ref.shape[0], : ref.shape[1]][v] - ref[v])
    assert np.median(err) < 0.02  # the same texture, within resampling
    shifted = np.abs(out.data[: ref.shape[0] - 4, : ref.shape[1]][v[4:]] - ref[4:][v[4:]])
    assert np.median(shifted) > 2 * np.median(err)  # and misplaced by 2 m it is not


def test_rectify_refuses_bad_input() -> None:
    cam = PinholeCamera(640, 480, 800.0, 800.0, 319.5, 239.5, name="test")
    img = GeoImage(
        np.zeros((100, 100, 1), np.float32), np.ones((100, 100), bool), Affine.identity(), None, 1.0
    )
    with pytest.raises(CameraModelError, match="100 × 100 px but camera test is 640 × 480"):
        rectify_frame(img, cam, Pose(LAT, LON, 300.0, 0, 0, 0), height_m=0.0)
    ok = GeoImage(
        np.zeros((480, 640, 1), np.float32), np.ones((480, 640), bool), Affine.identity(), None, 1.0
    )
    with pytest.raises(ValidationError, match="exactly one"):
        rectify_frame(ok, cam, Pose(LAT, LON, 300.0, 0, 0, 0))
    with pytest.raises(ValidationError, match="unbounded"):  # looking at the horizon
        rectify_frame(ok, cam, Pose(LAT, LON, 300.0, 0, 80.0, 0), height_m=0.0)
