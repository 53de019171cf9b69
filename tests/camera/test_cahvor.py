from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tan_gis._errors import CameraModelError
from tan_gis.camera import (
    CAHVORCamera,
    PinholeCamera,
    cahvor_to_pinhole,
    pinhole_to_cahv,
    pinhole_to_cahvor,
)
from tan_gis.frames import euler_321_to_dcm


def tilted(deg: float) -> tuple[float, float, float]:
    o = euler_321_to_dcm(0.0, np.radians(deg), np.radians(deg / 2)) @ [0.0, 0.0, 1.0]
    return float(o[0]), float(o[1]), float(o[2])


BASE = {"C": (0.0, 0.0, 0.0), "A": (0.0, 0.0, 1.0), "H": (800.0, 0.0, 511.5), "V": (0.0, 800.0, 383.5)}
DISTORTED = CAHVORCamera(1024, 768, **BASE, O=tilted(1.0), R=(0.001, -0.12, 0.03))


def test_hand_computed_projection() -> None:
    cam = CAHVORCamera(
        640, 480, C=(0, 0, 0), A=(0, 0, 1), H=(500, 0, 319.5), V=(0, 500, 239.5), O=(0, 0, 1), R=(0, 0.1, 0)
    )
    # p = (1, 0, 10): zeta = 10, lambda = (1, 0, 0), tau = 0.01, mu = 0.001, p' = (1.001, 0, 10)
    np.testing.assert_allclose(
        cam.project([[1.0, 0.0, 10.0]]), [[319.5 + 500 * 1.001 / 10, 239.5]], atol=1e-12
    )


def test_derived_quantities() -> None:
    R = euler_321_to_dcm(0.3, -0.2, 0.1)
    x, y, z = R[:, 0], R[:, 1], R[:, 2]
    cam = CAHVORCamera(
        1000,
        800,
        C=(1, 2, 3),
        A=tuple(z),
        H=tuple(900 * x + 499.5 * z),
        V=tuple(910 * y + 399.5 * z),
        O=tuple(z),
    )
    assert (cam.hs, cam.hc, cam.vs, cam.vc) == pytest.approx((900, 499.5, 910, 399.5))
    assert cam.theta_deg == pytest.approx(90.0)
    np.testing.assert_allclose(cam.H_prime, x, atol=1e-12)


def test_cahv_equals_pinhole(rng: np.random.Generator) -> None:
    pin = PinholeCamera(1024, 768, 800.0, 800.0, 511.5, 383.5)
    cahv = CAHVORCamera(1024, 768, **BASE, O=(0, 0, 1), R=(0, 0, 0))
    pts = rng.uniform([-5, -4, 3], [5, 4, 40], (2000, 3))
    np.testing.assert_allclose(cahv.project(pts), pin.project(pts), atol=1e-9)
    px = rng.uniform([0, 0], [1023, 767], (2000, 2))
    np.testing.assert_allclose(cahv.unproject(px), pin.unproject(px), atol=1e-12)


@given(st.floats(0, 1023), st.floats(0, 767))
def test_cahvor_project_unproject_identity(u: float, v: float) -> None:
    ray = DISTORTED.unproject([[u, v]])
    np.testing.assert_allclose(DISTORTED.project(DISTORTED.center + 12.0 * ray), [[u, v]], atol=1e-8)


def test_unproject_from_offset_centre(rng: np.random.Generator) -> None:
    cam = CAHVORCamera(1024, 768, **{**BASE, "C": (10.0, -5.0, 2.0)}, O=tilted(0.5), R=(0, -0.1, 0.02))
    pts = rng.uniform([-5, -10, 20], [25, 0, 60], (500, 3))
    uv = cam.project(pts)
    rays = cam.unproject(uv)
    d = pts - cam.center
    np.testing.assert_allclose(rays, d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-10)


def test_cahvor_to_pinhole_exact_when_o_equals_a(rng: np.random.Generator) -> None:
    cam = CAHVORCamera(1024, 768, **BASE, O=(0, 0, 1), R=(0.002, -0.1, 0.02))
    conv = cahvor_to_pinhole(cam)
    assert conv.max_px < 1e-9
    pin = conv.camera
    assert isinstance(pin, PinholeCamera)
    assert pin.fx == pytest.approx(800 * 1.002) and pin.k1 == pytest.approx(-0.1 / 1.002)
    pts = rng.uniform([-5, -4, 3], [5, 4, 40], (1000, 3))
    np.testing.assert_allclose(pin.project(pts), cam.project(pts), atol=1e-9)


