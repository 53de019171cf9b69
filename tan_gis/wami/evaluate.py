"""Evaluation of WAMI geo-coding and detection against a simulated truth (pure functions).

Mover error is measured one way everywhere (benchmark, demo): every truth mover at every frame
time is projected through the *true* model into each camera that sees it (plus detector noise,
default 0.3 px), geo-coded back through the model under test with the *recorded* navigation,
and compared with the truth on the ground (:func:`mover_sightings`, :func:`mover_errors`).

Detection is scored by matching detections to truth movers of the same frame on the ground
(Hungarian assignment within a radius, :func:`detection_metrics`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import world_to_pixel
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.crs import metric_crs_for, to_projected
from tan_gis.frames.pose import Pose
from tan_gis.wami.calibrate import Correspondences
from tan_gis.wami.model import RigCorrection, geocode, ground_distance_m

__all__ = [
    "DetectionMetrics",
    "detection_metrics",
    "mover_errors",
    "mover_sightings",
    "score_detector",
    "truth_at_frames",
]

Array = NDArray[np.float64]


def truth_at_frames(truth: pd.DataFrame, times_s: ArrayLike, *, tol_s: float = 1e-3) -> pd.DataFrame:
    """Rows of ``movers_truth.csv`` at the frame times, with a ``frame`` column.

    Parameters
    ----------
    truth : DataFrame
        ``time_s, mover_id, lat_deg, lon_deg``.
    times_s : (n_frames,) array_like
        Frame times, seconds.
    tol_s : float
        Largest time difference to a frame time, seconds.

    Returns
    -------
    DataFrame
        The matching rows plus ``frame`` (index into ``times_s``) and ``speed_mps`` (from the
        mover's neighbouring samples).
    """
    t = np.asarray(times_s, dtype=float).ravel()
    tt = truth.time_s.to_numpy(float)
    k = np.clip(np.searchsorted(t, tt), 0, t.size - 1)
    k = np.where((k > 0) & (np.abs(t[k - 1] - tt) < np.abs(t[k] - tt)), k - 1, k)
    ok = np.abs(t[k] - tt) <= tol_s
    out = truth.copy()
    out["frame"] = k
    # Speed from the truth samples (central differences per mover, projected metres).
    crs = metric_crs_for(float(truth.lat_deg.mean()), float(truth.lon_deg.mean()))
    x, y = to_projected(truth.lat_deg.to_numpy(float), truth.lon_deg.to_numpy(float), crs)
    out["_x"], out["_y"] = np.asarray(x), np.asarray(y)
    out = out.sort_values(["mover_id", "time_s"])
    speed = np.zeros(len(out))
    for _, g in out.groupby("mover_id", sort=False):
        if len(g) < 2:
            continue
        ts = g.time_s.to_numpy(float)
        vx = np.gradient(g._x.to_numpy(), ts)
        vy = np.gradient(g._y.to_numpy(), ts)
        speed[out.index.get_indexer(g.index)] = np.hypot(vx, vy)
    out["speed_mps"] = speed
    out = out.sort_index().drop(columns=["_x", "_y"])
    return out.loc[ok].reset_index(drop=True)


def mover_sightings(
    true_rig: CameraRig,
    true_poses: Sequence[Pose],
    times_s: ArrayLike,
    truth: pd.DataFrame,
    *,
    noise_px: float = 0.3,
    min_speed_mps: float = 0.0,
    rng: np.random.Generator | None = None,
) -> Correspondences:
    """Truth movers as they appear in every camera that sees them.

    Parameters
    ----------
    true_rig : CameraRig
        The true rig (mount errors included).
    true_poses : sequence of Pose
        True pose per frame.
    times_s : (n_frames,) array_like
        Frame times, seconds.
    truth : DataFrame
        ``time_s, mover_id, lat_deg, lon_deg`` (on the 0 m ground).
    noise_px : float
        1-sigma Gaussian detector noise added to the pixels.
    min_speed_mps : float
        Leave out movers slower than this (a differencing detector cannot see stopped ones).
    rng : numpy Generator, optional
        Noise source (default seeded 0).

    Returns
    -------
    Correspondences
        ``camera_index``, ``frame_index``, ``pixels`` (col, row; with noise) and ``lla`` (truth).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    at = truth_at_frames(truth, times_s)
    at = at[at.speed_mps >= min_speed_mps]
    ci: list[NDArray[np.int64]] = []
    fi: list[NDArray[np.int64]] = []
    px: list[Array] = []
    g: list[Array] = []
    for k, grp in at.groupby("frame", sort=True):
        lla = np.column_stack([grp.lat_deg, grp.lon_deg, np.zeros(len(grp))])
        for i, cam in enumerate(true_rig.cameras):
            p = world_to_pixel(cam, true_poses[int(k)], lla)
            ok = np.all(np.isfinite(p), axis=1)
            ok &= (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] <= cam.width - 1) & (p[:, 1] <= cam.height - 1)
            n = int(ok.sum())
            ci.append(np.full(n, i, dtype=np.int64))
            fi.append(np.full(n, int(k), dtype=np.int64))
            px.append(p[ok] + rng.normal(0.0, noise_px, (n, 2)))
            g.append(lla[ok])
    if not px or sum(len(p) for p in px) == 0:
        raise ValidationError("mover_sightings: no truth mover is seen by any camera at the frame times")
    return Correspondences(np.concatenate(ci), np.concatenate(fi), np.vstack(px), np.vstack(g))


