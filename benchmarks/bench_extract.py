"""Feature extraction: road metrics on real and simulated imagery vs an Otsu baseline; timing."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import geopandas as gpd
import numpy as np
from affine import Affine
from shapely.geometry import LineString

from tan_gis.features.extract import extract_features
from tan_gis.features.roads import road_graph_from_mask
from tan_gis.imagery import GeoImage, read_image
from tan_gis.imagery.classify import CLASSES
from tan_gis.metrics import score_roads
from tan_gis.metrics.roads import RoadScores
from tan_gis.sim.io import write_world
from tan_gis.sim.world import WorldSpec

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def row(bench: str, metric: str, value: float, unit: str, data: str) -> dict[str, object]:
    return {"benchmark": bench, "metric": metric, "value": float(value), "unit": unit, "data": data}


def otsu_baseline(img: GeoImage) -> gpd.GeoDataFrame:
    """What a user would try first: Otsu threshold (dark side), skeleton, graph, spur pruning."""
    grey = (img.grey * 255).astype(np.uint8)
    t, _ = cv2.threshold(grey[img.valid].reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    sg = road_graph_from_mask((grey < t) & img.valid, img.gsd_m)
    lines = [
        LineString(np.column_stack(img.pixel_to_xy(d["path"][:, 0], d["path"][:, 1])))
        for _, _, d in sg.graph.edges(data=True)
        if len(d["path"]) > 1
    ]
    return gpd.GeoDataFrame(geometry=lines, crs=img.crs)


def _scores(
    rows: list[dict[str, object]], bench: str, img: GeoImage, truth: gpd.GeoDataFrame, label: str
) -> None:
    t = time.process_time()  # CPU time: one core's work, robust to other jobs on the machine
    fs = extract_features(img)
    dt = time.process_time() - t
    for name, pred in (
        ("unsupervised chain", fs.layers["road_centrelines"]),
        ("Otsu + skeleton baseline", otsu_baseline(img)),
    ):
        s = score_roads(pred, truth.to_crs(img.crs), buffer_m=2.0)
        for metric in ("completeness", "correctness", "quality", "apls"):
            rows.append(row(bench, f"{name}: {metric} @ 2 m", getattr(s, metric), "", label))
    rows.append(
        row(
            bench,
            "unsupervised chain: time",
            dt,
            "s",
            f"{label}; {img.shape[1]} × {img.shape[0]} px, 1 core, CPU time",
        )
    )


def _hysteresis_ablation(rows: list[dict[str, object]], img: GeoImage, truth: gpd.GeoDataFrame) -> None:
    """The road mask's skeleton lines with and without the linear support's hysteresis (same
    classification, context and other parameters), to show what the hysteresis adds."""
    import dataclasses

    from tan_gis import settings
    from tan_gis.features.extract import road_mask
    from tan_gis.imagery.classify import classify_unsupervised
    from tan_gis.imagery.morphology import RoadMaskParams, content_context

    work = img.resampled(settings.extract_work_gsd_m)
    cls = classify_unsupervised(work)
    ctx = content_context({name: cls.fraction(k) for k, name in enumerate(CLASSES)})
    p = RoadMaskParams.for_context(ctx)
    for label, params in (("with", p), ("without", dataclasses.replace(p, support_grow_slack=0.0))):
        mask, _ = road_mask(work, cls, ctx, params=params)
        sg = road_graph_from_mask(mask, work.gsd_m)
        lines = [
            LineString(np.column_stack(work.pixel_to_xy(d["path"][:, 0], d["path"][:, 1])))
            for _, _, d in sg.graph.edges(data=True)
            if len(d["path"]) > 1
        ]
        s = score_roads(gpd.GeoDataFrame(geometry=lines, crs=work.crs), truth.to_crs(work.crs), buffer_m=2.0)
        rows.append(
            row(
                "roads, SpaceNet Vegas",
                f"road mask skeleton, {label} support hysteresis: quality @ 2 m",
                s.quality,
                "",
                f"real 11-bit grey tile, 0.3 m; {ctx.kind} context, slack {params.support_grow_slack}",
            )
        )


def _seed_spread(rows: list[dict[str, object]], img: GeoImage, truth: gpd.GeoDataFrame) -> None:
    """Quality of the unsupervised chain over FCM seeds 0–4 (the default is seed 0): how much
    of the Vegas figure is the clustering's initialisation."""
    q = [
        score_roads(
            extract_features(img, seed=s).layers["road_centrelines"], truth.to_crs(img.crs), buffer_m=2.0
        ).quality
        for s in range(5)
    ]
    data = "real 11-bit grey tile, 0.3 m; FCM seeds 0–4 (default 0)"
    for name, value in (("min", min(q)), ("median", float(np.median(q))), ("max", max(q))):
        rows.append(
            row(
                "roads, SpaceNet Vegas",
                f"unsupervised chain over 5 seeds: {name} quality @ 2 m",
                value,
                "",
                data,
            )
        )


