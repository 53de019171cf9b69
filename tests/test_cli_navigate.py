"""``tan simulate flight`` then ``tan navigate`` end to end over a tiny synthetic orthophoto."""

from __future__ import annotations

import json
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import rasterio
from click.testing import CliRunner
from rasterio.transform import from_origin

from tan_gis._errors import ReferenceDBError
from tan_gis.camera import PinholeCamera, write_camera
from tan_gis.cli.navigate import navigate
from tan_gis.cli.simulate_flight import flight
from tan_gis.frames import from_projected, utm_crs_for

LAT0, LON0 = -34.9, 138.6


@pytest.fixture(scope="module")
def flight_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import cv2

    d = tmp_path_factory.mktemp("nav")
    crs = utm_crs_for(LAT0, LON0)
    from tan_gis.frames import to_projected

    x0, y0 = (float(v) for v in to_projected(LAT0, LON0, crs))
    n = 1600
    rng = np.random.default_rng(0)
    tex = cv2.GaussianBlur(rng.random((n, n)).astype(np.float32), (0, 0), 3.0)
    tex = np.asarray(255 * (tex - tex.min()) / np.ptp(tex), dtype=np.uint8)
    with rasterio.open(
        d / "ortho.tif", "w", driver="GTiff", width=n, height=n, count=1, dtype="uint8", crs=crs,
        transform=from_origin(x0 - 800, y0 + 800, 1.0, 1.0),
    ) as dst:  # fmt: skip
        dst.write(tex, 1)
    lat, lon = from_projected(np.array([x0 - 250, x0 + 250, x0 + 250]), np.array([y0, y0, y0 + 250]), crs)
    rows = "\n".join(f"{a},{o},300,25" for a, o in zip(lat, lon, strict=True))
    (d / "wp.csv").write_text("lat_deg,lon_deg,alt_agl_m,speed_m_s\n" + rows + "\n")
    write_camera(PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5, name="tiny"), d / "cam.json")
    r = CliRunner().invoke(
        flight,
        ["--ortho", str(d / "ortho.tif"), "--waypoints", str(d / "wp.csv"), "--camera", str(d / "cam.json"),
         "--imu-rate-hz", "50", "-o", str(d / "flight")],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    return d / "flight"


def test_flight_folder(flight_dir: Path) -> None:
    meta = json.loads((flight_dir / "flight.json").read_text())
    assert meta["simulated"] and meta["camera"]["name"] == "tiny"
    frames = sorted((flight_dir / "frames").glob("*.png"))
    assert len(frames) > 15
    head = (flight_dir / "imu.csv").read_text().splitlines()[0]
    assert head.startswith("time_s,gyro_x_rad_s")


def test_navigate_writes_layers_and_plot(flight_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "traj.gpkg"
    args = ["--flight", str(flight_dir), "-o", str(out), "--plot", str(tmp_path / "err.png"), "--json"]
    r = CliRunner().invoke(navigate, args)
    assert r.exit_code == 0, r.output
    summary = json.loads(r.output)
    assert summary["fixes_simulated"] is True and summary["flow"] == "frames"
    assert summary["flow_accepted"] > 10  # real optical flow from the rendered frames
    assert summary["rmse_h_m"] < 6.0
    traj = gpd.read_file(out, layer="trajectory")
    assert {"time_s", "sigma_h_m", "error_h_m"} <= set(traj.columns) and len(traj) == summary["frames"]
    assert len(gpd.read_file(out, layer="trajectory_line")) == 1
    fixes = gpd.read_file(out, layer="fixes")
    assert set(fixes.status) <= {"accepted", "rejected", "failed"} and (fixes.status == "accepted").any()
    assert (tmp_path / "err.png").stat().st_size > 1000


def test_registration_fixes_need_a_real_db(flight_dir: Path, tmp_path: Path) -> None:
    # --db selects registration fixes (tests/test_demo.py runs them end to end); a file that is
    # not a reference DB is refused with its name, before anything is written
    db = tmp_path / "ref.gpkg"
    db.write_bytes(b"")
    r = CliRunner().invoke(
        navigate, ["--flight", str(flight_dir), "--db", str(db), "-o", str(tmp_path / "t.gpkg")]
    )
    assert r.exit_code == 1 and isinstance(r.exception, ReferenceDBError) and "ref.gpkg" in str(r.exception)
    assert not (tmp_path / "t.gpkg").exists()
    r = CliRunner().invoke(
        navigate, ["--flight", str(flight_dir), "--fixes", "registration", "-o", str(tmp_path / "t.gpkg")]
    )
    assert r.exit_code == 2 and "--db" in r.output


@pytest.mark.parametrize(
    ("truth", "message"),
    [
        ("", "not a readable CSV table of frames"),
        ('time_s,file\n0.0,"a.png\n1.0,b.png,extra,more\n', "not a readable CSV table of frames"),
        ("time_s,file\n0.0,a.png\nabc,b.png\n", "time_s must be a finite number of seconds (line 3: 'abc')"),
        ("time_s,file\n0.0,a.png\nnan,b.png\n", "time_s must be a finite number of seconds (line 3:"),
        ("time_s,file\n1.0,a.png\n0.5,b.png\n", "frame times must increase; line 3 has 0.5 s after 1.0 s"),
        ("time_s,file\n0.0,a.png\n\n1.0,b.png\nabc,c.png\n", "(line 5: 'abc')"),  # blank lines counted
    ],
)
def test_a_bad_frames_table_is_named(flight_dir: Path, tmp_path: Path, truth: str, message: str) -> None:
    from tan_gis._errors import FileFormatError
    from tan_gis.navigation.io import read_flight

    bad = tmp_path / "flight"
    bad.mkdir()
    for name in ("flight.json", "imu.csv"):
        (bad / name).write_bytes((flight_dir / name).read_bytes())
    (bad / "truth.csv").write_text(truth)
    with pytest.raises(FileFormatError) as e:
        read_flight(bad)
    assert "truth.csv" in str(e.value) and message in str(e.value)
