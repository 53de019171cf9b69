"""Multi-camera rigs: several mounted camera models on one body (the WAMI array case)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import geopandas as gpd
import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS
from shapely.geometry import Polygon

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, footprint, gsd_at_pixel, in_image, world_to_pixel
from tan_gis.camera.mount import Mount
from tan_gis.camera.pinhole import PinholeCamera
from tan_gis.frames.crs import metric_crs_for
from tan_gis.frames.pose import Pose
from tan_gis.imagery.dem import DEM

__all__ = ["CameraRig", "footprint_layer", "tiled_rig", "union_summary"]


@dataclass(frozen=True)
class CameraRig:
    """N camera models, each with its own mount, sharing one body pose.

    Attributes
    ----------
    cameras : tuple of CameraModel
        Pinhole or CAHVOR models; their ``name`` identifies them and must be unique.
    name : str
        Free label of the rig.
    """

    cameras: tuple[CameraModel, ...]
    name: str = ""

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if not cams:
            raise ValidationError("a camera rig needs at least one camera")
        names = [c.name for c in cams]
        if len(set(names)) != len(names):
            raise ValidationError(f"camera names in a rig must be unique, got {names}")
        object.__setattr__(self, "cameras", cams)

    def __len__(self) -> int:
        return len(self.cameras)

    def project(self, pose: Pose, lla: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project WGS84 points ``(N, 3)`` (lat_deg, lon_deg, h_m) into every camera.

        Returns
        -------
        pixels : (n_cameras, N, 2) ndarray
            (col, row) in each camera (NaN behind it).
        visible : (n_cameras, N) ndarray of bool
            True where the point falls inside that camera's image.
        """
        px = np.stack([world_to_pixel(c, pose, lla) for c in self.cameras])
        vis = np.stack([in_image(c, p) for c, p in zip(self.cameras, px, strict=True)])
        return px, vis

    def footprints(
        self, pose: Pose, *, height_m: float | None = None, dem: DEM | None = None
    ) -> list[Polygon]:
        """Ground footprint of each camera (UTM of the pose), see :func:`footprint`."""
        return [footprint(c, pose, height_m=height_m, dem=dem) for c in self.cameras]


def tiled_rig(
    *,
    across: int = 2,
    along: int = 3,
    width: int = 3600,
    height: int = 2700,
    altitude_m: float = 5000.0,
    extent_m: tuple[float, float] = (3500.0, 4000.0),
    overlap: float = 0.04,
    name: str = "wami",
) -> CameraRig:
    """A rig of ``across × along`` pinhole cameras whose footprints tile a ground rectangle.

    Camera (i, j) is tilted across-track by roll and along-track by pitch so that, from a level
    body at ``altitude_m`` above flat ground, the footprint centres fall on an ``across × along``
    grid over ``extent_m = (across-track, along-track)`` metres; the focal length is chosen so
    neighbouring footprints overlap by about ``overlap`` of their size. The outer footprints
    are trapezoids (oblique views), as in a real WAMI array. Default: 6 cameras of 3600 × 2700
    px over 3.5 × 4 km from 5 km, ~0.5 m ground sample distance at the centre.
    """
    if across < 1 or along < 1:
        raise ValidationError(f"a tiled rig needs across, along ≥ 1, got {across} × {along}")
    if altitude_m <= 0 or min(extent_m) <= 0:
        raise ValidationError(f"altitude_m and extent_m must be > 0, got {altitude_m}, {extent_m}")
    half_x = math.atan(extent_m[0] / 2 / altitude_m)
    half_y = math.atan(extent_m[1] / 2 / altitude_m)
    step_x, step_y = 2 * half_x / across, 2 * half_y / along
    # Half field of view of one camera: its share of the angle, widened for the overlap.
    fov_x, fov_y = step_x / 2 * (1 + overlap), step_y / 2 * (1 + overlap)
    f = min((width / 2) / math.tan(fov_x), (height / 2) / math.tan(fov_y))
    cameras: list[CameraModel] = []
    for j in range(along):
        for i in range(across):
            ang_x = -half_x + step_x * (i + 0.5)  # + right of track
            ang_y = half_y - step_y * (j + 0.5)  # + ahead
            cameras.append(
                PinholeCamera(
                    width,
                    height,
                    f,
                    f,
                    (width - 1) / 2,
                    (height - 1) / 2,
                    mount=Mount(roll_deg=-math.degrees(ang_x), pitch_deg=math.degrees(ang_y)),
                    name=f"cam{len(cameras) + 1}",
                )
            )
    return CameraRig(tuple(cameras), name=name)


def rig_from_cameras(cameras: Sequence[CameraModel], name: str = "") -> CameraRig:
    """Build a rig from a list of camera models (names must be unique)."""
    return CameraRig(tuple(cameras), name=name)


def footprint_layer(
    cameras: Sequence[CameraModel] | CameraRig,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    crs: CRS | None = None,
) -> gpd.GeoDataFrame:
    """Footprints of cameras sharing a pose, as a polygon layer (default CRS: UTM of the pose).

    Columns: ``camera_id``, ``model``, ``width_px``, ``height_px``, ``alt_agl_m`` (above the
    ground under the body), ``area_m2``, ``gsd_centre_m`` (m/px at the image centre).
    """
    cams = cameras.cameras if isinstance(cameras, CameraRig) else tuple(cameras)
    crs = metric_crs_for(pose.lat_deg, pose.lon_deg) if crs is None else crs
    ground = height_m if dem is None else float(dem.sample_geodetic(pose.lat_deg, pose.lon_deg))
    rows = []
    for i, cam in enumerate(cams):
        fp = footprint(cam, pose, height_m=height_m, dem=dem, crs=crs)
        rows.append(
            {
                "camera_id": cam.name or f"cam{i + 1}",
                "model": cam.model_name,
                "width_px": cam.width,
                "height_px": cam.height,
                "alt_agl_m": pose.alt_m - ground if ground is not None and np.isfinite(ground) else np.nan,
                "area_m2": fp.area,
                "gsd_centre_m": gsd_at_pixel(cam, pose, height_m=height_m, dem=dem),
                "geometry": fp,
            }
        )
    return gpd.GeoDataFrame(rows, geometry="geometry", crs=crs)


def union_summary(layer: gpd.GeoDataFrame) -> dict[str, float]:
    """Union area (m²), bounding extent (m) and overlap fraction of a footprint layer."""
    union = shapely.union_all(layer.geometry.values)
    minx, miny, maxx, maxy = union.bounds
    total = float(layer.geometry.area.sum())
    return {
        "union_area_m2": float(union.area),
        "extent_x_m": float(maxx - minx),
        "extent_y_m": float(maxy - miny),
        "overlap_fraction": (total - float(union.area)) / float(union.area),
    }