def _road_cue_seeds(rows: list[dict[str, object]], img: GeoImage, truth: gpd.GeoDataFrame) -> None:
    """The chain with the grey road cue (``classify_unsupervised(road_cue=True)``, off by
    default) over FCM seeds 0–4: seed 0's completeness, correctness and quality, and the
    spread of quality over the seeds, beside the default's rows above."""
    from tan_gis import settings
    from tan_gis.imagery.classify import classify_unsupervised

    work = img.resampled(settings.extract_work_gsd_m)
    t = truth.to_crs(img.crs)
    scores = [
        score_roads(
            extract_features(work, classification=classify_unsupervised(work, seed=s, road_cue=True)).layers[
                "road_centrelines"
            ],
            t,
            buffer_m=2.0,
        )
        for s in range(5)
    ]
    data = "real 11-bit grey tile, 0.3 m; grey road cue on (classify_unsupervised(road_cue=True))"
    _vegas_seed_rows(rows, "road cue", data, scores)


def _vegas_seed_rows(rows: list[dict[str, object]], label: str, data: str, scores: list[RoadScores]) -> None:
    """Rows of a Vegas variant over FCM seeds 0–4: seed 0's completeness, correctness, quality
    and APLS at 2 m, and the min / median / max quality over the seeds."""
    for metric in ("completeness", "correctness", "quality", "apls"):
        rows.append(
            row(
                "roads, SpaceNet Vegas",
                f"unsupervised chain with {label}, seed 0: {metric} @ 2 m",
                getattr(scores[0], metric),
                "",
                data,
            )
        )
    q = [s.quality for s in scores]
    for name, value in (("min", min(q)), ("median", float(np.median(q))), ("max", max(q))):
        rows.append(
            row(
                "roads, SpaceNet Vegas",
                f"unsupervised chain with {label} over 5 seeds: {name} quality @ 2 m",
                value,
                "",
                f"{data}; FCM seeds 0–4",
            )
        )


def _ridge_road_seeds(rows: list[dict[str, object]], img: GeoImage, truth: gpd.GeoDataFrame) -> None:
    """The chain with the width-tested ridge road added to the tone cluster's road
    (``extract_features(ridge_road=True)``, off by default) over FCM seeds 0–4: seed 0's
    completeness, correctness, quality and APLS, the spread of quality over the seeds (the
    default's are the seed-spread rows above) and the chain's CPU time at seed 0."""
    t = truth.to_crs(img.crs)
    scores, cpu = [], 0.0
    for s in range(5):
        c0 = time.process_time()
        fs = extract_features(img, seed=s, ridge_road=True)
        if s == 0:
            cpu = time.process_time() - c0
        scores.append(score_roads(fs.layers["road_centrelines"], t, buffer_m=2.0))
    data = "real 11-bit grey tile, 0.3 m; ridge road on (extract_features(ridge_road=True))"
    _vegas_seed_rows(rows, "ridge road", data, scores)
    rows.append(
        row(
            "roads, SpaceNet Vegas",
            "unsupervised chain with ridge road: time",
            cpu,
            "s",
            f"{data}; seed 0, {img.shape[1]} × {img.shape[0]} px, 1 core, CPU time",
        )
    )


