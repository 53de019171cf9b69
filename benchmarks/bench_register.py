"""Registration: frames rendered over orthophotos, registered to vector and imagery DBs, against
ORB and SIFT + RANSAC homography baselines on the same frames (success, errors, false fixes, time).

World (procedural, seed 7): 1024 × 768 frames, f = 1000 px, 300 m above ground (0.3 m GSD),
random position and heading, roll = pitch = 0 (known to the prior); priors off by 20–200 m
horizontally and ±5° in yaw, with σ_h = max(offset / 2, 20 m) and σ_yaw = 5° (so the truth lies at
about 2σ). The vector DB holds the world's roads, water, forest and building footprints (as an OSM
extract would); the same DB without its buildings is run too. Real orthophotos: the SpaceNet Vegas tile (640 × 480 frames at 0.3 m, priors 10–40 m;
DBs: its labelled centrelines, and one built from the tile by ``build_reference_db``) and the Bali
Pix4D orthophoto (320 × 240 frames at 0.35 m, priors 10–30 m; a DB built from it), each as is
and with the strong change ``STRONG``. The Colorado (57 × 35 m) and Duluth (106 × 106 m)
orthophotos are smaller than a frame plus its search window and are not used. A fix is *false*
when it is reported ok and more than 5 m off.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import geopandas as gpd
import numpy as np
import rasterio
import shapely
from affine import Affine
from rasterio.windows import from_bounds

from tan_gis.camera import PinholeCamera
from tan_gis.camera.ground import footprint
from tan_gis.frames import Pose
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.imagery import ArraySource, GeoImage, open_raster, read_image
from tan_gis.imagery.io import write_rgb8
from tan_gis.matching import register_frame
from tan_gis.refdb import ImageryParams, ReferenceDB, build_reference_db
from tan_gis.refdb.build import layers_from_vectors
from tan_gis.refdb.io import read_vectors_gpkg
from tan_gis.refdb.query import Region
from tan_gis.refdb.schema import BUILDINGS, PARCELS
from tan_gis.sim.effects import apply_effects
from tan_gis.sim.io import write_world
from tan_gis.sim.render import render_frame
from tan_gis.sim.world import WorldSpec

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
N_FRAMES = int(os.environ.get("TAN_BENCH_REGISTER_FRAMES", "15"))
STRONG = "season=dry,gamma=1.5,contrast=0.7,shadows=0.5,blur=1.0,noise=3"
#: The anchored-extraction mode of the "anchored" rows (``register_frame(anchor=...)``): the
#: frame classified with the imagery-DB tile's stored classifier (docs/registration.md).
ANCHOR = os.environ.get("TAN_BENCH_ANCHOR", "fallback")


def row(bench: str, metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": bench, "metric": metric, "value": float(value), "unit": unit, "data": data}


@dataclass
class Case:
    truth_xy: tuple[float, float]
    truth: Pose
    prior: Pose
    sigma_h: float
    frame: np.ndarray  # (rows, cols, 3) uint8
    valid: np.ndarray


def _cases(
    source: Any, cam: PinholeCamera, crs: Any, box: tuple[float, float, float, float], rng: np.random.Generator,
    *, alt: float, offsets: tuple[float, float], effects: str | None, n: int, min_valid: float = 0.98,
) -> list[Case]:  # fmt: skip
    out: list[Case] = []
    for _ in range(50 * n):
        if len(out) == n:
            break
        x, y = rng.uniform(box[0], box[2]), rng.uniform(box[1], box[3])
        lat, lon = from_projected(x, y, crs)
        yaw = float(rng.uniform(0, 360))
        truth = Pose(float(lat), float(lon), alt, 0.0, 0.0, yaw)
        fr = render_frame(source, cam, truth, height_m=0.0)
        if fr.valid.mean() < min_valid:
            continue
        img = apply_effects(fr.image, effects, seed=len(out)) if effects else fr.image
        off, ang = rng.uniform(*offsets), rng.uniform(0, 2 * np.pi)
        plat, plon = from_projected(x + off * np.cos(ang), y + off * np.sin(ang), crs)
        prior = Pose(float(plat), float(plon), alt, 0.0, 0.0, yaw + float(rng.uniform(-5, 5)))
        out.append(Case((x, y), truth, prior, max(off / 2.0, 20.0), img, fr.valid))
    return out


def _ours(
    cases: list[Case],
    cam: PinholeCamera,
    region_of: Any,
    crs: Any,
    split: list[tuple[float, float, float, float]] | None = None,
    anchor: str = "off",
    ridge_road: bool = False,
) -> tuple[list[float | None], list[float]]:
    """Register every case; ``split`` collects (features, association) seconds per frame, wall
    then CPU. ``anchor`` is ``register_frame``'s: ``"off"`` (the frame's own classifier, the
    rows before anchored extraction) or an anchored mode against an imagery DB."""
    errs: list[float | None] = []
    times: list[float] = []
    for c in cases:
        img = GeoImage(c.frame.astype(np.float32) / 255.0, c.valid, Affine.identity(), None, 1.0, "frame")
        region = region_of(c)
        t = time.perf_counter()
        res = register_frame(
            img, cam, c.prior, region, sigma_h_m=c.sigma_h, sigma_yaw_deg=5.0, height_m=0.0, anchor=anchor,
            ridge_road=ridge_road,
        )  # fmt: skip
        times.append(time.perf_counter() - t)
        tm = res.details.get("timing", {})
        if split is not None and tm:
            split.append(
                (
                    tm["features_ms"] / 1000.0,
                    tm["association_ms"] / 1000.0,
                    tm["features_cpu_ms"] / 1000.0,
                    tm["association_cpu_ms"] / 1000.0,
                )
            )
        if res:
            ex, ey = to_projected(res.lat_deg, res.lon_deg, crs)
            errs.append(float(np.hypot(ex - c.truth_xy[0], ey - c.truth_xy[1])))
        else:
            errs.append(None)
    return errs, times


def _orb(
    cases: list[Case], cam: PinholeCamera, ortho_path: Path, crs: Any, kind: str = "orb", *, gsd: float = 0.3
) -> tuple[list[float | None], list[float]]:
    """What a user would pick instead: ORB (4000) or SIFT + RANSAC homography of the frame against
    the reference orthophoto cropped to the prior's footprint grown by 3σ, resampled to the
    frame's GSD ``gsd`` (metres)."""
    det = cv2.ORB_create(4000) if kind == "orb" else cv2.SIFT_create(4000)
    norm = cv2.NORM_HAMMING if kind == "orb" else cv2.NORM_L2
    errs: list[float | None] = []
    times: list[float] = []
    with rasterio.open(ortho_path) as src:
        for c in cases:
            t = time.perf_counter()
            poly = footprint(cam, c.prior, height_m=0.0, crs=crs).buffer(3 * c.sigma_h)
            x0, y0, x1, y1 = poly.bounds
            w, h = int((x1 - x0) / gsd), int((y1 - y0) / gsd)
            ref = src.read(
                [1, 2, 3],
                window=from_bounds(x0, y0, x1, y1, src.transform),
                out_shape=(3, h, w),
                boundless=True,
            )
            ref_g = cv2.cvtColor(np.ascontiguousarray(ref.transpose(1, 2, 0)), cv2.COLOR_RGB2GRAY)
            fr_g = cv2.cvtColor(c.frame, cv2.COLOR_RGB2GRAY)
            k1, d1 = det.detectAndCompute(fr_g, None)
            k2, d2 = det.detectAndCompute(ref_g, None)
            est = None
            if d1 is not None and d2 is not None and len(k1) >= 8 and len(k2) >= 8:
                pairs = cv2.BFMatcher(norm).knnMatch(d1, d2, k=2)
                good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < 0.8 * p[1].distance]
                if len(good) >= 8:
                    a = np.float32([k1[m.queryIdx].pt for m in good])
                    b = np.float32([k2[m.trainIdx].pt for m in good])
                    H, inl = cv2.findHomography(a, b, cv2.RANSAC, 5.0)
                    if H is not None and int(inl.sum()) >= 15:
                        p = H @ np.array([cam.cx, cam.cy, 1.0])
                        col, rr = p[0] / p[2], p[1] / p[2]
                        est = (x0 + (col + 0.5) * gsd, y1 - (rr + 0.5) * gsd)
            times.append(time.perf_counter() - t)
            errs.append(
                None if est is None else float(np.hypot(est[0] - c.truth_xy[0], est[1] - c.truth_xy[1]))
            )
    return errs, times


