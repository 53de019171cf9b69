"""``build_reference_db``: every source into one reference DB file (the file side of the builders).

Vectors (OSM, GEODATA files, the simulated world) are read whole: they are small next to
imagery. Imagery is read tile by tile (windowed reads, a geographic raster warped on the fly
to UTM through a ``WarpedVRT``), each tile processed by :func:`_tile_job` — a pure function
of its arguments, so it runs in a process pool today and on Dask later — and cached in a work
folder beside the output, keyed by the source checksum and the parameters: an interrupted
build resumes where it stopped. Peak memory is one tile per worker (see
``docs/reference-db.md`` for the measured figure). The DB is written atomically.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import logging
import shutil
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from pyproj import CRS

from tan_gis import __version__
from tan_gis._atomic import atomic_path
from tan_gis._errors import CRSError, RasterError, ValidationError
from tan_gis.frames.crs import as_crs, transformer, utm_crs_for_bounds
from tan_gis.imagery.model import MODEL_FORMAT
from tan_gis.progress import ProgressCallback, report
from tan_gis.refdb.build import (
    SIMPLIFY_M,
    Layers,
    Tile,
    as_ridge,
    combine,
    layers_from_vectors,
    merge_tiles,
    ridge_as_layers,
    simplify_layers,
    tile_grid,
    tile_layers,
)
from tan_gis.refdb.io import (
    _write_gpkg,
    file_checksum,
    read_layers_file,
    read_models_file,
    read_osm_sources,
    read_vector_file,
    read_vectors_gpkg,
    write_db,
)
from tan_gis.refdb.schema import (
    AZIMUTH_REFERENCE,
    CLASSIFIER_MODEL_COLUMNS,
    FEATURE_LAYERS,
    OPTIONAL_LAYERS,
    RIDGE_LAYERS,
    SCHEMA_VERSION,
)

__all__ = ["BuildResult", "ImageryParams", "build_reference_db"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ImageryParams:
    """Parameters of the imagery builder (part of the tile cache key).

    Attributes
    ----------
    tile_size_m : float
        Core size of a tile, metres.
    overlap_m : float
        Margin read around each core, metres: more than the road graph's context (gap joins up
        to 30 m, spur pruning 12 m), so features in the core are extracted as in a whole image.
    seam_tol_m : float
        Line pieces meeting on a seam within this distance are joined, metres.
    seed : int
        Seed of the unsupervised classifier.
    classifier : {"tile", "mosaic"}
        ``"tile"`` (default): the unsupervised classifier is fitted on each tile (the chain as
        on a lone image); ``"mosaic"``: fitted once, on the whole mosaic (or, when it is larger
        than :data:`FIT_MAX_PX` at the extraction's working resolution, on its central window
        of that size), and applied to every tile, so all tiles name the same grey levels road.
        Neither wins everywhere, so the default keeps the per-tile fit: on the SpaceNet Vegas
        tile cut into 200 m tiles the per-tile fits kept 414 m of the 838 m of road the whole
        image gives, the mosaic fit 619 m; on the simulated 1 km world (seed 0, 400 m tiles)
        the per-tile fits keep 9.1 km within 5 m of the 10.8 km of true road, the mosaic fit
        6.7 km (as little as one whole-image extraction, 6.0 km); on the 1.6 km world (seed 7,
        800 m tiles) both keep 15.9 km of 15.8 km.
    ridge_layers : bool
        Extract every tile a second time with the road from its tone alone and store the
        result as the optional layers ``ridge_intersections`` and ``ridge_centrelines``
        (:data:`~tan_gis.refdb.schema.RIDGE_LAYERS`), what a frame's dark-ridge fallback is
        matched against (default; SpaceNet Vegas frames against a DB of the tile: 0 → 15 of 15
        fixes). The second extraction costs about a tenth of the build (Vegas 0.95 → 1.05 s,
        world seed 7 7.7 → 7.9 s), the two layers their features and indexes.
    """

    tile_size_m: float = 1000.0
    overlap_m: float = 60.0
    seam_tol_m: float = 3.0
    seed: int = 0
    classifier: str = "tile"
    ridge_layers: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.tile_size_m) and self.tile_size_m > 0):
            raise ValidationError(
                f"ImageryParams.tile_size_m (--tile-size-m) must be a finite length > 0 metres, got {self.tile_size_m}"
            )
        if not (np.isfinite(self.overlap_m) and self.overlap_m >= 0):
            raise ValidationError(
                f"ImageryParams.overlap_m (--overlap-m) must be a finite length >= 0 metres, got {self.overlap_m}"
            )
        if self.classifier not in ("mosaic", "tile"):
            raise ValidationError(
                f"ImageryParams.classifier: expected 'mosaic' or 'tile', got {self.classifier!r}"
            )


@dataclass(frozen=True)
class BuildResult:
    """What a build wrote: the path, counts per layer, metadata and per-stage seconds."""

    path: Path
    counts: dict[str, int]
    metadata: dict[str, Any]
    seconds: dict[str, float] = field(default_factory=dict)


# ----------------------------------------------------------------------------- raster helpers
def _open_imagery(path: str | Path) -> Any:
    """``rasterio.open``, with an unreadable file reported by name."""
    import rasterio
    from rasterio.errors import RasterioIOError

    try:
        return rasterio.open(path)
    except RasterioIOError as e:
        raise RasterError(f"imagery {path}: not a readable raster ({e})") from e


@contextmanager
def _metric_grid(path: str) -> Iterator[Any]:
    """The raster opened as a metric grid: itself, or a WarpedVRT of it in UTM (square
    pixels); both are closed on exit. A read that fails on corrupt or truncated data inside
    the block is reported by the file's name."""
    from rasterio.errors import RasterioIOError

    ds, grid = _open_metric_grid(path)
    try:
        yield grid
    except RasterioIOError as e:
        raise RasterError(f"imagery {path}: corrupt or truncated data ({e})") from e
    finally:
        if grid is not ds:
            grid.close()
        ds.close()


