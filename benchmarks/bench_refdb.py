"""Reference DB: builds from OSM, imagery and labels (counts, time, size), the Vegas
cross-source check, and query cost against DB size (10^3 .. 10^6 intersections)."""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import geopandas as gpd
import numpy as np
import shapely
from scipy.spatial import cKDTree

from tan_gis.refdb import FEATURE_LAYERS, ImageryParams, ReferenceDB, Region, build_reference_db, write_db
from tan_gis.refdb.topology import empty_layer
from tan_gis.sim.io import write_world
from tan_gis.sim.world import WorldSpec

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
B = "refdb"


def row(metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": B, "metric": metric, "value": float(value), "unit": unit, "data": data}


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _osm(tmp: Path) -> list[dict[str, object]]:
    pbf = DATA / "osm" / "Helsinki.osm.pbf"
    if not pbf.exists():
        return []
    t0 = time.perf_counter()
    r = build_reference_db(tmp / "hel.gpkg", osm=[pbf])
    dt = time.perf_counter() - t0
    data = "osm/Helsinki.osm.pbf"
    rows = [row(f"OSM build: {k}", v, "features", data) for k, v in r.counts.items()]
    rows += [
        row("OSM build: seconds", dt, "s", data),
        row("OSM build: DB size", r.path.stat().st_size / 1e6, "MB", data),
        row("OSM build: source size", pbf.stat().st_size / 1e6, "MB", data),
    ]
    return rows


def _imagery(
    tmp: Path, tif: Path, label: str, params: ImageryParams, workers: int = 1
) -> tuple[list[dict[str, object]], Path]:
    t0 = time.perf_counter()
    r = build_reference_db(tmp / f"{tif.stem}.gpkg", imagery=[tif], params=params, workers=workers)
    dt = time.perf_counter() - t0
    info = r.metadata["build_parameters"]["imagery_tiles"][tif.name]
    size = r.path.stat().st_size
    rows = [
        row("imagery build: km²/min", info["area_km2"] / (dt / 60.0), "km²/min", label),
        row(
            "imagery build: tiles",
            info["tiles"],
            "tiles",
            f"{label}, {params.tile_size_m:g} m tiles, {workers} workers",
        ),
        row("imagery build: intersections", r.counts["intersections"], "features", label),
        row("imagery build: centrelines", r.counts["road_centrelines"], "features", label),
        row(
            "imagery build: centreline length",
            float(gpd.read_file(r.path, layer="road_centrelines").length.sum()),
            "m",
            label,
        ),
        row("imagery build: DB size / source GeoTIFF", 100.0 * size / tif.stat().st_size, "%", label),
        row(
            "imagery build: DB size",
            size / 1e6,
            "MB",
            f"{label} (an empty DB is ~0.2 MB of GeoPackage tables)",
        ),
    ]
    return rows, r.path


def _vs_direct(tmp: Path) -> list[dict[str, object]]:
    """Road length of the imagery DB against ``extract_features`` on the same image (issue 6):
    the raw Vegas tile (EPSG:4326, 11-bit) and the registration benchmark's 8-bit grey RGB ortho
    of it (UTM, nodata 0), one tile and 200 m tiles (per-tile and mosaic classifier fits)."""

    from tan_gis.features.extract import extract_features
    from tan_gis.imagery.io import read_image, write_rgb8

    tif = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
    if not tif.exists():
        return []
    img = read_image(tif)
    ortho = write_rgb8(img.to_rgb8(), img.valid, img.transform, img.crs, tmp / "vegas_ortho8.tif")
    rows = []
    for src, label in ((tif, "Vegas tile (EPSG:4326, 11-bit)"), (ortho, "Vegas 8-bit grey RGB ortho (UTM)")):
        direct = extract_features(read_image(src)).layers["road_centrelines"]
        rows.append(row("imagery vs direct: direct extraction centrelines", len(direct), "features", label))
        rows.append(
            row("imagery vs direct: direct extraction length", float(direct.length.sum()), "m", label)
        )
        for ts, mode in ((1000.0, "tile"), (200.0, "tile"), (200.0, "mosaic")):
            c0, t0 = time.process_time(), time.perf_counter()
            r = build_reference_db(
                tmp / f"vd_{src.stem}_{ts:g}_{mode}.gpkg",
                imagery=[src],
                params=ImageryParams(ts, classifier=mode),
            )
            cpu, wall = time.process_time() - c0, time.perf_counter() - t0
            g = gpd.read_file(r.path, layer="road_centrelines")
            what = f"{label}, {ts:g} m tiles, {mode} classifier, 1 worker"
            rows += [
                row("imagery vs direct: DB centrelines", len(g), "features", what),
                row(
                    "imagery vs direct: DB length / direct length",
                    100 * g.length.sum() / direct.length.sum(),
                    "%",
                    what,
                ),
                row("imagery vs direct: build CPU", cpu, "s", what),
                row("imagery vs direct: build wall", wall, "s", what),
            ]
    return rows


def _cross_source(tmp: Path) -> list[dict[str, object]]:
    labels = DATA / "spacenet_vegas_gray" / "sample_roads_for_masking.geojson"
    tif = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
    if not labels.exists() or not tif.exists():
        return []
    r = build_reference_db(tmp / "vegas_both.gpkg", roads=[labels], imagery=[tif])
    inter = ReferenceDB.open(r.path).load_region().layers["intersections"]
    lab = inter[inter.source.str.startswith("roads:")]
    img = inter[inter.source.str.startswith("imagery:")]
    data = "spacenet_vegas_gray: labelled centrelines vs imagery"
    rows = [
        row("cross-source: label intersections", len(lab), "features", data),
        row("cross-source: imagery intersections", len(img), "features", data),
    ]
    if len(lab) and len(img):
        d, _ = cKDTree(shapely.get_coordinates(img.geometry.values)).query(
            shapely.get_coordinates(lab.geometry.values)
        )
        rows += [
            row(
                "cross-source: label intersections with an imagery one within 3 m",
                int((d <= 3.0).sum()),
                "features",
                data,
            ),
            row(
                "cross-source: label intersections with an imagery one within 10 m",
                int((d <= 10.0).sum()),
                "features",
                data,
            ),
            row(
                "cross-source: median distance label → nearest imagery intersection",
                float(np.median(d)),
                "m",
                data,
            ),
        ]
    return rows


def _synthetic_layers(n: int, rng: np.random.Generator) -> dict[str, gpd.GeoDataFrame]:
    side = 60.0 * np.sqrt(n)  # ~ one intersection per 60 m × 60 m, as in a city
    xy = rng.uniform(0, side, (n, 2)) + np.array([500_000.0, 6_600_000.0])
    layers = {name: empty_layer(name, "EPSG:32633") for name in FEATURE_LAYERS}
    inter = empty_layer("intersections", "EPSG:32633")
    layers["intersections"] = gpd.GeoDataFrame(
        {
            "intersection_id": np.arange(n),
            "n_branches": rng.integers(3, 6, n),
            "branch_azimuths_deg": "[0, 90, 180]",
            "branch_angles_deg": "[90, 90, 180]",
            "sigma_m": 2.0,
            "class": "road",
            "source": "synthetic",
            "epoch": "",
            "confidence": 1.0,
        },
        geometry=shapely.points(xy),
        crs=inter.crs,
    )
    return layers


def _queries(tmp: Path) -> list[dict[str, object]]:
    rng = np.random.default_rng(0)
    rows = []
    for n in (10**3, 10**4, 10**5, 10**6):
        layers = _synthetic_layers(n, rng)
        t0 = time.perf_counter()
        region = Region.from_layers(layers)
        t_index = time.perf_counter() - t0
        xy = shapely.get_coordinates(layers["intersections"].geometry.values)
        q = xy[rng.integers(0, n, 500)] + rng.normal(0, 30, (500, 2))
        t0 = time.perf_counter()
        found = 0
        for x, y in q:
            found += len(region.intersections_near(x, y, 150.0, n_branches=4))
        t_q = (time.perf_counter() - t0) / len(q)
        data = f"synthetic, {n:.0e} intersections, in memory"
        rows.append(row("query: intersections_near(150 m, n_branches=4)", 1e6 * t_q, "µs/query", data))
        rows.append(row("query: answers per query", found / len(q), "features", data))
        rows.append(row("query: index build (cKDTree + STRtrees)", t_index, "s", data))
        if n <= 10**5:  # a real GeoPackage: write, open, load a 500 m region through the R-tree
            path = write_db(tmp / f"syn_{n}.gpkg", layers, {"schema_version": 1, "crs": "EPSG:32633"})
            db = ReferenceDB.open(path)
            t0 = time.perf_counter()
            for x, y in q[:20]:
                db.load_region(center=(x, y), radius_m=500.0)
            t_load = (time.perf_counter() - t0) / 20
            rows.append(
                row(
                    "query: load_region(500 m) from the GeoPackage",
                    1e3 * t_load,
                    "ms",
                    f"synthetic GPKG, {n:.0e} intersections",
                )
            )
    return rows


def run() -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rows += _osm(tmp)
        vegas = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
        if vegas.exists():
            rows += _imagery(tmp, vegas, "spacenet_vegas_gray/road_mask_input.tif", ImageryParams())[0]
        for tif in sorted((DATA / "orthophotos").glob("*.tif")):
            rows += _imagery(
                tmp, tif, f"orthophotos/{tif.name}", ImageryParams(tile_size_m=60.0, overlap_m=30.0)
            )[0]
        world = write_world(WorldSpec(size_m=1000.0, gsd_m=1.0, seed=0), tmp / "world", n_movers=0)
        rows += _imagery(
            tmp,
            world["ortho_epoch1"],
            "simulated world 1 km, 1 m, seed 0",
            ImageryParams(tile_size_m=400.0),
            workers=2,
        )[0]
        rows.append(
            row(
                "imagery build: peak RSS of the building process",
                _peak_rss_mb(),
                "MB",
                "all builds above, largest tile 1300 × 1300 px (Vegas)",
            )
        )
        rows += _cross_source(tmp)
        rows += _vs_direct(tmp)
        rows += _queries(tmp)
    return rows


if __name__ == "__main__":
    for r in run():
        print(r)
