"""Render a world layout to orthophoto pixels, tile by tile (pure: arrays in, arrays out).

Textures are procedural and seamless: every value is a function of the global pixel position,
so any window renders alone, in bounded memory, identical to the same pixels of a full render.
Each epoch has its own season and sun: summer with a high sun (epoch 1), a dry autumn with a
low sun (epoch 2), so shadows, vegetation colour and field covers change while the geometry of
roads, shorelines and forest edges stays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from affine import Affine
from numpy.typing import NDArray
from rasterio.features import rasterize
from shapely.geometry import box

from tan_gis.sim.noise import fractal_noise, hash01, value_noise
from tan_gis.sim.world import WorldLayout

__all__ = ["SEASONS", "Season", "render_ortho_tile", "world_transform"]

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Season:
    """Palette and illumination of one epoch (colours RGB 0–255, angles in degrees)."""

    name: str
    grass: RGB
    crop: RGB
    bare: RGB
    sand: RGB
    forest: RGB
    lawn: RGB
    water: RGB
    sun_azimuth_deg: float
    sun_elevation_deg: float
    brightness: float = 1.0


SEASONS: dict[int, Season] = {
    1: Season(
        "summer",
        (88, 128, 58),
        (112, 150, 62),
        (128, 104, 80),
        (214, 200, 160),
        (42, 74, 38),
        (96, 130, 70),
        (34, 64, 88),
        135.0,
        58.0,
    ),
    2: Season(
        "autumn",
        (150, 138, 84),
        (176, 150, 92),
        (104, 84, 66),
        (205, 192, 155),
        (112, 86, 44),
        (140, 136, 84),
        (44, 70, 84),
        215.0,
        28.0,
        0.94,
    ),
}

ROOFS: NDArray[np.float32] = np.array(
    [(158, 70, 56), (112, 112, 118), (82, 82, 88), (190, 182, 170), (140, 96, 70)], dtype=np.float32
)
ASPHALT: dict[str, float] = {
    "primary": 62.0,
    "secondary": 70.0,
    "tertiary": 78.0,
    "residential": 84.0,
    "unclassified": 96.0,
}
COVER_CODE = {"grass": 1, "crop": 2, "bare": 3, "sand": 4}
TREE_HEIGHT_M = 14.0
PAD_PX = 96


def world_transform(layout: WorldLayout) -> Affine:
    """Geotransform of the world's orthophoto grid (top-left corner, GSD from the spec)."""
    minx, _, _, maxy = layout.spec.bounds
    g = layout.spec.gsd_m
    return Affine(g, 0.0, minx, 0.0, -g, maxy)


def _burn(
    gdf: Any,
    values: Any,
    shape: tuple[int, int],
    transform: Affine,
    window_box: Any,
    fill: int = 0,
    dtype: str = "int32",
) -> NDArray[Any]:
    if len(gdf) == 0:
        return np.full(shape, fill, dtype=dtype)
    idx = gdf.sindex.query(window_box, predicate="intersects")
    if idx.size == 0:
        return np.full(shape, fill, dtype=dtype)
    geoms = gdf.geometry.values[idx]
    vals = np.asarray(values)[idx]
    return rasterize(
        zip(geoms, vals, strict=True), out_shape=shape, transform=transform, fill=fill, dtype=dtype
    )


def _line_kernel(length_px: int, azimuth_deg: float) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """A dilation kernel that smears a mask ``length_px`` pixels towards ``azimuth_deg`` (from North)."""
    n = 2 * length_px + 1
    k = np.zeros((n, n), dtype=np.uint8)
    a = math.radians(azimuth_deg)
    dx, dy = math.sin(a), -math.cos(a)  # image: col right = East, row down = South
    for t in np.linspace(0, length_px, 4 * length_px + 1):
        k[int(round(length_px - t * dy)), int(round(length_px - t * dx))] = 1
    return k, (length_px, length_px)


def _shadow(mask: NDArray[np.bool_], length_px: int, away_azimuth_deg: float) -> NDArray[np.bool_]:
    if length_px < 1 or not mask.any():
        return np.zeros_like(mask)
    kernel, anchor = _line_kernel(length_px, away_azimuth_deg)
    out = cv2.dilate(
        mask.astype(np.uint8), kernel, anchor=anchor, borderType=cv2.BORDER_CONSTANT, borderValue=0
    )
    return out.astype(bool) & ~mask