#: A frame's DB lines pin both axes when, in their weakest direction, they add up to this many
#: 2 m samples of line across it (120 m): the smallest eigenvalue of the sum of the line
#: normals' outer products (:func:`_line_constraint`). Chosen from the strong-change frames of
#: world seeds 7, 11, 5 and 9 (docs/registration.md, eleventh round): below it none was fixed.
MIN_CONSTRAINT_SAMPLES = 60.0


def _line_constraint(region: Region, cam: PinholeCamera, pose: Pose, crs: Any) -> float:
    """How well the DB's road centrelines and shorelines inside the frame's true footprint pin a
    planar fit in its weakest direction: the smallest eigenvalue of ``sum(n nᵀ)`` over the lines'
    unit normals ``n`` every 2 m (in samples; a straight road alone gives 0). A diagnostic of the
    benchmark (it uses the truth), telling frames the DB cannot fix from frames it could."""
    fp = footprint(cam, pose, height_m=0.0, crs=crs)
    geoms = [g for name in ("road_centrelines", "shorelines") for g in region.layers[name].geometry]
    info = np.zeros((2, 2))
    for part in shapely.get_parts(shapely.intersection(np.asarray(geoms, dtype=object), fp)):
        if part.is_empty or part.geom_type != "LineString" or part.length < 4.0:
            continue
        pts = shapely.get_coordinates(part.interpolate(np.arange(0.0, part.length, 2.0)))
        t = np.gradient(pts, axis=0)
        t /= np.linalg.norm(t, axis=1, keepdims=True) + 1e-12
        n = np.column_stack([-t[:, 1], t[:, 0]])
        info += n.T @ n
    return float(np.linalg.eigvalsh(info)[0])


