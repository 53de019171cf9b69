"""``tan register`` end to end on a small procedural world: single frame, batch, bad input."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import cv2
import geopandas as gpd
import numpy as np
import pytest
from click.testing import CliRunner

from tan_gis.camera import PinholeCamera, write_camera, write_pose
from tan_gis.cli.main import cli
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.imagery import open_raster
from tan_gis.sim.io import write_world
from tan_gis.sim.render import render_frame
from tan_gis.sim.world import WorldSpec


def run(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(cli, ["--progress", "none", *args], obj={})
    return result.exit_code, result.stdout + result.stderr


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    tmp = tmp_path_factory.mktemp("register")
    files = write_world(WorldSpec(size_m=900.0, gsd_m=1.0, seed=5), tmp / "world", n_movers=0)
    code, out = run("db", "build", "-o", str(tmp / "ref.gpkg"), "--vectors", str(files["vectors_epoch1"]))
    assert code == 0, out
    crs = gpd.read_file(files["vectors_epoch1"], layer="roads").crs
    cam = PinholeCamera(640, 480, 640.0, 640.0, 319.5, 239.5, name="uav")
    write_camera(cam, tmp / "cam.json")
    minx, miny, maxx, maxy = gpd.read_file(files["vectors_epoch1"], layer="roads").total_bounds
    rng = np.random.default_rng(1)
    truths = []
    with open_raster(files["ortho_epoch1"]) as ortho:
        for k in range(3):
            x = (minx + maxx) / 2 + rng.uniform(-120, 120)
            y = (miny + maxy) / 2 + rng.uniform(-120, 120)
            lat, lon = from_projected(x, y, crs)
            truth = Pose(float(lat), float(lon), 300.0, 0.0, 0.0, float(rng.uniform(0, 360)))
            frame = render_frame(ortho, cam, truth, height_m=0.0)
            cv2.imwrite(str(tmp / f"f{k}.jpg"), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR))
            plat, plon = from_projected(x + 25.0, y - 20.0, crs)
            prior = Pose(float(plat), float(plon), 300.0, 0.0, 0.0, truth.yaw_deg + 3.0)
            write_pose(prior, tmp / f"prior{k}.json")
            truths.append((x, y, prior))
    # an all-grey frame: nothing to match
    cv2.imwrite(str(tmp / "blank.jpg"), np.full((480, 640, 3), 128, np.uint8))
    lines = ["file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg"]
    for k, (_, _, p) in enumerate(truths):
        lines.append(f"f{k}.jpg,{p.lat_deg},{p.lon_deg},{p.alt_m},0,0,{p.yaw_deg}")
    p0 = truths[0][2]
    lines.append(f"blank.jpg,{p0.lat_deg},{p0.lon_deg},300,0,0,0")
    (tmp / "frames.csv").write_text("\n".join(lines) + "\n")
    return {"tmp": tmp, "truths": truths, "crs": crs}


def _base(tmp: Path) -> list[str]:
    """``tan register`` against the scene's vector DB and camera, on flat ground at 0 m."""
    return [
        "register",
        "--db",
        str(tmp / "ref.gpkg"),
        "--camera",
        str(tmp / "cam.json"),
        "--ground-alt-m",
        "0",
    ]


def test_register_one_frame(scene: dict[str, object]) -> None:
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    x, y, _ = scene["truths"][0]  # type: ignore[index]
    base = _base(tmp)
    code, out = run(
        *base,
        str(tmp / "f0.jpg"),
        "--prior",
        str(tmp / "prior0.json"),
        "--sigma-h-m",
        "20",
        "-o",
        str(tmp / "fix.json"),
    )
    assert code == 0, out
    fix = json.loads(out.strip().splitlines()[-1])
    assert fix == json.loads((tmp / "fix.json").read_text())
    assert fix["ok"], fix
    assert set(fix) >= {
        "lat_deg",
        "lon_deg",
        "alt_m",
        "yaw_deg",
        "sigma_h_m",
        "n_matches",
        "modules",
        "time_ms",
    }
    ex, ey = to_projected(fix["lat_deg"], fix["lon_deg"], scene["crs"])
    assert np.hypot(ex - x, ey - y) < 2.0  # 32 m off before
    # the blank frame: a clear failure, exit code 0
    code, out = run(*base, str(tmp / "blank.jpg"), "--prior", str(tmp / "prior0.json"))
    assert code == 0
    failed = json.loads(out.strip().splitlines()[-1])
    assert failed["ok"] is False and failed["reason"]


def test_register_batch_to_csv_and_gpkg(scene: dict[str, object]) -> None:
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    base = _base(tmp)
    code, out = run(
        *base, "--frames", str(tmp / "frames.csv"), "--sigma-h-m", "20", "-o", str(tmp / "fixes.csv")
    )
    assert code == 0, out
    import pandas as pd

    df = pd.read_csv(tmp / "fixes.csv")
    assert list(df.file) == ["f0.jpg", "f1.jpg", "f2.jpg", "blank.jpg"]
    assert not df.ok.iloc[-1] and isinstance(df.reason.iloc[-1], str)
    assert df.ok.iloc[:3].sum() >= 2
    code, out = run(
        *base, "--frames", str(tmp / "frames.csv"), "--sigma-h-m", "20", "-o", str(tmp / "fixes.gpkg")
    )
    assert code == 0, out
    g = gpd.read_file(tmp / "fixes.gpkg", layer="fixes")
    assert len(g) == 4 and g.crs.to_epsg() == 4326 and g.geometry.isna().sum() >= 1


