from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tan_gis._errors import CameraModelError
from tan_gis.camera import PinholeCamera

STRONG = PinholeCamera(
    1280, 960, 1000.0, 1010.0, 645.0, 470.0, k1=-0.25, k2=0.08, p1=0.0012, p2=-0.0008, k3=-0.01
)


def test_matches_opencv_project_points(rng: np.random.Generator) -> None:
    pts = rng.uniform([-6, -4, 4], [6, 4, 30], (5000, 3))
    uv = STRONG.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), STRONG.K, STRONG.dist_coeffs)
    np.testing.assert_allclose(uv, ref[:, 0, :], atol=1e-6, rtol=0)


@given(
    st.floats(-0.4, 0.4),
    st.floats(-0.2, 0.2),
    st.floats(-0.005, 0.005),
    st.floats(-0.005, 0.005),
    st.floats(0, 1279),
    st.floats(0, 959),
)
def test_project_unproject_identity(k1: float, k2: float, p1: float, p2: float, u: float, v: float) -> None:
    try:
        cam = PinholeCamera(1280, 960, 1100.0, 1100.0, 640.0, 480.0, k1=k1, k2=k2, p1=p1, p2=p2)
    except CameraModelError:
        return  # folding distortion is refused; covered below
    ray = cam.unproject([[u, v]])
    assert np.linalg.norm(ray) == pytest.approx(1.0)
    np.testing.assert_allclose(cam.project(ray * 7.0), [[u, v]], atol=1e-8)


def test_distortion_jacobian_finite_differences(rng: np.random.Generator) -> None:
    xy = rng.uniform(-0.6, 0.6, (200, 2))
    J = STRONG.distortion_jacobian(xy)
    eps = 1e-7
    for k in range(2):
        d = np.zeros(2)
        d[k] = eps
        fd = (STRONG.distort(xy + d) - STRONG.distort(xy - d)) / (2 * eps)
        np.testing.assert_allclose(J[:, :, k], fd, atol=1e-7)


def test_project_jacobian_finite_differences(rng: np.random.Generator) -> None:
    pts = rng.uniform([-3, -3, 5], [3, 3, 20], (200, 3))
    J = STRONG.project_jacobian(pts)
    eps = 1e-6
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        fd = (STRONG.project(pts + d) - STRONG.project(pts - d)) / (2 * eps)
        np.testing.assert_allclose(J[:, :, k], fd, atol=1e-5, rtol=1e-6)


def test_behind_camera_is_nan() -> None:
    uv = STRONG.project([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [0.1, 0.0, 1.0]])
    assert np.isnan(uv[:2]).all() and np.isfinite(uv[2]).all()


def test_pixel_convention_centre_of_top_left_pixel() -> None:
    cam = PinholeCamera(4, 4, 10.0, 10.0, 1.5, 1.5)
    # The optical axis passes through the image centre, which is pixel (1.5, 1.5).
    np.testing.assert_allclose(cam.project([[0, 0, 1.0]]), [[1.5, 1.5]])
    # A ray through the centre of the top-left pixel:
    np.testing.assert_allclose(cam.project(cam.unproject([[0.0, 0.0]])), [[0.0, 0.0]], atol=1e-12)


def test_dji_from_sensor() -> None:
    cam = PinholeCamera.from_sensor(3.61, 6.17, 2400, 1800)
    assert cam.fx == pytest.approx(3.61 / 6.17 * 2400)
    assert cam.fy == cam.fx and (cam.cx, cam.cy) == (1199.5, 899.5)
    assert cam.fov_deg[0] == pytest.approx(81.0, abs=0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fx": 0.0}, "focal length fx must be > 0"),
        ({"fy": -5.0}, "focal length fy"),
        ({"fx": float("nan")}, "fx must be finite"),
        ({"cx": 5000.0}, "principal point cx"),
        ({"cy": -2000.0}, "principal point cy"),
        ({"width": 0}, "width must be a positive whole number"),
        ({"height": 10.5}, "height must be a positive whole number"),
        ({"k1": -2.0}, "folds back"),
        ({"k1": "0.1"}, "k1 must be a number"),
        (  # tangential terms fold part of the interior (Jacobian determinant ≤ 0 there)
            {
                "width": 2400,
                "height": 1800,
                "fx": 1000.0,
                "fy": 1000.0,
                "cx": 1199.5,
                "cy": 899.5,
                "k1": -0.05,
                "p1": 0.02,
                "p2": 0.02,
            },
            "folds back",
        ),
        ({"fx": 1e-300}, "implausibly small"),
        ({"width": 10**30}, "not a plausible image size"),
    ],
)
def test_impossible_cameras_refused(kwargs: dict[str, object], match: str) -> None:
    params: dict[str, object] = {
        "width": 640,
        "height": 480,
        "fx": 500.0,
        "fy": 500.0,
        "cx": 320.0,
        "cy": 240.0,
    }
    params.update(kwargs)
    with pytest.raises(CameraModelError, match=match):
        PinholeCamera(**params)  # type: ignore[arg-type]


def test_shape_errors() -> None:
    with pytest.raises(CameraModelError, match=r"\(N, 3\)"):
        STRONG.project([[1.0, 2.0]])
    with pytest.raises(CameraModelError, match=r"\(N, 2\)"):
        STRONG.unproject([[1.0, 2.0, 3.0]])


def test_points_beyond_the_lens_fold_are_not_projected() -> None:
    cam = PinholeCamera(2400, 1800, 1000.0, 1000.0, 1199.5, 899.5, k1=-0.05)
    # r_d = r (1 - 0.05 r²) peaks at r = 2.58 (69°): a point at 76° off axis is outside the lens's
    # field, even though the polynomial would put it inside the image.
    uv = cam.project([[4.0, 0.0, 1.0], [1.2, 0.0, 1.0]])
    assert np.isnan(uv[0]).all() and np.isfinite(uv[1]).all()
    np.testing.assert_allclose(cam.project(cam.unproject(uv[1:])), uv[1:], atol=1e-9)