def _report(
    rows: list[dict[str, object]],
    bench: str,
    name: str,
    errs: list[float | None],
    times: list[float],
    data: str,
) -> None:
    ok = [e for e in errs if e is not None]
    good = [e for e in ok if e <= 5.0]
    rows.append(row(bench, f"{name}: success", 100.0 * len(good) / len(errs), "%", data))
    rows.append(
        row(bench, f"{name}: median error", float(np.median(good)) if good else float("nan"), "m", data)
    )
    rows.append(
        row(
            bench,
            f"{name}: 95th pct error",
            float(np.percentile(good, 95)) if good else float("nan"),
            "m",
            data,
        )
    )
    rows.append(row(bench, f"{name}: false fixes (> 5 m)", len(ok) - len(good), f"of {len(errs)}", data))
    rows.append(
        row(
            bench,
            f"{name}: time per frame",
            1000.0 * float(np.median(times)),
            "ms",
            data + "; median, 1 process",
        )
    )


def _world(rows: list[dict[str, object]], tmp: Path) -> None:
    spec = WorldSpec(size_m=1600.0, gsd_m=0.5, seed=7)
    files = write_world(spec, tmp / "world", n_movers=0)
    vec = read_vectors_gpkg(files["vectors_epoch1"])
    crs = vec["roads"].crs
    # the world's vectors as a map gives them: roads, water, forest, building footprints and land
    # parcels; the same DB without its buildings measures the building tie-break, without its
    # parcels the outline resolver (RegistrationParams)
    vec_layers = layers_from_vectors(crs=crs, source="world vectors", **vec)
    vec_region = Region.from_layers(vec_layers)
    no_buildings = Region.from_layers({k: v for k, v in vec_layers.items() if k != BUILDINGS})
    no_parcels = Region.from_layers({k: v for k, v in vec_layers.items() if k != PARCELS})
    t = time.perf_counter()
    img_db = build_reference_db(
        tmp / "img.gpkg",
        imagery=[files["ortho_epoch1"]],
        epoch="1",
        params=ImageryParams(tile_size_m=800.0),
        workers=2,
    )
    rows.append(
        row(
            "registration, world",
            "imagery DB build",
            time.perf_counter() - t,
            "s",
            "1.6 km world ortho, 0.5 m, 2 workers",
        )
    )
    idb = ReferenceDB.open(img_db.path)
    cam = PinholeCamera(1024, 768, 1000.0, 1000.0, 511.5, 383.5, name="uav")
    c0 = 800.0 - 300.0
    minx, miny, maxx, maxy = vec_region.area.bounds
    cxm, cym = (minx + maxx) / 2, (miny + maxy) / 2
    box = (cxm - c0 + 200, cym - c0 + 200, cxm + c0 - 200, cym + c0 - 200)
    data = f"procedural 1.6 km world (seed 7, 0.5 m); {N_FRAMES} frames 1024 × 768 at 0.3 m; priors 20–200 m, ±5°"
    from tan_gis.matching.io import load_search_region

    def vec_of(c: Case) -> Region:
        return vec_region

    def vec_nob_of(c: Case) -> Region:
        return no_buildings

    def vec_nop_of(c: Case) -> Region:
        return no_parcels

    def img_of(c: Case) -> Region:
        return load_search_region(idb, cam, c.prior, sigma_h_m=c.sigma_h, height_m=0.0)

    for epoch, effects, label in (
        (1, None, "same epoch"),
        (2, None, "epoch 2 (other season)"),
        (2, STRONG, "epoch 2 + strong change"),
    ):
        with open_raster(files[f"ortho_epoch{epoch}"]) as src:
            cases = _cases(
                src,
                cam,
                crs,
                box,
                np.random.default_rng(epoch * 10 + (effects is not None)),
                alt=300.0,
                offsets=(20.0, 200.0),
                effects=effects,
                n=N_FRAMES,
            )
        bench = f"registration, world, {label}"
        for name, region_of, anchor in (
            ("ours, vector DB", vec_of, "off"),
            ("ours, vector DB without its buildings", vec_nob_of, "off"),
            ("ours, vector DB without its parcels", vec_nop_of, "off"),
            ("ours, imagery DB (epoch 1)", img_of, "off"),
            (f"ours, imagery DB (epoch 1), anchored ({ANCHOR})", img_of, ANCHOR),
        ):
            split: list[tuple[float, float, float, float]] = []
            errs, times = _ours(cases, cam, region_of, crs, split, anchor)
            _report(rows, bench, name, errs, times, data)
            if name == "ours, vector DB":
                # where the frame can be fixed at all: the DB lines in view pin both axes
                pinned = [
                    _line_constraint(vec_region, cam, c.truth, crs) >= MIN_CONSTRAINT_SAMPLES for c in cases
                ]
                sub = [e for e, k in zip(errs, pinned, strict=True) if k]
                rows.append(
                    row(
                        bench,
                        f"{name}: success where its lines pin both axes",
                        100.0 * sum(e is not None and e <= 5.0 for e in sub) / max(len(sub), 1),
                        "%",
                        data + f"; the {len(sub)} of {len(cases)} frames whose DB roads and shorelines "
                        f"in view give >= {MIN_CONSTRAINT_SAMPLES:.0f} samples (2 m) across their "
                        "weakest direction (a diagnostic from the true pose)",
                    )
                )
            if split:
                f_s, a_s, f_c, a_c = np.median(np.asarray(split), axis=0)
                d = data + "; median, 1 process"
                rows.append(
                    row(bench, f"{name}: time per frame, rectification + extraction", 1000 * f_s, "ms", d)
                )
                rows.append(
                    row(bench, f"{name}: time per frame, association + refinement", 1000 * a_s, "ms", d)
                )
                # CPU time: the machine is shared, and wall time counts other processes' turns
                d = data + "; median CPU time (time.process_time), 1 process"
                rows.append(
                    row(bench, f"{name}: CPU per frame, rectification + extraction", 1000 * f_c, "ms", d)
                )
                rows.append(
                    row(bench, f"{name}: CPU per frame, association + refinement", 1000 * a_c, "ms", d)
                )
        _report(
            rows,
            bench,
            "ORB + homography vs epoch-1 ortho",
            *_orb(cases, cam, files["ortho_epoch1"], crs),
            data,
        )
        _report(
            rows,
            bench,
            "SIFT + homography vs epoch-1 ortho",
            *_orb(cases, cam, files["ortho_epoch1"], crs, "sift"),
            data,
        )


