from __future__ import annotations

import json
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import rasterio
from click.testing import CliRunner

from tan_gis.camera import PinholeCamera, write_camera
from tan_gis.cli.main import cli
from tests.conftest import shared_file


def run(*args: str) -> tuple[int, str, str]:
    r = CliRunner().invoke(cli, list(args), obj={})
    return r.exit_code, r.stdout, r.stderr


def frames_cmd(ortho: str, camera: str, poses: str, *extra: str) -> tuple[int, str, str]:
    """``tan simulate frames`` over ``ortho`` on flat ground at 0 m, plus extra arguments."""
    return run(
        "simulate",
        "frames",
        "--ortho",
        ortho,
        "--camera",
        camera,
        "--poses",
        poses,
        "--ground-alt-m",
        "0",
        *extra,
    )


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("world")
    code, _, err = run(
        "--progress",
        "json",
        "simulate",
        "world",
        "-o",
        str(out),
        "--size-km",
        "0.8",
        "--gsd-m",
        "1",
        "--seed",
        "7",
        "--movers",
        "10",
        "--workers",
        "1",
    )
    assert code == 0, err
    stages = {json.loads(x)["stage"] for x in err.splitlines()}
    assert {"layout", "ortho_epoch1", "ortho_epoch2", "movers"} <= stages
    return out


def test_world_files(world: Path) -> None:
    for name in (
        "vectors.gpkg",
        "vectors_epoch2.gpkg",
        "ortho_epoch1.tif",
        "ortho_epoch2.tif",
        "movers.gpkg",
        "movers_truth.csv",
        "world.json",
    ):
        assert (world / name).stat().st_size > 0, name
    layers = {
        name: gpd.read_file(world / "vectors.gpkg", layer=name)
        for name in ("roads", "water", "forest", "buildings")
    }
    assert len(layers["roads"]) > 5 and {"highway", "width_m", "lanes"} <= set(layers["roads"].columns)
    truth = pd.read_csv(world / "movers_truth.csv")
    assert (
        list(truth.columns) == ["time_s", "mover_id", "lat_deg", "lon_deg"] and truth.mover_id.nunique() == 10
    )
    with rasterio.open(world / "ortho_epoch1.tif") as a, rasterio.open(world / "ortho_epoch2.tif") as b:
        assert a.shape == (800, 800) and a.crs == b.crs
        assert np.abs(a.read().astype(float) - b.read()).mean() > 5


def test_frames_over_the_world(world: Path, tmp_path: Path) -> None:
    meta = json.loads((world / "world.json").read_text())
    minx, miny, maxx, maxy = meta["bounds"]
    from tan_gis.frames import from_projected

    lat, lon = from_projected(
        np.linspace(minx + 300, maxx - 300, 4), np.full(4, (miny + maxy) / 2), meta["crs"]
    )
    poses = pd.DataFrame(
        {
            "time_s": [0.0, 1.0, 2.0, 3.0],
            "lat_deg": lat,
            "lon_deg": lon,
            "alt_m": 150.0,
            "roll_deg": 0.0,
            "pitch_deg": 0.0,
            "yaw_deg": 90.0,
        }
    )
    poses.to_csv(tmp_path / "poses.csv", index=False)
    write_camera(PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5), tmp_path / "cam.json")
    out = tmp_path / "flight"
    code, _, err = frames_cmd(
        str(world / "ortho_epoch2.tif"),
        str(tmp_path / "cam.json"),
        str(tmp_path / "poses.csv"),
        "--effects",
        "season=dry,jpeg=85",
        "--movers",
        str(world / "movers.gpkg"),
        "-o",
        str(out),
    )
    assert code == 0, err
    truth = pd.read_csv(out / "truth.csv")
    assert list(truth.columns[:2]) == ["file", "time_s"] and len(truth) == 4
    assert all((out / f).exists() for f in truth.file)
    import cv2

    img = cv2.imread(str(out / truth.file[0]))
    assert img.shape == (240, 320, 3) and img.std() > 5


def test_bad_poses_file_reports_every_bad_line(tmp_path: Path, world: Path) -> None:
    (tmp_path / "poses.csv").write_text(
        "time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\n0,-34.9,138.6,100,0,0,0\n1,abc,138.6,100,0,0,0\n2,-34.9,138.6,100,0,95,0\n3,-34.9\n"
    )
    write_camera(PinholeCamera(32, 24, 30.0, 30.0, 15.5, 11.5), tmp_path / "cam.json")
    code, _, err = frames_cmd(
        str(world / "ortho_epoch1.tif"),
        str(tmp_path / "cam.json"),
        str(tmp_path / "poses.csv"),
        "-o",
        str(tmp_path / "o"),
    )
    assert code == 1 and err.count("\n") == 1
    assert "3 bad line(s)" in err and "line 3" in err and "line 4" in err and "line 5" in err


@pytest.mark.realdata
def test_world_from_osm(tmp_path: Path) -> None:
    code, _, err = run(
        "--progress",
        "none",
        "simulate",
        "world",
        "-o",
        str(tmp_path),
        "--osm",
        str(shared_file("osm/Helsinki.osm.pbf")),
        "--size-km",
        "0.5",
        "--gsd-m",
        "1",
        "--epochs",
        "1",
        "--movers",
        "5",
        "--workers",
        "1",
    )
    assert code == 0, err
    meta = json.loads((tmp_path / "world.json").read_text())
    assert meta["crs"] == "EPSG:32635" and meta["notes"]["source"] == "OSM Helsinki.osm.pbf"
    assert len(gpd.read_file(tmp_path / "vectors.gpkg", layer="roads")) > 20


def test_frames_off_the_ortho_are_flagged_and_stay_black(world: Path, tmp_path: Path) -> None:
    meta = json.loads((world / "world.json").read_text())
    minx, miny, maxx, maxy = meta["bounds"]
    from tan_gis.frames import from_projected

    lat, lon = from_projected(
        np.array([(minx + maxx) / 2, maxx + 5000.0]), np.array([(miny + maxy) / 2] * 2), meta["crs"]
    )
    pd.DataFrame(
        {
            "time_s": [0.0, 1.0],
            "lat_deg": lat,
            "lon_deg": lon,
            "alt_m": 120.0,
            "roll_deg": 0.0,
            "pitch_deg": 0.0,
            "yaw_deg": 0.0,
        }
    ).to_csv(tmp_path / "poses.csv", index=False)
    write_camera(PinholeCamera(64, 48, 60.0, 60.0, 31.5, 23.5), tmp_path / "cam.json")
    code, _, err = frames_cmd(
        str(world / "ortho_epoch1.tif"),
        str(tmp_path / "cam.json"),
        str(tmp_path / "poses.csv"),
        "--effects",
        "brightness=20,noise=5",
        "-o",
        str(tmp_path / "o"),
    )
    assert code == 0 and "1 frame(s) have less than half" in err
    truth = pd.read_csv(tmp_path / "o" / "truth.csv")
    assert truth.valid_fraction.tolist() == [1.0, 0.0]
    import cv2

    assert cv2.imread(str(tmp_path / "o" / truth.file[1])).max() == 0  # no data stays black under effects


@pytest.mark.realdata
def test_osm_world_is_centred_on_the_data() -> None:
    from tan_gis.sim.world import WorldSpec, layout_from_osm

    # West Oakland: ways run far beyond the extract's box; the world must sit on the data.
    L = layout_from_osm(shared_file("osm/West-Oakland.osm"), WorldSpec(size_m=600.0, gsd_m=1.0))
    assert len(L.buildings) == 23 and len(L.roads) >= 20
