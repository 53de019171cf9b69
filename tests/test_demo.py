"""The demo is the main job: any failure of it is a test failure."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
from click.testing import CliRunner

from tan_gis.camera import read_camera, read_pose, read_rig
from tan_gis.cli.main import cli
from tan_gis.imagery import read_dem


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo")
    result = CliRunner().invoke(cli, ["--progress", "json", "demo", "--quick", "--out", str(out)], obj={})
    assert result.exit_code == 0, result.output + result.stderr
    stages = {json.loads(line)["stage"] for line in result.stderr.splitlines() if line.startswith("{")}
    assert {
        "layout",
        "ortho_epoch1",
        "ortho_epoch2",
        "movers",
        "frames",
        "extract",
        "terrain",
        "camera",
        "rig",
        "register",
        "write",
    } <= stages
    assert "outputs" in result.stdout
    return out


def test_outputs_exist_and_open(demo_dir: Path) -> None:
    for name in (
        "footprints.gpkg",
        "terrain.tif",
        "camera_dji_fc350.json",
        "camera_dji_fc350.cahvor",
        "rig_wami.json",
        "pose_wami.json",
        "summary.json",
        "tan_demo.qgs",
        "report.html",
    ):
        assert (demo_dir / name).stat().st_size > 0, name
    assert len(read_rig(demo_dir / "rig_wami.json")) == 6
    assert read_camera(demo_dir / "camera_dji_fc350.cahvor").width == 2400
    assert read_pose(demo_dir / "pose_wami.json").alt_m > 5000
    assert read_dem(demo_dir / "terrain.tif").shape[0] > 100
    assert not list(demo_dir.glob(".*tmp*")), "no temporary files left behind"


def test_world_and_flight(demo_dir: Path) -> None:
    import cv2
    import pandas as pd

    world = demo_dir / "world"
    for name in (
        "vectors.gpkg",
        "vectors_epoch2.gpkg",
        "ortho_epoch1.tif",
        "ortho_epoch2.tif",
        "movers.gpkg",
        "movers_truth.csv",
    ):
        assert (world / name).stat().st_size > 0, name
    for e in (1, 2):
        png = cv2.imread(str(demo_dir / f"world_epoch{e}.png"))
        assert png is not None and png.shape[0] >= 500 and png.std() > 10
    truth = pd.read_csv(demo_dir / "flight" / "truth.csv")
    assert len(truth) == 4
    frames = [cv2.imread(str(demo_dir / "flight" / f)) for f in truth.file]
    assert all(f is not None and f.shape == (768, 1024, 3) and f.std() > 10 for f in frames)
    # Consecutive frames overlap: the flight is a sequence, not random shots.
    assert truth.lon_deg.is_monotonic_increasing and np.ptp(truth.lat_deg) < 1e-3  # west to east


def test_features_stage(demo_dir: Path) -> None:
    s = json.loads((demo_dir / "summary.json").read_text())["features"]
    for name in ("intersections", "road_centrelines", "water_bodies", "shorelines", "vegetation_edges"):
        layer = gpd.read_file(demo_dir / "features.gpkg", layer=name)
        assert len(layer) == s["counts"][name]
    assert s["counts"]["intersections"] >= 5 and s["counts"]["road_centrelines"] >= 10
    # The chain finds the world's roads (quick world; benchmarks/results.md has the full figures).
    assert (
        s["roads_vs_world_vectors"]["completeness"] > 0.4 and s["roads_vs_world_vectors"]["correctness"] > 0.7
    )


def test_footprints_layer(demo_dir: Path) -> None:
    layer = gpd.read_file(demo_dir / "footprints.gpkg", layer="footprints")
    assert len(layer) == 7
    assert set(layer.platform) == {"uav", "wami"}
    assert layer.crs.to_epsg() == 32754
    assert {"camera_id", "model", "area_m2", "gsd_centre_m", "alt_agl_m"} <= set(layer.columns)
    with sqlite3.connect(demo_dir / "footprints.gpkg") as db:
        tables = {r[0] for r in db.execute("select name from sqlite_master where type='table'")}
    assert "rtree_footprints_geom" in tables, "GeoPackage layers carry the R-tree spatial index"


def test_headline_numbers(demo_dir: Path) -> None:
    s = json.loads((demo_dir / "summary.json").read_text())
    uav, rig = s["uav_camera"], s["wami_rig"]
    assert uav["pinhole_to_cahvor_max_px"] < 1e-6 and uav["cahvor_to_pinhole_max_px"] < 1e-6
    assert 25_000 < uav["footprint_area_m2"] < 40_000  # ~205 × 154 m, on hilly terrain
    assert 0.07 < uav["gsd_centre_m"] < 0.1
    assert rig["cameras"] == 6
    assert 13 < rig["union_area_km2"] < 17
    assert 0.0 < rig["overlap_fraction"] < 0.1
    assert all(0.45 < g < 0.6 for g in rig["gsd_centre_m"])


def test_deterministic(demo_dir: Path, tmp_path: Path) -> None:
    again = CliRunner().invoke(cli, ["--progress", "none", "demo", "--quick", "--out", str(tmp_path)], obj={})
    assert again.exit_code == 0
    a = json.loads((demo_dir / "summary.json").read_text())
    b = json.loads((tmp_path / "summary.json").read_text())
    for s in (a, b):  # timings are the only thing allowed to differ
        (
            s.pop("seconds"),
            s["world"].pop("seconds"),
            s["flight"].pop("ms_per_frame"),
            s["features"].pop("seconds"),
        )
        for db in s["reference_db"].values():
            db.pop("seconds")
        for reg in s["registration"].values():
            reg.pop("ms_per_frame"), reg.pop("features_ms_per_frame"), reg.pop("association_ms_per_frame")
        s["navigation"].pop("seconds_simulate"), s["navigation"].pop("seconds_navigate")
        s["wami"].pop("seconds")
    assert a == b
    for name in ("world/ortho_epoch2.tif", "world/movers_truth.csv", "flight/truth.csv"):
        assert (demo_dir / name).read_bytes() == (tmp_path / name).read_bytes(), name


def test_reference_db_stage(demo_dir: Path) -> None:
    from tan_gis.refdb.io import ReferenceDB

    s = json.loads((demo_dir / "summary.json").read_text())["reference_db"]
    for name in ("vectors", "imagery"):
        db = ReferenceDB.open(demo_dir / f"reference_{name}.gpkg")
        assert db.counts() == s[name]["counts"]
        assert all(db.spatial_indexes().values())
        assert db.counts()["intersections"] > 20 and db.counts()["road_centrelines"] > 50


def test_registration_stage(demo_dir: Path) -> None:
    s = json.loads((demo_dir / "summary.json").read_text())["registration"]["vector"]
    assert s["registered"] >= 3 and s["false_fixes_over_5m"] == 0  # of 4 frames, priors 30-60 m off
    assert s["median_error_m"] < 3.0
    # the time split is measured, not copied: each part positive and within the total
    for part in ("features_ms_per_frame", "association_ms_per_frame"):
        assert 0 < s[part] <= 1.05 * s["ms_per_frame"] + 50, part
    fixes = gpd.read_file(demo_dir / "fixes_vector_db.gpkg", layer="fixes")
    assert len(fixes) == s["frames"] and fixes.crs.to_epsg() == 4326
    assert s["frames_anchored"] == 0  # a vector DB stores no classifier
    assert s["db_ridge_centrelines"] == 0  # nor dark-ridge roads: they come from imagery
    assert s["frames_fixed_with_vegetation_evidence"] == 0  # nor imagery-drawn vegetation edges
    _check_dark_ridge_counts(s, fixes)
    # the world's building footprints are in the vector DB, and a frame they decided says so
    assert s["db_buildings"] > 50  # 96 in the quick world
    decided = fixes["ok"].astype(bool) & fixes["modules"].astype(str).str.contains("buildings")
    assert s["frames_fixed_by_buildings"] == int(decided.sum())
    # and its land parcels (the world's fields); a frame their outlines placed says so
    assert s["db_parcels"] > 5
    placed = fixes["ok"].astype(bool) & fixes["modules"].astype(str).str.contains("outlines")
    assert s["frames_placed_by_outlines"] == int(placed.sum())


def _check_dark_ridge_counts(s: dict[str, object], fixes: gpd.GeoDataFrame) -> None:
    """The dark-ridge fallback runs on the frames the colour classes left unfixed, and the
    summary's counts are those of the fixes layer's rows (its ``modules`` column)."""
    ridge = fixes["modules"].astype(str).str.contains("ridge")
    ok = fixes["ok"].astype(bool)
    assert s["frames_tried_from_dark_ridges"] == int(ridge.sum())
    assert s["frames_fixed_from_dark_ridges"] == int((ridge & ok).sum())
    assert 0 <= s["frames_fixed_against_db_ridge_roads"] <= s["frames_fixed_from_dark_ridges"]
    if s["db_ridge_centrelines"] == 0:  # a DB without dark-ridge roads cannot fix against them
        assert s["frames_fixed_against_db_ridge_roads"] == 0
    # every frame without a fix has been through the fallback
    assert int((~ok & ~ridge).sum()) == 0


def test_registration_against_the_imagery_db_is_anchored(demo_dir: Path) -> None:
    """Against the imagery DB every frame is first classified with the DB tile's stored
    classifier (anchor="fallback"), and no fix is false."""
    s = json.loads((demo_dir / "summary.json").read_text())["registration"]["imagery"]
    assert s["frames_anchored"] == s["frames"] == 4
    assert s["db_ridge_centrelines"] > 20  # the world ortho's dark-ridge roads, stored apart
    # a fix from the vegetation evidence carries "vegetation" among its modules (fixes layer)
    fixes_ = gpd.read_file(demo_dir / "fixes_imagery_db.gpkg", layer="fixes")
    veg = fixes_["ok"].astype(bool) & fixes_["modules"].astype(str).str.contains("vegetation")
    assert s["frames_fixed_with_vegetation_evidence"] <= int(veg.sum())
    assert s["db_buildings"] == 0 and s["frames_fixed_by_buildings"] == 0  # no footprints in imagery
    # nor parcels: the outline resolver scans the DB's vegetation edges instead
    # (RegistrationParams.vegetation_outlines); no fix false, below, includes what it placed
    assert s["db_parcels"] == 0
    outl = fixes_["ok"].astype(bool) & fixes_["modules"].astype(str).str.contains("outlines")
    assert s["frames_placed_by_outlines"] == int(outl.sum())
    assert 0 <= s["frames_anchored_then_own_classifier"] <= s["frames"]
    assert s["registered"] >= 2 and s["false_fixes_over_5m"] == 0
    fixes = gpd.read_file(demo_dir / "fixes_imagery_db.gpkg", layer="fixes")
    assert len(fixes) == s["frames"]
    _check_dark_ridge_counts(s, fixes)


def test_navigation_stage(demo_dir: Path) -> None:
    import cv2

    s = json.loads((demo_dir / "summary.json").read_text())["navigation"]
    assert s["fixes_simulated"] is False  # fixes come from registering the frames to the DB
    assert s["fixes_accepted"] >= 3 and s["flow_accepted"] >= 3
    assert s["rmse_h_m"] < 5.0 and s["rmse_h_m"] < s["ins_only_rmse_h_m"]
    for layer in ("trajectory", "trajectory_line", "fixes"):
        assert len(gpd.read_file(demo_dir / "trajectory.gpkg", layer=layer)) > 0, layer
    for name in ("navigation_error.png", "trajectory_map.png"):
        png = cv2.imread(str(demo_dir / name))
        assert png is not None and png.std() > 5, name


def test_report(demo_dir: Path) -> None:
    md = (demo_dir / "report.md").read_text()
    page = (demo_dir / "report.html").read_text()
    s = json.loads((demo_dir / "summary.json").read_text())
    for text in (md, page):
        assert "Registration" in text and "Navigation" in text and "WAMI" in text
        assert f"{s['wami']['mover_error_mean_m_after']:.2f} m" in text  # the numbers of this run
    for img in ("trajectory_map.png", "navigation_error.png", "wami/mover_errors.png", "world_epoch1.png"):
        assert f'src="{img}"' in page and (demo_dir / img).exists()


def test_wami_stage(demo_dir: Path) -> None:
    s = json.loads((demo_dir / "summary.json").read_text())["wami"]
    assert s["mover_error_mean_m_after"] < 0.5 * s["mover_error_mean_m_before"]
    assert s["mover_error_mean_m_before"] > 10.0  # the uncalibrated rig is tens of metres off
    assert s["tracks"] > 0
    for name in ("movers.gpkg", "movers_uncorrected.gpkg"):
        for layer in ("movers", "tracks"):
            assert len(gpd.read_file(demo_dir / "wami" / name, layer=layer)) > 0, (name, layer)
    assert (demo_dir / "wami" / "rig_corrected.json").stat().st_size > 0
