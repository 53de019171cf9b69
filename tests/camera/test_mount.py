"""Mount.with_rotation: the inverse of Mount.R_body_ref on either base."""

from __future__ import annotations

import numpy as np
import pytest

from tan_gis.camera.mount import Mount


@pytest.mark.parametrize("base", ["nadir", "identity"])
def test_with_rotation_round_trips_on_either_base(base: str) -> None:
    m = Mount(roll_deg=1.5, pitch_deg=-0.7, yaw_deg=12.0, base=base, lever_arm_m=(0.1, 0.0, -0.2))  # type: ignore[arg-type]
    back = Mount(base=base).with_rotation(m.R_body_ref, lever_arm_m=np.array(m.lever_arm_m))  # type: ignore[arg-type]
    assert back.base == base
    np.testing.assert_allclose(back.R_body_ref, m.R_body_ref, atol=1e-12)
    assert (back.roll_deg, back.pitch_deg, back.yaw_deg) == pytest.approx((1.5, -0.7, 12.0))
    assert back.lever_arm_m == pytest.approx(m.lever_arm_m)
    assert m.with_rotation(np.eye(3)).lever_arm_m == m.lever_arm_m  # kept unless given
