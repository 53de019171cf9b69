from __future__ import annotations

import numpy as np
import rasterio
from rasterio.features import rasterize

from tan_gis.sim.io import write_ortho
from tan_gis.sim.noise import fractal_noise, value_noise
from tan_gis.sim.ortho import render_ortho_tile, world_transform
from tan_gis.sim.world import WorldLayout


def test_noise_is_seamless_and_seeded() -> None:
    big = value_noise(0, 0, 400, 300, 17.0, 1)
    assert np.array_equal(big[100:200, 150:350], value_noise(150, 100, 200, 100, 17.0, 1))
    assert not np.array_equal(big, value_noise(0, 0, 400, 300, 17.0, 2))
    f = fractal_noise(0, 0, 256, 256, [64, 16, 4], 3)
    assert 0.0 <= f.min() and f.max() <= 1.0 and 0.05 < f.std() < 0.3


def test_tiles_join_without_seams(small_layout: WorldLayout) -> None:
    whole = render_ortho_tile(small_layout, 1, 300, 300, 400, 300)
    part = render_ortho_tile(small_layout, 1, 450, 380, 120, 90)
    assert np.array_equal(whole[80:170, 150:270], part)


def _class_mask(layout: WorldLayout, gdf, col0: int, row0: int, w: int, h: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    from affine import Affine

    T = world_transform(layout) @ Affine.translation(col0, row0)
    return rasterize(((g, 1) for g in gdf.geometry), out_shape=(h, w), transform=T, fill=0).astype(bool)


def test_classes_look_like_themselves(small_layout: WorldLayout) -> None:
    n = round(small_layout.spec.size_m / small_layout.spec.gsd_m)
    img = render_ortho_tile(small_layout, 1, 0, 0, n, n).astype(float)
    water = _class_mask(small_layout, small_layout.water, 0, 0, n, n)
    forest = _class_mask(small_layout, small_layout.forest, 0, 0, n, n)
    roads = small_layout.roads_at(1)
    road = _class_mask(small_layout, roads.assign(geometry=roads.geometry.buffer(1.0)), 0, 0, n, n)
    rgb = lambda m: img[m].mean(axis=0)  # noqa: E731
    assert rgb(water)[2] > rgb(water)[0] + 20  # water is blue
    assert (
        rgb(forest)[1] > rgb(forest)[2] and rgb(forest).sum() < rgb(~forest & ~water & ~road).sum()
    )  # canopy dark green
    assert abs(rgb(road)[0] - rgb(road)[2]) < 15 and rgb(road).mean() < 110  # asphalt grey and dark


def test_epochs_differ_in_season_but_not_in_geometry(small_layout: WorldLayout) -> None:
    a = render_ortho_tile(small_layout, 1, 0, 0, 600, 600).astype(float)
    b = render_ortho_tile(small_layout, 2, 0, 0, 600, 600).astype(float)
    assert np.abs(a - b).mean() > 10  # a visibly different season
    forest = _class_mask(small_layout, small_layout.forest, 0, 0, 600, 600)
    if forest.any():
        assert (
            a[forest][:, 1].mean() > b[forest][:, 1].mean() - 5
            or a[forest][:, 0].mean() < b[forest][:, 0].mean()
        )


def test_written_ortho_is_tiled_with_overviews(small_layout: WorldLayout, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = write_ortho(small_layout, 1, tmp_path / "o.tif", workers=1)
    with rasterio.open(path) as src:
        assert src.count == 3 and src.crs.to_epsg() == small_layout.crs.to_epsg()
        assert src.res == (1.0, 1.0) and src.block_shapes[0] == (512, 512)
        assert src.overviews(1) == [2, 4]
        data = src.read(window=rasterio.windows.Window(100, 200, 64, 64))
    ref = render_ortho_tile(small_layout, 1, 100, 200, 64, 64)
    assert np.abs(np.moveaxis(data, 0, -1).astype(int) - ref).mean() < 3  # JPEG-in-TIFF, quality 90
    assert not list(tmp_path.glob(".*tmp*"))