def test_register_bad_input(scene: dict[str, object], tmp_path: Path) -> None:
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    base = ["register", "--db", str(tmp / "ref.gpkg"), "--camera", str(tmp / "cam.json")]
    code, out = run(*base, str(tmp / "f0.jpg"), "--prior", str(tmp / "prior0.json"))
    assert code == 1 and "--ground-alt-m" in out
    code, out = run(*base, "--ground-alt-m", "0", str(tmp / "f0.jpg"))
    assert code == 2 and "--prior" in out
    bad = tmp_path / "frames.csv"
    bad.write_text(
        "file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\nmissing.jpg,1,2,3,0,0,0\nf0.jpg,abc,2,3,0,0,0\n"
    )
    (tmp_path / "f0.jpg").write_bytes((tmp / "f0.jpg").read_bytes())
    code, out = run(*base, "--ground-alt-m", "0", "--frames", str(bad))
    assert code == 1 and "line 2" in out and "missing.jpg" in out and "line 3" in out and "'abc'" in out
    not_db = tmp_path / "not.gpkg"
    not_db.write_text("hello")
    code, out = run(
        "register",
        "--db",
        str(not_db),
        "--camera",
        str(tmp / "cam.json"),
        "--ground-alt-m",
        "0",
        str(tmp / "f0.jpg"),
        "--prior",
        str(tmp / "prior0.json"),
    )
    assert code == 1 and "not.gpkg" in out


@pytest.mark.parametrize(
    ("option", "value"),
    [("--sigma-h-m", "inf"), ("--sigma-h-m", "nan"), ("--sigma-yaw-deg", "inf"), ("--ground-alt-m", "nan")],
)
def test_register_non_finite_numbers_are_refused(scene: dict[str, object], option: str, value: str) -> None:
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    base = ["register", "--db", str(tmp / "ref.gpkg"), "--camera", str(tmp / "cam.json")]
    args = [*base, str(tmp / "f0.jpg"), "--prior", str(tmp / "prior0.json"), option, value]
    if option != "--ground-alt-m":
        args += ["--ground-alt-m", "0"]
    code, out = run(*args)
    assert code == 1 and option in out and "finite" in out and "Traceback" not in out


def test_register_a_frame_of_another_size_than_the_camera_is_an_error(
    scene: dict[str, object], tmp_path: Path
) -> None:
    # a wrong camera model is bad input (exit 1), not a frame that found no fix (exit 0)
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    half = tmp_path / "half.jpg"
    cv2.imwrite(str(half), cv2.resize(cv2.imread(str(tmp / "f0.jpg")), (320, 240)))
    code, out = run(*_base(tmp), str(half), "--prior", str(tmp / "prior0.json"))
    assert code == 1 and "320 × 240 px" in out and "wrong camera model" in out


def test_register_a_db_with_unreadable_branch_azimuths_is_an_error(
    scene: dict[str, object], tmp_path: Path
) -> None:
    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    bad = tmp_path / "bad.gpkg"
    bad.write_bytes((tmp / "ref.gpkg").read_bytes())
    with sqlite3.connect(bad) as con:
        # the GeoPackage's R-tree triggers name these; an update of an attribute never calls them
        for name in ("ST_IsEmpty", "ST_MinX", "ST_MaxX", "ST_MinY", "ST_MaxY"):
            con.create_function(name, 1, lambda g: 0)
        fid = con.execute("SELECT min(fid) FROM intersections").fetchone()[0]
        con.execute("UPDATE intersections SET branch_azimuths_deg = 'north' WHERE fid = ?", (fid,))
    args = ["register", "--db", str(bad), "--camera", str(tmp / "cam.json"), "--ground-alt-m", "0"]
    code, out = run(*args, str(tmp / "f0.jpg"), "--prior", str(tmp / "prior0.json"), "--sigma-h-m", "500")
    assert code == 1 and "Traceback" not in out
    assert f"layer intersections, fid {fid}: branch_azimuths_deg = 'north'" in out and "JSON list" in out


def test_register_anchor_option_reaches_the_registration(
    scene: dict[str, object], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--anchor``, ``--ridge-road`` and ``--ridge-fallback`` are passed through to
    ``register_frame``; an unknown mode is refused by click."""
    import tan_gis.matching.io as mio

    tmp = scene["tmp"]
    assert isinstance(tmp, Path)
    seen: list[str] = []
    real = mio.register_frame

    def spy(*args: object, **kw: object) -> object:
        seen.append(f"{kw['anchor']} {kw['ridge_road']} {kw['ridge_fallback']}")
        return real(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(mio, "register_frame", spy)
    base = _base(tmp)
    frame = [str(tmp / "f0.jpg"), "--prior", str(tmp / "prior0.json"), "--sigma-h-m", "20"]
    assert run(*base, *frame)[0] == 0
    code, out = run(*base, *frame, "--anchor", "off", "--ridge-road", "--no-ridge-fallback")
    assert code == 0 and json.loads(out.strip().splitlines()[-1])["ok"], out  # a vector DB: as before
    assert seen == ["fallback False True", "off True False"]
    code, out = run(*base, *frame, "--anchor", "sideways")
    assert code == 2 and "sideways" in out
