"""Raster input through rasterio (GDAL). The only imagery module that touches files."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import rasterio
from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

from tan_gis._atomic import atomic_path
from tan_gis._errors import RasterError
from tan_gis.imagery.dem import DEM
from tan_gis.imagery.raster import GeoImage

__all__ = [
    "FileRasterSource",
    "open_raster",
    "read_dem",
    "read_image",
    "read_mask",
    "read_plain_image",
    "write_dem",
    "write_mask",
    "write_rgb8",
]


def _open(path: Path, what: str) -> rasterio.io.DatasetReader:
    """Open a raster; GDAL's own no-georeference warning is silenced (callers check it)."""
    if not path.exists():
        raise RasterError(f"{what} {path} does not exist")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            return rasterio.open(path)
    except RasterioIOError as e:
        raise RasterError(f"{what} {path}: cannot be read as a raster ({e})") from e


def read_dem(path: str | Path, *, band: int | None = None, geoid_offset_m: float = 0.0) -> DEM:
    """Read a DEM raster (any GDAL format and CRS) into memory.

    Nodata cells (the band's nodata value, or its mask: an alpha band too) become NaN. A DEM has
    one band of heights (and perhaps an alpha band); from a raster of several, ``band`` (1-based)
    picks one — without it such a raster (an RGB image given as a DEM) is refused rather than
    read as heights.

    Raises
    ------
    RasterError
        When the file cannot be opened, has no CRS or geotransform, lacks ``band``, has several
        bands and no ``band`` was given, or is all nodata; the message names the file.
    """
    path = Path(path)
    src = _open(path, "DEM")
    try:
        with src:
            if src.crs is None:
                raise RasterError(f"DEM {path}: the raster has no CRS; expected a georeferenced DEM")
            if src.transform.is_identity:
                raise RasterError(f"DEM {path}: the raster has no geotransform")
            if band is None:  # the one band that is not an alpha (mask) band
                height_bands = [i + 1 for i, c in enumerate(src.colorinterp) if c.name != "alpha"]
                if len(height_bands) != 1:
                    raise RasterError(
                        f"DEM {path}: the raster has {len(height_bands)} bands besides any alpha "
                        f"({', '.join(src.dtypes)}); a DEM has one band of heights (an image given as a DEM?)"
                    )
                band = height_bands[0]
            if not 1 <= band <= src.count:
                raise RasterError(f"DEM {path}: band {band} requested, the raster has {src.count}")
            data = src.read(band, masked=True).astype(float)
            heights = np.ma.filled(data, np.nan)
            return DEM(heights, src.transform, src.crs.to_wkt(), geoid_offset_m, name=str(path))
    except RasterioIOError as e:
        raise RasterError(f"DEM {path}: corrupt or truncated data ({e})") from e


def _write_band(
    array: np.ndarray, transform: object, crs_wkt: str, path: str | Path, *, nodata: float | None
) -> Path:
    """One band to a tiled, deflate-compressed GeoTIFF, atomically."""
    path = Path(path)
    rows, cols = array.shape
    profile = {
        "driver": "GTiff",
        "width": cols,
        "height": rows,
        "count": 1,
        "dtype": str(array.dtype),
        "crs": crs_wkt,
        "transform": transform,
        "nodata": nodata,
        "tiled": True,
        "blockxsize": 256,
        "blockysize": 256,
        "compress": "deflate",
    }
    with atomic_path(path) as tmp, rasterio.open(tmp, "w", **profile) as dst:
        dst.write(array, 1)
    return path


def write_dem(dem: DEM, path: str | Path) -> Path:
    """Write a DEM as a tiled, compressed float32 GeoTIFF (NaN as nodata), atomically."""
    return _write_band(
        dem.heights.astype("float32"), dem.transform, dem.crs.to_wkt(), path, nodata=float("nan")
    )