def _open_metric_grid(path: str) -> tuple[Any, Any]:
    """(dataset, grid): the raster, and itself or a WarpedVRT of it in UTM (square pixels)."""
    import rasterio
    from rasterio.enums import Resampling
    from rasterio.vrt import WarpedVRT
    from rasterio.warp import calculate_default_transform

    ds = _open_imagery(path)
    if ds.crs is None or ds.transform.is_identity:
        ds.close()
        raise RasterError(f"imagery {path}: no CRS or geotransform; expected a georeferenced mosaic")
    if not ds.crs.is_geographic and ds.transform.b == 0 and ds.transform.d == 0:
        return ds, ds
    dst = utm_crs_for_bounds(*rasterio.warp.transform_bounds(ds.crs, "EPSG:4326", *ds.bounds))
    t, _, _ = calculate_default_transform(ds.crs, dst.to_wkt(), ds.width, ds.height, *ds.bounds)
    res = float(np.sqrt(abs(t.a * t.e)))
    t, w, h = calculate_default_transform(
        ds.crs, dst.to_wkt(), ds.width, ds.height, *ds.bounds, resolution=res
    )
    # float32, as read_image reprojects: an integer VRT would round the bilinear samples
    vrt = WarpedVRT(
        ds,
        crs=dst.to_wkt(),
        transform=t,
        width=w,
        height=h,
        resampling=Resampling.bilinear,
        dtype="float32",
        # the warp footprint as an alpha band (the dataset mask): without it a source with
        # no nodata value reads as valid zeros outside its footprint
        add_alpha=True,
    )
    return ds, vrt


def _valid_mask(grid: Any, **read_kw: Any) -> np.ndarray:
    """Valid pixels of a (window of a) grid: its alpha band where it has one (the float32
    WarpedVRT's ``dataset_mask`` reports every pixel valid, footprint or not), else the
    dataset mask. ``read_kw`` are ``window`` / ``out_shape`` as for ``read``."""
    alpha = [i + 1 for i, c in enumerate(grid.colorinterp) if c.name == "alpha"]
    if alpha:
        return np.asarray(grid.read(alpha[0], **read_kw) > 0)
    return np.asarray(grid.dataset_mask(**read_kw) > 0)


def _colour_bands(grid: Any) -> list[int]:
    colour = [i + 1 for i, c in enumerate(grid.colorinterp) if c.name != "alpha"]
    return colour[:3] if len(colour) >= 3 else colour[:1]


