"""The windowed raster source the renderer reads orthophotos through: band counts, non-finite
values and broken files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

from tan_gis._errors import RasterError
from tan_gis.imagery import open_raster

T = Affine(1.0, 0.0, 500_000.0, 0.0, -1.0, 6_000_000.0)


def _write(path: Path, data: np.ndarray) -> Path:
    with rasterio.open(
        path, "w", driver="GTiff", width=data.shape[2], height=data.shape[1], count=data.shape[0],
        dtype=data.dtype, crs="EPSG:32633", transform=T,
    ) as dst:  # fmt: skip
        dst.write(data)
    return path


def test_a_two_band_raster_reads_as_grey(tmp_path: Path) -> None:
    # two bands (grey + something) made 2-channel frames that OpenCV could not write
    data = np.stack([np.full((16, 16), 100, np.uint8), np.full((16, 16), 7, np.uint8)])
    with open_raster(_write(tmp_path / "two.tif", data)) as src:
        pixels, valid = src.read(0, 0, 16, 16, (16, 16))
    assert src.count == 1 and pixels.shape == (1, 16, 16) and (pixels == 100).all() and valid.all()


def test_non_finite_values_are_invalid_pixels(tmp_path: Path) -> None:
    data = np.linspace(0.0, 1.0, 3 * 16 * 16, dtype=np.float32).reshape(3, 16, 16)
    data[:, :4] = np.nan
    with open_raster(_write(tmp_path / "nan.tif", data)) as src:
        pixels, valid = src.read(0, 0, 16, 16, (16, 16))
    assert not valid[:4].any() and valid[4:].all() and pixels[:, 4:].max() > 0
    with pytest.raises(RasterError, match=r"allnan\.tif: no valid \(finite, not nodata\) value"):
        open_raster(_write(tmp_path / "allnan.tif", np.full((3, 16, 16), np.nan, np.float32)))


def test_a_truncated_raster_is_named(tmp_path: Path) -> None:
    good = _write(
        tmp_path / "good.tif", np.random.default_rng(0).integers(0, 255, (3, 256, 256), dtype=np.uint8)
    )
    cut = tmp_path / "cut.tif"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(RasterError, match=r"cut\.tif"):
        with open_raster(cut) as src:
            src.read(0, 0, 256, 256, (256, 256))


def test_a_mask_of_another_place_is_refused(tmp_path: Path) -> None:
    from tan_gis.imagery.io import read_mask

    img = _write(tmp_path / "img.tif", np.full((3, 16, 16), 90, np.uint8))
    here = _write(tmp_path / "here.tif", np.full((1, 16, 16), 255, np.uint8))
    assert read_mask(here, (16, 16), image_path=img).all()
    elsewhere = tmp_path / "elsewhere.tif"  # the same size, 1 km east: the pixel size alone agreed
    with rasterio.open(
        elsewhere, "w", driver="GTiff", width=16, height=16, count=1, dtype="uint8", crs="EPSG:32633",
        transform=Affine(1.0, 0.0, 501_000.0, 0.0, -1.0, 6_000_000.0),
    ) as dst:  # fmt: skip
        dst.write(np.full((1, 16, 16), 255, np.uint8))
    with pytest.raises(RasterError, match=r"elsewhere\.tif .* is not on the grid of image .*img\.tif"):
        read_mask(elsewhere, (16, 16), image_path=img)
