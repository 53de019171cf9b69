"""Render what a camera sees over a georeferenced orthophoto (and optional DEM).

For each output pixel the viewing ray is intersected with the ground (constant ellipsoidal
height or DEM) through the camera model of :mod:`tan_gis.camera`, mapped into the ortho's pixel
grid, and the ortho is resampled with ``cv2.remap``. The exact mapping is computed on a grid
every ``grid_step_px`` pixels and interpolated bicubically in between; the mapping is smooth, so
the interpolation error is far below a pixel (the tests bound it at 0.01 px). When a frame pixel
covers several ortho pixels, the ortho is read at a matching decimation (its overviews), so the
frame is anti-aliased rather than sparkling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from affine import Affine
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, pixel_to_ground
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.crs import transformer
from tan_gis.frames.pose import Pose
from tan_gis.imagery.dem import DEM
from tan_gis.imagery.source import RasterSource
from tan_gis.sim.movers import draw_movers

__all__ = ["Frame", "frame_to_ortho_map", "render_frame", "render_rig"]


@dataclass(frozen=True, eq=False)
class Frame:
    """A rendered camera frame.

    Attributes
    ----------
    image : (height, width, bands) ndarray of uint8
    valid : (height, width) ndarray of bool
        False where the ray misses the ground or the ortho has no data.
    decimation : int
        Ortho decimation used (1: full resolution; 2, 4, …: overview level).
    """

    image: NDArray[np.uint8]
    valid: NDArray[np.bool_]
    decimation: int


def frame_to_ortho_map(
    camera: CameraModel,
    pose: Pose,
    source: RasterSource,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    grid_step_px: int = 8,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Ortho pixel coordinates (col, row; (0, 0) the centre of its top-left pixel) of every
    frame pixel, as two ``(height, width)`` float32 maps; NaN where the ray misses."""
    if grid_step_px < 1:
        raise ValidationError(f"grid_step_px must be ≥ 1, got {grid_step_px}")
    w, h = camera.width, camera.height
    gc = np.arange(0.0, w - 1 + grid_step_px, grid_step_px)
    gr = np.arange(0.0, h - 1 + grid_step_px, grid_step_px)
    # Extend two steps beyond the image on each side: the bicubic stencil needs them.
    s = float(grid_step_px)
    gc = np.concatenate([[-2 * s, -s], gc, [gc[-1] + s, gc[-1] + 2 * s]])
    gr = np.concatenate([[-2 * s, -s], gr, [gr[-1] + s, gr[-1] + 2 * s]])
    cc, rr = np.meshgrid(gc, gr)
    g = pixel_to_ground(camera, pose, np.column_stack([cc.ravel(), rr.ravel()]), height_m=height_m, dem=dem)
    x, y = transformer(4326, source.crs).transform(g[:, 1], g[:, 0])
    col, row = ~source.transform @ (np.asarray(x), np.asarray(y))
    col = (np.asarray(col) - 0.5).reshape(cc.shape)
    row = (np.asarray(row) - 0.5).reshape(cc.shape)
    # Frame pixel (u, v) sits at grid position ((u - gc0) / step, (v - gr0) / step). Upsample
    # with separable cubic convolution as two small matrix products: exact arithmetic, unlike
    # cv2.remap, which rounds sample positions to 1/32 of a cell.
    Wx = _cubic_weights(w, gc[0], s, gc.size)
    Wy = _cubic_weights(h, gr[0], s, gr.size)
    bad = (~np.isfinite(col) | ~np.isfinite(row)).astype(np.float64)
    full_c = Wy @ np.nan_to_num(col.astype(np.float64)) @ Wx.T
    full_r = Wy @ np.nan_to_num(row.astype(np.float64)) @ Wx.T
    missing = (np.abs(Wy) @ bad @ np.abs(Wx).T) > 0
    full_c[missing] = np.nan
    full_r[missing] = np.nan
    return full_c.astype(np.float32), full_r.astype(np.float32)


def _cubic_weights(n_out: int, g0: float, step: float, n_grid: int) -> NDArray[np.float64]:
    """(n_out, n_grid) Keys cubic-convolution weights (a = −½) for pixels 0..n_out−1 on a grid
    of ``n_grid`` samples starting at ``g0`` with spacing ``step``."""
    t = (np.arange(n_out) - g0) / step
    i = np.floor(t).astype(int)
    f = t - i
    W = np.zeros((n_out, n_grid))
    rows = np.arange(n_out)
    for k, x in ((-1, 1 + f), (0, f), (1, 1 - f), (2, 2 - f)):
        ax = np.abs(x)
        wk = np.where(ax <= 1, 1.5 * ax**3 - 2.5 * ax**2 + 1, -0.5 * ax**3 + 2.5 * ax**2 - 4 * ax + 2)
        wk = np.where(ax < 2, wk, 0.0)
        idx = np.clip(i + k, 0, n_grid - 1)
        np.add.at(W, (rows, idx), wk)
    return W


