from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from tan_gis._errors import ValidationError
from tan_gis.camera import (
    CameraRig,
    PinholeCamera,
    footprint_layer,
    pixel_to_ground,
    tiled_rig,
    union_summary,
)
from tan_gis.frames import Pose, to_projected

POSE = Pose(-34.9, 138.6, 5000.0)


def test_wami_rig_tiles_the_ground() -> None:
    rig = tiled_rig()
    assert len(rig) == 6
    layer = footprint_layer(rig, POSE, height_m=0.0)
    e, n = to_projected(POSE.lat_deg, POSE.lon_deg, layer.crs)
    union = shapely.union_all(layer.geometry.values)
    # No gaps: the union covers the whole 3.5 × 4 km rectangle below the aircraft...
    assert union.contains(box(float(e) - 1750, float(n) - 2000, float(e) + 1750, float(n) + 2000))
    stats = union_summary(layer)
    # ...with little overlap (the nominal 4 % plus the oblique widening) and ~0.5 m GSD.
    assert 0.01 < stats["overlap_fraction"] < 0.10
    assert 13e6 < stats["union_area_m2"] < 17e6
    assert layer.gsd_centre_m.between(0.45, 0.6).all()
    assert (layer.alt_agl_m == 5000.0).all()


def test_points_near_a_seam_are_seen_by_two_cameras() -> None:
    rig = tiled_rig()
    cam1 = rig.cameras[0]
    # A ground point at the right edge of cam1's image, halfway down: inside the overlap with cam2.
    g = pixel_to_ground(cam1, POSE, [[cam1.width - 20.0, cam1.height / 2]], height_m=0.0)
    _, visible = rig.project(POSE, g)
    assert visible[:, 0].sum() == 2 and visible[0, 0] and visible[1, 0]
    g_centre = pixel_to_ground(cam1, POSE, [[cam1.width / 2, cam1.height / 2]], height_m=0.0)
    _, visible = rig.project(POSE, g_centre)
    assert visible[:, 0].tolist() == [True, False, False, False, False, False]


def test_rig_validation() -> None:
    cam = PinholeCamera(10, 10, 5.0, 5.0, 4.5, 4.5, name="a")
    with pytest.raises(ValidationError, match="unique"):
        CameraRig((cam, cam))
    with pytest.raises(ValidationError, match="at least one"):
        CameraRig(())
    with pytest.raises(ValidationError, match="across, along"):
        tiled_rig(across=0)


def test_tiled_rig_is_symmetric() -> None:
    rig = tiled_rig()
    rolls = np.array([c.mount.roll_deg for c in rig.cameras])
    pitches = np.array([c.mount.pitch_deg for c in rig.cameras])
    assert rolls.sum() == pytest.approx(0.0, abs=1e-9) and pitches.sum() == pytest.approx(0.0, abs=1e-9)
