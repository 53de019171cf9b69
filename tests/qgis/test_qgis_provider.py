"""Every tan algorithm through ``processing.run`` in a real headless QGIS, on small real inputs.

Run with the system Python (``make test-qgis``); skipped under the venv Python (no ``qgis``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import QGIS_SKIP, ROOT, TAN, layer_fields, shared_file

pytestmark = pytest.mark.skipif(bool(QGIS_SKIP), reason=QGIS_SKIP or "qgis available")

CAMERA = ROOT / "examples" / "cameras" / "dji_fc350.json"
ODD = "dir with spaces 'quote' \"dq\" ü ø"  # paths with spaces, quotes and non-ASCII must work
TINY_CAMERA = {"model": "pinhole", "width": 320, "height": 240, "fx": 300.0, "fy": 300.0, "cx": 159.5,
               "cy": 119.5, "mount": "nadir", "name": "tiny"}  # fmt: skip


def run(alg: str, params: dict, feedback=None, context=None):  # type: ignore[no-untyped-def]
    import processing

    return processing.run(f"tan:{alg}", params, feedback=feedback, context=context)


def _register_available(words: list[str]) -> str:
    proc = subprocess.run([TAN, *words, "--help"], capture_output=True, text=True, check=False)
    return (
        ""
        if proc.returncode == 0
        else f"'tan {' '.join(words)}' does not exist yet: {proc.stderr.strip()[:120]}"
    )


@pytest.fixture
def odd(tmp_path: Path) -> Path:
    d = tmp_path / ODD
    d.mkdir()
    return d


def _centre_wgs84(raster: Path) -> tuple[float, float]:
    from qgis.core import QgsCoordinateReferenceSystem, QgsCoordinateTransform, QgsProject, QgsRasterLayer

    layer = QgsRasterLayer(str(raster), "r")
    assert layer.isValid()
    tr = QgsCoordinateTransform(layer.crs(), QgsCoordinateReferenceSystem("EPSG:4326"), QgsProject.instance())
    c = tr.transform(layer.extent().center())
    return c.y(), c.x()


# ---- registry and styles -----------------------------------------------------------------------
def test_every_algorithm_is_registered_in_its_group(qgis_app) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsApplication

    provider = QgsApplication.processingRegistry().providerById("tan")
    algs = {a.name(): a for a in provider.algorithms()}
    expected = {"dbbuild": "Reference DB", "dbinfo": "Reference DB", "dbquery": "Reference DB",
                "extractfeatures": "Features", "roadsscore": "Features", "classifytrain": "Features",
                "register": "Registration", "simulateworld": "Simulation", "simulateframes": "Simulation",
                "simulateflight": "Simulation", "simulatewami": "Simulation", "demo": "Simulation",
                "navigate": "Navigation", "motion": "Navigation", "wamicalibrate": "WAMI", "wamicorrect": "WAMI",
                "camerainfo": "Camera", "cameraconvert": "Camera", "camerafootprint": "Camera"}  # fmt: skip
    assert {n: a.group() for n, a in algs.items()} == expected
    for alg in algs.values():
        names = [p.name() for p in alg.parameterDefinitions()]
        assert "INPUT" in names or "OUTPUT" in names, f"{alg.name()}: neither INPUT nor OUTPUT in {names}"
        assert alg.shortHelpString() and alg.canExecute()[0]


def test_every_output_layer_has_a_style_that_loads(qgis_app) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsVectorLayer
    from tan_gis_processing.algorithms.base import STYLES

    geometry = {"intersections": "Point", "fixes": "Point", "trajectory": "Point", "movers": "Point",
                "registration_fixes": "Point", "footprints": "Polygon", "water_bodies": "Polygon",
                "water": "Polygon", "road_centrelines": "LineString", "shorelines": "LineString",
                "vegetation_edges": "LineString", "trajectory_line": "LineString", "tracks": "LineString",
                "roads": "LineString", "buildings": "Polygon", "forest": "Polygon"}  # fmt: skip
    assert {q.stem for q in STYLES.glob("*.qml")} == set(geometry)
    for name, kind in geometry.items():
        layer = QgsVectorLayer(f"{kind}?crs=EPSG:4326", name, "memory")
        message, ok = layer.loadNamedStyle(str(STYLES / f"{name}.qml"))
        assert ok, f"{name}.qml: {message}"


# ---- camera ------------------------------------------------------------------------------------
def test_camera_info_convert_footprint_in_odd_paths(qgis_app, odd: Path) -> None:  # type: ignore[no-untyped-def]
    cam = odd / "cam ü.json"
    shutil.copy(CAMERA, cam)
    info = run("camerainfo", {"INPUT": str(cam)})
    assert info["MODEL"] == "pinhole" and json.loads(info["JSON"])["width"] == 2400
    conv = run("cameraconvert", {"INPUT": str(cam), "TO": 1, "OUTPUT": str(odd / "cam 'q'.cahvor")})
    assert Path(conv["OUTPUT"]).read_text().strip() and conv["MAX_PX"] < 0.01
    (odd / "pose.json").write_text(json.dumps({"lat_deg": 41.5486, "lon_deg": -83.6986, "alt_m": 310.0,
                                               "roll_deg": 0, "pitch_deg": 0, "yaw_deg": 90}))  # fmt: skip
    fp = run("camerafootprint", {"INPUT": str(cam), "POSE": str(odd / "pose.json"), "GROUND_ALT_M": 190.0,
                                 "OUTPUT": str(odd / "fp.gpkg")})  # fmt: skip
    n, fields = layer_fields(fp["FOOTPRINTS"])
    assert n == 1 and {"camera_id", "area_m2", "gsd_centre_m"} <= fields


def test_cli_error_message_becomes_the_exception(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsProcessingException

    bad = tmp_path / "not a camera.json"
    bad.write_text('{"model": "fisheye"}')
    with pytest.raises(QgsProcessingException) as e:
        run("camerainfo", {"INPUT": str(bad)})
    # processing.run wraps the message; the algorithm's own message is in the log. Check through the alg:
    from qgis.core import QgsApplication, QgsProcessingContext, QgsProcessingFeedback

    alg = QgsApplication.processingRegistry().createAlgorithmById("tan:camerainfo")
    errors: list[str] = []

    class Feedback(QgsProcessingFeedback):
        def reportError(self, error, fatalError=False):  # type: ignore[no-untyped-def]
            errors.append(error)

    with pytest.raises(QgsProcessingException) as e:
        alg.processAlgorithm({"INPUT": str(bad)}, QgsProcessingContext(), Feedback())
    assert (
        "tan camera info failed" in str(e.value)
        and "fisheye" in str(e.value).lower() + " ".join(errors).lower()
    )


def test_missing_tan_gives_the_install_hint(qgis_app, monkeypatch: pytest.MonkeyPatch) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsApplication
    from tan_gis_processing import tan_runner

    monkeypatch.setenv("TAN_EXECUTABLE", "/nonexistent/tan")
    ok, message = QgsApplication.processingRegistry().createAlgorithmById("tan:camerainfo").canExecute()
    assert not ok and "/nonexistent/tan" in message and "pip install" in message
    monkeypatch.delenv("TAN_EXECUTABLE")
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(Exception, match="not found"):
        tan_runner.configured_executable()


def test_too_old_tan_is_refused(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsProcessingException
    from tan_gis_processing import tan_runner

    old = tmp_path / "tan"
    old.write_text("#!/bin/sh\necho 'tan, version 0.0.1'\n")
    old.chmod(0o755)
    with pytest.raises(QgsProcessingException, match=r"needs 0\.1\.0 or newer"):
        tan_runner.tan_version(str(old))


# ---- features ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def vegas_features(qgis_app, tmp_path_factory) -> dict:  # type: ignore[no-untyped-def]
    from qgis.core import QgsRasterLayer

    mask = shared_file("spacenet_vegas_gray/sample_road_raster_mask.tif")
    out = tmp_path_factory.mktemp("feat") / "vegas features ü.gpkg"
    layer = QgsRasterLayer(str(mask), "Vegas road mask 'ü'")  # a layer object, not a path
    return run("extractfeatures", {"INPUT": layer, "EPOCH": "2017", "OUTPUT": str(out)})


def test_extract_features_writes_five_layers(vegas_features: dict) -> None:
    assert Path(vegas_features["OUTPUT"]).is_file()
    n, fields = layer_fields(vegas_features["INTERSECTIONS"])
    assert n >= 5 and {"n_branches", "branch_azimuths_deg", "epoch"} <= fields
    n, fields = layer_fields(vegas_features["ROAD_CENTRELINES"])
    assert n >= 5
    for key in ("WATER_BODIES", "SHORELINES", "VEGETATION_EDGES"):
        layer_fields(vegas_features[key])  # valid, possibly empty on a road mask


def test_roads_score_against_the_labels(qgis_app, vegas_features: dict) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsVectorLayer

    truth = shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")
    pred = QgsVectorLayer(vegas_features["ROAD_CENTRELINES"], "pred", "ogr")
    s = run("roadsscore", {"INPUT": pred, "TRUTH": str(truth), "BUFFER_M": 4.0})
    assert 0.5 < s["COMPLETENESS"] <= 1 and 0.5 < s["CORRECTNESS"] <= 1 and 0 < s["QUALITY"] <= 1
    assert json.loads(s["JSON"])["buffer_m"] == 4.0 if "buffer_m" in json.loads(s["JSON"]) else True


def test_classify_train_then_extract_with_the_model(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    img, mask = shared_file("deepglobe_roads/104_sat.jpg"), shared_file("deepglobe_roads/104_mask.png")
    res = run("classifytrain", {"INPUT": [str(img)], "MASKS": [str(mask)], "GSD_M": 0.5,
                                "OUTPUT": str(tmp_path / "roads ü.skops")})  # fmt: skip
    assert Path(res["OUTPUT"]).stat().st_size > 1000


# ---- reference DB ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def refdb(qgis_app, tmp_path_factory) -> dict:  # type: ignore[no-untyped-def]
    from qgis.core import QgsVectorLayer

    roads = QgsVectorLayer(
        str(shared_file("spacenet_vegas_gray/sample_roads_for_masking.geojson")), "labels", "ogr"
    )
    out = tmp_path_factory.mktemp("db") / ODD / "ref.gpkg"
    return run("dbbuild", {"ROADS": [roads], "EPOCH": "2017", "OUTPUT": str(out)})


def test_db_build_info_query(qgis_app, refdb: dict) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsPointXY, QgsVectorLayer

    n, fields = layer_fields(refdb["INTERSECTIONS"])
    assert n >= 3 and {"n_branches", "branch_azimuths_deg", "source"} <= fields
    info = run("dbinfo", {"INPUT": refdb["OUTPUT"]})
    assert info["N_INTERSECTIONS"] == n and "UTM" in info["CRS"]
    inter = QgsVectorLayer(refdb["INTERSECTIONS"], "i", "ogr")
    first = next(inter.getFeatures()).geometry().asPoint()
    centre = f"{first.x()},{first.y()} [{inter.crs().authid()}]"
    q = run("dbquery", {"INPUT": refdb["OUTPUT"], "CENTER": centre, "RADIUS_M": 50.0, "OUTPUT": "memory:"})
    layer = q["OUTPUT"] if not isinstance(q["OUTPUT"], str) else QgsVectorLayer(q["OUTPUT"])
    assert q["COUNT"] >= 1 and layer.featureCount() == q["COUNT"]
    got = next(layer.getFeatures()).geometry().asPoint()
    assert math.dist((got.x(), got.y()), (first.x(), first.y())) < 50.0 and isinstance(first, QgsPointXY)


def test_db_build_from_osm(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    osm = shared_file("osm/kotka_test.osm.pbf")
    res = run("dbbuild", {"OSM": [str(osm)], "OUTPUT": str(tmp_path / "kotka.gpkg")})
    assert layer_fields(res["INTERSECTIONS"])[0] > 10 and layer_fields(res["ROAD_CENTRELINES"])[0] > 10


def test_db_build_from_imagery_with_and_without_the_ridge_layers(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    import sqlite3

    tif = shared_file("spacenet_vegas_gray/road_mask_input.tif")

    def tables(path: str) -> set[str]:
        con = sqlite3.connect(path)
        try:
            return {r[0] for r in con.execute("SELECT table_name FROM gpkg_contents")}
        finally:
            con.close()

    on = run("dbbuild", {"IMAGERY": [str(tif)], "OUTPUT": str(tmp_path / "on.gpkg")})
    off = run("dbbuild", {"IMAGERY": [str(tif)], "RIDGE_LAYERS": False, "OUTPUT": str(tmp_path / "off.gpkg")})
    assert {"ridge_intersections", "ridge_centrelines", "road_centrelines"} <= tables(on["OUTPUT"])
    assert "ridge_centrelines" not in tables(off["OUTPUT"]) and "road_centrelines" in tables(off["OUTPUT"])


# ---- simulation and navigation -----------------------------------------------------------------
@pytest.fixture(scope="module")
def world(qgis_app, tmp_path_factory) -> dict:  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("world") / "world ü"
    return run("simulateworld", {"SIZE_KM": 1.2, "GSD_M": 1.0, "EPOCHS": 1, "MOVERS": 3, "WORKERS": 1,
                                 "SEED": 3, "OUTPUT": str(out)})  # fmt: skip


def test_simulate_world_outputs(world: dict) -> None:
    folder = Path(world["OUTPUT"])
    assert (folder / "vectors.gpkg").is_file() and (folder / "ortho_epoch1.tif").is_file()
    assert layer_fields(world["ROADS"])[0] > 3 and layer_fields(world["MOVERS_LAYER"])[0] >= 3
    assert world["ORTHO"].startswith(str(folder))


@pytest.mark.parametrize("param, layer, least", [("BUILDINGS", "buildings", 10), ("PARCELS", "parcels", 5)])
def test_db_build_keeps_the_optional_map_layers(
    world: dict, tmp_path: Path, param: str, layer: str, least: int
) -> None:
    """Building footprints and land parcels, given as their own inputs, reach the DB's
    optional layers of those names."""
    import sqlite3

    src = f"{Path(world['OUTPUT']) / 'vectors.gpkg'}|layername="
    res = run("dbbuild", {"ROADS": [src + "roads"], param: [src + layer],
                          "OUTPUT": str(tmp_path / f"with {layer}.gpkg")})  # fmt: skip
    con = sqlite3.connect(res["OUTPUT"])
    try:
        (n,) = con.execute(f"SELECT COUNT(*) FROM {layer}").fetchone()
    finally:
        con.close()
    assert n > least and layer_fields(res["ROAD_CENTRELINES"])[0] > 3


def test_simulate_frames_over_a_real_orthophoto(qgis_app, odd: Path) -> None:  # type: ignore[no-untyped-def]
    ortho = shared_file("orthophotos/bali_pix4d_0p35m.tif")
    lat, lon = _centre_wgs84(ortho)
    (odd / "cam.json").write_text(json.dumps(TINY_CAMERA))
    (odd / "poses.csv").write_text(
        "time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\n"
        f"0,{lat},{lon},60,0,0,0\n1,{lat + 0.00005},{lon},60,0,0,10\n"
    )
    res = run("simulateframes", {"INPUT": str(ortho), "CAMERA": str(odd / "cam.json"), "POSES": str(odd / "poses.csv"),
                                 "GROUND_ALT_M": 0.0, "EFFECTS": "blur=0.8", "OUTPUT": str(odd / "frames out")})  # fmt: skip
    folder = Path(res["OUTPUT"])
    assert len(list(folder.rglob("*.png"))) == 2 and (folder / "truth.csv").is_file()


@pytest.fixture(scope="module")
def flight(qgis_app, world: dict, tmp_path_factory) -> Path:  # type: ignore[no-untyped-def]
    d = tmp_path_factory.mktemp("flight")
    lat0, lon0 = -34.90, 138.60  # the world's centre (the CLI default)
    dlat, dlon = 1 / 111_320, 1 / (111_320 * math.cos(math.radians(lat0)))
    rows = [(lat0, lon0 - 250 * dlon), (lat0, lon0 + 250 * dlon), (lat0 + 250 * dlat, lon0 + 250 * dlon)]
    (d / "wp.csv").write_text(
        "lat_deg,lon_deg,alt_agl_m,speed_m_s\n" + "".join(f"{a},{o},300,25\n" for a, o in rows)
    )
    (d / "cam.json").write_text(json.dumps(TINY_CAMERA))
    res = run("simulateflight", {"INPUT": world["ORTHO"], "WAYPOINTS": str(d / "wp.csv"), "CAMERA": str(d / "cam.json"),
                                 "IMU_RATE_HZ": 50.0, "OUTPUT": str(d / "flight ü")})  # fmt: skip
    return Path(res["OUTPUT"])


def test_simulate_flight_then_navigate(qgis_app, flight: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    assert (flight / "imu.csv").is_file() and len(list((flight / "frames").glob("*.png"))) > 10
    res = run("navigate", {"INPUT": str(flight), "OUTPUT": str(tmp_path / "traj 'ü'.gpkg"),
                           "PLOT": str(tmp_path / "err.png")})  # fmt: skip
    n, fields = layer_fields(res["TRAJECTORY"])
    assert n > 10 and {"time_s", "sigma_h_m", "error_h_m"} <= fields
    assert layer_fields(res["TRAJECTORY_LINE"])[0] == 1 and layer_fields(res["FIXES"])[0] > 0
    assert 0 < res["RMSE_H_M"] < 20 and Path(res["PLOT"]).stat().st_size > 1000


def test_motion_between_two_real_frames(qgis_app) -> None:  # type: ignore[no-untyped-def]
    a, b = shared_file("drone_toledo/DJI_0061.JPG"), shared_file("drone_toledo/DJI_0062.JPG")
    res = run("motion", {"INPUT": str(a), "FRAME_B": str(b), "CAMERA": str(CAMERA), "ALT_AGL_M": 120.0,
                         "MAX_SIDE_PX": 800})  # fmt: skip
    assert res["OK"] is True and 5 < res["DISPLACEMENT_M"] < 60  # GPS: the frames are ~22 m apart


def test_demo_quick(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    res = run("demo", {"QUICK": True, "OUTPUT": str(tmp_path / "demo ü")})
    summary = json.loads((Path(res["OUTPUT"]) / "summary.json").read_text())
    assert summary["features"]["counts"]["intersections"] > 0


# ---- commands still to come (issues 6 and 8) -----------------------------------------------------
@pytest.mark.skipif(bool(_register_available(["register"])), reason=_register_available(["register"]) or "ok")
def test_register_frames(qgis_app, refdb: dict, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ortho = shared_file("spacenet_vegas_gray/road_mask_input.tif")
    lat, lon = _centre_wgs84(ortho)
    (tmp_path / "cam.json").write_text(json.dumps(TINY_CAMERA))
    (tmp_path / "poses.csv").write_text(
        f"time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\n0,{lat},{lon},100,0,0,0\n"
    )
    frames = run("simulateframes", {"INPUT": str(ortho), "CAMERA": str(tmp_path / "cam.json"),
                                    "POSES": str(tmp_path / "poses.csv"), "GROUND_ALT_M": 0.0,
                                    "OUTPUT": str(tmp_path / "frames")})  # fmt: skip
    frame = next(Path(frames["OUTPUT"]).rglob("*.png"))
    (tmp_path / "frames.csv").write_text(
        f"file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\n{frame},{lat + 0.0002},{lon},100,0,0,2\n"
    )
    res = run("register", {"INPUT": str(tmp_path / "frames.csv"), "DB": refdb["OUTPUT"], "CAMERA": str(tmp_path / "cam.json"),
                           "GROUND_ALT_M": 0.0, "OUTPUT": str(tmp_path / "fixes.gpkg")})  # fmt: skip
    n, fields = layer_fields(res["FIXES"])
    assert n == 1 and {"ok"} <= fields
    # the anchored-extraction mode, the ridge road and the ridge fallback reach the CLI (which
    # refuses unknown values)
    res = run("register", {"INPUT": str(tmp_path / "frames.csv"), "DB": refdb["OUTPUT"], "CAMERA": str(tmp_path / "cam.json"),
                           "GROUND_ALT_M": 0.0, "ANCHOR": 4, "RIDGE_ROAD": True, "RIDGE_FALLBACK": False,
                           "OUTPUT": str(tmp_path / "fixes_off.gpkg")})  # fmt: skip
    assert layer_fields(res["FIXES"])[0] == 1


@pytest.mark.skipif(
    bool(_register_available(["simulate", "wami"])), reason=_register_available(["simulate", "wami"]) or "ok"
)
@pytest.mark.skipif(bool(_register_available(["wami"])), reason=_register_available(["wami"]) or "ok")
def test_wami_simulate_calibrate_correct(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The quick demo's WAMI scenario through the toolbox: calibration succeeds, movers move."""
    from qgis.core import QgsVectorLayer

    sim = run("simulatewami", {"SEED": 0, "FRAMES": 5, "ALTITUDE_M": 1500.0, "GSD_M": 1.5, "MOVERS": 25,
                               "OUTPUT": str(tmp_path / "wami ü")})  # fmt: skip
    folder = Path(sim["OUTPUT"])
    assert (folder / "rig.json").is_file() and (folder / "nav.csv").is_file()
    assert len(list((folder / "frames").glob("*.png"))) == 30
    db = run(
        "dbbuild", {"VECTORS": [str(folder / "world" / "vectors.gpkg")], "OUTPUT": str(tmp_path / "ref.gpkg")}
    )
    cal = run(
        "wamicalibrate", {"INPUT": str(folder), "DB": db["OUTPUT"], "OUTPUT": str(tmp_path / "rig c.json")}
    )
    rig = json.loads(Path(cal["OUTPUT"]).read_text())
    flags = rig["wami_correction"]["calibrated"]
    assert len(flags) == 6 and any(flags.values()), flags
    assert sorted(rig["calibration_report"]["uncalibrated_cameras"]) == sorted(
        k for k, v in flags.items() if not v
    )
    layers = {}
    for name, rig_file in (("nominal", folder / "rig.json"), ("corrected", Path(cal["OUTPUT"]))):
        out = run(
            "wamicorrect",
            {"INPUT": str(folder), "RIG": str(rig_file), "OUTPUT": str(tmp_path / f"{name}.gpkg")},
        )
        n, fields = layer_fields(out["MOVERS"])
        assert n > 0 and {"time_s", "time", "track_id", "camera_id", "sigma_m", "raw_x", "raw_y"} <= fields
        _, fields = layer_fields(out["TRACKS"])
        assert "mean_speed_mps" in fields
        layers[name] = QgsVectorLayer(out["MOVERS"], name, "ogr")
    # the nominal rig leaves the movers where they were detected; the corrected one moves them
    # (the scenario's geo-coding errors are tens of metres), and calibrated cameras are trusted more
    for name, moved in (("nominal", False), ("corrected", True)):
        shifts = [f.geometry().asPoint().distance(f["raw_x"], f["raw_y"]) for f in layers[name].getFeatures()]
        assert (min(shifts) > 1.0) if moved else (max(shifts) < 1e-6), (name, shifts[:5])
    calibrated = [f["sigma_m"] for f in layers["corrected"].getFeatures() if flags[f["camera_id"]]]
    nominal = [f["sigma_m"] for f in layers["nominal"].getFeatures()]
    if calibrated:
        assert max(calibrated) < min(nominal), (calibrated[:5], nominal[:5])


