"""WAMI files: the simulated scenario folder, GCP files, the corrected rig, detections, mover layers.

Scenario folder (``tan simulate wami -o WAMI_DIR``)::

    WAMI_DIR/world/            the procedural world (vectors.gpkg, ortho_epoch1.tif, movers)
    WAMI_DIR/rig.json          the nominal rig (errors not included)
    WAMI_DIR/nav.csv           the recorded pose per frame set (errors included)
    WAMI_DIR/frames/           frame_NNNNN_<camera>.png, one per camera per frame set
    WAMI_DIR/movers_truth.csv  time_s,mover_id,lat_deg,lon_deg
    WAMI_DIR/truth/            rig_true.json, poses_true.csv, errors.json (for evaluation only)
    WAMI_DIR/scenario.json     the spec
"""

from __future__ import annotations

import json
import logging
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import geopandas as gpd
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from tan_gis._atomic import atomic_path, atomic_write_text
from tan_gis._errors import FileFormatError
from tan_gis.camera.io import read_poses_csv, read_rig, write_poses_csv, write_rig
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.pose import Pose
from tan_gis.progress import ProgressCallback, report
from tan_gis.vector_io import write_layers
from tan_gis.wami.correspond import MapFeatures, map_features
from tan_gis.wami.gcps import GcpSet, parse_gcp_text
from tan_gis.wami.model import RigCorrection
from tan_gis.wami.scenario import Scenario, WamiSpec, simulate_scenario

__all__ = [
    "WamiData",
    "load_map_features",
    "read_corrected_rig",
    "read_detections",
    "read_frame_gray",
    "read_gcps",
    "read_wami",
    "write_corrected_rig",
    "write_wami_scenario",
]

logger = logging.getLogger(__name__)

_FRAME = re.compile(r"^frame_(\d+)_(.+)\.(png|jpg)$")


def write_wami_scenario(
    out_dir: str | Path,
    spec: WamiSpec,
    *,
    workers: int | None = 1,
    progress: ProgressCallback | None = None,
) -> Scenario:
    """Simulate a WAMI scenario and write its folder (layout in the module docstring)."""
    from tan_gis.imagery import open_raster
    from tan_gis.sim.io import read_movers, write_frames, write_world

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = simulate_scenario(spec)
    duration = float(sc.times_s[-1]) + 2.0 * spec.frame_interval_s
    files = write_world(
        spec.world(),
        out / "world",
        n_movers=spec.n_movers,
        movers_duration_s=max(duration, 2.0),
        workers=workers,
        progress=progress,
    )
    write_rig(sc.nominal_rig, out / "rig.json")
    write_poses_csv(out / "nav.csv", sc.times_s.tolist(), sc.recorded_poses)
    (out / "truth").mkdir(exist_ok=True)
    write_rig(sc.true_rig, out / "truth" / "rig_true.json")
    write_poses_csv(out / "truth" / "poses_true.csv", sc.times_s.tolist(), sc.true_poses)
    atomic_write_text(
        out / "truth" / "errors.json", json.dumps(sc.true_correction.summary(), indent=2) + "\n"
    )
    movers = read_movers(files["movers"])
    with open_raster(files["ortho_epoch1"]) as source:
        write_frames(
            source,
            sc.true_rig,
            sc.times_s.tolist(),
            sc.true_poses,
            out,
            height_m=0.0,
            movers=movers,
            progress=progress,
        )
    (out / "truth.csv").replace(out / "truth" / "frames_truth.csv")
    truth = pd.read_csv(files["movers_truth"])
    with atomic_path(out / "movers_truth.csv") as tmp:
        truth.to_csv(tmp, index=False, float_format="%.9f")
    meta = {
        "spec": asdict(spec),
        "world": asdict(spec.world()),
        "cameras": [c.name for c in sc.nominal_rig.cameras],
    }
    atomic_write_text(out / "scenario.json", json.dumps(meta, indent=2, default=float) + "\n")
    report(progress, "wami", 1.0, f"{spec.n_frames} frame sets of {len(sc.nominal_rig)} cameras")
    return sc


@dataclass(frozen=True, eq=False)
class WamiData:
    """A WAMI folder read back.

    Attributes
    ----------
    root : Path
    rig : CameraRig
        ``rig.json`` (nominal).
    times_s : list of float
    poses : list of Pose
        ``nav.csv`` (recorded).
    frames : DataFrame
        ``frame, camera, camera_index, path`` of every frame file found.
    """

    root: Path
    rig: CameraRig
    times_s: list[float]
    poses: list[Pose]
    frames: pd.DataFrame

    def movers_truth(self) -> pd.DataFrame | None:
        """``movers_truth.csv`` if there is one."""
        p = self.root / "movers_truth.csv"
        return pd.read_csv(p) if p.exists() else None


