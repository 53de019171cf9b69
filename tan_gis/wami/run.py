"""WAMI operations on a folder: what ``tan wami calibrate`` and ``tan wami correct`` run.

An io-level module (it reads the WAMI folder, the DB, GCP and detection files, and writes the
corrected rig and the mover layers); the computation is in :mod:`tan_gis.wami.pipeline`,
:mod:`tan_gis.wami.calibrate` and :mod:`tan_gis.wami.movers`.

- :func:`calibrate_dir` → :class:`CalibrationReport`, written by :func:`write_calibration`;
- :func:`correct_dir` → ``(movers, tracks, summary)``, written by :func:`write_correction`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import pandas as pd

from tan_gis._errors import ValidationError
from tan_gis.camera.rig import CameraRig
from tan_gis.progress import ProgressCallback, report
from tan_gis.wami.calibrate import Correspondences, Solution, residual_table, solve_rig
from tan_gis.wami.model import RigCorrection, apply_to_rig
from tan_gis.wami.movers import DetectParams, TrackParams

__all__ = [
    "CalibrationReport",
    "CorrectionSummary",
    "calibrate_dir",
    "correct_dir",
    "detect_dir",
    "write_calibration",
    "write_correction",
]

logger = logging.getLogger(__name__)

RESIDUAL_COLUMNS = ("phase", "camera", "frame", "col", "row", "before_px", "after_px", "inlier")


@dataclass(frozen=True, eq=False)
class CalibrationReport:
    """Outcome of :func:`calibrate_dir`.

    Attributes
    ----------
    rig : CameraRig
        The nominal rig (``rig.json``).
    corrected_rig : CameraRig
        The rig with the corrected mounts (attitude bias folded in, see
        :func:`tan_gis.wami.model.apply_to_rig`); the position bias is in ``correction``.
    correction : RigCorrection
        The final correction (mounts, attitude bias, position bias NED m, covariance).
    solution : Solution
        The final least-squares solution (automatic if a DB was given, else manual).
    residuals : DataFrame
        One row per correspondence and phase: ``phase`` ("manual"/"automatic"), ``camera``,
        ``frame``, ``col``, ``row`` (px), ``before_px``, ``after_px`` (reprojection error norm with
        the nominal and the corrected model, px), ``inlier``.
    counts : dict
        ``frames`` (frame sets used), ``gcps`` (usable GCPs, 0 without), ``gcp_bad_lines``,
        ``correspondences`` (automatic, all found), ``inliers`` (of the final solve).
    consistent : bool
        The cross-camera consistency check of the final solution passed.
    uncalibrated : tuple of str
        Cameras whose mount could not be estimated (no correspondences that passed the checks):
        ``calibrated: false`` in the rig JSON.
    message : str
        The solver's message.
    issues : tuple of str
        Bad GCP lines (each with its line number and reason).
    details : dict
        Per-phase report (passes, per-camera RMS) as written into the rig JSON.
    """

    rig: CameraRig
    corrected_rig: CameraRig
    correction: RigCorrection
    solution: Solution
    residuals: pd.DataFrame
    counts: dict[str, int]
    consistent: bool
    message: str
    issues: tuple[str, ...] = ()
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def uncalibrated(self) -> tuple[str, ...]:
        return self.correction.uncalibrated_cameras

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready report (what goes into ``calibration_report`` of the corrected rig)."""
        return {
            **self.details,
            "counts": dict(self.counts),
            "consistent": self.consistent,
            "uncalibrated_cameras": list(self.uncalibrated),
            "message": self.message,
            "correction": self.correction.summary(),
        }


def _residual_frame(
    phase: str, rig: CameraRig, poses: Any, obs: Correspondences, sol: Solution
) -> pd.DataFrame:
    rows = residual_table(rig, poses, obs, sol)
    df = pd.DataFrame(rows, columns=list(RESIDUAL_COLUMNS[1:]))
    df.insert(0, "phase", phase)
    return df


