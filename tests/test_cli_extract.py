"""``tan extract`` on georeferenced rasters, masks, elevation grids and onboard frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import geopandas as gpd
import numpy as np
import rasterio
from click.testing import CliRunner

from tan_gis.camera import PinholeCamera, write_camera, write_pose
from tan_gis.cli.main import cli
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected
from tan_gis.imagery import ArraySource
from tan_gis.sim.render import render_frame
from tests.conftest import shared_file
from tests.imagery.test_read_classify import _synthetic_scene

CROSS_XY = (500_000 + 157 * 0.5, 6_000_000 - 108 * 0.5)  # centre of the synthetic road cross


def run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(cli, ["--progress", "none", *args], obj={})
    return result.exit_code, result.stdout + result.stderr


def _write(path: Path, bands: np.ndarray, dtype: str, nodata: float | None = None) -> Path:
    img = _synthetic_scene()
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=bands.shape[2],
        height=bands.shape[1],
        count=bands.shape[0],
        dtype=dtype,
        crs=img.crs,
        transform=img.transform,
        nodata=nodata,
    ) as dst:
        dst.write(bands.astype(dtype))
    return path


def test_extract_a_georeferenced_raster(tmp_path: Path) -> None:
    rgb = (_synthetic_scene().data * 255).transpose(2, 0, 1)
    src = _write(tmp_path / "scene.tif", rgb, "uint8")
    code, out = run(
        "extract", str(src), "-o", str(tmp_path / "f.gpkg"), "--road-mask", str(tmp_path / "m.tif")
    )
    assert code == 0, out
    inter = gpd.read_file(tmp_path / "f.gpkg", layer="intersections")
    assert len(inter) >= 1
    d = np.hypot(inter.geometry.x - CROSS_XY[0], inter.geometry.y - CROSS_XY[1]).min()
    assert d < 2.0
    with rasterio.open(tmp_path / "m.tif") as m:
        assert m.read(1).max() == 255


def test_elevation_is_refused_and_masks_are_taken_as_masks(tmp_path: Path) -> None:
    dem = _write(tmp_path / "dem.tif", np.full((1, 240, 320), 250, np.int16), "int16", nodata=-32768)
    code, out = run("extract", str(dem), "-o", str(tmp_path / "d.gpkg"))
    assert code == 1 and "elevation" in out and "dem.tif" in out and "--treat-as-image" in out
    assert not (tmp_path / "d.gpkg").exists()
    mask = np.zeros((1, 240, 320), np.uint8)
    mask[0, 100:116, :] = 255
    mask[0, :, 150:164] = 255
    src = _write(tmp_path / "mask.tif", mask, "uint8")
    code, out = run("extract", str(src), "-o", str(tmp_path / "m.gpkg"))
    assert code == 0 and "road mask" in out, out
    inter = gpd.read_file(tmp_path / "m.gpkg", layer="intersections")
    assert len(inter) == 1 and int(inter.n_branches.iloc[0]) == 4
    assert np.hypot(inter.geometry.x - CROSS_XY[0], inter.geometry.y - CROSS_XY[1]).min() < 1.5


def test_extract_an_onboard_frame_with_camera_and_pose(tmp_path: Path) -> None:
    scene = _synthetic_scene()
    ortho = ArraySource((scene.data * 255).astype(np.uint8).transpose(2, 0, 1), scene.transform, scene.crs)
    lat, lon = from_projected(CROSS_XY[0] - 5.0, CROSS_XY[1] + 3.0, scene.crs)
    cam = PinholeCamera(640, 480, 800.0, 800.0, 319.5, 239.5, name="test")
    pose = Pose(float(lat), float(lon), 120.0, 1.0, -2.0, 20.0)
    frame = render_frame(ortho, cam, pose, height_m=0.0)
    cv2.imwrite(str(tmp_path / "frame.jpg"), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR))
    write_camera(cam, tmp_path / "cam.json")
    write_pose(pose, tmp_path / "pose.json")
    args = ["extract", str(tmp_path / "frame.jpg"), "-o", str(tmp_path / "f.gpkg")]
    code, out = run(*args)
    assert code == 1 and "plain image" in out
    code, out = run(*args, "--camera", str(tmp_path / "cam.json"))
    assert code == 1 and "--pose" in out
    code, out = run(*args, "--camera", str(tmp_path / "cam.json"), "--pose", str(tmp_path / "pose.json"))
    assert code == 1 and "--ground-alt-m" in out
    code, out = run(
        *args,
        "--camera",
        str(tmp_path / "cam.json"),
        "--pose",
        str(tmp_path / "pose.json"),
        "--ground-alt-m",
        "0",
    )
    assert code == 0 and "rectified frame" in out, out
    inter = gpd.read_file(tmp_path / "f.gpkg", layer="intersections").to_crs(scene.crs)
    # The frame's junction lands on the map where the (here exact) pose puts it.
    assert np.hypot(inter.geometry.x - CROSS_XY[0], inter.geometry.y - CROSS_XY[1]).min() < 2.0


def test_every_real_raster_is_extracted_or_clearly_refused(tmp_path: Path) -> None:
    data = shared_file("README.md").parent
    for path in sorted(data.glob("*/*.tif")):
        code, out = run("extract", str(path), "-o", str(tmp_path / f"{path.stem}.gpkg"))
        if "dem" in path.parent.name:
            assert code == 1 and "elevation" in out, (path, out)
        else:
            assert code == 0 and "wrote" in out, (path, out)


def test_real_toledo_frame_as_an_onboard_frame(tmp_path: Path) -> None:
    frame = shared_file("drone_toledo/DJI_0061.JPG")
    write_pose(Pose(41.54859617, -83.69864878, 119.7, 0.0, 0.0, 103.0), tmp_path / "pose.json")
    cam = Path(__file__).resolve().parents[1] / "examples" / "cameras" / "dji_fc350.json"
    code, out = run(
        "extract", str(frame), "--camera", str(cam), "--pose", str(tmp_path / "pose.json"),
        "--ground-alt-m", "0", "-o", str(tmp_path / "t.gpkg"),
    )  # fmt: skip
    assert code == 0 and "at 0.300 m, rectified frame" in out, out
    veg = gpd.read_file(tmp_path / "t.gpkg", layer="vegetation_edges")
    assert veg.crs.to_epsg() == 32617  # UTM 17N, where Toledo is