def _real(
    rows: list[dict[str, object]],
    tmp: Path,
    *,
    name: str,
    src: ArraySource,
    ortho: Path,
    vec_region: Region | None,
    cam: PinholeCamera,
    alt: float,
    box: tuple[float, float, float, float],
    offsets: tuple[float, float],
    seed: int,
    data: str,
    min_valid: float = 0.98,
    ridge_rows: bool = False,
) -> None:
    """One real orthophoto: frames rendered over it (as is, and with the strong change), our
    registration against an imagery DB built from the same orthophoto (and the labelled-vector DB
    where there is one), and the ORB / SIFT baselines against the same orthophoto."""
    crs = src.crs
    t = time.perf_counter()
    built = build_reference_db(tmp / f"{name}_img.gpkg", imagery=[ortho], epoch="1", crs=crs)
    rows.append(row(f"registration, {name}", "imagery DB build", time.perf_counter() - t, "s", data))
    rows.append(
        row(
            f"registration, {name}",
            "imagery DB road centrelines",
            built.counts.get("road_centrelines", 0),
            "lines",
            data,
        )
    )
    img_region = ReferenceDB.open(built.path).load_region()
    gsd = alt * 1.0 / cam.fx
    for effects, label in ((None, "same imagery"), (STRONG, "strong change")):
        cases = _cases(
            src, cam, crs, box, np.random.default_rng(seed), alt=alt, offsets=offsets,
            effects=effects, n=N_FRAMES, min_valid=min_valid,
        )  # fmt: skip
        bench = f"registration, {name}, {label}"
        d = data + f"; {len(cases)} frames"
        dbs: list[tuple[str, Region, str, bool]] = [
            ("ours, imagery DB (same ortho)", img_region, "off", False),
            (f"ours, imagery DB (same ortho), anchored ({ANCHOR})", img_region, ANCHOR, False),
        ]
        if vec_region is not None:
            dbs.insert(0, ("ours, labelled-vector DB", vec_region, "off", False))
        if ridge_rows:  # grey frames: the opt-in ridge road of the extraction (register_frame)
            if vec_region is not None:
                dbs.append(("ours, labelled-vector DB, ridge road (opt-in)", vec_region, "off", True))
            dbs.append(
                (
                    f"ours, imagery DB (same ortho), anchored ({ANCHOR}), ridge road (opt-in)",
                    img_region,
                    ANCHOR,
                    True,
                )
            )
        for db_name, region, anchor, ridge in dbs:
            split: list[tuple[float, float, float, float]] = []
            _report(
                rows, bench, db_name, *_ours(cases, cam, lambda c, r=region: r, crs, split, anchor, ridge), d
            )  # fmt: skip
            if split:
                a_c = float(np.median(np.asarray(split)[:, 3]))
                rows.append(
                    row(
                        bench,
                        f"{db_name}: CPU per frame, association + refinement",
                        1000 * a_c,
                        "ms",
                        d + "; median CPU time (time.process_time), 1 process",
                    )
                )
        for kind in ("orb", "sift"):
            _report(
                rows, bench, f"{kind.upper()} + homography vs the ortho",
                *_orb(cases, cam, ortho, crs, kind, gsd=gsd), d,
            )  # fmt: skip


