"""The two WAMI operations behind ``tan wami calibrate`` and ``tan wami correct``.

:func:`calibrate` (phase 1 with GCPs, phase 2 automatic) and :func:`correct` (detections →
geo-corrected movers and tracks) take a WAMI folder read by :func:`tan_gis.wami.io.read_wami`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import pixel_to_ground
from tan_gis.camera.rig import CameraRig
from tan_gis.frames.crs import metric_crs_for
from tan_gis.frames.geodetic import geodetic_to_ecef
from tan_gis.frames.pose import Pose
from tan_gis.progress import ProgressCallback, report
from tan_gis.wami.calibrate import Correspondences, Solution, solve_rig
from tan_gis.wami.correspond import MapFeatures, MatchParams, frame_correspondences
from tan_gis.wami.gcps import GcpSet, check_location
from tan_gis.wami.model import MOUNT_PRIOR_SIGMA_DEG, RigCorrection, apply_to_pose, apply_to_rig, geocode
from tan_gis.wami.movers import DetectParams, TrackParams, merge_duplicates, track_movers

__all__ = [
    "AutoResult",
    "auto_calibrate",
    "detect_all",
    "gcp_correspondences",
    "geocode_sigma_m",
    "geocode_tracks",
    "wide_search_radius_m",
]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]


def gcp_correspondences(
    gcps: GcpSet, rig: CameraRig, poses: Sequence[Pose], *, min_points: int = 8
) -> Correspondences:
    """GCPs as correspondences, after checking their number and location.

    Raises
    ------
    ValidationError
        Fewer than ``min_points`` usable points (every bad line is listed), frames without a
        pose, or points far from the imaged area (a wrong CRS header, see
        :func:`tan_gis.wami.gcps.check_location`).
    """
    p0 = poses[0]
    where = check_location(gcps, p0.lat_deg, p0.lon_deg, max_km=max(20.0, p0.alt_m / 100.0))
    if where:
        raise ValidationError(where + ("\n" + gcps.report() if gcps.issues else ""))
    pts = gcps.points
    if len(pts) < min_points:
        raise ValidationError(
            f"{gcps.source}: {len(pts)} usable ground control points, at least {min_points} needed"
            + ("; problems:\n" + gcps.report() if gcps.issues else "")
        )
    if (pts.frame >= len(poses)).any():
        raise ValidationError(
            f"{gcps.source}: GCP frames go up to {int(pts.frame.max())}, nav.csv has {len(poses)} poses"
        )
    names = [c.name for c in rig.cameras]
    return Correspondences(
        pts.camera.map(names.index).to_numpy(),
        pts.frame.to_numpy(),
        pts[["col", "row"]].to_numpy(float),
        pts[["lat_deg", "lon_deg", "h_m"]].to_numpy(float),
    )


@dataclass(frozen=True, eq=False)
class AutoResult:
    """Result of :func:`auto_calibrate`: the final solution, the correspondences and per-pass counts."""

    solution: Solution
    correspondences: Correspondences
    passes: list[dict[str, Any]]


def _correspondences(
    frames: pd.DataFrame,
    read: Any,
    rig: CameraRig,
    corr: RigCorrection,
    poses: Sequence[Pose],
    feats: MapFeatures,
    params: MatchParams,
    progress: ProgressCallback | None,
    stage: str,
) -> Correspondences:
    fixed = apply_to_rig(rig, corr)
    parts = []
    rng = np.random.default_rng(0)
    for n, r in enumerate(frames.itertuples()):
        pose = apply_to_pose(poses[int(r.frame)], corr.position_ned_m)
        parts.append(
            frame_correspondences(
                read(r.path),
                fixed.cameras[int(r.camera_index)],
                int(r.camera_index),
                int(r.frame),
                pose,
                feats,
                params,
                rng=rng,
            )
        )
        report(progress, stage, (n + 1) / len(frames), f"{sum(len(p) for p in parts)} correspondences")
    return Correspondences.concat(parts)


def _drop_inconsistent(
    rig: CameraRig,
    poses: Sequence[Pose],
    obs: Correspondences,
    sol: Solution,
    initial: RigCorrection | None,
    *,
    max_drops: int = 3,
) -> tuple[Solution, Correspondences, list[str]]:
    """Drop the camera that fails the cross-camera check (largest correction / worst fit) and re-solve.

    At most ``max_drops`` cameras; returns the last solution, the correspondences it used and
    the names dropped (their mounts are then held at zero by the prior: flagged uncalibrated).
    """
    dropped: list[str] = []
    for _ in range(max_drops):
        if sol.consistent:
            break
        w = np.degrees(np.linalg.norm(sol.correction.mount_rotvec_rad, axis=1))
        rms = np.array([v["rms_after_px"] for v in sol.per_camera.values()])
        worst = int(np.nanargmax(np.where(np.isfinite(rms), rms, 0) + w * 100))
        keep = obs.camera_index != worst
        if np.bincount(obs.camera_index[keep], minlength=len(rig)).max(initial=0) < 3:
            break  # nothing left to solve: keep the inconsistent solution and say so
        dropped.append(rig.cameras[worst].name)
        obs = obs.subset(keep)
        sol = solve_rig(rig, poses, obs, initial=initial)
    return sol, obs, dropped


def auto_calibrate(
    frames: pd.DataFrame,
    read: Any,
    rig: CameraRig,
    poses: Sequence[Pose],
    feats: MapFeatures,
    *,
    initial: RigCorrection | None = None,
    first_frames: int = 4,
    params: MatchParams | None = None,
    fine_search_m: float = 15.0,
    progress: ProgressCallback | None = None,
) -> AutoResult:
    """Phase 2: calibrate from DB road intersections found in the frames.

    Pass 1 matches the first ``first_frames`` frame sets with a wide search (``params.search_m``)
    and solves; cameras whose correspondences fail the cross-camera check (a correction above
    2° or a poor fit: a whole-frame match one street-grid period off) are dropped from it and the
    rest re-solved. Pass 2 re-predicts *every* frame through that solution: cameras solved in
    pass 1 are matched with a search of only ``fine_search_m`` (no grid ambiguity left); the
    others (no or dropped pass-1 correspondences) keep an unknown mount error on top of the
    pass-1 shared bias — the bias even carries the mean of the solved cameras' mount errors
    (gauge ``Σ ω = 0``) — so they are searched wide again (``params.search_m``). All cameras
    are then solved jointly (shared attitude and position bias, per-camera mounts, soft-L1
    loss) from the pass-1 solution; a camera failing the cross-camera check is dropped again.

    A camera left without correspondences is flagged ``calibrated = False`` in the
    correction: it keeps its nominal mount plus the shared correction (the model of smaller
    expected error, see :func:`tan_gis.wami.model.mark_uncalibrated`) and the mount prior as
    its uncertainty.

    Parameters
    ----------
    frames : DataFrame
        ``frame, camera_index, path`` rows (:attr:`tan_gis.wami.io.WamiData.frames`).
    read : callable
        ``read(path) -> (H, W) uint8`` grey frame.
    rig, poses : CameraRig, sequence of Pose
        Nominal rig and recorded poses.
    feats : MapFeatures
        DB roads and intersections.
    initial : RigCorrection, optional
        Starting model (e.g. a GCP solution); default nominal.
    first_frames : int
        Frame sets of pass 1.
    params : MatchParams, optional
        Correspondence search (``search_m`` is the wide radius, metres).
    fine_search_m : float
        Search radius (metres) of pass 2 for cameras solved in pass 1.
    progress : callable, optional

    Returns
    -------
    AutoResult
        ``passes``: per pass the frame sets, points, ``dropped_cameras``; pass 2 also
        ``wide_search_cameras`` and ``uncalibrated_cameras``.
    """
    p = MatchParams() if params is None else params
    corr = RigCorrection.zero(rig) if initial is None else initial
    passes: list[dict[str, Any]] = []
    sets = sorted(frames.frame.unique())[:first_frames]
    first = frames[frames.frame.isin(sets)]
    obs1 = _correspondences(first, read, rig, corr, poses, feats, p, progress, "wami_match_coarse")
    if len(obs1) < 6:
        which = f"the first {len(sets)}" if len(sets) == first_frames else f"all {len(sets)}"
        raise ValidationError(
            f"automatic calibration: only {len(obs1)} DB intersections found in {which} frame sets; "
            "is the DB of this area?"
        )
    sol = solve_rig(rig, poses, obs1, initial=initial)
    sol, obs1, dropped = _drop_inconsistent(rig, poses, obs1, sol, initial)
    trusted = np.array(sol.correction.calibrated_flags) & np.array(
        [c.name not in dropped for c in rig.cameras]
    )
    passes.append(
        {"pass": 1, "frames": int(first.frame.nunique()), "points": len(obs1), "dropped_cameras": dropped}
    )
    fine = replace(p, search_m=fine_search_m)
    cam_of = frames.camera_index.to_numpy(int)
    is_trusted = trusted[cam_of]
    wide = [c.name for c, t in zip(rig.cameras, trusted, strict=True) if not t]
    parts = [
        _correspondences(
            frames[is_trusted], read, rig, sol.correction, poses, feats, fine, progress, "wami_match_fine"
        )
    ]
    radii: dict[str, float] = {}
    for i in np.nonzero(~trusted)[0]:
        rows = frames[cam_of == i]
        if len(rows) == 0:
            continue
        radius = wide_search_radius_m(
            rig.cameras[int(i)],
            apply_to_pose(poses[int(rows.frame.iloc[0])], sol.correction.position_ned_m),
            height_m=float(np.median(feats.intersections_lla[:, 2])) if len(feats.intersections_lla) else 0.0,
            n_solved=int(trusted.sum()),
            max_m=p.search_m,
            min_m=fine_search_m,
        )
        radii[rig.cameras[int(i)].name] = round(radius, 1)
        parts.append(
            _correspondences(
                rows,
                read,
                rig,
                sol.correction,
                poses,
                feats,
                replace(p, search_m=radius),
                progress,
                "wami_match_wide",
            )
        )
    obs2 = Correspondences.concat(parts)
    if len(obs2) < 6:
        raise ValidationError(f"automatic calibration: only {len(obs2)} correspondences in the fine pass")
    sol2 = solve_rig(rig, poses, obs2, initial=sol.correction)
    sol2, obs2, dropped2 = _drop_inconsistent(rig, poses, obs2, sol2, sol.correction)
    uncal = list(sol2.correction.uncalibrated_cameras)
    if uncal:
        logger.warning(
            "automatic calibration: cameras %s have no usable correspondences: nominal mount + shared correction",
            uncal,
        )
    passes.append(
        {
            "pass": 2,
            "frames": int(frames.frame.nunique()),
            "points": int(sol2.inliers.sum()),
            "wide_search_cameras": wide,
            "wide_search_radius_m": radii,
            "dropped_cameras": dropped2,
            "uncalibrated_cameras": uncal,
        }
    )
    return AutoResult(sol2, obs2, passes)


def wide_search_radius_m(
    camera: Any,
    pose: Pose,
    *,
    height_m: float,
    n_solved: int,
    max_m: float,
    min_m: float,
    k: float = 3.5,
    mount_sigma_deg: float = MOUNT_PRIOR_SIGMA_DEG,
) -> float:
    """Search radius (metres) for a camera that pass 1 could not solve, once the shared bias is known.

    Its prediction is then off by its own mount error against the mean of the ``n_solved``
    solved cameras' (see :func:`tan_gis.wami.model.mark_uncalibrated`): 1-σ per axis
    ``σ √(1 + 1/n_solved)`` radians times the slant range to the ground at the image centre.
    The radius is ``k`` of those σ (3.5 σ holds 99.8 % of a circular 2-D normal), clipped to
    ``[min_m, max_m]``. A radius sized by what is still unknown, not the pass-1 radius: over a
    street grid a search wider than half a block period finds the grid shifted by one block as
    a second, equally good match and is refused (at 1.5 km and 1.5 m GSD that left 3 of 6
    cameras uncalibrated).
    """
    c = ((camera.width - 1) / 2.0, (camera.height - 1) / 2.0)
    g = pixel_to_ground(camera, pose, [c], height_m=height_m)
    xyz = geodetic_to_ecef(g[:, 0], g[:, 1], g[:, 2])[0]
    slant = float(np.linalg.norm(xyz - pose.position_ecef))
    if not np.isfinite(slant):
        return max_m
    sigma = np.radians(mount_sigma_deg) * np.sqrt(1.0 + 1.0 / max(n_solved, 1)) * slant
    return float(np.clip(k * sigma, min_m, max_m))


def geocode_sigma_m(
    rig: CameraRig, corr: RigCorrection | None, pose: Pose, *, height_m: float = 0.0
) -> Array:
    """1-sigma horizontal geo-coding uncertainty (m) at each camera's image centre.

    Propagates the correction's covariance (or, for the nominal model or a correction without
    one, a prior of :data:`~tan_gis.wami.model.MOUNT_PRIOR_SIGMA_DEG` per mount axis, 0.3°
    attitude and 30 m position: the scenario's error ranges) through the numerical Jacobian of
    the ground point with respect to the parameters. Cameras flagged uncalibrated carry the
    mount prior in the covariance (:func:`tan_gis.wami.model.mark_uncalibrated`), so their
    σ is that of an unknown mount, not of the fit.

    Parameters
    ----------
    rig : CameraRig
        Nominal rig.
    corr : RigCorrection or None
        Correction (None: the nominal model).
    pose : Pose
        Recorded pose at which to evaluate.
    height_m : float
        Ground height, metres.

    Returns
    -------
    (n_cameras,) ndarray
        Horizontal 1-sigma (m): ``sqrt(trace(C) / 2)`` of the 2×2 ground covariance.
    """
    n = len(rig)
    base = RigCorrection.zero(rig) if corr is None else corr
    if corr is not None and corr.covariance is not None:
        cov = corr.covariance
    else:
        cov = np.diag(
            np.r_[
                np.full(3 * n, np.radians(MOUNT_PRIOR_SIGMA_DEG)),
                np.full(3, np.radians(0.3)),
                np.full(3, 30.0),
            ]
            ** 2
        )
    x0 = base.as_vector()
    names = list(base.camera_names)
    crs = metric_crs_for(pose.lat_deg, pose.lon_deg)
    from tan_gis.frames.crs import to_projected

    def ground(x: Array) -> Array:
        c = RigCorrection.from_vector(names, x)
        r = apply_to_rig(rig, c)
        ps = apply_to_pose(pose, c.position_ned_m)
        pts = np.array(
            [
                pixel_to_ground(cam, ps, [[(cam.width - 1) / 2, (cam.height - 1) / 2]], height_m=height_m)[0]
                for cam in r.cameras
            ]
        )
        e, nn = to_projected(pts[:, 0], pts[:, 1], crs)
        return np.column_stack([e, nn])

    g0 = ground(x0)
    J = np.zeros((n, 2, x0.size))
    for j in range(x0.size):
        h = 1e-6 if j < 3 * n + 3 else 1e-2
        dx = np.zeros_like(x0)
        dx[j] = h
        J[:, :, j] = (ground(x0 + dx) - g0) / h
    C = np.einsum("nij,jk,nlk->nil", J, cov, J)
    return np.asarray(np.sqrt(np.clip(np.trace(C, axis1=1, axis2=2) / 2, 0, None)), dtype=float)


def geocode_tracks(
    rig: CameraRig,
    corr: RigCorrection | None,
    poses: Sequence[Pose],
    times_s: Sequence[float],
    detections: pd.DataFrame,
    *,
    height_m: float = 0.0,
    track_params: TrackParams | None = None,
) -> dict[str, Any]:
    """Geo-code detections (corrected and raw), merge camera-overlap duplicates, track on the ground.

    ``detections`` has ``frame, camera_index, col, row, time_s``. Returns arrays (per merged
    detection): ``lla``, ``raw_lla``, ``time_s``, ``track_id``, ``camera_id``, ``sigma_m``, and
    the CRS they were tracked in.
    """
    if len(detections) == 0:
        raise ValidationError("no detections to geo-code")
    ci = detections.camera_index.to_numpy(int)
    fi = detections.frame.to_numpy(int)
    px = detections[["col", "row"]].to_numpy(float)
    lla = geocode(rig, corr, poses, ci, fi, px, height_m=height_m)
    raw = geocode(rig, None, poses, ci, fi, px, height_m=height_m)
    crs = metric_crs_for(poses[0].lat_deg, poses[0].lon_deg)
    from tan_gis.frames.crs import to_projected

    ok = np.all(np.isfinite(lla[:, :2]), axis=1)
    e, n = to_projected(
        np.where(ok, lla[:, 0], poses[0].lat_deg), np.where(ok, lla[:, 1], poses[0].lon_deg), crs
    )
    xy = np.column_stack([e, n])
    tp = TrackParams() if track_params is None else track_params
    lab = merge_duplicates(xy, fi, tp.merge_m)
    _, first = np.unique(lab, return_index=True)
    groups = lab[first]
    # Merged detection: mean position of its members; camera of the first.
    inv = np.searchsorted(groups, lab)
    cnt = np.bincount(inv)
    mxy = np.column_stack([np.bincount(inv, xy[:, 0]), np.bincount(inv, xy[:, 1])]) / cnt[:, None]
    mlla = np.column_stack([np.bincount(inv, lla[:, k]) for k in range(3)]) / cnt[:, None]
    mraw = np.column_stack([np.bincount(inv, raw[:, k]) for k in range(3)]) / cnt[:, None]
    mf = fi[first]
    tid = track_movers(mxy, mf, times_s, tp)
    tid[~ok[first]] = -1
    sig = geocode_sigma_m(rig, corr, poses[0], height_m=height_m)
    names = np.array([c.name for c in rig.cameras], dtype=object)
    return {
        "lla": mlla,
        "raw_lla": mraw,
        "time_s": detections.time_s.to_numpy(float)[first],
        "frame": mf,
        "track_id": tid,
        "camera_id": names[ci[first]],
        "sigma_m": sig[ci[first]],
        "crs": crs,
    }


def rotation_error_deg(a: Array, b: Array) -> Array:
    """Angle (degrees) between rotation matrices ``a`` and ``b`` ``(n, 3, 3)``."""
    return np.asarray(
        np.degrees(Rotation.from_matrix(np.einsum("nji,njk->nik", a, b)).magnitude()), dtype=float
    )


def detect_all(
    frames: pd.DataFrame,
    rig: CameraRig,
    poses: Sequence[Pose],
    times_s: Sequence[float],
    *,
    read: Any = None,
    params: DetectParams | None = None,
    progress: ProgressCallback | None = None,
) -> pd.DataFrame:
    """Run :func:`tan_gis.wami.movers.detect_movers` on every camera's frame sequence.

    Returns detections ``frame, camera_index, col, row, time_s``.
    """
    from tan_gis.wami.io import read_frame_gray
    from tan_gis.wami.movers import detect_movers

    read = read_frame_gray if read is None else read
    out = []
    cams = sorted(frames.camera_index.unique())
    for n, ci in enumerate(cams):
        f = frames[frames.camera_index == ci].sort_values("frame")
        imgs = [read(p) for p in f.path]
        idx = f.frame.to_numpy(int)
        d = detect_movers(imgs, rig.cameras[int(ci)], [poses[int(k)] for k in idx], params=params)
        if len(d):
            fr = idx[d.frame.to_numpy(int)]
            out.append(
                pd.DataFrame(
                    {
                        "frame": fr,
                        "camera_index": int(ci),
                        "col": d.col,
                        "row": d.row,
                        "time_s": np.asarray(times_s, dtype=float)[fr],
                    }
                )
            )
        report(progress, "wami_detect", (n + 1) / len(cams), f"camera {rig.cameras[int(ci)].name}")
    cols = ["frame", "camera_index", "col", "row", "time_s"]
    return pd.concat(out, ignore_index=True)[cols] if out else pd.DataFrame(columns=cols)
