"""Write a procedural world to disk: vectors, orthophotos (tiled, with overviews), movers."""

from __future__ import annotations

import json
import logging
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd
import rasterio
from rasterio.enums import Resampling
from rasterio.windows import Window

from tan_gis._atomic import atomic_path, atomic_write_text
from tan_gis.frames.crs import from_projected
from tan_gis.progress import ProgressCallback, report
from tan_gis.sim.movers import simulate_movers
from tan_gis.sim.ortho import render_ortho_tile, world_transform
from tan_gis.sim.world import WorldLayout, WorldSpec, generate_layout
from tan_gis.vector_io import write_layers

__all__ = ["TILE_PX", "write_movers", "write_ortho", "write_world"]

logger = logging.getLogger(__name__)

TILE_PX = 1024

_WORKER_LAYOUT: WorldLayout | None = None


def _init_worker(layout: WorldLayout) -> None:
    global _WORKER_LAYOUT
    _WORKER_LAYOUT = layout


def _tile(args: tuple[int, int, int, int, int]) -> tuple[int, int, np.ndarray]:
    epoch, c, r, w, h = args
    assert _WORKER_LAYOUT is not None
    return c, r, render_ortho_tile(_WORKER_LAYOUT, epoch, c, r, w, h)


def write_ortho(
    layout: WorldLayout,
    epoch: int,
    path: str | Path,
    *,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
) -> Path:
    """Render the world's orthophoto of one epoch to a tiled RGB GeoTIFF with overviews.

    JPEG-in-TIFF (YCbCr, quality 90) as real orthophoto mosaics are distributed; tiles of
    1024 px are rendered in ``workers`` processes (default: the CPU count) and written as they
    arrive, so memory stays bounded whatever the world size. Atomic: the file appears complete
    or not at all.
    """
    spec = layout.spec
    n = round(spec.size_m / spec.gsd_m)
    jobs = [
        (epoch, c, r, min(TILE_PX, n - c), min(TILE_PX, n - r))
        for r in range(0, n, TILE_PX)
        for c in range(0, n, TILE_PX)
    ]
    profile = {
        "driver": "GTiff",
        "width": n,
        "height": n,
        "count": 3,
        "dtype": "uint8",
        "crs": spec.crs.to_wkt(),
        "transform": world_transform(layout),
        "tiled": True,
        "blockxsize": 512,
        "blockysize": 512,
        "compress": "JPEG",
        "photometric": "YCBCR",
        "jpeg_quality": 90,
        "interleave": "pixel",
        "BIGTIFF": "IF_SAFER",
    }
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    stage = f"ortho_epoch{epoch}"
    # GDAL's block cache defaults to 5 % of RAM; a fixed 256 MB keeps the writer's memory bounded.
    with atomic_path(path) as tmp, rasterio.Env(GDAL_CACHEMAX=256):
        with rasterio.open(tmp, "w", **profile) as dst:
            if workers == 1:
                _init_worker(layout)
                results = map(_tile, jobs)
                for k, (c, r, tile) in enumerate(results):
                    dst.write(np.moveaxis(tile, -1, 0), window=Window(c, r, tile.shape[1], tile.shape[0]))
                    report(progress, stage, (k + 1) / len(jobs), f"tile {k + 1}/{len(jobs)}")
            else:
                with ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(layout,)) as pool:
                    for k, (c, r, tile) in enumerate(pool.map(_tile, jobs)):
                        dst.write(np.moveaxis(tile, -1, 0), window=Window(c, r, tile.shape[1], tile.shape[0]))
                        report(progress, stage, (k + 1) / len(jobs), f"tile {k + 1}/{len(jobs)}")
        with rasterio.open(tmp, "r+") as dst:
            factors = [f for f in (2, 4, 8, 16, 32) if n // f >= 256]
            if factors:
                dst.build_overviews(factors, Resampling.average)
                dst.update_tags(ns="rio_overview", resampling="average")
    return Path(path)


def write_movers(truth: pd.DataFrame, crs: Any, out_dir: str | Path) -> dict[str, Path]:
    """Movers truth as ``movers.gpkg`` (layer ``movers``: points) and ``movers_truth.csv``.

    The CSV has ``time_s,mover_id,lat_deg,lon_deg`` (WGS84), the layer the projected x, y plus
    heading and speed.
    """
    out = Path(out_dir)
    gdf = gpd.GeoDataFrame(truth.copy(), geometry=gpd.points_from_xy(truth.x, truth.y), crs=crs)
    gpkg = write_layers(out / "movers.gpkg", {"movers": gdf})
    lat, lon = from_projected(truth.x.to_numpy(), truth.y.to_numpy(), crs)
    csv = pd.DataFrame({"time_s": truth.time_s, "mover_id": truth.mover_id, "lat_deg": lat, "lon_deg": lon})
    with atomic_path(out / "movers_truth.csv") as tmp:
        csv.to_csv(tmp, index=False, float_format="%.9f")
    return {"movers": gpkg, "movers_truth": out / "movers_truth.csv"}


def write_world(
    spec: WorldSpec,
    out_dir: str | Path,
    *,
    layout: WorldLayout | None = None,
    n_movers: int = 40,
    movers_duration_s: float = 120.0,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
) -> dict[str, Path]:
    """Generate (or take) a world layout and write everything of it to ``out_dir``.

    Files: ``vectors.gpkg`` (epoch 1: layers ``roads``, ``water``, ``forest``, ``buildings``,
    ``parcels``),
    ``vectors_epoch2.gpkg``, ``ortho_epoch1.tif`` (and ``ortho_epoch2.tif``), ``movers.gpkg``,
    ``movers_truth.csv`` and ``world.json`` (the spec and what was generated).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report(progress, "layout", 0.0, "laying out roads, water, forest, buildings")
    layout = generate_layout(spec) if layout is None else layout
    report(progress, "layout", 1.0, f"{len(layout.roads)} roads, {len(layout.buildings)} buildings")
    files: dict[str, Path] = {}
    for epoch in range(1, spec.epochs + 1):
        name = "vectors.gpkg" if epoch == 1 else f"vectors_epoch{epoch}.gpkg"
        files[f"vectors_epoch{epoch}"] = write_layers(out / name, layout.vector_layers(epoch))
    files["fields"] = write_layers(out / "landcover.gpkg", {"fields": layout.fields, "urban": layout.urban})
    for epoch in range(1, spec.epochs + 1):
        files[f"ortho_epoch{epoch}"] = write_ortho(
            layout, epoch, out / f"ortho_epoch{epoch}.tif", workers=workers, progress=progress
        )
    report(progress, "movers", 0.0, f"driving {n_movers} vehicles")
    truth = simulate_movers(
        layout.roads_at(1), n_movers=n_movers, duration_s=movers_duration_s, seed=spec.seed
    )
    files.update(write_movers(truth, spec.crs, out))
    report(progress, "movers", 1.0, f"{truth.mover_id.nunique() if len(truth) else 0} movers")
    meta = {
        "spec": asdict(spec),
        "crs": spec.crs.to_string(),
        "bounds": list(spec.bounds),
        "notes": layout.notes,
        "files": {k: v.name for k, v in files.items()},
    }
    atomic_write_text(out / "world.json", json.dumps(meta, indent=2, default=float) + "\n")
    files["world"] = out / "world.json"
    return files


def read_movers(path: str | Path) -> pd.DataFrame:
    """Read a movers truth layer (``movers.gpkg``) as a table with x, y in its CRS (``attrs["crs"]``)."""
    from tan_gis._errors import FileFormatError

    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"movers file {path} does not exist")
    try:
        gdf = gpd.read_file(path, layer="movers", engine="pyogrio")
    except Exception as e:  # pyogrio raises several kinds for unreadable files
        raise FileFormatError(f"movers file {path}: cannot read layer 'movers' ({e})") from e
    missing = {"time_s", "mover_id", "heading_deg"} - set(gdf.columns)
    if missing:
        raise FileFormatError(f"movers file {path}: columns {sorted(missing)} missing")
    df = pd.DataFrame(
        {
            "time_s": gdf.time_s,
            "mover_id": gdf.mover_id,
            "x": gdf.geometry.x,
            "y": gdf.geometry.y,
            "heading_deg": gdf.heading_deg,
        }
    )
    df.attrs["crs"] = gdf.crs
    return df


def write_frames(
    source: Any,
    cameras: Any,
    times_s: list[float],
    poses: list[Any],
    out_dir: str | Path,
    *,
    height_m: float | None = None,
    dem: Any = None,
    effects: str | None = None,
    movers: pd.DataFrame | None = None,
    image_format: str = "png",
    seed: int = 0,
    progress: ProgressCallback | None = None,
) -> dict[str, Path]:
    """Render a frame per pose (per camera, for a rig) over ``source`` and write them with truth.

    Writes ``out_dir/frames/frame_NNNNN[_CAM].png|jpg`` and ``out_dir/truth.csv`` (columns
    ``file,time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg``, files relative to the CSV,
    ``camera_id`` for a rig, and ``valid_fraction``: the share of the frame's pixels that saw the
    ortho — a frame off the ortho or above the horizon is black and says so here). Pixels without
    data stay 0 whatever the effects. ``movers`` (x, y in ``movers.attrs["crs"]`` or the source CRS) are drawn
    at each frame's time; ``effects`` (see :mod:`tan_gis.sim.effects`) are applied per frame with
    a per-frame seed.
    """
    import cv2

    from tan_gis.camera.io import write_poses_csv
    from tan_gis.camera.rig import CameraRig
    from tan_gis.frames.crs import transformer
    from tan_gis.sim.effects import apply_effects, parse_effects
    from tan_gis.sim.movers import movers_at
    from tan_gis.sim.render import render_frame

    parse_effects(effects)  # fail before rendering anything
    if image_format not in ("png", "jpg"):
        from tan_gis._errors import ValidationError

        raise ValidationError(f"image_format must be 'png' or 'jpg', got {image_format!r}")
    cams = list(cameras.cameras) if isinstance(cameras, CameraRig) else [cameras]
    out = Path(out_dir)
    (out / "frames").mkdir(parents=True, exist_ok=True)
    if movers is not None and len(movers):
        mcrs = movers.attrs.get("crs")
        if mcrs is not None and not source.crs.equals(mcrs):
            x, y = transformer(mcrs, source.crs).transform(movers.x.to_numpy(), movers.y.to_numpy())
            movers = movers.assign(x=x, y=y)
    files: list[str] = []
    valid_fraction: list[float] = []
    rows_t: list[float] = []
    rows_p: list[Any] = []
    cam_ids: list[str] = []
    total = len(poses) * len(cams)
    for k, (t, pose) in enumerate(zip(times_s, poses, strict=True)):
        present = movers_at(movers, t) if movers is not None and len(movers) else None
        for j, cam in enumerate(cams):
            frame = render_frame(source, cam, pose, height_m=height_m, dem=dem, movers=present)
            img = (
                apply_effects(frame.image, effects, seed=seed * 100_003 + k * 101 + j)
                if effects
                else frame.image
            )
            img[~frame.valid] = 0  # effects must not paint over where there is no data
            valid_fraction.append(float(frame.valid.mean()))
            suffix = f"_{cam.name}" if len(cams) > 1 else ""
            name = f"frames/frame_{k:05d}{suffix}.{image_format}"
            bgr = img[..., ::-1] if img.shape[2] == 3 else img
            params = [cv2.IMWRITE_JPEG_QUALITY, 95] if image_format == "jpg" else []
            with atomic_path(out / name) as tmp:
                if not cv2.imwrite(str(tmp), np.ascontiguousarray(bgr), params):
                    raise OSError(f"could not write {out / name}")
            files.append(name)
            rows_t.append(t)
            rows_p.append(pose)
            cam_ids.append(cam.name)
            report(progress, "frames", (k * len(cams) + j + 1) / total, name)
    write_poses_csv(out / "truth.csv", rows_t, rows_p, files=files)
    truth = pd.read_csv(out / "truth.csv")
    if len(cams) > 1:
        truth["camera_id"] = cam_ids
    truth["valid_fraction"] = np.round(valid_fraction, 4)
    with atomic_path(out / "truth.csv") as tmp:
        truth.to_csv(tmp, index=False)
    poor = int(np.sum(np.asarray(valid_fraction) < 0.5))
    if poor:
        logger.warning(
            "%d of %d frames have less than half of their pixels on the ortho (truth.csv: valid_fraction)",
            poor,
            len(valid_fraction),
        )
    return {"frames": out / "frames", "truth": out / "truth.csv", "poor_frames": poor}  # type: ignore[dict-item]


def write_preview(raster_path: str | Path, png_path: str | Path, *, max_px: int = 1000) -> Path:
    """A downsampled PNG of a raster (from its overviews), for a person to look at."""
    import cv2

    with rasterio.open(raster_path) as src:
        scale = max(src.width, src.height) / max_px
        shape = (
            min(src.count, 3),
            max(1, round(src.height / max(scale, 1))),
            max(1, round(src.width / max(scale, 1))),
        )
        data = src.read(list(range(1, shape[0] + 1)), out_shape=shape, resampling=Resampling.average)
    img = np.moveaxis(data, 0, -1)
    bgr = img[..., ::-1] if img.shape[2] == 3 else img
    with atomic_path(png_path) as tmp:
        cv2.imwrite(str(tmp), np.ascontiguousarray(bgr))
    return Path(png_path)