def _vegas(rows: list[dict[str, object]], tmp: Path) -> None:
    tif = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
    if not tif.exists():
        return
    img = read_image(tif)
    crs = img.crs
    rgb = img.to_rgb8()
    src = ArraySource(rgb, img.transform, crs, valid=img.valid)
    ortho = write_rgb8(rgb, img.valid, img.transform, crs, tmp / "vegas.tif")
    truth = gpd.read_file(DATA / "spacenet_vegas_gray" / "sample_roads_for_masking.geojson").to_crs(crs)
    region = Region.from_layers(
        layers_from_vectors(crs=crs, source="SpaceNet labels", roads=truth[["geometry"]])
    )
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5, name="uav_small")
    b = img.bounds_box().bounds
    box = (b[0] + 110, b[1] + 100, b[2] - 110, b[3] - 100)
    data = (
        "SpaceNet Vegas tile (real, 0.3 m, grey); DBs: its 9 labelled centrelines, and one built from "
        "the tile itself; 640 × 480 frames at 0.3 m; priors 10–40 m, ±5°"
    )
    _real(
        rows, tmp, name="Vegas", src=src, ortho=ortho, vec_region=region, cam=cam, alt=150.0,
        box=box, offsets=(10.0, 40.0), seed=3, data=data, ridge_rows=True,
    )  # fmt: skip