def mover_errors(
    rig: CameraRig, corr: RigCorrection | None, poses: Sequence[Pose], sightings: Correspondences
) -> Array:
    """Horizontal geo-coding error (m) of every sighting through ``rig`` + ``corr`` and the recorded ``poses``.

    Returns
    -------
    (N,) ndarray
        Distance to the truth, metres; NaN where the ray misses the ground.
    """
    gc = geocode(rig, corr, poses, sightings.camera_index, sightings.frame_index, sightings.pixels)
    return ground_distance_m(gc, sightings.lla)


@dataclass(frozen=True)
class DetectionMetrics:
    """Detections scored against the truth movers on the ground.

    Attributes
    ----------
    truth_visible : int
        Truth (mover, frame) pairs in the scored frames that some camera sees.
    detected : int
        Of those, matched to a detection within ``match_m``.
    detections : int
        Detections scored.
    clutter : int
        Detections matched to no truth mover.
    rate : float
        ``detected / truth_visible`` (NaN without truth).
    clutter_fraction : float
        ``clutter / detections`` (NaN without detections).
    clutter_per_frame : float
        Clutter per scored frame set.
    median_error_m : float
        Median distance of the matched detections to their truth, metres.
    """

    truth_visible: int
    detected: int
    detections: int
    clutter: int
    rate: float
    clutter_fraction: float
    clutter_per_frame: float
    median_error_m: float

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


def detection_metrics(
    det_lla: ArrayLike,
    det_frame: ArrayLike,
    sightings: Correspondences,
    *,
    match_m: float = 6.0,
    frames: ArrayLike | None = None,
) -> DetectionMetrics:
    """Score geo-coded detections against truth movers per frame (one-to-one, Hungarian).

    Parameters
    ----------
    det_lla : (N, 3) array_like
        Detections on the ground (lat_deg, lon_deg, h_m), geo-coded through the model under test.
    det_frame : (N,) array_like of int
        Frame of each detection.
    sightings : Correspondences
        Truth sightings (:func:`mover_sightings`); a mover seen by two cameras counts once.
    match_m : float
        Largest detection–truth distance of a match, metres (include the model's geo-coding
        error: score corrected detections, or raise it for uncorrected ones).
    frames : (F,) array_like of int, optional
        Frames to score (default: those with detections); others are ignored.
    """
    d = np.asarray(det_lla, dtype=float).reshape(-1, 3)
    df = np.asarray(det_frame, dtype=np.int64).ravel()
    fr = np.unique(df) if frames is None else np.unique(np.asarray(frames, dtype=np.int64))
    tl = sightings.lla
    key = pd.DataFrame({"f": sightings.frame_index, "la": tl[:, 0], "lo": tl[:, 1]}).drop_duplicates()
    key = key[key.f.isin(fr)]
    crs = metric_crs_for(float(tl[:, 0].mean()), float(tl[:, 1].mean()))
    tx, ty = to_projected(key.la.to_numpy(), key.lo.to_numpy(), crs)
    sel = np.isin(df, fr) & np.all(np.isfinite(d[:, :2]), axis=1)
    dx, dy = to_projected(d[sel, 0], d[sel, 1], crs)
    dfs = df[sel]
    tf = key.f.to_numpy()
    detected, errs = 0, []
    for f in fr:
        a = np.nonzero(tf == f)[0]
        b = np.nonzero(dfs == f)[0]
        if a.size == 0 or b.size == 0:
            continue
        cost = np.hypot(
            np.asarray(tx)[a][:, None] - np.asarray(dx)[b][None],
            np.asarray(ty)[a][:, None] - np.asarray(dy)[b][None],
        )
        r, c = linear_sum_assignment(np.where(cost <= match_m, cost, 1e9))
        good = cost[r, c] <= match_m
        detected += int(good.sum())
        errs += list(cost[r, c][good])
    n_truth, n_det = len(key), int(sel.sum())
    clutter = n_det - detected
    return DetectionMetrics(
        truth_visible=n_truth,
        detected=detected,
        detections=n_det,
        clutter=clutter,
        rate=detected / n_truth if n_truth else float("nan"),
        clutter_fraction=clutter / n_det if n_det else float("nan"),
        clutter_per_frame=clutter / fr.size if fr.size else float("nan"),
        median_error_m=float(np.median(errs)) if errs else float("nan"),
    )


def score_detector(
    true_rig: CameraRig,
    true_poses: Sequence[Pose],
    times_s: ArrayLike,
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    *,
    n_frames: int,
    min_speed_mps: float = 3.0,
) -> DetectionMetrics:
    """The image detector on its own: detections (``frame``, ``camera_index``, ``col``, ``row``)
    geo-coded through the *true* rig and poses, against truth movers faster than
    ``min_speed_mps`` (m/s), in the frames that have a neighbour on both sides (three-frame
    differencing sees nothing in the first and last)."""
    moving = mover_sightings(true_rig, true_poses, times_s, truth, noise_px=0.0, min_speed_mps=min_speed_mps)
    lla = geocode(
        true_rig,
        None,
        true_poses,
        detections.camera_index,
        detections.frame,
        detections[["col", "row"]].to_numpy(float),
    )
    return detection_metrics(lla, detections.frame.to_numpy(), moving, frames=range(1, n_frames - 1))
