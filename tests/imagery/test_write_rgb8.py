from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from pyproj import CRS

from tan_gis._errors import RasterError
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.io import write_rgb8

T = Affine(0.5, 0, 500000, 0, -0.5, 6000000)
UTM = CRS.from_epsg(32633)


def test_grey_image_round_trips_as_three_bands_with_nodata_outside(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    grey = rng.uniform(0, 1, (20, 30)).astype(np.float32)
    grey[0, 0] = 0.0  # a valid black pixel must not become nodata
    valid = np.ones((20, 30), bool)
    valid[:, -5:] = False
    img = GeoImage(grey, valid, T, UTM, 0.5)
    rgb = img.to_rgb8()
    assert rgb.shape == (3, 20, 30) and rgb.dtype == np.uint8
    assert (rgb[0] == rgb[2]).all() and rgb[1, 3, 4] == int(grey[3, 4] * 255)
    path = write_rgb8(rgb, valid, img.transform, img.crs, tmp_path / "o.tif")
    with rasterio.open(path) as src:
        assert src.count == 3 and src.nodata == 0 and src.transform == T
        assert src.crs.to_epsg() == 32633
        back = src.read()
    assert (back[:, :, -5:] == 0).all()
    assert back[0, 0, 0] == 1
    assert (back[:, valid] == np.maximum(rgb[:, valid], 1)).all()
    again = read_image(path)
    assert (again.valid == valid).all()
    assert [p.name for p in tmp_path.iterdir()] == ["o.tif"]  # atomic: no temporary left beside it


def test_colour_image_keeps_its_bands() -> None:
    data = np.zeros((10, 10, 3), np.float32)
    data[..., 1] = 1.0
    rgb = GeoImage(data, np.ones((10, 10), bool), T, UTM, 0.5).to_rgb8()
    assert (rgb[1] == 255).all() and (rgb[0] == 0).all() and (rgb[2] == 0).all()


@pytest.mark.parametrize(
    ("rgb", "valid", "crs", "match"),
    [
        (np.zeros((1, 8, 8), np.uint8), np.ones((8, 8), bool), UTM, "expected"),
        (np.zeros((3, 8, 8), np.float32), np.ones((8, 8), bool), UTM, "uint8"),
        (np.zeros((3, 8, 8), np.uint8), np.ones((8, 9), bool), UTM, "valid mask"),
        (np.zeros((3, 8, 8), np.uint8), np.ones((8, 8), bool), None, "no CRS"),
    ],
)
def test_bad_input_is_refused_naming_the_file(
    tmp_path: Path, rgb: np.ndarray, valid: np.ndarray, crs: CRS | None, match: str
) -> None:
    with pytest.raises(RasterError, match=match) as e:
        write_rgb8(rgb, valid, T, crs, tmp_path / "bad.tif")
    assert "bad.tif" in str(e.value)
    assert not (tmp_path / "bad.tif").exists()
