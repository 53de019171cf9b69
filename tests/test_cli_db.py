"""``tan db build / info / query`` through click, and the kill-mid-build atomicity test."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import geopandas as gpd
import pytest
from click.testing import CliRunner
from shapely.geometry import LineString

from tan_gis._errors import RasterError, ValidationError
from tan_gis.cli.db import db
from tan_gis.frames.crs import from_projected
from tan_gis.refdb import ReferenceDB

UTM33 = "EPSG:32633"


def _roads_file(tmp_path: Path, n: int = 4) -> Path:
    x0, y0, step = 500_000.0, 6_600_000.0, 100.0
    lines = []
    for i in range(n):
        lines.append(LineString([(x0 + k * step, y0 + i * step) for k in range(n)]))
        lines.append(LineString([(x0 + i * step, y0 + k * step) for k in range(n)]))
    path = tmp_path / "roads.gpkg"
    gpd.GeoDataFrame({"type": ["residential"] * len(lines)}, geometry=lines, crs=UTM33).to_file(path)
    return path


def _run(*args: str) -> tuple[int, str]:
    r = CliRunner().invoke(db, list(args), obj={"progress": "none"})
    return r.exit_code, r.output


def test_build_info_query(tmp_path: Path) -> None:
    out = tmp_path / "ref.gpkg"
    code, text = _run(
        "build", "-o", str(out), "--roads", str(_roads_file(tmp_path)), "--field", "road_class=type"
    )
    assert code == 0, text
    assert "12 intersections" in text
    code, text = _run("info", str(out), "--json")
    info = json.loads(text)
    assert info["layers"]["intersections"]["features"] == 12
    assert all(v["rtree"] for v in info["layers"].values())
    code, text = _run("info", str(out))
    assert code == 0 and "rtree=yes" in text and "roads.gpkg" in text
    lat, lon = from_projected(500_100.0, 6_600_100.0, UTM33)
    code, text = _run(
        "query", str(out), "--lat", str(float(lat)), "--lon", str(float(lon)), "--radius-m", "50", "--json"
    )
    assert code == 0, text
    got = json.loads(text)
    assert len(got["intersections"]) == 1 and got["intersections"][0]["n_branches"] == 4
    assert got["intersections"][0]["distance_m"] < 0.05
    db_ = ReferenceDB.open(out)
    assert db_.metadata["build_parameters"]["field_map"] == {"road_class": "type"}


def test_bad_inputs_are_clear(tmp_path: Path) -> None:
    assert _run("build", "-o", str(tmp_path / "x.gpkg"))[0] != 0

    r = CliRunner().invoke(db, ["build", "-o", str(tmp_path / "x.gpkg")], obj={"progress": "none"})
    assert isinstance(r.exception, ValidationError) and "no sources" in str(r.exception)
    r = CliRunner().invoke(
        db,
        ["build", "-o", str(tmp_path / "x.gpkg"), "--roads", str(_roads_file(tmp_path)), "--field", "oops"],
        obj={"progress": "none"},
    )
    assert r.exit_code == 2 and "KEY=COLUMN" in r.output
    junk = tmp_path / "junk.tif"
    junk.write_text("not a raster")
    r = CliRunner().invoke(
        db, ["build", "-o", str(tmp_path / "x.gpkg"), "--imagery", str(junk)], obj={"progress": "none"}
    )
    assert (
        isinstance(r.exception, RasterError)
        and "imagery" in str(r.exception)
        and "junk.tif" in str(r.exception)
    )
    out = tmp_path / "ref.gpkg"
    assert _run("build", "-o", str(out), "--roads", str(_roads_file(tmp_path)))[0] == 0
    r = CliRunner().invoke(db, ["query", str(out), "--lat", "95", "--lon", "0", "--radius-m", "10"], obj={})
    assert r.exit_code == 2 and "--lat" in r.output
    with pytest.raises(ValidationError, match="does not map into the DB's CRS"):
        ReferenceDB.open(out).load_region(center=(0.0, 95.0), radius_m=10.0, crs="EPSG:4326")


def test_killed_build_leaves_previous_db_intact(tmp_path: Path) -> None:
    """Start ``tan db build`` in a subprocess, SIGKILL it while it writes, check the old DB."""
    out = tmp_path / "ref.gpkg"
    roads = _roads_file(tmp_path)
    assert _run("build", "-o", str(out), "--roads", str(roads))[0] == 0
    before = out.read_bytes()
    env = dict(os.environ, TAN_GIS_REFDB_WRITE_DELAY_S="5")  # sleep after each layer is written
    code = "import sys; from tan_gis.cli.db import db; db(sys.argv[1:], obj={'progress': 'none'})"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "build", "-o", str(out), "--roads", str(roads), "--epoch", "second"],
        env=env,
    )
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".ref.*.tmp.gpkg")):  # the temporary DB beside the target
            assert proc.poll() is None, "the build ended before it started writing"
            assert time.monotonic() < deadline, "the build never started writing"
            time.sleep(0.05)
        time.sleep(0.3)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert out.read_bytes() == before
    assert ReferenceDB.open(out).metadata["build_parameters"]["epoch"] == ""
    # a killed process cannot clean up: its temporary file is left beside the target, never at it
    assert all(p.name.startswith(".ref.") for p in tmp_path.glob("*.tmp.gpkg*"))


@pytest.mark.parametrize("args", [["info"], ["query", "--lat", "0", "--lon", "0", "--radius-m", "5"]])
def test_missing_db_is_one_clear_error(tmp_path: Path, args: list[str]) -> None:
    from tan_gis._errors import ReferenceDBError

    cmd = [args[0], str(tmp_path / "none.gpkg"), *args[1:]]
    r = CliRunner().invoke(db, cmd, obj={"progress": "none"})
    assert isinstance(r.exception, ReferenceDBError) and "does not exist" in str(r.exception)


@pytest.mark.realdata
def test_build_from_imagery_with_and_without_the_ridge_layers(tmp_path: Path) -> None:
    from tests.conftest import shared_file

    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    on, off = tmp_path / "on.gpkg", tmp_path / "off.gpkg"
    code, text = _run("build", "-o", str(on), "--imagery", str(tif))
    assert code == 0 and "ridge_centrelines" in text, text
    code, text = _run("build", "-o", str(off), "--imagery", str(tif), "--no-ridge-layers")
    assert code == 0 and "ridge_centrelines" not in text, text
    assert "ridge_centrelines" in ReferenceDB.open(on).layer_names()
    assert "ridge_centrelines" not in ReferenceDB.open(off).layer_names()
    assert ReferenceDB.open(off).metadata["build_parameters"]["imagery"]["ridge_layers"] is False


def test_build_with_building_footprints(tmp_path: Path) -> None:
    import shapely

    houses = [shapely.box(500_010.0 + 30 * i, 6_600_010.0, 500_025.0 + 30 * i, 6_600_022.0) for i in range(5)]
    bfile = tmp_path / "houses.geojson"
    gpd.GeoDataFrame({"height": ["9", "12 m", None, "x", "7.5"]}, geometry=houses, crs=UTM33).to_file(bfile)
    out = tmp_path / "ref.gpkg"
    code, text = _run(
        "build", "-o", str(out), "--roads", str(_roads_file(tmp_path)), "--buildings", str(bfile)
    )
    assert code == 0 and "5 buildings" in text, text
    db_ = ReferenceDB.open(out)
    assert "buildings" in db_.layer_names() and db_.info()["layers"]["buildings"]["rtree"]
    region = db_.load_region(center=(500_040.0, 6_600_016.0), radius_m=20.0)
    got = region.layers["buildings"]
    assert 1 <= len(got) < 5 and set(got["class"]) == {"building"}
    assert sorted(db_.load_region().layers["buildings"]["height_m"].dropna()) == [7.5, 9.0, 12.0]
    # a line file given as buildings is refused, naming it
    r = CliRunner().invoke(
        db, ["build", "-o", str(tmp_path / "bad.gpkg"), "--buildings", str(_roads_file(tmp_path))], obj={}
    )
    msg = str(r.exception)
    assert r.exit_code != 0 and "buildings file" in msg and "roads.gpkg" in msg and "Polygon" in msg, msg