def _discrimination(rows: list[dict[str, object]], img: GeoImage, truth: gpd.GeoDataFrame) -> None:
    """Frequency-based discrimination of ambiguous road components
    (``extract_features(discriminate=...)``, urban scenes only) on and off, over FCM seeds
    0–4, without and with the grey road cue (same classifications), and its CPU time on a
    1024 × 768 crop of the tile."""
    from tan_gis import settings
    from tan_gis.imagery.classify import classify_unsupervised
    from tan_gis.imagery.discriminate import discriminate_road_components

    work = img.resampled(settings.extract_work_gsd_m)
    t = truth.to_crs(img.crs)
    for cue in (False, True):
        q: dict[bool, list[float]] = {False: [], True: []}
        for s in range(5):
            cls = classify_unsupervised(work, seed=s, road_cue=cue)
            for on in (False, True):
                fs = extract_features(work, classification=cls, discriminate=on)
                sc = score_roads(fs.layers["road_centrelines"], t, buffer_m=2.0)
                q[on].append(sc.quality)
                if s == 0:
                    for metric in ("completeness", "correctness", "quality"):
                        rows.append(
                            row(
                                "roads, SpaceNet Vegas",
                                f"discrimination {'on' if on else 'off'}, road cue {'on' if cue else 'off'}, "
                                f"seed 0: {metric} @ 2 m",
                                getattr(sc, metric),
                                "",
                                "real 11-bit grey tile, 0.3 m (urban context)",
                            )
                        )
        for on in (False, True):
            for name, fn in (("min", np.min), ("median", np.median), ("max", np.max)):
                rows.append(
                    row(
                        "roads, SpaceNet Vegas",
                        f"discrimination {'on' if on else 'off'}, road cue {'on' if cue else 'off'}, "
                        f"over 5 seeds: {name} quality @ 2 m",
                        float(fn(q[on])),
                        "",
                        "real 11-bit grey tile, 0.3 m; FCM seeds 0–4",
                    )
                )
    crop = GeoImage(
        work.data[:768, :1024], work.valid[:768, :1024], work.transform, work.crs, work.gsd_m, "c"
    )
    fs = extract_features(crop, seed=1)
    runs = []
    for _ in range(10):
        c = time.process_time()
        discriminate_road_components(fs.image, fs.classification, fs.road_mask)
        runs.append(time.process_time() - c)
    rows.append(
        row(
            "extraction time",
            "1024 × 768 image, discrimination of road components",
            1000 * min(runs),
            "ms",
            "Vegas crop, 0.3 m, grey, 1 core, CPU time, best of 10 (target 10 ms)",
        )
    )


#: The Bali road's centreline digitised by eye on the orthophoto (EPSG:32750), the file the
#: tests use too.
BALI_ROAD = Path(__file__).resolve().parents[1] / "tests" / "data" / "bali_road_by_eye.geojson"


def _bali(rows: list[dict[str, object]]) -> None:
    """The Bali orthophoto (no labelled truth): the road-labelled fraction of the valid pixels
    (flooded rice fields were taken for road), the scene context, and the extracted centrelines
    against the road digitised by eye, at a 3 m buffer (the road is about 4 m wide and the
    digitising good to a metre or so)."""

    path = DATA / "orthophotos" / "bali_pix4d_0p35m.tif"
    if not path.exists():
        return
    img = read_image(path)
    fs = extract_features(img)
    truth = gpd.read_file(BALI_ROAD).to_crs(img.crs)
    s = score_roads(fs.layers["road_centrelines"], truth, buffer_m=3.0)
    data = f"real RGBA orthophoto, 0.35 m, road digitised by eye; {fs.info['context']} context"
    fractions = fs.info["fractions"]
    assert isinstance(fractions, dict)
    rows.append(row("roads, Bali", "road-labelled fraction of the valid pixels", fractions["road"], "", data))
    for metric in ("completeness", "correctness", "quality"):
        rows.append(row("roads, Bali", f"unsupervised chain: {metric} @ 3 m", getattr(s, metric), "", data))