def render_frame(
    source: RasterSource,
    camera: CameraModel,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    movers: pd.DataFrame | None = None,
    grid_step_px: int = 8,
    max_window_px: int = 12_000,
) -> Frame:
    """Render the frame a camera at ``pose`` would take over ``source``.

    Parameters
    ----------
    source : RasterSource
        Georeferenced orthophoto (any CRS).
    camera, pose : CameraModel, Pose
        Camera model with its mount; body pose.
    height_m, dem : float or DEM
        The ground: a constant ellipsoidal height or a DEM (exactly one).
    movers : DataFrame, optional
        Vehicles to draw (columns x, y in the source CRS, heading_deg), e.g.
        :func:`tan_gis.sim.movers.movers_at`.
    grid_step_px : int
        Spacing of the exactly computed mapping grid.
    max_window_px : int
        Largest ortho window (after decimation) read for one frame.

    Returns
    -------
    Frame
    """
    map_c, map_r = frame_to_ortho_map(
        camera, pose, source, height_m=height_m, dem=dem, grid_step_px=grid_step_px
    )
    finite = np.isfinite(map_c) & np.isfinite(map_r)
    blank = Frame(
        np.zeros((camera.height, camera.width, source.count), np.uint8),
        np.zeros((camera.height, camera.width), bool),
        1,
    )
    if not finite.any():
        return blank
    # Ortho pixels per frame pixel, from the mapping's local scale (median over the frame).
    dc = np.hypot(np.diff(map_c, axis=1), np.diff(map_r, axis=1))
    scale = float(np.nanmedian(dc)) if np.isfinite(dc).any() else 1.0
    decimation = 2 ** max(0, int(math.floor(math.log2(max(scale, 1.0)))))
    c_lo, c_hi = np.nanmin(map_c[finite]), np.nanmax(map_c[finite])
    r_lo, r_hi = np.nanmin(map_r[finite]), np.nanmax(map_r[finite])
    if max(c_hi - c_lo, r_hi - r_lo) / decimation > max_window_px:
        raise ValidationError(
            f"the camera sees {c_hi - c_lo:.0f} × {r_hi - r_lo:.0f} px of {source.name}'s grid: far too much ground "
            "(horizon in view?); tilt it down or raise max_window_px"
        )
    col0 = max(int(math.floor(c_lo)) - 2, 0)
    row0 = max(int(math.floor(r_lo)) - 2, 0)
    col1 = min(int(math.ceil(c_hi)) + 3, source.width)
    row1 = min(int(math.ceil(r_hi)) + 3, source.height)
    if col1 <= col0 or row1 <= row0:
        return blank
    # Align the window to the decimation so decimated pixel centres are exact.
    col0 -= col0 % decimation
    row0 -= row0 % decimation
    wd, hd = -(-(col1 - col0) // decimation), -(-(row1 - row0) // decimation)
    wd = min(wd, (source.width - col0) // decimation)
    hd = min(hd, (source.height - row0) // decimation)
    if wd <= 0 or hd <= 0:
        return blank
    if max(wd, hd) > max_window_px:
        raise ValidationError(
            f"frame would read a {wd} × {hd} px window of {source.name}: the camera sees far too much ground "
            "(horizon in view?); tilt it down or raise max_window_px"
        )
    data, valid_src = source.read(col0, row0, wd * decimation, hd * decimation, (hd, wd))
    img = np.ascontiguousarray(np.moveaxis(data, 0, -1))
    if movers is not None and len(movers):
        win_t = source.transform @ Affine.translation(col0, row0) @ Affine.scale(decimation)
        img = draw_movers(img if img.shape[2] == 3 else np.repeat(img[..., :1], 3, axis=2), win_t, movers)
        if data.shape[0] == 1:
            img = img[..., :1]
    # Frame pixel -> window pixel at the decimated resolution (pixel centres).
    mx = ((map_c - col0 + 0.5) / decimation - 0.5).astype(np.float32)
    my = ((map_r - row0 + 0.5) / decimation - 0.5).astype(np.float32)
    mx[~finite] = -1e6
    my[~finite] = -1e6
    out = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    if out.ndim == 2:
        out = out[..., None]
    inside = cv2.remap(
        valid_src.astype(np.uint8) * 255,
        mx,
        my,
        cv2.INTER_NEAREST,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
    valid = finite & (inside > 0)
    out[~valid] = 0
    return Frame(np.asarray(out, dtype=np.uint8), valid, decimation)


def render_rig(
    source: RasterSource,
    rig: CameraRig,
    pose: Pose,
    *,
    height_m: float | None = None,
    dem: DEM | None = None,
    movers: pd.DataFrame | None = None,
    grid_step_px: int = 8,
) -> list[Frame]:
    """Render every camera of a rig at one body pose (one :class:`Frame` per camera)."""
    return [
        render_frame(source, cam, pose, height_m=height_m, dem=dem, movers=movers, grid_step_px=grid_step_px)
        for cam in rig.cameras
    ]
