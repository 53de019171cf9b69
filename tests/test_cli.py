from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import geopandas as gpd
import pytest
from click.testing import CliRunner

from tan_gis import __version__
from tan_gis.camera import PinholeCamera, tiled_rig, write_camera, write_pose, write_rig
from tan_gis.cli.main import cli
from tan_gis.frames import Pose
from tests.conftest import shared_file


def run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, list(args), obj={})
    return result.exit_code, result.stdout, result.stderr


def test_help_and_version() -> None:
    code, out, _ = run("--help")
    assert code == 0 and "demo" in out and "camera" in out
    code, out, _ = run("--version")
    assert code == 0 and __version__ in out


def test_console_script_installed() -> None:
    exe = Path(sys.executable).with_name("tan")
    proc = subprocess.run([str(exe), "--version"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and __version__ in proc.stdout


def test_camera_info_and_convert(tmp_path: Path) -> None:
    cam_path = tmp_path / "dji.json"
    write_camera(PinholeCamera.from_sensor(3.61, 6.17, 2400, 1800, k1=-0.02), cam_path)
    code, out, _ = run("camera", "info", str(cam_path), "--json")
    assert code == 0 and json.loads(out)["model"] == "pinhole"
    code, out, _ = run(
        "camera", "convert", str(cam_path), "--to", "cahvor", "-o", str(tmp_path / "dji.cahvor")
    )
    assert code == 0 and "residual" in out
    code, out, _ = run("camera", "info", str(tmp_path / "dji.cahvor"))
    assert code == 0 and "hs" in out


def test_camera_footprint_rig_flat(tmp_path: Path) -> None:
    write_rig(tiled_rig(), tmp_path / "rig.json")
    write_pose(Pose(-34.9, 138.6, 5000.0), tmp_path / "pose.json")
    out_path = tmp_path / "fp.gpkg"
    code, _, err = run(
        "camera",
        "footprint",
        str(tmp_path / "rig.json"),
        "--rig",
        "--pose",
        str(tmp_path / "pose.json"),
        "--ground-alt-m",
        "0",
        "-o",
        str(out_path),
    )
    assert code == 0, err
    layer = gpd.read_file(out_path, layer="footprints")
    assert len(layer) == 6 and layer.crs.to_epsg() == 32754


@pytest.mark.realdata
def test_camera_footprint_on_real_dem(tmp_path: Path) -> None:
    dem = shared_file("dem/duluth_odm_dtm.tif")
    write_camera(PinholeCamera(400, 300, 900.0, 900.0, 199.5, 149.5), tmp_path / "cam.json")
    write_pose(Pose(46.84258, -91.99389, 200.0), tmp_path / "pose.json")  # ~38 m above the DTM centre
    code, _, err = run(
        "camera",
        "footprint",
        str(tmp_path / "cam.json"),
        "--pose",
        str(tmp_path / "pose.json"),
        "--dem",
        str(dem),
        "-o",
        str(tmp_path / "fp.gpkg"),
    )
    assert code == 0, err
    assert gpd.read_file(tmp_path / "fp.gpkg").area.iloc[0] > 100


def test_errors_are_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(
        '{"model": "pinhole", "width": 640, "height": 480, "fx": 0, "fy": 500, "cx": 320, "cy": 240}'
    )
    code, _, err = run("camera", "info", str(bad))
    assert code == 1
    assert (
        err.strip().count("\n") == 0 and err.startswith("tan: error:") and "bad.json" in err and "fx" in err
    )
    code, _, err = run("--progress", "json", "camera", "info", str(bad))
    assert code == 1 and json.loads(err.splitlines()[0])["error"].startswith("camera file")


def test_usage_errors(tmp_path: Path) -> None:
    write_camera(PinholeCamera(10, 10, 5.0, 5.0, 4.5, 4.5), tmp_path / "c.json")
    write_pose(Pose(0, 0, 100), tmp_path / "p.json")
    code, _, err = run(
        "camera",
        "footprint",
        str(tmp_path / "c.json"),
        "--pose",
        str(tmp_path / "p.json"),
        "-o",
        str(tmp_path / "o.gpkg"),
    )
    assert code == 2 and "exactly one" in err


def test_file_system_errors_are_one_line(tmp_path: Path) -> None:
    code, _, err = run("demo", "--quick", "--out", "/proc/no/such/place")
    assert code == 1 and err.startswith("tan: error:") and err.strip().count("\n") == 0


def test_usage_error_is_one_line() -> None:
    code, _, err = run("camera", "info")
    assert code == 2 and err.strip().count("\n") == 0 and "--help" in err


def test_json_mode_reports_only_json(tmp_path: Path) -> None:
    code, _, err = run("--progress", "json", "camera", "info", str(tmp_path / "missing.json"))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "error" in json.loads(lines[0])


def test_footprint_near_the_pole_uses_ups(tmp_path: Path) -> None:
    write_camera(PinholeCamera(100, 100, 80.0, 80.0, 49.5, 49.5), tmp_path / "c.json")
    write_pose(Pose(86.0, 20.0, 1000.0), tmp_path / "p.json")
    code, _, err = run(
        "camera",
        "footprint",
        str(tmp_path / "c.json"),
        "--pose",
        str(tmp_path / "p.json"),
        "--ground-alt-m",
        "0",
        "-o",
        str(tmp_path / "fp.gpkg"),
    )
    assert code == 0, err
    assert gpd.read_file(tmp_path / "fp.gpkg").crs.to_epsg() == 32661