def _deepglobe(rows: list[dict[str, object]]) -> None:
    """Leave-one-out on the three DeepGlobe pairs: supervised (trained on the other two) vs
    unsupervised vs baseline, truth = the skeleton of the labelled mask (plain images, 0.5 m)."""
    from pyproj import CRS

    from tan_gis.features.extract import road_mask
    from tan_gis.imagery.io import read_mask, read_plain_image
    from tan_gis.imagery.supervised import SupervisedRoadClassifier

    ids = (104, 113, 343)
    if not all((DATA / "deepglobe_roads" / f"{k}_sat.jpg").exists() for k in ids):
        return
    local = CRS.from_epsg(32633)  # any metric CRS: the pairs are not georeferenced
    imgs = [read_plain_image(DATA / "deepglobe_roads" / f"{k}_sat.jpg", gsd_m=0.5) for k in ids]
    imgs = [GeoImage(i.data, i.valid, i.transform, local, i.gsd_m, i.name) for i in imgs]
    masks = [
        read_mask(DATA / "deepglobe_roads" / f"{k}_mask.png", i.shape) for k, i in zip(ids, imgs, strict=True)
    ]

    def lines(mask: np.ndarray, img: GeoImage) -> gpd.GeoDataFrame:
        sg = road_graph_from_mask(mask, img.gsd_m)
        geoms = [
            LineString(np.column_stack(img.pixel_to_xy(d["path"][:, 0], d["path"][:, 1])))
            for _, _, d in sg.graph.edges(data=True)
            if len(d["path"]) > 1
        ]
        return gpd.GeoDataFrame(geometry=geoms, crs=local)

    from sklearn.metrics import roc_auc_score

    q: dict[str, list[float]] = {"supervised": [], "unsupervised": [], "Otsu baseline": []}
    auc: list[float] = []
    for t in range(3):
        clf = SupervisedRoadClassifier().fit(
            [imgs[i] for i in range(3) if i != t], [masks[i] for i in range(3) if i != t]
        )
        truth = lines(masks[t], imgs[t])
        sup = clf.classify(imgs[t])
        pick = np.random.default_rng(0).choice(masks[t].size, 100_000, replace=False)
        auc.append(roc_auc_score(masks[t].reshape(-1)[pick], sup.memberships[..., 0].reshape(-1)[pick]))
        sup_mask, _ = road_mask(imgs[t], sup)
        unsup = extract_features(imgs[t]).layers["road_centrelines"]
        for name, pred in (
            ("supervised", lines(sup_mask, imgs[t])),
            ("unsupervised", unsup),
            ("Otsu baseline", otsu_baseline(imgs[t])),
        ):
            q[name].append(score_roads(pred, truth).quality if len(pred) else 0.0)
    for k, value in zip(ids, auc, strict=True):
        rows.append(
            row(
                "roads, DeepGlobe",
                f"supervised, image {k}: per-pixel ROC AUC of the road probability",
                value,
                "",
                "trained on the other two pairs; 100 000 random pixels",
            )
        )
    for name, vals in q.items():
        rows.append(
            row(
                "roads, DeepGlobe",
                f"{name}: mean quality @ 2 m",
                float(np.mean(vals)),
                "",
                "3 RGB pairs, 0.5 m, leave-one-out (supervised trained on the other two)",
            )
        )