def calibrate_dir(
    wami_dir: str | Path,
    *,
    db: str | Path | None = None,
    gcps: str | Path | None = None,
    max_frames: int | None = None,
    progress: ProgressCallback | None = None,
) -> CalibrationReport:
    """Calibrate the rig of a WAMI folder from GCPs (phase 1), the reference DB (phase 2), or both.

    Parameters
    ----------
    wami_dir : path
        WAMI folder (``rig.json``, ``nav.csv``, ``frames/``; see :mod:`tan_gis.wami.io`).
    db : path, optional
        Reference DB (GeoPackage) of the area: automatic calibration from its road
        intersections found in every frame (:func:`tan_gis.wami.pipeline.auto_calibrate`).
    gcps : path, optional
        GCP file (CSV ``camera,col,row,lat,lon[,h][,frame]`` or ODM ``gcp_list.txt``): ordinary
        least squares on them; bad lines are reported in ``issues``, never fatal unless fewer
        than 8 points remain. With both, the automatic pass starts from the GCP solution.
    max_frames : int, optional
        Use only frame sets ``0 .. max_frames - 1`` (automatic phase).
    progress : callable, optional
        Progress callback.

    Returns
    -------
    CalibrationReport

    Raises
    ------
    ValidationError
        Neither ``db`` nor ``gcps``; too few usable GCPs or DB correspondences.
    FileFormatError, ReferenceDBError
        Unreadable WAMI folder, GCP file or DB.
    """
    from tan_gis.wami.io import load_map_features, read_frame_gray, read_gcps, read_wami
    from tan_gis.wami.pipeline import auto_calibrate, gcp_correspondences

    if db is None and gcps is None:
        raise ValidationError(
            "WAMI calibration needs a reference DB (automatic) or a GCP file (manual), or both"
        )
    if max_frames is not None and max_frames < 1:
        raise ValidationError(f"max_frames must be ≥ 1, got {max_frames}")
    data = read_wami(wami_dir)
    frames = data.frames if max_frames is None else data.frames[data.frames.frame < max_frames]
    details: dict[str, Any] = {}
    tables: list[pd.DataFrame] = []
    issues: tuple[str, ...] = ()
    counts = {"frames": int(frames.frame.nunique()), "gcps": 0, "gcp_bad_lines": 0}
    initial: RigCorrection | None = None
    sol: Solution | None = None
    if gcps is not None:
        gset = read_gcps(gcps, data.rig)
        issues = tuple(f"{gset.source}: {i}" for i in gset.issues)
        for msg in issues:
            logger.warning(msg)
        obs = gcp_correspondences(gset, data.rig, data.poses)
        report(progress, "wami_manual", 0.0, f"{len(obs)} ground control points")
        sol = solve_rig(data.rig, data.poses, obs, loss="linear")
        initial = sol.correction
        tables.append(_residual_frame("manual", data.rig, data.poses, obs, sol))
        counts.update(gcps=len(obs), gcp_bad_lines=len(issues))
        details["manual"] = {
            "points": len(obs),
            "message": sol.message,
            "per_camera": sol.per_camera,
            "residuals": tables[-1].drop(columns="phase").to_dict("records"),
            "bad_lines": list(issues),
        }
        report(progress, "wami_manual", 1.0, sol.message)
    if db is not None:
        if len(frames) == 0:
            raise ValidationError(f"WAMI folder {wami_dir}: no frames to calibrate from (frames/ is empty)")
        feats = load_map_features(db)
        res = auto_calibrate(
            frames, read_frame_gray, data.rig, data.poses, feats, initial=initial, progress=progress
        )
        sol = res.solution
        tables.append(_residual_frame("automatic", data.rig, data.poses, res.correspondences, sol))
        counts.update(correspondences=len(res.correspondences), inliers=int(sol.inliers.sum()))
        details["automatic"] = {"passes": res.passes, "message": sol.message, "per_camera": sol.per_camera}
    else:
        assert sol is not None
        counts["inliers"] = int(sol.inliers.sum())
    assert sol is not None
    residuals = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame(columns=RESIDUAL_COLUMNS)
    return CalibrationReport(
        rig=data.rig,
        corrected_rig=apply_to_rig(data.rig, sol.correction),
        correction=sol.correction,
        solution=sol,
        residuals=residuals,
        counts=counts,
        consistent=bool(sol.consistent),
        message=sol.message,
        issues=issues,
        details=details,
    )


def write_calibration(result: CalibrationReport, path: str | Path) -> Path:
    """Write the corrected rig JSON (read back by :func:`tan_gis.wami.io.read_corrected_rig`), atomically."""
    from tan_gis.wami.io import write_corrected_rig

    write_corrected_rig(result.rig, result.correction, path, result.as_dict())
    return Path(path)


@dataclass(frozen=True)
class CorrectionSummary:
    """Counts of :func:`correct_dir`.

    Attributes
    ----------
    source : str
        ``"image"`` (frame differencing), ``"csv"`` (a detections file) or ``"table"``.
    corrected : bool
        The rig file carried a correction (False: the uncorrected baseline).
    detections : int
        Detections before merging camera-overlap duplicates.
    movers : int
        Points in the ``movers`` layer (tracked detections; clutter left out).
    tracks : int
        Lines in the ``tracks`` layer.
    frames : int
        Frame sets the detections came from.
    uncalibrated : tuple of str
        Cameras the rig file flags ``calibrated: false`` (nominal mount + shared correction;
        their movers' ``sigma_m`` is that of the mount prior).
    """

    source: str
    corrected: bool
    detections: int
    movers: int
    tracks: int
    frames: int
    uncalibrated: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "corrected": self.corrected,
            "detections": self.detections,
            "movers": self.movers,
            "tracks": self.tracks,
            "frames": self.frames,
            "uncalibrated": list(self.uncalibrated),
        }


DETECTION_TABLE_COLUMNS = ("frame", "camera_index", "col", "row", "time_s")