def read_wami(root: str | Path) -> WamiData:
    """Read a WAMI folder: ``rig.json``, ``nav.csv`` and the ``frames/`` listing.

    Raises
    ------
    FileFormatError
        When ``rig.json`` or ``nav.csv`` is missing or unreadable, or frames name cameras the
        rig does not have.
    """
    root = Path(root)
    for name in ("rig.json", "nav.csv"):
        if not (root / name).exists():
            raise FileFormatError(f"WAMI folder {root}: {name} missing (expected rig.json, nav.csv, frames/)")
    rig = read_rig(root / "rig.json")
    times, poses = read_poses_csv(root / "nav.csv")
    names = [c.name for c in rig.cameras]
    rows = []
    fdir = root / "frames"
    for p in sorted(fdir.iterdir()) if fdir.is_dir() else []:
        m = _FRAME.match(p.name)
        if not m:
            continue
        cam = m.group(2)
        if cam not in names:
            raise FileFormatError(
                f"WAMI folder {root}: frame {p.name} names camera {cam!r}, the rig has {names}"
            )
        k = int(m.group(1))
        if k >= len(poses):
            raise FileFormatError(
                f"WAMI folder {root}: frame {p.name} has no pose in nav.csv ({len(poses)} rows)"
            )
        rows.append({"frame": k, "camera": cam, "camera_index": names.index(cam), "path": p})
    frames = pd.DataFrame(rows, columns=["frame", "camera", "camera_index", "path"])
    return WamiData(root, rig, times, poses, frames)


def read_frame_gray(path: str | Path) -> NDArray[np.uint8]:
    """A frame as a grey-level ``(height, width)`` uint8 array."""
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise FileFormatError(f"frame {path}: not a readable image")
    return np.asarray(img, dtype=np.uint8)


def load_map_features(
    db_path: str | Path, bbox_wgs84: tuple[float, float, float, float] | None = None
) -> MapFeatures:
    """DB intersections and centrelines (within a lon/lat box, default all) as :class:`MapFeatures`."""
    from tan_gis.refdb.io import ReferenceDB
    from tan_gis.refdb.schema import INTERSECTIONS, ROAD_CENTRELINES

    db = ReferenceDB.open(db_path)
    region = db.load_region(bbox=bbox_wgs84, crs="EPSG:4326") if bbox_wgs84 is not None else db.load_region()
    return map_features(region.layers[INTERSECTIONS], region.layers[ROAD_CENTRELINES])


