"""Camera mounts: how a camera model's reference frame sits on the body."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.frames.rotations import dcm_to_euler_321, mount_rotation

__all__ = ["NADIR", "Mount"]


@dataclass(frozen=True)
class Mount:
    """Placement of a camera model's reference frame in the body frame.

    Attributes
    ----------
    roll_deg, pitch_deg, yaw_deg : float
        3-2-1 angles (degrees) of an extra rotation applied on top of ``base``:
        ``R_body_ref = R_321(yaw, pitch, roll) @ R_base``. See
        :func:`tan_gis.frames.rotations.mount_rotation` for their sense.
    base : {"nadir", "identity"}
        ``"nadir"``: the reference frame is a camera frame (x right, y down, z optical axis)
        looking down with image top forward. ``"identity"``: the reference frame *is* the body
        frame (for CAHVOR models whose vectors are already expressed in body axes).
    lever_arm_m : tuple of 3 float
        Origin of the reference frame in body coordinates (metres, x forward, y right, z down).
    """

    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    base: Literal["nadir", "identity"] = "nadir"
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("roll_deg", "pitch_deg", "yaw_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ValidationError(f"mount {name} must be a finite number of degrees, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.base not in ("nadir", "identity"):
            raise ValidationError(f"mount base must be 'nadir' or 'identity', got {self.base!r}")
        arm = tuple(float(v) for v in self.lever_arm_m)
        if len(arm) != 3 or not all(math.isfinite(v) for v in arm):
            raise ValidationError(f"mount lever_arm_m must be 3 finite metres, got {self.lever_arm_m!r}")
        object.__setattr__(self, "lever_arm_m", arm)

    @property
    def R_body_ref(self) -> NDArray[np.float64]:
        """Rotation from the camera model's reference frame to the body frame, ``(3, 3)``."""
        R = mount_rotation(self.roll_deg, self.pitch_deg, self.yaw_deg)
        if self.base == "identity":
            R = R @ mount_rotation().T  # undo the nadir part
        return R

    def with_rotation(
        self, R_body_ref: NDArray[np.float64], *, lever_arm_m: NDArray[np.float64] | None = None
    ) -> Mount:
        """A mount on the same ``base`` whose :attr:`R_body_ref` is ``R_body_ref`` ``(3, 3)``,
        with this lever arm or ``lever_arm_m`` (body metres)."""
        R = np.asarray(R_body_ref, dtype=float)
        extra = R @ mount_rotation().T if self.base == "nadir" else R
        yaw, pitch, roll = dcm_to_euler_321(extra)
        arm = (
            self.lever_arm_m if lever_arm_m is None else np.asarray(lever_arm_m, dtype=float) + 0.0
        )  # -0.0 → 0.0
        return Mount(
            roll_deg=math.degrees(roll),
            pitch_deg=math.degrees(pitch),
            yaw_deg=math.degrees(yaw),
            base=self.base,
            lever_arm_m=(float(arm[0]), float(arm[1]), float(arm[2])),
        )


#: The default mount: camera looking straight down, image top towards the body's nose.
NADIR = Mount()