#: Mosaics of at most this many pixels get their stretch from every valid pixel at full
#: resolution, exactly as :func:`tan_gis.imagery.io.read_image` stretches an image (the chain is
#: sensitive to it: on the SpaceNet Vegas tile a 1-in-255 change of the upper percentile, from
#: a 1024-pixel overview, took the road centrelines from 33 to 2). Larger mosaics are read
#: decimated to this many pixels.
STRETCH_FULL_PX = 16_000_000


def _stretch(grid: Any, bands: list[int]) -> tuple[float, float]:
    """2nd and 98th percentiles of all colour bands together over the valid pixels (float32,
    as :func:`tan_gis.imagery.raster.percentile_stretch`): one stretch for the whole mosaic,
    so tiles look alike and a one-tile mosaic is stretched as ``read_image`` stretches it.
    Full resolution up to :data:`STRETCH_FULL_PX` pixels, a decimated read beyond."""
    scale = min(1.0, float(np.sqrt(STRETCH_FULL_PX / max(grid.width * grid.height, 1))))
    shape = (max(int(grid.height * scale), 1), max(int(grid.width * scale), 1))
    data = grid.read(bands, out_shape=(len(bands), *shape), masked=True)
    valid = _valid_mask(grid, out_shape=shape) & ~np.ma.getmaskarray(data).any(axis=0)
    vals = np.ma.filled(data, 0).astype(np.float32)[:, valid]
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        raise RasterError(f"imagery {grid.name}: every pixel is nodata")
    lo, hi = np.percentile(vals, [2, 98])
    return float(lo), float(hi)


#: The mosaic classifier (:attr:`ImageryParams.classifier`) is fitted on at most this many
#: pixels at the extraction's working resolution (a central window of larger mosaics).
FIT_MAX_PX = 4_000_000


@dataclass(frozen=True)
class MosaicClassifier:
    """Unsupervised classifier fitted once on a mosaic, applied tile by tile.

    Attributes
    ----------
    fcm : FuzzyCMeans
        The fitted clustering (:class:`tan_gis.imagery.classify.FuzzyCMeans`).
    classes : (n_clusters,) ndarray of int
        The class of each cluster (:func:`tan_gis.imagery.classify.label_clusters`).
    names : tuple of str
        The pixel features it was fitted on (grey or colour).
    """

    fcm: Any
    classes: np.ndarray
    names: tuple[str, ...]


def _work_image(image: Any) -> Any:
    """``image`` as ``extract_features`` works on it without a classification: area-averaged
    to the working resolution, and a grey image stored as equal RGB bands made one band (the
    same rules as :func:`tan_gis.features.extract.extract_features`)."""
    from tan_gis import settings
    from tan_gis.imagery.raster import GeoImage

    image = image.resampled(settings.extract_work_gsd_m)
    d = image.data
    if (
        d.shape[2] == 3
        and np.abs(d[..., 0] - d[..., 1]).max() < 1e-3
        and np.abs(d[..., 0] - d[..., 2]).max() < 1e-3
    ):
        image = GeoImage(d[..., :1], image.valid, image.transform, image.crs, image.gsd_m, image.name)
    return image


def _fit_classifier(image: Any, seed: int, n_clusters: int = 8, retries: int = 2) -> MosaicClassifier:
    """Fit the classifier of :func:`tan_gis.imagery.classify.classify_unsupervised` (Fuzzy
    C-Means on the pixel features, more clusters while none is named road) on a work image."""
    from tan_gis.imagery.classify import ROAD, FuzzyCMeans, label_clusters, pixel_features

    feats, names = pixel_features(image)
    X = feats.reshape(-1, feats.shape[2])
    for attempt in range(retries + 1):
        k = int(round(n_clusters * (1.0 + 0.5 * attempt)))
        fcm = FuzzyCMeans(n_clusters=k, seed=seed).fit(X, valid=image.valid.reshape(-1))
        classes = label_clusters(fcm.centres, names)
        if ROAD in classes:
            break
    return MosaicClassifier(fcm, np.asarray(classes), tuple(names))