def _run() -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    _deepglobe(rows)
    _bali(rows)
    vegas = DATA / "spacenet_vegas_gray" / "road_mask_input.tif"
    if vegas.exists():
        img = read_image(vegas)
        truth = gpd.read_file(DATA / "spacenet_vegas_gray" / "sample_roads_for_masking.geojson")
        _scores(
            rows, "roads, SpaceNet Vegas", img, truth, "real 11-bit grey tile, 0.3 m, 9 labelled centrelines"
        )
        _hysteresis_ablation(rows, img, truth)
        _seed_spread(rows, img, truth)
        _road_cue_seeds(rows, img, truth)
        _ridge_road_seeds(rows, img, truth)
        _discrimination(rows, img, truth)
        vegas_img: GeoImage | None = img
    else:
        vegas_img = None
    with tempfile.TemporaryDirectory() as tmp:
        files = write_world(WorldSpec(size_m=1200.0, gsd_m=1.0, seed=11), tmp, n_movers=0)
        for epoch in (1, 2):
            img = read_image(files[f"ortho_epoch{epoch}"])
            truth = gpd.read_file(files[f"vectors_epoch{epoch}"], layer="roads")
            _scores(
                rows,
                f"roads, world epoch {epoch}",
                img,
                truth,
                f"procedural 1.2 km world, seed 11, 1 m, epoch {epoch}",
            )
        ortho = read_image(files["ortho_epoch1"])
    crop = GeoImage(
        ortho.data[:768, :1024], ortho.valid[:768, :1024], ortho.transform, ortho.crs, ortho.gsd_m, "crop"
    )
    _timing(rows, crop, "1024 × 768 image", "world ortho crop, 1 m")
    _timing_fresh(rows, crop, "1024 × 768 image", "world ortho crop, 1 m")
    frame = _registration_frame()
    _timing(rows, frame, "0.3 m registration frame", _REG_FRAME_DATA)
    _timing_fresh(rows, frame, "0.3 m registration frame", _REG_FRAME_DATA)
    if vegas_img is not None:  # the issue's second size: the whole 1300 × 1300 tile
        tile_data = "SpaceNet Vegas tile (real, 11-bit grey, 0.3 m)"
        _timing(rows, vegas_img, "1300 × 1300 tile", tile_data)
        _timing_fresh(rows, vegas_img, "1300 × 1300 tile", tile_data)
    return rows


_REG_FRAME_DATA = (
    "a registration benchmark's kind of frame: 1024 × 768 camera frame (f = 1000 px, 300 m up, "
    "yaw 313°) over the seed-7 procedural world's street grid, rectified to 0.3 m (about half of "
    "the rectified raster outside the footprint)"
)


def _registration_frame() -> GeoImage:
    """A frame of the kind ``bench_register.py`` registers: rendered from a seeded world at 0.5 m
    and rectified onto the ground at the camera's 0.3 m GSD (the chain's working GSD)."""
    from tan_gis.camera import PinholeCamera
    from tan_gis.frames import Pose
    from tan_gis.frames.crs import from_projected
    from tan_gis.imagery import open_raster
    from tan_gis.imagery.onboard import rectify_frame
    from tan_gis.sim.render import render_frame

    cam = PinholeCamera(1024, 768, 1000.0, 1000.0, 511.5, 383.5, name="uav")
    with tempfile.TemporaryDirectory() as tmp:
        files = write_world(WorldSpec(size_m=1600.0, gsd_m=0.5, seed=7), tmp, n_movers=0)
        with open_raster(files["ortho_epoch1"]) as src:
            cx, cy = src.transform * (src.width / 2, src.height / 2)
            # where bench_register.py's frame 5 (seed 7, epoch 1) was taken: a street grid
            lat, lon = from_projected(cx - 207.3, cy - 149.9, src.crs)
            pose = Pose(float(lat), float(lon), 300.0, 0.0, 0.0, 313.2)
            fr = render_frame(src, cam, pose, height_m=0.0)
            crs = src.crs
    img = GeoImage(fr.image.astype(np.float32) / 255.0, fr.valid, Affine.identity(), None, 1.0, "frame")
    return rectify_frame(img, cam, pose, height_m=0.0, crs=crs)


