from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tan_gis._errors import ValidationError
from tan_gis.frames import (
    R_BODY_CAM_NADIR,
    Pose,
    dcm_to_euler_321,
    euler_321_to_dcm,
    is_rotation,
    mount_rotation,
    nearest_rotation,
)

angle = st.floats(-np.pi + 1e-9, np.pi)
pitch = st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)


@given(angle, pitch, angle)
def test_euler_round_trip(yaw: float, p: float, roll: float) -> None:
    R = euler_321_to_dcm(yaw, p, roll)
    assert is_rotation(R, atol=1e-12)
    y2, p2, r2 = dcm_to_euler_321(R)
    wrap = lambda a: (a + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    assert abs(wrap(y2 - yaw)) < 1e-12
    assert abs(p2 - p) < 1e-12
    assert abs(wrap(r2 - roll)) < 1e-12


@given(angle, angle, angle, angle, pitch, angle)
def test_inverse_and_chain(y1: float, p1: float, r1: float, y2: float, p2: float, r2: float) -> None:
    R_a_b = euler_321_to_dcm(y1, np.clip(p1, -1.5, 1.5), r1)
    R_b_c = euler_321_to_dcm(y2, p2, r2)
    np.testing.assert_allclose(R_a_b @ R_a_b.T, np.eye(3), atol=1e-12)  # T_a_b @ T_b_a = I
    assert is_rotation(R_a_b @ R_b_c, atol=1e-12)


def test_gimbal_lock_reconstructs_matrix() -> None:
    for p in (np.pi / 2, -np.pi / 2):
        R = euler_321_to_dcm(0.7, p, 0.2)
        y, p2, r = dcm_to_euler_321(R)
        assert r == 0.0
        np.testing.assert_allclose(euler_321_to_dcm(y, p2, r), R, atol=1e-12)


def test_aerospace_senses() -> None:
    fwd = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        euler_321_to_dcm(np.pi / 2, 0, 0) @ fwd, [0, 1, 0], atol=1e-15
    )  # yaw 90 -> East
    assert (euler_321_to_dcm(0, 0.1, 0) @ fwd)[2] < 0  # nose up: forward axis gains an up (−D) part
    assert (euler_321_to_dcm(0, 0, 0.1) @ np.array([0, 1.0, 0]))[2] > 0  # right wing down


def test_nadir_mount_image_axes() -> None:
    # Level, heading North: image top (−y_cam) is North, image right (+x_cam) is East, z is Down.
    R_ned_cam = Pose(0, 0, 0).R_ned_body @ R_BODY_CAM_NADIR
    np.testing.assert_allclose(R_ned_cam @ [0, -1, 0], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(R_ned_cam @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R_ned_cam @ [0, 0, 1], [0, 0, 1], atol=1e-15)
    # Heading East: image top points East.
    R_ned_cam = Pose(0, 0, 0, yaw_deg=90).R_ned_body @ R_BODY_CAM_NADIR
    np.testing.assert_allclose(R_ned_cam @ [0, -1, 0], [0, 1, 0], atol=1e-15)


def test_mount_angles() -> None:
    np.testing.assert_array_equal(mount_rotation(), R_BODY_CAM_NADIR)
    axis = mount_rotation(pitch_deg=20) @ [0, 0, 1]  # optical axis in body
    assert np.degrees(np.arctan2(axis[0], axis[2])) == pytest.approx(20)
    axis = mount_rotation(roll_deg=10) @ [0, 0, 1]
    assert axis[1] < 0  # looks left
    with pytest.raises(ValidationError, match="roll_deg"):
        mount_rotation(roll_deg=float("nan"))


def test_nearest_rotation() -> None:
    R = euler_321_to_dcm(0.3, 0.2, 0.1)
    R2, res = nearest_rotation(R + 1e-3 * np.eye(3))
    assert is_rotation(R2) and res > 0
    _, res0 = nearest_rotation(R)
    assert res0 < 1e-12
    assert not is_rotation(np.diag([1.0, 1.0, -1.0]))


def test_pose_validation() -> None:
    with pytest.raises(ValidationError, match="lat_deg"):
        Pose(95, 0, 0)
    with pytest.raises(ValidationError, match="alt_m"):
        Pose(0, 0, float("inf"))
    with pytest.raises(ValidationError, match="yaw_deg"):
        Pose(0, 0, 0, yaw_deg="north")  # type: ignore[arg-type]
    assert is_rotation(Pose(10, 20, 30, 1, 2, 3).R_ecef_body)