def _feature_names(image: Any) -> tuple[str, ...]:
    """Names of the pixel features of a work image (grey or colour set)."""
    from tan_gis.imagery.classify import FEATURES_GREY, FEATURES_RGB

    return tuple(FEATURES_GREY if image.data.shape[2] == 1 else FEATURES_RGB)


def _apply_classifier(model: MosaicClassifier, image: Any) -> Any:
    """:class:`~tan_gis.imagery.classify.Classification` of a work image by a fitted model
    (memberships summed per class, labels their argmax, −1 where invalid)."""
    from tan_gis.imagery.classify import CLASSES, Classification, pixel_features

    feats, names = pixel_features(image)
    if tuple(names) != model.names:
        raise ValidationError(f"mosaic classifier fitted on {model.names}, tile has features {names}")
    rows, cols = image.shape
    to_class = np.zeros((len(model.classes), len(CLASSES)), dtype=np.float32)
    to_class[np.arange(len(model.classes)), model.classes] = 1.0
    M = model.fcm.memberships(feats.reshape(-1, feats.shape[2]), groups=to_class)  # (N, 6)
    valid = image.valid.reshape(-1)
    M[~valid] = 0.0
    labels = np.where(valid, np.argmax(M, axis=1), -1).astype(np.int8)
    return Classification(
        np.ascontiguousarray(M.reshape(rows, cols, len(CLASSES)), dtype=np.float32),
        labels.reshape(rows, cols),
        model.classes,
    )


def _read_grid_window(
    grid: Any, win: Any, stretch: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, Any, CRS]:
    """(data, valid, transform, crs) of a window of a metric grid: its colour bands stretched
    to [0, 1] by ``stretch`` = (lo, hi), ``(rows, cols, bands)`` float32, its valid pixels
    ``(rows, cols)``, the window's affine transform and the grid's CRS."""
    lo, hi = stretch
    raw = grid.read(_colour_bands(grid), window=win, masked=True)
    valid = _valid_mask(grid, window=win) & ~np.ma.getmaskarray(raw).any(axis=0)
    data = np.clip((np.ma.filled(raw.astype("float32"), 0.0) - lo) / max(hi - lo, 1e-9), 0.0, 1.0)
    crs = CRS.from_wkt(grid.crs.to_wkt())
    return np.moveaxis(data.astype(np.float32), 0, -1), valid, grid.window_transform(win), crs