class FileRasterSource:
    """A raster file opened through rasterio, read by window (see :class:`~tan_gis.imagery.source.RasterSource`).

    uint16/float bands are scaled to uint8 by the 2nd–98th percentiles of an overview read, so
    11-bit imagery in uint16 renders correctly. The alpha band, nodata, the dataset mask and
    non-finite values give the validity; only the first three colour bands are returned (of two,
    the first: grey, as :func:`read_image`).

    Raises
    ------
    RasterError
        Unreadable, corrupt or truncated data, no CRS or geotransform, or no valid value in the
        overview read; the message names the file.
    """

    def __init__(self, path: str | Path) -> None:
        self.name = str(path)
        self._ds = _open(Path(path), "raster")
        ds = self._ds
        if ds.crs is None or ds.transform.is_identity:
            ds.close()
            raise RasterError(f"raster {path}: no CRS or geotransform; expected a georeferenced raster")
        from tan_gis.frames.crs import as_crs

        self.crs = as_crs(ds.crs.to_wkt(), name=f"raster {path} CRS")
        self.transform = ds.transform
        self.width, self.height = ds.width, ds.height
        colour = [i + 1 for i, c in enumerate(ds.colorinterp) if c.name != "alpha"][:3]
        self._bands = (colour[:1] if len(colour) == 2 else colour) or [1]
        self.count = len(self._bands)
        self._scale: tuple[np.ndarray, np.ndarray] | None = None
        if ds.dtypes[self._bands[0] - 1] != "uint8":
            try:
                small = ds.read(
                    self._bands,
                    out_shape=(len(self._bands), min(ds.height, 512), min(ds.width, 512)),
                    masked=True,
                )
            except RasterioIOError as e:
                ds.close()
                raise RasterError(f"raster {path}: corrupt or truncated data ({e})") from e
            values = [b.compressed()[np.isfinite(b.compressed())] for b in small]
            if min(v.size for v in values) == 0:
                ds.close()
                raise RasterError(f"raster {path}: no valid (finite, not nodata) value in a band")
            lo = np.array([np.percentile(v, 2) for v in values], dtype=float)
            hi = np.array([np.percentile(v, 98) for v in values], dtype=float)
            self._scale = (lo, np.maximum(hi - lo, 1e-9))

    def read(
        self, col0: int, row0: int, width: int, height: int, out_shape: tuple[int, int]
    ) -> tuple[np.ndarray, np.ndarray]:
        from rasterio.enums import Resampling
        from rasterio.windows import Window

        win = Window(col0, row0, width, height)
        try:
            data = self._ds.read(
                self._bands, window=win, out_shape=(self.count, *out_shape), resampling=Resampling.average
            )
            mask = self._ds.read_masks(1, window=win, out_shape=out_shape, resampling=Resampling.nearest) > 0
        except RasterioIOError as e:
            raise RasterError(f"raster {self.name}: corrupt or truncated data ({e})") from e
        if data.dtype.kind == "f":
            mask &= np.isfinite(data).all(axis=0)
            data = np.where(np.isfinite(data), data, 0.0)
        if self._scale is not None:
            lo, span = self._scale
            data = np.clip(
                (data.astype(float) - lo[:, None, None]) / span[:, None, None] * 255.0, 0, 255
            ).astype(np.uint8)
        return data.astype(np.uint8), mask

    def close(self) -> None:
        self._ds.close()

    def __enter__(self) -> FileRasterSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_raster(path: str | Path) -> FileRasterSource:
    """Open a georeferenced raster for windowed reads (use as a context manager)."""
    return FileRasterSource(Path(path))