def _timing(rows: list[dict[str, object]], img: GeoImage, what: str, data: str) -> None:
    """Rows of the chain's CPU time on ``img``: whole chain best of 5, wall clock, the first
    frame of its size (the per-size caches empty) and each stage's best."""
    # the first frame of a size fills the linear support's per-size caches (rotated in-image
    # weights, their box sums and source pixels, tan_gis.imagery.morphology) and the
    # structuring elements' decompositions; later frames of that size reuse them
    from tan_gis.imagery import morphology

    for cache in (
        morphology._rotated_ones,
        morphology._rotated_ones_sums,
        morphology._rotated_ones_box,
        morphology._rotated_sources,
        morphology._plan,
        morphology._kernel_plan,
        morphology._points_kernel,
    ):
        cache.cache_clear()
    c = time.process_time()
    fs = extract_features(img)
    cold = time.process_time() - c
    runs = []
    for _ in range(5):
        t, c = time.perf_counter(), time.process_time()
        fs = extract_features(img)
        runs.append((time.process_time() - c, time.perf_counter() - t, fs.info["cpu_s"]))
    cpu = min(r[0] for r in runs)
    wall = min(r[1] for r in runs)
    where = f"{data}; {fs.image.shape[1]} × {fs.image.shape[0]} px, {fs.context.kind} context"
    base = f"{where}, 1 core (OpenCV and BLAS single-threaded), best of 5"
    target = " (target 150 ms)" if what.startswith("1024") else ""
    rows.append(row("extraction time", f"{what}, whole chain", 1000 * cpu, "ms", f"{base}, CPU time{target}"))
    rows.append(row("extraction time", f"{what}, whole chain, wall clock", 1000 * wall, "ms", base))
    rows.append(
        row(
            "extraction time",
            f"{what}, whole chain, first frame of its size",
            1000 * cold,
            "ms",
            f"{where}, 1 core, one run, CPU time (the per-size caches empty)",
        )
    )
    stages = runs[0][2]
    assert isinstance(stages, dict)
    for stage in stages:
        if stage != "total":
            # each stage's best CPU time over the runs (one core's work, robust to other jobs)
            best = min(float(r[2][stage]) for r in runs)  # type: ignore[index]
            rows.append(
                row(
                    "extraction time",
                    f"{what}, stage: {stage}",
                    1000 * best,
                    "ms",
                    f"{base}, CPU time of the stage",
                )
            )


# The chain timed in a new interpreter, as ``tan extract`` or ``tan register`` runs it: the
# benchmark's own process has run the quality rows before (Vegas, DeepGlobe, two worlds), and
# the same code takes ~10 % more CPU there (2026-12-15: 162 against 140–148 ms on the crop).
_FRESH = """
import json, pickle, sys, time
import cv2
from threadpoolctl import threadpool_limits
from tan_gis.features.extract import extract_features
cv2.setNumThreads(1)
with open(sys.argv[1], "rb") as f:
    img = pickle.load(f)  # the benchmark's own temporary file
with threadpool_limits(limits=1):
    extract_features(img)
    runs = []
    for _ in range(5):
        c = time.process_time()
        extract_features(img)
        runs.append(time.process_time() - c)
print(json.dumps({"cpu_s": min(runs)}))
"""


def _timing_fresh(rows: list[dict[str, object]], img: GeoImage, what: str, data: str) -> None:
    """The whole chain's CPU time on ``img`` in a new Python process (warm, best of 5)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "image.pkl"
        with path.open("wb") as f:
            pickle.dump(img, f)
        out = subprocess.run(
            [sys.executable, "-c", _FRESH, str(path)], capture_output=True, text=True, check=True, timeout=600
        )
    cpu = json.loads(out.stdout.strip().splitlines()[-1])["cpu_s"]
    target = " (target 150 ms)" if what.startswith("1024") else ""
    rows.append(
        row(
            "extraction time",
            f"{what}, whole chain, fresh process",
            1000 * cpu,
            "ms",
            f"{data}; a new Python process, as the CLI runs it; 1 core (OpenCV and BLAS "
            f"single-threaded), warm, best of 5, CPU time{target}",
        )
    )


def run() -> list[dict[str, object]]:
    """All rows, with OpenCV and BLAS on one thread so that the times are one core's, as the
    target asks."""
    from threadpoolctl import threadpool_limits  # scikit-learn's dependency

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with threadpool_limits(limits=1):
            return _run()
    finally:
        cv2.setNumThreads(threads)