def _mosaic_classifier(
    path: str, stretch: tuple[float, float], params: ImageryParams
) -> MosaicClassifier | None:
    """Fit the mosaic classifier on the whole mosaic, or its central window of
    :data:`FIT_MAX_PX` pixels at the working resolution (None when that window holds fewer
    than 64 valid pixels: the tiles then fit their own)."""
    from rasterio.windows import Window

    from tan_gis import settings
    from tan_gis.imagery.raster import GeoImage

    with _metric_grid(path) as grid:
        gsd = float(np.sqrt(abs(grid.transform.a * grid.transform.e)))
        side = int(np.sqrt(FIT_MAX_PX) * max(settings.extract_work_gsd_m / gsd, 1.0))
        w, h = min(grid.width, side), min(grid.height, side)
        win = Window((grid.width - w) // 2, (grid.height - h) // 2, w, h)
        data, valid, transform, crs = _read_grid_window(grid, win, stretch)
    if valid.sum() < 64:
        log.info("imagery %s: the central window has no data to fit on; per-tile classifiers", path)
        return None
    return _fit_classifier(_work_image(GeoImage(data, valid, transform, crs, gsd, name=path)), params.seed)


def _tile_job(
    args: tuple[str, Tile, tuple[float, float], ImageryParams, str, str, str, MosaicClassifier | None],
) -> str:
    """Extract one tile and cache its core's layers, its dark-ridge road layers
    (:data:`~tan_gis.refdb.schema.RIDGE_LAYERS`: the same chain on the road the tone alone
    gives, :func:`~tan_gis.imagery.ridge_mask.ridge_road_classification`) and the classifier it
    was extracted with (a one-row :data:`~tan_gis.refdb.schema.CLASSIFIER_MODELS` table, core
    in the grid's CRS); returns the cache file (pure but for its own read and cache write, so
    it can run in any worker)."""
    from rasterio.windows import Window

    from tan_gis.features.extract import extract_features
    from tan_gis.imagery.classify import fit_classifier
    from tan_gis.imagery.model import ClassifierModel, work_image
    from tan_gis.imagery.raster import GeoImage
    from tan_gis.imagery.ridge_mask import ridge_road_classification

    path, tile, (lo, hi), params, source, epoch, cache, model = args
    with _metric_grid(path) as grid:
        win = Window(tile.col0, tile.row0, tile.width, tile.height)
        data, valid, transform, crs = _read_grid_window(grid, win, (lo, hi))
    from tan_gis.refdb.topology import empty_layer

    fitted: ClassifierModel | None = None
    if valid.sum() < 64 or min(valid.shape) < 16:
        layers = {
            n: empty_layer(n, crs) for n in (*FEATURE_LAYERS, *(RIDGE_LAYERS if params.ridge_layers else ()))
        }
    else:
        gsd = float(np.sqrt(abs(transform.a * transform.e)))
        image = GeoImage(data, valid, transform, crs, gsd, name=f"{path} tile {tile.index}")
        work = work_image(image)
        if model is None or _feature_names(work) != model.names:
            # no mosaic model, or a tile whose bands differ in kind from the fit window's
            # (grey-as-RGB there, colour here): the tile's own fit — the classification
            # extract_features would compute itself on the same work image, bit for bit
            cls, fitted = fit_classifier(work, seed=params.seed)
        else:
            cls = _apply_classifier(model, work)
            fitted = ClassifierModel.from_fcm(model.fcm, model.classes, model.names)
        fs = extract_features(work, classification=cls, source=source, epoch=epoch, seed=params.seed)
        fitted = fitted.with_context(fs.context)
        layers = tile_layers(fs.layers, tile)
        if params.ridge_layers:
            # the roads of the tone alone, as register_frame's dark-ridge fallback extracts a frame
            ridge = extract_features(
                work,
                classification=ridge_road_classification(work),
                source=source,
                epoch=epoch,
                seed=params.seed,
            )
            layers.update(as_ridge(tile_layers(ridge.layers, tile)))
    models = None
    if fitted is not None:
        models = pd.DataFrame(
            {
                "tile": [f"{tile.index[0]},{tile.index[1]}"],
                "source": [source],
                "epoch": [epoch],
                "core_wkt": [shapely.box(*tile.core).wkt],
                "model": [json.dumps(fitted.to_json())],
            }
        )
    target = Path(cache)
    with atomic_path(target) as tmp:
        _write_gpkg(tmp, layers, None, models)
    return str(target)


def _imagery_layers(
    path: Path,
    *,
    params: ImageryParams,
    epoch: str,
    workers: int,
    work_dir: Path,
    checksum: str,
    crs: CRS,
    progress: ProgressCallback | None,
) -> tuple[Layers, dict[str, Any], pd.DataFrame]:
    with _metric_grid(str(path)) as grid:
        grid_crs = CRS.from_wkt(grid.crs.to_wkt())
        tiles = tile_grid(
            grid.width,
            grid.height,
            grid.transform,
            tile_size_m=params.tile_size_m,
            overlap_m=params.overlap_m,
        )
        stretch = _stretch(grid, _colour_bands(grid))
        area_km2 = grid.width * grid.height * abs(grid.transform.a * grid.transform.e) / 1e6
    source = f"imagery:{path.name}"
    work_dir.mkdir(parents=True, exist_ok=True)
    pending: list[tuple[Tile, Path]] = []
    cached = 0
    caches = [
        work_dir / f"tile_{t.index[0]}_{t.index[1]}_{_tile_key(t, checksum, params, epoch)}.gpkg"
        for t in tiles
    ]
    for t, cache in zip(tiles, caches, strict=True):
        if cache.exists():
            cached += 1
        else:
            pending.append((t, cache))
    model = (
        _mosaic_classifier(str(path), stretch, params) if pending and params.classifier == "mosaic" else None
    )
    jobs = [(str(path), t, stretch, params, source, epoch, str(c), model) for t, c in pending]
    done = cached
    report(progress, "imagery", done / len(tiles), f"{path.name}: {len(tiles)} tiles ({cached} cached)")
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            for fut in as_completed([pool.submit(_tile_job, j) for j in jobs]):
                fut.result()
                done += 1
                report(progress, "imagery", done / len(tiles), f"{path.name}: tile {done}/{len(tiles)}")
    else:
        for j in jobs:
            _tile_job(j)
            done += 1
            report(progress, "imagery", done / len(tiles), f"{path.name}: tile {done}/{len(tiles)}")
    per_tile = [read_layers_file(c) for c in caches]
    cores = [t.core for t in tiles]
    merged = merge_tiles(per_tile, cores, grid_crs, tol_m=params.seam_tol_m)
    ridge_tiles = [ridge_as_layers(d, grid_crs) for d in per_tile]
    if params.ridge_layers and all(r is not None for r in ridge_tiles):  # (the cache key says they are there)
        merged.update(as_ridge(merge_tiles(ridge_tiles, cores, grid_crs, tol_m=params.seam_tol_m)))  # type: ignore[arg-type]
    merged = {n: g.to_crs(crs) for n, g in merged.items()}
    info = {"tiles": len(tiles), "tiles_cached": cached, "area_km2": area_km2, "crs": grid_crs.name}
    models = pd.concat([read_models_file(c) for c in caches], ignore_index=True)
    if len(models) and not grid_crs.equals(crs):  # the cores into the DB's CRS
        to_db = transformer(grid_crs, crs)
        cores = shapely.segmentize(shapely.from_wkt(models["core_wkt"].to_numpy()), 10.0)
        models["core_wkt"] = shapely.to_wkt(
            shapely.transform(cores, lambda c: np.column_stack(to_db.transform(c[:, 0], c[:, 1])))
        )
    return merged, info, models[list(CLASSIFIER_MODEL_COLUMNS)]


def _tile_key(t: Tile, checksum: str, params: ImageryParams, epoch: str) -> str:
    """Cache key of a tile: the source checksum, the window, the parameters and the versions."""
    parts = [
        checksum,
        t.col0,
        t.row0,
        t.width,
        t.height,
        t.core,
        params.__dict__,
        epoch,
        SCHEMA_VERSION,
        __version__,
        ("classifier_models", MODEL_FORMAT),  # caches from before the models were stored miss them
        ("ridge_layers", 1),  # and those from before the ridge layers, these
    ]
    return hashlib.sha256(json.dumps(parts).encode()).hexdigest()[:24]


# ------------------------------------------------------------------------------------ build
#: Widest span of longitude (degrees) whose DB gets the UTM zone of its centre by default: ±6°
#: from a zone's central meridian the scale error reaches ~0.5 % at the equator.
MAX_AUTO_UTM_SPAN_DEG = 12.0


def _wgs84_bounds(
    paths: Sequence[Path], frames: Sequence[gpd.GeoDataFrame]
) -> tuple[float, float, float, float]:
    from rasterio.warp import transform_bounds

    boxes = []
    for p in paths:
        with _open_imagery(p) as ds:
            if ds.crs is None:
                raise RasterError(f"imagery {p}: no CRS; expected a georeferenced mosaic")
            boxes.append(transform_bounds(ds.crs, "EPSG:4326", *ds.bounds))
    for g in frames:
        if len(g):
            boxes.append(tuple(g.to_crs(4326).total_bounds))
    if not boxes:
        raise ValidationError("tan db build: no input features (all sources empty)")
    b = np.asarray(boxes, dtype=float)
    return float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())