def raster_kind(path: str | Path) -> str:
    """What a raster holds, from its bands, data type, nodata and values.

    Returns
    -------
    str
        ``"elevation"`` for one band of a signed integer or floating type (a DEM or another
        measurement grid, not an image: imagery is unsigned); ``"mask"`` for one unsigned band
        holding only two values, one of them 0 (a road mask: 0/1 or 0/255); ``"image"``
        otherwise (and for plain photos).
    """
    path = Path(path)
    src = _open(path, "raster")
    with src:
        colour = [i + 1 for i, c in enumerate(src.colorinterp) if c.name != "alpha"]
        if len(colour) != 1:
            return "image"
        dtype = np.dtype(src.dtypes[colour[0] - 1])
        if dtype.kind in "fi":
            return "elevation"
        step = max(1, int(np.sqrt(src.width * src.height / 1e6)))
        try:
            sample = src.read(colour[0], out_shape=(max(1, src.height // step), max(1, src.width // step)))
        except RasterioIOError as e:
            raise RasterError(f"raster {path}: corrupt or truncated data ({e})") from e
        values = np.unique(sample)
        return "mask" if len(values) == 2 and values[0] == 0 else "image"


def read_image(path: str | Path, *, max_pixels: int = 64_000_000) -> GeoImage:
    """Read a georeferenced raster for extraction: 1, 3 or 4 bands, any bit depth, any CRS.

    - The alpha band, the nodata value and the dataset mask mark invalid pixels.
    - Each band is stretched to [0, 1] by its 2nd–98th percentiles (11-bit imagery in uint16 and
      8-bit imagery then look alike); 4-band RGBA keeps RGB, 2-band keeps the first.
    - A geographic CRS (e.g. EPSG:4326) is reprojected to the UTM zone of the raster's centre at
      the same ground resolution, so the working CRS is always metric.

    Raises
    ------
    RasterError
        Unreadable file, no CRS or geotransform (a plain photo: give its camera and pose
        instead), no valid pixel, or more than ``max_pixels`` pixels (read a window).
    """
    from rasterio.enums import Resampling
    from rasterio.warp import calculate_default_transform, reproject

    from tan_gis.frames.crs import as_crs, utm_crs_for_bounds
    from tan_gis.imagery.raster import GeoImage, percentile_stretch

    path = Path(path)
    src = _open(path, "raster")
    with src:
        if src.crs is None or src.transform.is_identity:
            raise RasterError(
                f"raster {path} has no CRS or geotransform: it is a plain image; georeference it, or pass its camera "
                "model and pose (the onboard-frame case)"
            )
        if src.width * src.height > max_pixels:
            raise RasterError(
                f"raster {path}: {src.width} × {src.height} pixels is more than {max_pixels}; read it by windows"
            )
        colour = [i + 1 for i, c in enumerate(src.colorinterp) if c.name != "alpha"]
        bands = colour[:3] if len(colour) >= 3 else colour[:1]
        if not bands:
            raise RasterError(f"raster {path}: no colour band (only alpha)")
        try:
            data = src.read(bands, masked=True)
            mask = src.dataset_mask() > 0
        except RasterioIOError as e:
            raise RasterError(f"raster {path}: corrupt or truncated data ({e})") from e
        valid = mask & ~np.ma.getmaskarray(data).any(axis=0)
        arr = np.moveaxis(np.ma.filled(data.astype("float32"), 0.0), 0, -1)
        finite = np.isfinite(arr).all(axis=2)
        valid &= finite
        arr[~finite] = 0.0
        crs = as_crs(src.crs.to_wkt(), name=f"raster {path} CRS")
        transform = src.transform
        if crs.is_geographic:
            west, south, east, north = src.bounds
            dst_crs = utm_crs_for_bounds(west, south, east, north)
            dst_t, dw, dh = calculate_default_transform(
                src.crs, dst_crs.to_wkt(), src.width, src.height, *src.bounds
            )
            res = float(np.sqrt(abs(dst_t.a * dst_t.e)))
            dst_t, dw, dh = calculate_default_transform(
                src.crs, dst_crs.to_wkt(), src.width, src.height, *src.bounds, resolution=res
            )
            out = np.zeros((dh, dw, arr.shape[2]), dtype=np.float32)
            for b in range(arr.shape[2]):
                reproject(
                    arr[..., b],
                    out[..., b],
                    src_transform=transform,
                    src_crs=src.crs,
                    dst_transform=dst_t,
                    dst_crs=dst_crs.to_wkt(),
                    resampling=Resampling.bilinear,
                )
            vout = np.zeros((dh, dw), dtype=np.uint8)
            reproject(
                valid.astype(np.uint8),
                vout,
                src_transform=transform,
                src_crs=src.crs,
                dst_transform=dst_t,
                dst_crs=dst_crs.to_wkt(),
                resampling=Resampling.nearest,
                dst_nodata=0,
            )
            arr, valid, transform, crs = out, vout > 0, dst_t, dst_crs
        if not valid.any():
            raise RasterError(f"raster {path}: every pixel is nodata")
        gsd = float(np.sqrt(abs(transform.a * transform.e - transform.b * transform.d)))
        return GeoImage(percentile_stretch(arr, valid), valid, transform, crs, gsd, name=str(path))


def write_mask(mask: np.ndarray, image: GeoImage, path: str | Path) -> Path:
    """Write a boolean mask on an image's grid as a 0/255 uint8 GeoTIFF, atomically."""
    if image.crs is None:
        raise RasterError(f"image {image.name} has no CRS: its mask cannot be written as a GeoTIFF")
    return _write_band(mask.astype(np.uint8) * 255, image.transform, image.crs.to_wkt(), path, nodata=None)


def write_rgb8(rgb: np.ndarray, valid: np.ndarray, transform: object, crs: object, path: str | Path) -> Path:
    """Write a 3-band 8-bit image as a GeoTIFF with nodata 0 outside ``valid``, atomically.

    Parameters
    ----------
    rgb : ndarray
        ``(3, rows, cols)`` uint8 band-first (rasterio's order).
    valid : ndarray
        ``(rows, cols)`` bool; valid pixels are raised to at least 1 so that none reads as
        nodata.
    transform : affine.Affine
        Pixel-to-CRS transform of the grid.
    crs : pyproj.CRS or rasterio.crs.CRS
        The grid's CRS.
    path : str or Path
        Output GeoTIFF.
    """
    rgb = np.asarray(rgb)
    valid = np.asarray(valid, dtype=bool)
    if rgb.ndim != 3 or rgb.shape[0] != 3 or rgb.dtype != np.uint8:
        raise RasterError(f"image for {path}: expected (3, rows, cols) uint8, got {rgb.shape} {rgb.dtype}")
    if valid.shape != rgb.shape[1:]:
        raise RasterError(
            f"image for {path}: valid mask {valid.shape} does not match the image {rgb.shape[1:]}"
        )
    if crs is None:
        raise RasterError(f"image for {path} has no CRS: it cannot be written as a GeoTIFF")
    data = np.where(valid[None], np.maximum(rgb, 1), 0).astype(np.uint8)
    profile = {
        "driver": "GTiff",
        "width": data.shape[2],
        "height": data.shape[1],
        "count": 3,
        "dtype": "uint8",
        "crs": crs.to_wkt() if hasattr(crs, "to_wkt") else crs,
        "transform": transform,
        "nodata": 0,
    }
    path = Path(path)
    with atomic_path(path) as tmp, rasterio.open(tmp, "w", **profile) as dst:
        dst.write(data)
    return path


def read_plain_image(path: str | Path, *, gsd_m: float) -> GeoImage:
    """Read a plain (not georeferenced) JPEG/PNG as a :class:`GeoImage` without a CRS, at a
    given ground sample distance — for training and scoring on image + mask pairs."""
    import cv2
    from affine import Affine

    from tan_gis.imagery.raster import percentile_stretch

    path = Path(path)
    if not path.exists():
        raise RasterError(f"image {path} does not exist")
    data = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if data is None:
        raise RasterError(f"image {path} cannot be read as an image")
    if data.ndim == 3:
        data = cv2.cvtColor(data[..., :3], cv2.COLOR_BGR2RGB)
    else:
        data = data[..., None]
    valid = np.ones(data.shape[:2], dtype=bool)
    stretched = percentile_stretch(np.asarray(data, dtype=np.float32), valid)
    return GeoImage(stretched, valid, Affine(gsd_m, 0, 0, 0, -gsd_m, 0), None, gsd_m, name=str(path))


def read_mask(
    path: str | Path, shape: tuple[int, int] | None = None, *, image_path: str | Path | None = None
) -> np.ndarray:
    """Read a road mask (any raster or image; non-zero = road) as bool, checking its shape.

    With ``image_path`` (the image the mask labels), a georeferenced mask of a georeferenced
    image must lie on the image's grid: the same CRS and geotransform (a mask of another place
    of the same size would otherwise train on the wrong pixels).
    """
    import cv2

    path = Path(path)
    if image_path is not None:
        _check_same_grid(Path(image_path), path)
    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if m is None:
        src = _open(path, "mask")
        with src:
            m = src.read(1)
    mask = np.asarray(m) > 127 if np.asarray(m).max() > 1 else np.asarray(m) > 0
    if shape is not None and mask.shape != tuple(shape):
        raise RasterError(
            f"mask {path} is {mask.shape[1]} × {mask.shape[0]} px, the image is {shape[1]} × {shape[0]}"
        )
    return mask


def _check_same_grid(image_path: Path, mask_path: Path) -> None:
    """Refuse a georeferenced mask whose CRS or geotransform is not its georeferenced image's."""
    import warnings

    import rasterio
    from rasterio.errors import NotGeoreferencedWarning

    grids = []
    for p in (image_path, mask_path):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                with rasterio.open(p) as ds:
                    grids.append(
                        None if ds.crs is None or ds.transform.is_identity else (ds.crs, ds.transform)
                    )
        except RasterioIOError:
            return  # a plain image (PNG/JPEG read by OpenCV): nothing to compare
    (a, b) = grids
    if a is None or b is None:
        return
    if a[0] != b[0] or not a[1].almost_equals(b[1], precision=1e-6 * max(abs(a[1].a), 1e-9)):
        raise RasterError(
            f"mask {mask_path} ({b[0].to_string()}, origin {b[1].c:.2f}, {b[1].f:.2f}, pixel {b[1].a:g}) is not on "
            f"the grid of image {image_path} ({a[0].to_string()}, origin {a[1].c:.2f}, {a[1].f:.2f}, pixel {a[1].a:g})"
        )


def write_raster_window(src_path: str | Path, dst_path: str | Path, *, size_m: float) -> Path:
    """Copy the central ``size_m`` × ``size_m`` metres of a projected raster (all bands, same
    pixels and profile) to a new GeoTIFF, atomically — e.g. to build a DB over part of a mosaic."""
    from rasterio.windows import Window

    src_path = Path(src_path)
    src = _open(src_path, "raster")
    with src:
        if src.crs is None or src.crs.is_geographic:
            raise RasterError(f"raster {src_path}: a projected CRS is needed to cut a window in metres")
        res = abs(src.transform.a)
        n = min(int(round(size_m / res)), src.width, src.height)
        win = Window((src.width - n) // 2, (src.height - n) // 2, n, n)
        profile = src.profile.copy()
        profile.update(width=n, height=n, transform=src.window_transform(win))
        if profile.get("tiled"):
            profile.update(blockxsize=min(256, n // 16 * 16 or 16), blockysize=min(256, n // 16 * 16 or 16))
        data = src.read(window=win)
        with atomic_path(dst_path) as tmp, rasterio.open(tmp, "w", **profile) as dst:
            dst.write(data)  # nodata and alpha travel with the profile and the bands
    return Path(dst_path)