def read_gcps(path: str | Path, rig: CameraRig | None = None) -> GcpSet:
    """Read a GCP file (CSV or ODM ``gcp_list.txt``); bad lines are reported in ``issues``, not raised."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise FileFormatError(f"GCP file {path}: cannot read ({e.strerror or e})") from e
    cams = [c.name for c in rig.cameras] if rig is not None else None
    sizes = {c.name: (c.width, c.height) for c in rig.cameras} if rig is not None else None
    return parse_gcp_text(text, source=path.name, cameras=cams, image_size=sizes)


def write_corrected_rig(
    rig: CameraRig, corr: RigCorrection, path: str | Path, report_: dict[str, Any]
) -> None:
    """Write the corrected rig JSON: cameras with corrected mounts (attitude bias folded in), plus
    ``wami_correction`` (the raw correction, position bias included) that :func:`read_corrected_rig` reads."""
    from tan_gis.camera.io import camera_to_dict
    from tan_gis.wami.model import apply_to_rig

    fixed = apply_to_rig(rig, corr)
    data = {
        "name": rig.name,
        "cameras": [camera_to_dict(c) for c in fixed.cameras],
        "wami_correction": {
            "nominal_cameras": [camera_to_dict(c) for c in rig.cameras],
            "vector": corr.as_vector().tolist(),
            "camera_names": list(corr.camera_names),
            "covariance": None if corr.covariance is None else corr.covariance.tolist(),
            **corr.summary(),
        },
        "calibration_report": report_,
    }
    atomic_write_text(path, json.dumps(data, indent=2, default=float) + "\n")


def read_corrected_rig(path: str | Path) -> tuple[CameraRig, RigCorrection | None]:
    """The nominal rig and its correction from a corrected rig JSON; a plain rig JSON gives (rig, None).

    The correction carries its covariance and the per-camera ``calibrated`` flags when the file
    has them (files written before they existed read as all calibrated, no covariance).
    """
    from tan_gis.camera.io import camera_from_dict

    path = Path(path)
    rig = read_rig(path)
    data = json.loads(path.read_text())
    wc = data.get("wami_correction") if isinstance(data, dict) else None
    if not wc:
        return rig, None
    try:
        cams = tuple(camera_from_dict(c, source=f"{path} nominal camera") for c in wc["nominal_cameras"])
        nominal = CameraRig(cams, name=rig.name)
        names = list(wc["camera_names"])
        cov = wc.get("covariance")
        flags = wc.get("calibrated")  # {camera: bool}; absent in files written before it existed
        return nominal, RigCorrection.from_vector(
            names,
            wc["vector"],
            None if cov is None else np.asarray(cov, dtype=float),
            None if flags is None else [bool(flags[c]) for c in names],
        )
    except (KeyError, TypeError, ValueError) as e:
        raise FileFormatError(f"corrected rig {path}: 'wami_correction' is malformed ({e})") from e


DETECTION_COLUMNS = ("frame", "camera", "col", "row", "time")


def read_detections(path: str | Path, rig: CameraRig, n_frames: int) -> pd.DataFrame:
    """Read a detections CSV ``frame,camera,col,row,time`` (time in seconds); bad rows reported together."""
    path = Path(path)
    try:
        # as text: the cells as written go into the messages, and are parsed below
        df = pd.read_csv(path, dtype=str, keep_default_na=False, skip_blank_lines=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise FileFormatError(f"detections {path}: not a readable CSV ({e})") from e
    missing = [c for c in DETECTION_COLUMNS if c not in df.columns]
    if missing:
        raise FileFormatError(
            f"detections {path}: columns {missing} missing; expected {list(DETECTION_COLUMNS)}"
        )
    # blank lines kept as rows above, dropped here: the index stays the line number − 2
    df = df[(df[list(DETECTION_COLUMNS)] != "").any(axis=1)]
    line = df.index.to_numpy() + 2  # the file's line numbers (header = 1)
    names = [c.name for c in rig.cameras]
    problems = []
    num = {
        c: pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        for c in ("frame", "col", "row", "time")
    }
    for c, v in num.items():
        problems += [
            f"line {line[i]}: {c} {df[c].iloc[i]!r} is "
            + ("not finite" if np.isinf(v[i]) or df[c].iloc[i].strip().lower() == "nan" else "not a number")
            for i in np.flatnonzero(~np.isfinite(v))[:20]
        ]
    frac = np.isfinite(num["frame"]) & (num["frame"] != np.round(num["frame"]))
    problems += [
        f"line {line[i]}: frame {df['frame'].iloc[i]!r} is not a whole number"
        for i in np.flatnonzero(frac)[:20]
    ]
    cams = df["camera"].astype(str)
    bad_cam = ~cams.isin(names)
    problems += [
        f"line {line[i]}: camera {cams.iloc[i]!r} is not in the rig {names}"
        for i in np.nonzero(bad_cam.to_numpy())[0][:20]
    ]
    if not problems:  # pixels on the camera's image: (0, 0) the centre of the top-left pixel
        size = np.array([(c.width, c.height) for c in rig.cameras], dtype=float)[
            cams.map(names.index).to_numpy()
        ]
        off = ~(
            (num["col"] >= -0.5)
            & (num["col"] <= size[:, 0] - 0.5)
            & (num["row"] >= -0.5)
            & (num["row"] <= size[:, 1] - 0.5)
        )
        problems += [
            f"line {line[i]}: pixel (col {num['col'][i]:g}, row {num['row'][i]:g}) is off camera "
            f"{cams.iloc[i]!r}'s {size[i, 0]:.0f} × {size[i, 1]:.0f} px image"
            for i in np.flatnonzero(off)[:20]
        ]
    if problems:
        raise FileFormatError(f"detections {path}: " + "; ".join(problems))
    out = pd.DataFrame(
        {
            "frame": num["frame"].astype(int),
            "camera_index": cams.map(names.index).astype(int),
            "col": num["col"],
            "row": num["row"],
            "time_s": num["time"],
        }
    )
    if (out.frame < 0).any() or (out.frame >= n_frames).any():
        raise FileFormatError(f"detections {path}: frame indices must be within 0..{n_frames - 1}")
    return out


def write_mover_layers(path: str | Path, movers: gpd.GeoDataFrame, tracks: gpd.GeoDataFrame) -> Path:
    """Write the ``movers`` and ``tracks`` layers to one GeoPackage (atomic, R-tree)."""
    return write_layers(path, {"movers": movers, "tracks": tracks})
