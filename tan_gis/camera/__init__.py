"""Camera models (pinhole, CAHVOR), conversions, rigs and ground projection.

Every model has ``project(points (N, 3)) → pixels (N, 2)`` and ``unproject(pixels) → unit
rays (N, 3)`` in its reference frame, plus a :class:`Mount` placing that frame on the body.
"""

from tan_gis.camera.cahvor import CAHVORCamera
from tan_gis.camera.convert import (
    Conversion,
    cahvor_to_pinhole,
    pinhole_to_cahv,
    pinhole_to_cahvor,
    pixel_grid,
)
from tan_gis.camera.ground import (
    CameraModel,
    border_pixels,
    camera_pose_ecef,
    footprint,
    gsd_at_pixel,
    in_image,
    intersect_dem,
    intersect_height,
    pixel_rays_ecef,
    pixel_to_ground,
    world_to_pixel,
)
from tan_gis.camera.io import (
    camera_from_dict,
    camera_from_exif,
    camera_to_dict,
    pose_from_dict,
    read_camera,
    read_pose,
    read_poses_csv,
    read_rig,
    write_camera,
    write_pose,
    write_poses_csv,
    write_rig,
)
from tan_gis.camera.mount import NADIR, Mount
from tan_gis.camera.pinhole import PinholeCamera
from tan_gis.camera.rig import CameraRig, footprint_layer, tiled_rig, union_summary

__all__ = [
    "NADIR",
    "CAHVORCamera",
    "CameraModel",
    "CameraRig",
    "Conversion",
    "Mount",
    "PinholeCamera",
    "border_pixels",
    "cahvor_to_pinhole",
    "camera_from_dict",
    "camera_from_exif",
    "camera_pose_ecef",
    "camera_to_dict",
    "footprint",
    "footprint_layer",
    "gsd_at_pixel",
    "in_image",
    "intersect_dem",
    "intersect_height",
    "pinhole_to_cahv",
    "pinhole_to_cahvor",
    "pixel_grid",
    "pixel_rays_ecef",
    "pixel_to_ground",
    "pose_from_dict",
    "read_camera",
    "read_pose",
    "read_poses_csv",
    "read_rig",
    "tiled_rig",
    "union_summary",
    "world_to_pixel",
    "write_camera",
    "write_pose",
    "write_poses_csv",
    "write_rig",
]