# ---- progress, cancel, styled loading ----------------------------------------------------------
def test_progress_reaches_the_feedback(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsProcessingFeedback

    seen: list[float] = []
    texts: list[str] = []

    class Feedback(QgsProcessingFeedback):
        def setProgressText(self, text):  # type: ignore[no-untyped-def]
            texts.append(text)

    fb = Feedback()
    fb.progressChanged.connect(seen.append)
    ortho = shared_file("orthophotos/bali_pix4d_0p35m.tif")
    lat, lon = _centre_wgs84(ortho)
    (tmp_path / "cam.json").write_text(json.dumps(TINY_CAMERA))
    rows = "".join(f"{i},{lat + 0.00002 * i},{lon},60,0,0,0\n" for i in range(5))
    (tmp_path / "poses.csv").write_text("time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg\n" + rows)
    run("simulateframes", {"INPUT": str(ortho), "CAMERA": str(tmp_path / "cam.json"), "POSES": str(tmp_path / "poses.csv"),
                           "GROUND_ALT_M": 0.0, "OUTPUT": str(tmp_path / "frames")}, feedback=fb)  # fmt: skip
    assert max(seen) == 100 and len([v for v in seen if 0 < v < 100]) >= 3, seen
    assert any(":" in t for t in texts), texts


def test_cancel_kills_the_process_tree_and_leaves_no_output(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import QgsProcessingException, QgsProcessingFeedback

    pids: list[int] = []

    class Feedback(QgsProcessingFeedback):
        def pushDebugInfo(self, info):  # type: ignore[no-untyped-def]
            if info.startswith("tan pid "):
                pids.append(int(info.split()[-1]))

    fb = Feedback()
    fb.progressChanged.connect(lambda value: fb.cancel())  # cancel at the first progress event
    out = tmp_path / "big world"
    with pytest.raises(QgsProcessingException):
        run("simulateworld", {"SIZE_KM": 4.0, "GSD_M": 0.5, "WORKERS": 2, "OUTPUT": str(out)}, feedback=fb)
    assert pids, "the algorithm did not report the pid of tan"
    with pytest.raises(ProcessLookupError):
        os.killpg(pids[0], 0)  # no process of the group is left (workers included)
    assert not out.exists() or not any(out.iterdir()), f"partial output left: {list(out.iterdir())}"


def test_output_layers_load_with_their_styles(qgis_app, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from qgis.core import (
        QgsGraduatedSymbolRenderer,
        QgsProcessingContext,
        QgsProcessingFeedback,
        QgsProject,
        QgsVectorLayer,
    )

    mask = shared_file("spacenet_vegas_gray/sample_road_raster_mask.tif")
    context = QgsProcessingContext()
    project = QgsProject()
    context.setProject(project)
    feedback = QgsProcessingFeedback()
    res = run("extractfeatures", {"INPUT": str(mask), "OUTPUT": str(tmp_path / "f.gpkg")}, feedback, context)
    to_load = context.layersToLoadOnCompletion()
    assert res["INTERSECTIONS"] in to_load and len(to_load) == 5
    details = to_load[res["INTERSECTIONS"]]
    layer = QgsVectorLayer(res["INTERSECTIONS"], details.name, "ogr")
    details.postProcessor().postProcessLayer(layer, context, feedback)
    renderer = layer.renderer()
    assert isinstance(renderer, QgsGraduatedSymbolRenderer) and renderer.classAttribute() == "n_branches"