def _bali(rows: list[dict[str, object]], tmp: Path) -> None:
    tif = DATA / "orthophotos" / "bali_pix4d_0p35m.tif"
    if not tif.exists():
        return
    with rasterio.open(tif) as s:
        rgba = s.read()
        transform, crs = s.transform, s.crs
    valid = rgba[3] > 0
    src = ArraySource(rgba[:3], transform, crs, valid=valid)
    ortho = write_rgb8(rgba[:3], valid, transform, crs, tmp / "bali.tif")
    cam = PinholeCamera(320, 240, 500.0, 500.0, 159.5, 119.5, name="uav_tiny")
    b = rasterio.transform.array_bounds(rgba.shape[1], rgba.shape[2], transform)
    west, south, east, north = b[0], b[1], b[2], b[3]
    box = (west + 60, south + 60, east - 60, north - 60)
    data = (
        "Bali Pix4D orthophoto (real, 686 × 758 px at 0.35 m, one road through rice fields); DB built "
        "from the same ortho; 320 × 240 frames at 0.35 m; priors 10–30 m, ±5°"
    )
    _real(
        rows, tmp, name="Bali", src=src, ortho=ortho, vec_region=None, cam=cam, alt=175.0,
        box=box, offsets=(10.0, 30.0), seed=4, data=data, min_valid=0.95,
    )  # fmt: skip


#: The parts to run (``TAN_BENCH_REGISTER_PARTS``, comma-separated, default all): a part's rows
#: can be re-measured alone and merged (``benchmarks/run.py --merge``).
PARTS = tuple(os.environ.get("TAN_BENCH_REGISTER_PARTS", "vegas,bali,world").split(","))


def run() -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    parts = {"vegas": _vegas, "bali": _bali, "world": _world}
    unknown = sorted(set(PARTS) - set(parts))
    if unknown:
        raise SystemExit(
            f"TAN_BENCH_REGISTER_PARTS: unknown part(s) {unknown}; expected some of {sorted(parts)}"
        )
    with tempfile.TemporaryDirectory() as tmp:
        for name, part in parts.items():
            if name in PARTS:
                part(rows, Path(tmp))
    return rows
