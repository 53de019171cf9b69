"""Registration from files: frames, the batch frames CSV, the DB region around a prior, fix outputs."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import shapely

from tan_gis._atomic import atomic_write_text
from tan_gis._csvio import raise_problems, read_table
from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, footprint
from tan_gis.frames.pose import Pose
from tan_gis.imagery.dem import DEM
from tan_gis.imagery.io import read_plain_image
from tan_gis.matching.register import RegistrationParams, register_frame
from tan_gis.matching.result import FailedRegistration, Registration
from tan_gis.progress import ProgressCallback, report
from tan_gis.refdb.io import ReferenceDB
from tan_gis.refdb.query import Region
from tan_gis.vector_io import write_layers

__all__ = [
    "FIX_COLUMNS",
    "FRAMES_CSV_COLUMNS",
    "RegistrationFixSource",
    "load_search_region",
    "read_frames_csv",
    "register_file",
    "register_files",
    "write_fixes",
]

FRAMES_CSV_COLUMNS = ("file", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg")
FIX_COLUMNS = (
    "file",
    "ok",
    "lat_deg",
    "lon_deg",
    "alt_m",
    "yaw_deg",
    "sigma_h_m",
    "n_matches",
    "modules",
    "time_ms",
    "reason",
)


def load_search_region(
    db: ReferenceDB,
    camera: CameraModel,
    prior: Pose,
    *,
    sigma_h_m: float,
    height_m: float | None = None,
    dem: DEM | None = None,
    params: RegistrationParams | None = None,
) -> Region:
    """DB features under the prior footprint grown by the search radius (plus 60 m for the
    fine stage's margin), read through the DB's R-tree."""
    p = params or RegistrationParams()
    if dem is not None:
        height_m = float(dem.sample_geodetic(prior.lat_deg, prior.lon_deg))
    poly = footprint(camera, prior, height_m=height_m, crs=db.crs)
    return db.load_region(polygon=shapely.buffer(poly, p.search_sigmas * sigma_h_m + 60.0))


def read_frames_csv(path: str | Path) -> list[tuple[Path, Pose]]:
    """The batch input: header ``file,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,yaw_deg`` (the
    prior of each frame; ``file`` relative to the CSV). Every bad line is reported at once."""
    path = Path(path)
    rows, problems = read_table(path, "frames", FRAMES_CSV_COLUMNS, FRAMES_CSV_COLUMNS[1:])
    out: list[tuple[Path, Pose]] = []
    for lineno, text, values in rows:
        frame = (path.parent / text["file"]).resolve()
        if not frame.is_file():
            problems.append(f"line {lineno}: frame {text['file']!r} not found (looked at {frame})")
            continue
        try:
            out.append((frame, Pose(**values)))
        except ValidationError as e:
            problems.append(f"line {lineno}: {e}")
    raise_problems(path, "frames", problems, n_rows=len(out))
    return out


def register_file(
    frame_path: str | Path,
    db: ReferenceDB,
    camera: CameraModel,
    prior: Pose,
    *,
    sigma_h_m: float = 50.0,
    sigma_yaw_deg: float = 5.0,
    height_m: float | None = None,
    dem: DEM | None = None,
    params: RegistrationParams | None = None,
    seed: int = 0,
    anchor: str = "fallback",
    ridge_road: bool = False,
    ridge_fallback: bool = True,
    progress: ProgressCallback | None = None,
) -> Registration | FailedRegistration:
    """Read a frame (JPEG/PNG/TIFF) and register it (see :func:`register_frame`; ``anchor``
    is its choice of classifier against an imagery DB's stored ones, ``ridge_road`` the
    extraction's opt-in ridge road for grey frames, ``ridge_fallback`` the dark-ridge road
    tried when the colour classes give no fix)."""
    frame = read_plain_image(frame_path, gsd_m=1.0)
    region = load_search_region(
        db, camera, prior, sigma_h_m=sigma_h_m, height_m=height_m, dem=dem, params=params
    )
    return register_frame(
        frame,
        camera,
        prior,
        region,
        sigma_h_m=sigma_h_m,
        sigma_yaw_deg=sigma_yaw_deg,
        height_m=height_m,
        dem=dem,
        params=params,
        seed=seed,
        anchor=anchor,
        ridge_road=ridge_road,
        ridge_fallback=ridge_fallback,
        progress=progress,
    )


def register_files(
    frames: list[tuple[Path, Pose]],
    db: ReferenceDB,
    camera: CameraModel,
    *,
    progress: ProgressCallback | None = None,
    **kwargs: Any,
) -> Iterator[tuple[Path, Registration | FailedRegistration]]:
    """Register frames one by one (a generator, so a long batch reports as it goes)."""
    for k, (path, prior) in enumerate(frames):
        report(progress, "register", k / len(frames), f"frame {k + 1}/{len(frames)}: {path.name}")
        yield path, register_file(path, db, camera, prior, **kwargs)
    report(progress, "register", 1.0, f"{len(frames)} frames")


def fix_row(path: Path | str, result: Registration | FailedRegistration) -> dict[str, Any]:
    """One output row (:data:`FIX_COLUMNS`)."""
    d = result.to_dict()
    row: dict[str, Any] = {c: None for c in FIX_COLUMNS}
    row.update({k: d.get(k) for k in FIX_COLUMNS if k in d})
    row["file"] = str(Path(path).name)
    row["modules"] = "+".join(d.get("modules", []))
    row["reason"] = d.get("reason", "")
    return row


def write_fixes(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Write fix rows as CSV, or as a GeoPackage point layer ``fixes`` (WGS84) when ``path``
    ends in ``.gpkg``; atomically."""
    path = Path(path)
    if path.suffix.lower() == ".gpkg":
        geoms = [shapely.Point(r["lon_deg"], r["lat_deg"]) if r["ok"] else None for r in rows]
        gdf = gpd.GeoDataFrame(rows, columns=list(FIX_COLUMNS), geometry=geoms, crs="EPSG:4326")
        return write_layers(path, {"fixes": gdf})  # failed frames: rows without a geometry
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(FIX_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(
            {
                k: (
                    ""
                    if v is None
                    else (f"{v:.9f}" if isinstance(v, float) and k in ("lat_deg", "lon_deg") else v)
                )
                for k, v in r.items()
            }
        )
    atomic_write_text(path, buf.getvalue())
    return path


class RegistrationFixSource:
    """Absolute fixes for the navigator from registering each frame to a reference DB.

    Implements :class:`tan_gis.navigation.sources.FixSource`: the prior pose and its horizontal
    uncertainty (the navigator's) set the DB search region; a failed registration is a
    :class:`~tan_gis.navigation.sources.Failure` carrying the reason.

    Parameters
    ----------
    db : ReferenceDB
    camera : CameraModel
        The flight camera.
    height_m : float
        Ellipsoidal height of the (flat) ground, metres.
    sigma_yaw_deg : float
        Heading 1-σ given to the search (the navigator's attitude is not in its prior).
    min_sigma_m, max_sigma_m : float
        The search σ is the prior's horizontal σ clipped to this range; ``min_sigma_m`` is also
        the floor of the fix's own 1-σ per axis (the fit's covariance ignores systematic
        errors of the extraction and of the DB).
    """

    def __init__(
        self,
        db: ReferenceDB,
        camera: CameraModel,
        *,
        height_m: float = 0.0,
        sigma_yaw_deg: float = 3.0,
        min_sigma_m: float = 10.0,
        max_sigma_m: float = 150.0,
        fix_sigma_floor_m: float = 0.5,
        seed: int = 0,
    ) -> None:
        self.db, self.camera, self.height_m = db, camera, height_m
        self.sigma_yaw_deg, self.min_sigma_m, self.max_sigma_m = sigma_yaw_deg, min_sigma_m, max_sigma_m
        self.fix_sigma_floor_m, self.seed = fix_sigma_floor_m, seed
        self.results: list[Registration | FailedRegistration] = []

    def fix(self, frame: Any, time_s: float, prior: Any) -> Any:
        from tan_gis.navigation.sources import Failure, Fix

        if frame.path is None:
            return Failure("the frame has no image file to register")
        cov = np.asarray(prior.covariance_ned_m2, dtype=float)[:2, :2]
        sigma = float(np.clip(np.sqrt(np.max(np.linalg.eigvalsh(cov))), self.min_sigma_m, self.max_sigma_m))
        res = register_file(
            frame.path,
            self.db,
            self.camera,
            prior.pose,
            sigma_h_m=sigma,
            sigma_yaw_deg=self.sigma_yaw_deg,
            height_m=self.height_m,
            seed=self.seed,
        )
        self.results.append(res)
        if isinstance(res, FailedRegistration):
            return Failure(f"registration: {res.reason}")
        enu = res.covariance_enu_m2[:2, :2]
        ne = (
            np.array([[enu[1, 1], enu[1, 0]], [enu[0, 1], enu[0, 0]]]) + np.eye(2) * self.fix_sigma_floor_m**2
        )
        return Fix(res.lat_deg, res.lon_deg, None, ne, source="registration")