def _detect(
    data: Any, max_frames: int | None, params: DetectParams | None, progress: ProgressCallback | None
) -> pd.DataFrame:
    from tan_gis.wami.pipeline import detect_all

    frames = data.frames if max_frames is None else data.frames[data.frames.frame < max_frames]
    if len(frames) == 0:
        raise ValidationError(f"WAMI folder {data.root}: no frames to detect movers in")
    return detect_all(frames, data.rig, data.poses, data.times_s, params=params, progress=progress)


def detect_dir(
    wami_dir: str | Path,
    *,
    max_frames: int | None = None,
    params: DetectParams | None = None,
    progress: ProgressCallback | None = None,
) -> pd.DataFrame:
    """Movers detected in the frames of a WAMI folder (registered three-frame differencing).

    Returns
    -------
    DataFrame
        ``frame, camera_index, col, row, time_s`` (pixels: (0, 0) the centre of the top-left
        pixel); pass it to :func:`correct_dir` to geo-code one detection run through several rigs.
    """
    from tan_gis.wami.io import read_wami

    return _detect(read_wami(wami_dir), max_frames, params, progress)


def correct_dir(
    wami_dir: str | Path,
    rig_path: str | Path,
    *,
    detections: str | Path | pd.DataFrame | None = None,
    max_frames: int | None = None,
    detect_params: DetectParams | None = None,
    track_params: TrackParams | None = None,
    progress: ProgressCallback | None = None,
) -> tuple[gpd.GeoDataFrame, gpd.GeoDataFrame, CorrectionSummary]:
    """Detect (or read) movers of a WAMI folder, geo-code them through a rig, track them on the ground.

    Parameters
    ----------
    wami_dir : path
        WAMI folder.
    rig_path : path
        Corrected rig JSON (:func:`write_calibration`) or a plain rig JSON (the nominal
        ``rig.json`` gives the uncorrected baseline).
    detections : path or DataFrame, optional
        CSV ``frame,camera,col,row,time`` from another detector, or a table of
        :func:`detect_dir` (``frame, camera_index, col, row, time_s``); default: registered
        three-frame differencing of the frames (:func:`tan_gis.wami.movers.detect_movers`).
    max_frames : int, optional
        Use only frame sets ``0 .. max_frames - 1`` (image detection).
    detect_params, track_params : optional
        Detector and tracker parameters.
    progress : callable, optional

    Returns
    -------
    movers, tracks : GeoDataFrame
        Layers of :func:`tan_gis.wami.movers.mover_layers` (in the scenario's metric CRS).
    summary : CorrectionSummary

    Raises
    ------
    ValidationError
        The rig's cameras are not those of the folder, or there are no detections.
    """
    from tan_gis.wami.io import read_corrected_rig, read_detections, read_wami
    from tan_gis.wami.movers import mover_layers
    from tan_gis.wami.pipeline import geocode_tracks

    data = read_wami(wami_dir)
    rig, corr = read_corrected_rig(rig_path)
    if [c.name for c in rig.cameras] != [c.name for c in data.rig.cameras]:
        raise ValidationError(
            f"{rig_path}: cameras {[c.name for c in rig.cameras]} are not those of {wami_dir}/rig.json "
            f"({[c.name for c in data.rig.cameras]})"
        )
    if isinstance(detections, pd.DataFrame):
        missing = [c for c in DETECTION_TABLE_COLUMNS if c not in detections.columns]
        if missing:
            raise ValidationError(
                f"detections table: columns {missing} missing, expected {DETECTION_TABLE_COLUMNS}"
            )
        det = detections
        source = "table"
    elif detections is not None:
        det = read_detections(detections, data.rig, len(data.poses))
        source = "csv"
    else:
        det = _detect(data, max_frames, detect_params, progress)
        source = "image"
    if len(det) == 0:
        raise ValidationError(
            f"WAMI folder {wami_dir}: no mover detections"
            + (" (image differencing found none; supply --detections)" if source == "image" else "")
        )
    out = geocode_tracks(rig, corr, data.poses, data.times_s, det, track_params=track_params)
    movers, tracks = mover_layers(
        out["lla"],
        out["raw_lla"],
        out["time_s"],
        out["track_id"],
        out["camera_id"],
        out["sigma_m"],
        out["crs"],
    )
    summary = CorrectionSummary(
        source=source,
        corrected=corr is not None,
        detections=len(det),
        movers=len(movers),
        tracks=len(tracks),
        frames=int(np.unique(det.frame).size),
        uncalibrated=() if corr is None else corr.uncalibrated_cameras,
    )
    if summary.uncalibrated:
        logger.warning(
            "%s: cameras %s are not calibrated (nominal mount + shared correction)",
            rig_path,
            list(summary.uncalibrated),
        )
    report(progress, "wami_correct", 1.0, f"{summary.movers} movers in {summary.tracks} tracks")
    return movers, tracks, summary


def write_correction(path: str | Path, movers: gpd.GeoDataFrame, tracks: gpd.GeoDataFrame) -> Path:
    """Write layers ``movers`` and ``tracks`` to one GeoPackage (atomic, R-tree)."""
    from tan_gis.wami.io import write_mover_layers

    return write_mover_layers(path, movers, tracks)