def test_cahvor_to_pinhole_tilted_o_reports_residual() -> None:
    conv = cahvor_to_pinhole(DISTORTED)
    no_dist = cahvor_to_pinhole(DISTORTED, distortion=False)
    assert 0 < conv.max_px < 0.5  # a 1° tilted distortion axis is absorbed to well under a pixel
    assert no_dist.max_px > 5 * conv.max_px  # dropping distortion is visibly worse, and reported


def test_pinhole_round_trips_through_cahvor() -> None:
    pin = PinholeCamera(2400, 1800, 1404.2, 1404.2, 1199.5, 899.5, k1=-0.05, k2=0.01)
    conv = pinhole_to_cahvor(pin)
    assert conv.max_px < 1e-9
    back = cahvor_to_pinhole(conv.camera)  # type: ignore[arg-type]
    assert back.max_px < 1e-9
    assert back.camera.fx == pytest.approx(pin.fx) and back.camera.k2 == pytest.approx(pin.k2)  # type: ignore[union-attr]
    assert pinhole_to_cahv(pin).max_px > 1.0  # distortion dropped: the residual says so
    tangential = PinholeCamera(2400, 1800, 1404.2, 1404.2, 1199.5, 899.5, p1=0.002)
    assert pinhole_to_cahvor(tangential).max_px > 0.5  # CAHVOR has no tangential terms


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"V": (60.0, 800.0, 383.5)}, "not orthogonal"),
        ({"H": (0.0, 0.0, 511.5)}, "zero or implausibly small focal length"),
        ({"H": (1e-5, 0.0, 511.5)}, "implausibly small focal length"),
        ({"H": (800.0, 0.0, 5000.0)}, "principal point hc"),
        ({"A": (0.0, 0.0, 2.0)}, "A must be a unit vector"),
        ({"H": (-800.0, 0.0, 511.5)}, "mirrored"),
        ({"C": (0.0, float("nan"), 0.0)}, r"C\[1\] must be finite"),
        ({"R": (0.0, -3.0, 0.0)}, "folds back"),
        ({"O": (0.0, 1.0, 0.0)}, "O is more than 45"),
        ({"O": tilted(20.0), "R": (0.0, -0.15, 0.0)}, "folds back"),  # folds about a tilted O
    ],
)
def test_impossible_cahvor_refused(override: dict[str, tuple[float, float, float]], match: str) -> None:
    params = {**BASE, "O": (0.0, 0.0, 1.0), "R": (0.0, 0.0, 0.0), **override}
    with pytest.raises(CameraModelError, match=match):
        CAHVORCamera(1024, 768, **params)  # type: ignore[arg-type]


def test_cahvor_points_beyond_the_fold_are_not_projected() -> None:
    cam = CAHVORCamera(1024, 768, **BASE, O=(0, 0, 1), R=(0, -0.1, 0))  # folds at tan = 1.83
    uv = cam.project([[3.0, 0.0, 1.0], [0.5, 0.0, 1.0]])
    assert np.isnan(uv[0]).all() and np.isfinite(uv[1]).all()


def test_conversion_keeps_the_camera_on_the_body(rng: np.random.Generator) -> None:
    from tan_gis.camera import Mount, pixel_to_ground
    from tan_gis.frames import Pose

    # A CAHVOR model whose axis is tilted 30° and whose centre is off the reference origin:
    # the converted pinhole must see the same ground, so orientation and centre go into its mount.
    R = euler_321_to_dcm(0.2, np.radians(30.0), -0.1)
    x, y, z = R[:, 0], R[:, 1], R[:, 2]
    cam = CAHVORCamera(
        1024,
        768,
        C=(0.5, -0.3, 0.2),
        A=tuple(z),
        H=tuple(800 * x + 511.5 * z),
        V=tuple(800 * y + 383.5 * z),
        O=tuple(z),
        R=(0.0, -0.05, 0.0),
        mount=Mount(roll_deg=3.0, lever_arm_m=(1.0, 0.0, 0.5)),
    )
    conv = cahvor_to_pinhole(cam)
    assert conv.max_px < 1e-9
    pose = Pose(45.0, 7.0, 1500.0, 1.0, 2.0, 40.0)
    px = rng.uniform([0, 0], [1023, 767], (50, 2))
    truth = pixel_to_ground(cam, pose, px, height_m=0.0)
    np.testing.assert_allclose(
        pixel_to_ground(conv.camera, pose, px, height_m=0.0)[:, :2], truth[:, :2], atol=1e-11
    )  # ~1 µm
    back = pinhole_to_cahvor(conv.camera, R_ref_cam=conv.R_ref_cam, center=cam.C)  # type: ignore[arg-type]
    assert back.max_px < 1e-9
    np.testing.assert_allclose(
        pixel_to_ground(back.camera, pose, px, height_m=0.0)[:, :2], truth[:, :2], atol=1e-11
    )