def render_ortho_tile(
    layout: WorldLayout, epoch: int, col0: int, row0: int, width: int, height: int
) -> NDArray[np.uint8]:
    """RGB pixels ``(height, width, 3)`` uint8 of the world orthophoto window at (col0, row0).

    Parameters
    ----------
    layout : WorldLayout
    epoch : int
        1 or 2: season, sun, field covers and roads of that epoch.
    col0, row0 : int
        Window offset on the world's pixel grid (:func:`world_transform`).
    width, height : int
        Window size in pixels.
    """
    season = SEASONS[epoch]
    gsd = layout.spec.gsd_m
    seed = layout.spec.seed * 1000 + 17
    c0, r0 = col0 - PAD_PX, row0 - PAD_PX
    W, H = width + 2 * PAD_PX, height + 2 * PAD_PX
    T = world_transform(layout) @ Affine.translation(c0, r0)
    wb = box(T.c, T.f - H * gsd, T.c + W * gsd, T.f)
    shape = (H, W)

    def m(metres: float) -> float:
        return max(metres / gsd, 1.0)

    # --- land cover rasters
    f = layout.fields
    cover = _burn(f, [COVER_CODE[c] for c in f[f"cover_{epoch}"]], shape, T, wb)
    fid = _burn(f, f.field_id.values + 1, shape, T, wb)
    urban = _burn(layout.urban, np.ones(len(layout.urban), dtype=int), shape, T, wb) > 0
    forest = _burn(layout.forest, np.ones(len(layout.forest), dtype=int), shape, T, wb) > 0
    water = _burn(layout.water, np.ones(len(layout.water), dtype=int), shape, T, wb) > 0
    roads = layout.roads_at(epoch)
    road_polys = roads.geometry.buffer(roads.width_m.values / 2.0, cap_style="flat")
    order = np.argsort(-roads.width_m.values)  # narrow roads burnt last, on top
    import geopandas as gpd  # local: keeps the module import light for workers

    road_gdf = gpd.GeoDataFrame(
        {"v": np.arange(1, len(roads) + 1)}, geometry=road_polys.values, crs=roads.crs
    ).iloc[order]
    road_id = _burn(road_gdf, road_gdf.v.values, shape, T, wb)
    major = roads[roads.highway.isin(["primary", "secondary", "tertiary"])]
    dash = np.zeros(shape, dtype=bool)
    if len(major):
        # Centre-line dashes: 3 m painted, 6 m gap, as points every 0.25 m along each line.
        pieces = []
        for g in major.geometry.values:
            if not g.intersects(wb):
                continue
            d = np.arange(0.0, g.length, 0.25)
            on = (d % 9.0) < 3.0
            pts = np.asarray([(p.x, p.y) for p in g.interpolate(d[on])]) if on.any() else np.empty((0, 2))
            pieces.append(pts)
        if pieces:
            pts = np.vstack(pieces)
            cols, rows = ~T @ (pts[:, 0], pts[:, 1])
            cols, rows = np.floor(cols).astype(int), np.floor(rows).astype(int)
            ok = (cols >= 0) & (cols < W) & (rows >= 0) & (rows < H)
            dash[rows[ok], cols[ok]] = True
            r_px = max(int(round(0.075 / gsd)), 0)
            if r_px:
                dash = cv2.dilate(dash.astype(np.uint8), np.ones((2 * r_px + 1,) * 2, np.uint8)).astype(bool)
    b = layout.buildings
    bid = _burn(b, b.building_id.values + 1, shape, T, wb)
    bheight = _burn(b, b.height_m.values, shape, T, wb, dtype="float32")

    # --- noise fields (global pixel grid, so tiles join without seams)
    big = fractal_noise(c0, r0, W, H, [m(60), m(25), m(10)], seed)
    fine = fractal_noise(c0, r0, W, H, [m(3), m(1.2)], seed + 1)
    crowns = fractal_noise(c0, r0, W, H, [m(6), m(2.5)], seed + 2, gain=0.7)
    img = np.zeros((H, W, 3), dtype=np.float32)

    def paint(mask: NDArray[np.bool_], rgb: RGB, variation: NDArray[np.float32] | float = 1.0) -> None:
        if mask.any():
            v = variation[mask] if isinstance(variation, np.ndarray) else variation
            img[mask] = np.asarray(rgb, dtype=np.float32)[None, :] * np.asarray(v, dtype=np.float32).reshape(
                -1, 1
            )

    tone = 0.82 + 0.36 * big
    paint(cover == 0, season.grass, tone)
    paint(cover == COVER_CODE["grass"], season.grass, tone * (0.92 + 0.16 * fine))
    paint(cover == COVER_CODE["bare"], season.bare, tone * (0.9 + 0.2 * fine))
    paint(cover == COVER_CODE["sand"], season.sand, 0.93 + 0.1 * big + 0.05 * fine)
    crop = cover == COVER_CODE["crop"]
    if crop.any():
        angles = np.zeros(int(f.field_id.max()) + 2, dtype=np.float32)
        angles[f.field_id.values + 1] = np.radians(f.row_angle_deg.values)
        theta = angles[fid]
        cols = (c0 + np.arange(W, dtype=np.float32))[None, :] * gsd
        rows = (r0 + np.arange(H, dtype=np.float32))[:, None] * gsd
        stripes = 0.5 + 0.5 * np.sin(2 * np.pi * (cols * np.cos(theta) + rows * np.sin(theta)) / 2.5)
        paint(crop, season.crop, tone * (0.84 + 0.22 * stripes) * (0.95 + 0.1 * fine))
    lawn = urban & (big > 0.5)
    paint(urban & ~lawn, (150, 148, 140), 0.9 + 0.2 * fine)
    paint(lawn, season.lawn, 0.85 + 0.3 * fine)
    # forest canopy: crowns with dark gaps between them
    canopy_tone = np.where(crowns > 0.42, 0.8 + 0.5 * (crowns - 0.42), 0.45 + 0.3 * crowns)
    paint(forest, season.forest, canopy_tone * (0.9 + 0.2 * big))
    # water with glint
    glint = hash01(
        (c0 + np.arange(W, dtype=np.int64))[None, :], (r0 + np.arange(H, dtype=np.int64))[:, None], seed + 3
    )
    paint(water, season.water, 0.85 + 0.3 * big)
    sparkle = water & (glint > 0.996) & (fine > 0.55)
    img[sparkle] = 235.0
    # roads: asphalt per class with wear, then markings
    on_road = road_id > 0
    if on_road.any():
        shade = np.zeros(len(roads) + 1, dtype=np.float32)
        shade[1:] = [ASPHALT[h] for h in roads.highway]
        base = shade[road_id]
        wear = 0.88 + 0.2 * fine + 0.08 * big
        img[on_road] = (base[on_road] * wear[on_road])[:, None] * np.array([1.0, 1.0, 1.04], dtype=np.float32)
        img[dash & on_road] = (228.0, 226.0, 214.0)
    # --- shadows, cast away from the sun
    away = (season.sun_azimuth_deg + 180.0) % 360.0
    cot = 1.0 / math.tan(math.radians(season.sun_elevation_deg))
    shadow = np.zeros(shape, dtype=bool)
    on_building = bid > 0
    for lo, hi in ((0.0, 5.0), (5.0, 7.0), (7.0, 100.0)):
        group = on_building & (bheight > lo) & (bheight <= hi)
        shadow |= _shadow(group, int(round(min(hi, 9.0) * cot / gsd)), away)
    shadow |= _shadow(forest, int(round(TREE_HEIGHT_M * cot / gsd)), away)
    shadow &= ~on_building
    img[shadow] *= 0.6
    # --- roofs (lit), one colour per building with a darker half for the gable
    if on_building.any():
        roof_idx = np.zeros(int(b.building_id.max()) + 2, dtype=np.int64)
        roof_idx[b.building_id.values + 1] = b.roof.values
        colour = ROOFS[roof_idx[bid[on_building]]]
        img[on_building] = colour * (0.92 + 0.12 * fine[on_building])[:, None]
    # --- optics: a Gaussian point-spread function of 0.6 px (edges are soft in real imagery),
    # illumination, vignetting per 256 m acquisition block, sensor noise
    img = np.asarray(cv2.GaussianBlur(img, (0, 0), 0.6), dtype=np.float32)
    img *= season.brightness
    block_px = 256.0 / gsd
    cc = ((c0 + np.arange(W)) % block_px) / block_px - 0.5
    rr = ((r0 + np.arange(H)) % block_px) / block_px - 0.5
    img *= (1.0 - 0.10 * (cc[None, :] ** 2 + rr[:, None] ** 2))[..., None].astype(np.float32)
    noise = value_noise(c0, r0, W, H, 1.0, seed + 4) - 0.5
    img += (noise * 2.5 * math.sqrt(12.0))[..., None]
    out = np.clip(img[PAD_PX : PAD_PX + height, PAD_PX : PAD_PX + width], 0, 255).astype(np.uint8)
    return out
