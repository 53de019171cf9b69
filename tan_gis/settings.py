"""Typed, documented defaults.

A function argument left as ``None`` falls back to the value here, read at call time, so a
program can change a default for a whole run::

    import tan_gis.settings
    tan_gis.settings.dem_ray_tolerance_m = 0.001
"""

from __future__ import annotations

#: Newton iterations and convergence threshold (normalised image units, i.e. px / focal length)
#: for inverting lens distortion when unprojecting pixels to rays.
undistort_max_iterations: int = 50
undistort_tolerance: float = 1e-14

#: Largest allowed angle (degrees) between the CAHVOR H' and V' axes and 90°. Real JPL models
#: are orthogonal to well under 0.1°; more than this means the file is broken.
cahvor_max_skew_deg: float = 0.5

#: The principal point must lie within this many image widths/heights of the image centre.
max_principal_point_offset: float = 1.0

#: Ray-DEM intersection: the ray is marched in horizontal steps of this fraction of the DEM cell
#: size, then the crossing is refined by bisection until the height residual is below
#: ``dem_ray_tolerance_m`` (metres, along the vertical).
dem_ray_step_fraction: float = 0.5
dem_ray_tolerance_m: float = 1e-4

#: Points per image edge used to draw a camera footprint polygon on the ground.
footprint_points_per_edge: int = 16

#: Feature extraction works at no finer than this ground sample distance (metres/pixel): finer
#: images (drone frames at a few cm, aerial orthophotos at 0.1 m) are area-averaged down to it
#: first. Roads are metres wide, so nothing is lost, and the chain's cost falls with the square of
#: the factor.
extract_work_gsd_m: float = 0.3