def build_reference_db(
    output: str | Path,
    *,
    imagery: Sequence[str | Path] = (),
    osm: Sequence[str | Path] = (),
    vectors: Sequence[str | Path] = (),
    roads: Sequence[str | Path] = (),
    water: Sequence[str | Path] = (),
    forest: Sequence[str | Path] = (),
    buildings: Sequence[str | Path] = (),
    parcels: Sequence[str | Path] = (),
    field_map: Mapping[str, str] | None = None,
    crs: Any = None,
    epoch: str = "",
    params: ImageryParams | None = None,
    workers: int = 1,
    work_dir: str | Path | None = None,
    keep_work: bool = False,
    progress: ProgressCallback | None = None,
) -> BuildResult:
    """Build one reference DB from any mix of sources, atomically.

    Parameters
    ----------
    output : path
        The GeoPackage to write (replaced atomically if it exists).
    imagery : paths
        Georeferenced mosaics (GeoTIFF, any CRS), built tile by tile.
    osm : paths
        ``.osm.pbf`` / ``.osm`` extracts (roads by :data:`tan_gis.features.io.OSM_ROAD_CLASSES`,
        water, forest, coastline, buildings).
    vectors : paths
        GeoPackages with layers ``roads``, ``water``, ``forest``, ``buildings``, ``parcels`` (any
        present).
    roads, water, forest, buildings, parcels : paths
        Single OGR-readable files of one kind each. Building footprints (from any source)
        become the optional ``buildings`` layer, which the registration uses to break grid
        ambiguities (:mod:`tan_gis.matching.edges`); land parcels (field polygons of a parcel
        register or cadastre) the optional ``parcels`` layer, whose outlines place a frame
        along a road or river that alone cannot (the outline resolver of
        :mod:`tan_gis.matching.register`).
    field_map : mapping, optional
        Column names of the single files (``{"road_class": "type"}``), see
        :func:`tan_gis.refdb.io.read_vector_file`.
    crs : CRS-like, optional
        The DB's projected CRS; default the UTM zone of the centre of all inputs.
    epoch : str
        ``epoch`` of every feature (e.g. the survey year).
    params : ImageryParams, optional
        Imagery tiling; default :class:`ImageryParams()`.
    workers : int
        Processes for imagery tiles (1: in this process).
    work_dir : path, optional
        Tile cache; default ``.<output name>.work`` beside the output. Removed after a
        successful build unless ``keep_work``.
    progress : callable, optional
        Receives :class:`~tan_gis.progress.ProgressEvent` (stages ``read``, ``imagery``,
        ``write``).

    Returns
    -------
    BuildResult
    """
    import time

    t0 = time.perf_counter()
    output = Path(output)
    params = params or ImageryParams()
    if workers < 1:
        raise ValidationError(f"workers must be >= 1, got {workers}")
    if crs is not None:  # checked before any input is read
        crs = as_crs(crs, name="the reference DB's CRS (--crs)")
        if not crs.is_projected:
            raise CRSError(
                f"the reference DB's CRS (--crs): expected a projected (metric) CRS, got {crs.name}"
            )
    inputs = [("imagery", Path(p)) for p in imagery] + [("osm", Path(p)) for p in osm]
    inputs += [("vectors", Path(p)) for p in vectors]
    singles = (
        ("roads", roads), ("water", water), ("forest", forest), ("buildings", buildings), ("parcels", parcels),
    )  # fmt: skip
    inputs += [(k, Path(p)) for k, ps in singles for p in ps]
    if not inputs:
        raise ValidationError(
            "tan db build: no sources; give --imagery, --osm, --vectors, --roads, --water, --forest, "
            "--buildings or --parcels"
        )
    for kind, p in inputs:
        if not p.exists():
            raise ValidationError(f"{kind} source {p} does not exist")
    report(progress, "read", 0.0, "reading vector sources")
    vec_sources: list[tuple[str, Path, dict[str, gpd.GeoDataFrame]]] = []
    single: dict[str, list[Path]] = {kind: [] for kind, _ in singles}
    for i, (kind, p) in enumerate(inputs):
        if kind == "osm":
            vec_sources.append((f"osm:{p.name}", p, read_osm_sources(p)))
        elif kind == "vectors":
            vec_sources.append((f"vectors:{p.name}", p, read_vectors_gpkg(p)))
        elif kind in single:
            vec_sources.append(
                (f"{kind}:{p.name}", p, {kind: read_vector_file(p, kind=kind, field_map=field_map)})
            )
        report(progress, "read", (i + 1) / len(inputs), f"read {p.name}")
    t_read = time.perf_counter() - t0
    if crs is None:
        west, south, east, north = _wgs84_bounds(
            [p for k, p in inputs if k == "imagery"], [g for _, _, s in vec_sources for g in s.values()]
        )
        if east - west > MAX_AUTO_UTM_SPAN_DEG:
            raise ValidationError(
                f"tan db build: the inputs span {west:.2f}..{east:.2f}° of longitude ({east - west:.1f}°); "
                f"the UTM zone of their centre would distort distances at their edges (more than "
                f"{MAX_AUTO_UTM_SPAN_DEG:g}°): give --crs, a projected CRS for the whole area, or build "
                "one DB per region"
            )
        crs = utm_crs_for_bounds(west, south, east, north)
    parts: list[Layers] = []
    records: list[dict[str, Any]] = []
    sums = {p: file_checksum(p) for _, p in inputs}
    for kind, p in inputs:
        records.append(
            {
                "kind": kind,
                "path": str(p.resolve()),
                "name": p.name,
                "sha256": sums[p],
                "size_bytes": p.stat().st_size,
                "epoch": epoch,
            }
        )
    t1 = time.perf_counter()
    for label, _, s in vec_sources:
        parts.append(
            layers_from_vectors(
                crs=crs,
                source=label,
                epoch=epoch,
                roads=s.get("roads"),
                water=s.get("water"),
                forest=s.get("forest"),
                coastline=s.get("coastline"),
                buildings=s.get("buildings"),
                parcels=s.get("parcels"),
                confidence=1.0 if label.startswith("roads:") else 0.9,
            )
        )
    t_vec = time.perf_counter() - t1
    work = Path(work_dir) if work_dir else output.parent / f".{output.name}.work"
    imagery_info = {}
    model_tables: list[pd.DataFrame] = []
    t2 = time.perf_counter()
    for kind, p in inputs:
        if kind != "imagery":
            continue
        layers, info, tile_models = _imagery_layers(
            p,
            params=params,
            epoch=epoch,
            workers=workers,
            work_dir=work / p.stem,
            checksum=sums[p],
            crs=crs,
            progress=progress,
        )
        parts.append(layers)
        imagery_info[p.name] = info
        model_tables.append(tile_models)
    t_img = time.perf_counter() - t2
    layers = simplify_layers(combine(parts, crs))
    # the imagery's dark-ridge roads, combined and simplified as the feature layers, apart
    ridge_parts = [r for r in (ridge_as_layers(p, crs) for p in parts) if r is not None]
    if ridge_parts:
        layers.update(as_ridge(simplify_layers(combine(ridge_parts, crs))))
    report(progress, "write", 0.0, f"writing {output.name}")
    bounds = np.array([g.total_bounds for n, g in layers.items() if len(g) and n in FEATURE_LAYERS])
    extent = (
        [*bounds[:, :2].min(axis=0).tolist(), *bounds[:, 2:].max(axis=0).tolist()] if len(bounds) else None
    )
    extent_wgs84 = (
        list(
            transformer(crs, 4326).transform_bounds(
                extent[0], extent[1], extent[2], extent[3], densify_pts=21
            )
        )
        if extent
        else None
    )
    counts = {n: len(layers[n]) for n in (*FEATURE_LAYERS, *(r for r in OPTIONAL_LAYERS if r in layers))}
    metadata: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "crs": crs.to_wkt(),
        "crs_name": crs.name,
        "azimuth_reference": AZIMUTH_REFERENCE,
        "sources": records,
        "build_parameters": {
            "imagery": params.__dict__,
            "epoch": epoch,
            "field_map": dict(field_map or {}),
            "imagery_tiles": imagery_info,
            "simplify_m": dict(SIMPLIFY_M),
        },
        "tool_version": f"tan_gis {__version__}",
        "built_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "extent": extent,
        "extent_wgs84": extent_wgs84,
        "counts": counts,
    }
    t3 = time.perf_counter()
    models = pd.concat(model_tables, ignore_index=True) if model_tables else None
    write_db(output, layers, metadata, models)
    t_write = time.perf_counter() - t3
    if not keep_work and work.exists():
        shutil.rmtree(work, ignore_errors=True)
    report(progress, "write", 1.0, ", ".join(f"{v} {k}" for k, v in counts.items()))
    seconds = {
        "read": t_read,
        "vectors": t_vec,
        "imagery": t_img,
        "write": t_write,
        "total": time.perf_counter() - t0,
    }
    return BuildResult(output, counts, metadata, seconds)
