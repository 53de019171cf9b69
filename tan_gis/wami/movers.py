"""Movers: detection by registered three-frame differencing, tracking on the ground, mover layers.

Detection (per camera, frame k): frames k−1 and k+1 of the same camera are warped onto frame k
by the ground-plane homography of the model (pixels of k → ground → pixels of k±1), refined
by image alignment, and a pixel moves when it differs from *both*: a vehicle shows at its
position at time k only, not where it was or will be.

- Registration: the model homography is off by several pixels at 5 km (the mount and attitude
  errors turn with the aircraft's heading), which turns every edge into a difference; an
  ECC alignment (``cv2.findTransformECC``, translation) of the reduced frames removes it
  (``align_px``). At 5 km / 0.9 m GSD this took the clutter from ~7 700 to a few blobs per
  frame set.
- The rest of the misregistration (a fraction of a pixel) is absorbed by comparing a pixel of
  ``I_k`` with the grey-level *range* of the warped neighbour over a ``(2 tolerance_px + 1)²``
  window (erosion/dilation): only a value outside it counts
  (``max(I_k − max W, min W − I_k, 0)``), after a slight blur (``smooth_px``) against the
  aliasing of thin lane markings.
- Hysteresis: blobs are the regions above ``grow_threshold`` holding a pixel above
  ``threshold``; they are kept when their ground area is within ``area_m2`` and their
  bounding box within ``max_length_m`` (sizes in metres from the GSD at the frame centre).

Tracking is done on the ground (metres in a projected CRS), so a vehicle crossing from one
camera into the next keeps its track: detections of one frame closer than ``merge_m`` (the
same vehicle in two overlapping cameras) are merged, then constant-velocity Kalman tracks
(``filterpy``) are associated to detections by the Hungarian method
(``scipy.optimize.linear_sum_assignment``) within a gate. Track ids are stable and increasing;
tracks with fewer than ``min_hits`` detections are dropped as clutter.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import geopandas as gpd
import numpy as np
import pandas as pd
import shapely
from filterpy.kalman import KalmanFilter
from numpy.typing import NDArray
from pyproj import CRS
from scipy.optimize import linear_sum_assignment

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, gsd_at_pixel, pixel_to_ground, world_to_pixel
from tan_gis.frames.crs import to_projected
from tan_gis.frames.pose import Pose

__all__ = [
    "DetectParams",
    "TrackParams",
    "detect_movers",
    "mover_layers",
    "track_movers",
]

Array = NDArray[np.float64]

#: ``time`` of the layers is this instant plus ``time_s`` (the scenario has no absolute clock).
EPOCH = dt.datetime(2024, 1, 1, tzinfo=dt.UTC)


@dataclass(frozen=True)
class DetectParams:
    """Detection parameters.

    Attributes
    ----------
    threshold : float
        Grey-level difference (0–255) of a moving pixel beyond the neighbour's local range.
    area_m2 : (float, float)
        Ground area range of a vehicle blob, m² (a car is 4.6 × 1.9 m plus its shadow).
    tolerance_px : int
        Registration tolerance: half-size of the window over which the warped neighbour's
        grey-level range is taken, pixels (0: plain absolute difference).
    align_px : int
        Refine the model homography between neighbouring frames by a shift found by image
        alignment (ECC) on frames reduced to this many pixels across; 0 uses the model
        homography alone.
    grow_threshold : float or None
        Hysteresis: a blob is the connected region of pixels above this difference that holds
        at least one pixel above ``threshold`` (None: ``threshold`` alone). Gives whole vehicle
        blobs (area, centroid) from a few strong pixels.
    max_length_m : float
        Largest side of a blob's bounding box on the ground, metres (a truck and its shadow).
    smooth_px : float
        Gaussian blur (sigma, pixels) of the frames before differencing: thin bright lines
        (lane markings) resampled at another sub-pixel phase otherwise differ by tens of grey
        levels even within the tolerance window; 0 turns it off.

    The defaults were chosen on the seed-0 scenarios at 2 km / 1 m and 5 km / 0.9 m GSD
    (``benchmarks/bench_wami.py``; docs/wami.md gives the before/after numbers).
    """

    threshold: float = 15.0
    area_m2: tuple[float, float] = (2.0, 40.0)
    tolerance_px: int = 1
    align_px: int = 256
    grow_threshold: float | None = 8.0
    max_length_m: float = 15.0
    smooth_px: float = 0.7

    def __post_init__(self) -> None:
        lo, hi = self.area_m2
        if not (0 <= lo < hi) or self.threshold <= 0 or not (0 <= self.tolerance_px <= 5):
            raise ValidationError(
                f"DetectParams: need threshold > 0, 0 ≤ area_m2[0] < area_m2[1], 0 ≤ tolerance_px ≤ 5; "
                f"got {self.threshold}, {self.area_m2}, {self.tolerance_px}"
            )
        if self.grow_threshold is not None and not (0 < self.grow_threshold <= self.threshold):
            raise ValidationError(
                f"DetectParams: grow_threshold must be within 0 and threshold ({self.threshold}), "
                f"got {self.grow_threshold}"
            )
        if self.align_px < 0 or self.max_length_m <= 0:
            raise ValidationError(
                f"DetectParams: need align_px ≥ 0 and max_length_m > 0, got {self.align_px}, {self.max_length_m}"
            )


def _homography(cam: CameraModel, pose_to: Pose, pose_from: Pose, height_m: float) -> Array | None:
    """Homography mapping pixels of ``pose_to``'s frame to pixels of ``pose_from``'s frame (ground plane)."""
    u = np.linspace(0, cam.width - 1, 5)
    v = np.linspace(0, cam.height - 1, 5)
    uu, vv = np.meshgrid(u, v)
    px = np.column_stack([uu.ravel(), vv.ravel()])
    g = pixel_to_ground(cam, pose_to, px, height_m=height_m)
    q = world_to_pixel(cam, pose_from, g)
    ok = np.all(np.isfinite(q), axis=1)
    if ok.sum() < 4:
        return None
    H, _ = cv2.findHomography(px[ok], q[ok], 0)
    return None if H is None else np.asarray(H, dtype=float)


def _scaling(scale: float) -> Array:
    """Pixel (col, row) of a frame → pixel of the frame resized by ``scale`` (pixel centres kept)."""
    o = 0.5 * scale - 0.5
    return np.array([[scale, 0.0, o], [0.0, scale, o], [0.0, 0.0, 1.0]])


def _refine_homography(cur: NDArray[np.uint8], src: NDArray[np.uint8], H: Array, max_px: int) -> Array:
    """``H`` (pixels of ``cur`` → pixels of ``src``) refined by aligning the images (ECC, translation).

    The model homography is off by several pixels at 5 km (the mount and attitude errors turn
    with the aircraft's heading: 0.5° at 5 km is ~45 m, and 6° of heading change in a second
    moves that by ~4 m), far beyond the detector's tolerance. OpenCV's ECC
    (``cv2.findTransformECC``) on frames reduced to ≤ ``max_px`` estimates the residual shift
    ``W`` of ``src`` warped by ``H`` against ``cur``; the result is ``H S⁻¹ W S`` (``S`` the
    reduction). A translation, not an affine map: the residual is nearly a pure shift, and the
    affine fit on reduced frames is ill-conditioned (its scale/shear errors grow towards the
    frame edges: at 5 km it left 5× the clutter, at twice the time). If ECC fails (flat
    frames, little overlap) or finds more than a tenth of the frame, ``H`` is returned.
    """
    h, w = cur.shape
    scale = min(1.0, max_px / max(h, w))
    S = _scaling(scale)
    size = (max(8, round(w * scale)), max(8, round(h * scale)))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    cur_s = cv2.resize(cur, size, interpolation=interp)
    src_s = cv2.resize(src, size, interpolation=interp)
    Hs = S @ H @ np.linalg.inv(S)
    warped = cv2.warpPerspective(src_s, Hs, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    valid = ((cur_s > 0) & (warped > 0)).astype(np.uint8)
    if valid.mean() < 0.2:
        return H
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 60, 1e-5)
    try:
        _, W = cv2.findTransformECC(
            cur_s, warped, np.eye(2, 3, dtype=np.float32), cv2.MOTION_TRANSLATION, criteria, valid, 5
        )
    except cv2.error:
        return H
    W3 = np.vstack([np.asarray(W, dtype=float), [0.0, 0.0, 1.0]])
    if not np.all(np.isfinite(W3)) or np.abs(W3[:2, 2]).max() > 0.1 * max(size):
        return H
    return np.asarray(H @ np.linalg.inv(S) @ W3 @ S, dtype=float)


def detect_movers(
    frames: Sequence[NDArray[np.uint8]],
    camera: CameraModel,
    poses: Sequence[Pose],
    *,
    height_m: float = 0.0,
    params: DetectParams | None = None,
) -> pd.DataFrame:
    """Moving blobs in a sequence of one camera's grey frames.

    Parameters
    ----------
    frames : sequence of (height, width) uint8 ndarray
        Consecutive frames of one camera (0 = no data).
    camera : CameraModel
        Its model (nominal is enough: only frame-to-frame registration depends on it).
    poses : sequence of Pose
        Pose of each frame (recorded).
    height_m : float
        Ground height for the registration homography.

    Returns
    -------
    DataFrame
        ``frame`` (index into ``frames``), ``col``, ``row`` (blob centroid, pixels),
        ``area_m2``; the first and last frame give none (they lack a neighbour).
    """
    p = DetectParams() if params is None else params
    if len(frames) != len(poses):
        raise ValidationError(f"detect_movers: {len(frames)} frames but {len(poses)} poses")
    rows = []
    kernel = np.ones((3, 3), np.uint8)
    tol = np.ones((2 * p.tolerance_px + 1,) * 2, np.uint8)

    def smooth(img: NDArray[np.uint8]) -> NDArray[np.uint8]:
        if p.smooth_px <= 0:
            return img
        return np.asarray(cv2.GaussianBlur(img, (0, 0), p.smooth_px), dtype=np.uint8)

    for k in range(1, len(frames) - 1):
        raw = np.ascontiguousarray(frames[k], dtype=np.uint8)
        cur = smooth(raw)
        has_data = cv2.threshold(raw, 0, 255, cv2.THRESH_BINARY)[1]  # 255 where the frame has data
        gsd = gsd_at_pixel(camera, poses[k], height_m=height_m)
        diffs = []
        for j in (k - 1, k + 1):
            H = _homography(camera, poses[k], poses[j], height_m)
            if H is None:
                break
            if p.align_px > 0:
                H = _refine_homography(raw, np.ascontiguousarray(frames[j], dtype=np.uint8), H, p.align_px)
            warped = cv2.warpPerspective(
                smooth(np.ascontiguousarray(frames[j], dtype=np.uint8)),
                H,
                (camera.width, camera.height),
                flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            )
            lo = cv2.erode(warped, tol)
            hi = cv2.dilate(warped, tol)
            # max(cur - hi, lo - cur, 0) with OpenCV's saturating uint8 arithmetic (lo ≤ hi, so at
            # most one term is positive): the same values as in int16, several times faster.
            d = cv2.max(cv2.subtract(cur, hi), cv2.subtract(lo, cur))
            # No data (0) in either frame, or next to it in the warped one: no difference.
            d = cv2.bitwise_and(d, cv2.bitwise_and(cv2.threshold(lo, 0, 255, cv2.THRESH_BINARY)[1], has_data))
            diffs.append(d)
        if len(diffs) != 2:
            continue
        both = cv2.min(diffs[0], diffs[1])
        low = p.threshold if p.grow_threshold is None else p.grow_threshold
        moving = np.asarray(cv2.threshold(both, low, 1, cv2.THRESH_BINARY)[1], dtype=np.uint8)
        moving = np.asarray(cv2.morphologyEx(moving, cv2.MORPH_CLOSE, kernel), dtype=np.uint8)
        _, lab, stats, cent = cv2.connectedComponentsWithStats(moving, connectivity=8)
        area = stats[1:, cv2.CC_STAT_AREA] * gsd * gsd
        side = np.maximum(stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT]) * gsd
        keep = (area >= p.area_m2[0]) & (area <= p.area_m2[1]) & (side <= p.max_length_m)
        if p.grow_threshold is not None:
            # Hysteresis: keep the regions holding a strong pixel.
            strong = np.zeros(len(stats), bool)
            strong[np.unique(lab[both > p.threshold])] = True
            keep &= strong[1:]
        for (c, r), a in zip(cent[1:][keep], area[keep], strict=True):
            rows.append({"frame": k, "col": float(c), "row": float(r), "area_m2": float(a)})
    return pd.DataFrame(rows, columns=["frame", "col", "row", "area_m2"])


@dataclass(frozen=True)
class TrackParams:
    """Tracking parameters (metres and seconds).

    Attributes
    ----------
    gate_m : float
        Largest distance between a track's prediction and a detection it takes.
    merge_m : float
        Detections of one frame closer than this are one vehicle (camera overlaps).
    max_missed : int
        Frames a track may go without a detection before it ends.
    min_hits : int
        Tracks with fewer detections are dropped.
    accel_mps2 : float
        Process noise (white acceleration) of the constant-velocity model.
    sigma_m : float
        Measurement noise of a detection on the ground.
    max_speed_mps : float
        A track with one detection (velocity unknown) gates ``gate_m + max_speed_mps × dt``.
    """

    gate_m: float = 12.0
    merge_m: float = 4.0
    max_missed: int = 2
    min_hits: int = 3
    accel_mps2: float = 3.0
    sigma_m: float = 1.5
    max_speed_mps: float = 35.0


@dataclass
class _Track:
    id: int
    kf: KalmanFilter
    hits: int = 1
    missed: int = 0
    rows: list[int] = field(default_factory=list)


def _new_filter(xy: Array, p: TrackParams) -> KalmanFilter:
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([xy[0], xy[1], 0.0, 0.0])
    kf.H = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    kf.P = np.diag([p.sigma_m**2, p.sigma_m**2, 20.0**2, 20.0**2])
    kf.R = np.eye(2) * p.sigma_m**2
    return kf


def _predict(kf: KalmanFilter, dt_s: float, q: float) -> None:
    kf.F = np.array([[1, 0, dt_s, 0], [0, 1, 0, dt_s], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    g = np.array([[dt_s**2 / 2, 0], [0, dt_s**2 / 2], [dt_s, 0], [0, dt_s]])
    kf.Q = g @ g.T * q * q
    kf.predict()


def merge_duplicates(xy: Array, frame: NDArray[np.int64], merge_m: float) -> NDArray[np.int64]:
    """Group label per detection: detections of the same frame within ``merge_m`` share one."""
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    labels = np.arange(len(xy))
    if len(xy) == 0:
        return labels
    pts = np.column_stack([xy, frame * 1e7])  # frames far apart in a third dimension
    pairs = cKDTree(pts).query_pairs(merge_m, output_type="ndarray")
    from scipy.sparse import coo_matrix

    m = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(xy), len(xy)))
    _, lab = connected_components(m, directed=False)
    return np.asarray(lab, dtype=np.int64)


def track_movers(
    xy: Array, frame: NDArray[np.int64], times_s: Sequence[float], params: TrackParams | None = None
) -> NDArray[np.int64]:
    """Track ids of ground detections (−1 for clutter).

    Parameters
    ----------
    xy : (N, 2) ndarray
        Detection positions, projected metres.
    frame : (N,) ndarray of int
        Frame of each detection (merge duplicates first, see :func:`merge_duplicates`).
    times_s : sequence of float
        Time of each frame, seconds.

    Returns
    -------
    (N,) ndarray of int
        Track id per detection, 0, 1, … in order of track start; −1 for detections in tracks
        shorter than ``min_hits``.
    """
    p = TrackParams() if params is None else params
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    frame = np.asarray(frame, dtype=np.int64).ravel()
    out = np.full(len(xy), -1, dtype=np.int64)
    active: list[_Track] = []
    finished: list[_Track] = []
    next_id = 0
    frames = np.unique(frame)
    prev_t: float | None = None
    for f in frames:
        t = float(times_s[int(f)])
        dt_s = 0.0 if prev_t is None else t - prev_t
        prev_t = t
        for tr in active:
            _predict(tr.kf, dt_s, p.accel_mps2)
        det = np.nonzero(frame == f)[0]
        taken = np.zeros(det.size, bool)
        if active and det.size:
            pred = np.array([tr.kf.x[:2] for tr in active])
            cost = np.linalg.norm(pred[:, None, :] - xy[det][None, :, :], axis=2)
            big = 1e6
            gate = np.array([p.gate_m + (p.max_speed_mps * dt_s if tr.hits == 1 else 0.0) for tr in active])
            cost = np.where(cost <= gate[:, None], cost, big)
            ri, ci = linear_sum_assignment(cost)
            matched = set()
            for a, b in zip(ri, ci, strict=True):
                if cost[a, b] >= big:
                    continue
                tr = active[a]
                tr.kf.update(xy[det[b]])
                tr.hits += 1
                tr.missed = 0
                tr.rows.append(int(det[b]))
                taken[b] = True
                matched.add(a)
            for a, tr in enumerate(active):
                if a not in matched:
                    tr.missed += 1
        else:
            for tr in active:
                tr.missed += 1
        still: list[_Track] = []
        for tr in active:
            (finished if tr.missed > p.max_missed else still).append(tr)
        active = still
        for b in np.nonzero(~taken)[0]:
            active.append(_Track(next_id, _new_filter(xy[det[b]], p), rows=[int(det[b])]))
            next_id += 1
    finished += active
    kept = sorted((tr for tr in finished if tr.hits >= p.min_hits), key=lambda tr: tr.id)
    for new_id, tr in enumerate(kept):
        out[tr.rows] = new_id
    return out


def mover_layers(
    lla: Array,
    raw_lla: Array,
    time_s: Array,
    track_id: NDArray[np.int64],
    camera_id: Sequence[str],
    sigma_m: Array,
    crs: CRS,
) -> tuple[gpd.GeoDataFrame, gpd.GeoDataFrame]:
    """The ``movers`` (points) and ``tracks`` (lines) layers in ``crs``.

    ``movers``: Point at the corrected position; ``time_s``, ``time`` (UTC datetime, :data:`EPOCH`
    + ``time_s``), ``track_id``, ``camera_id``, ``sigma_m``, ``raw_x``, ``raw_y`` (uncorrected
    position in ``crs``). Detections without a track (clutter) are left out. ``tracks``: one
    LineString per track with ``track_id``, ``start_time``, ``end_time``, ``n_points``,
    ``length_m``, ``mean_speed_mps``. Both load into ``movingpandas.TrajectoryCollection(gdf,
    traj_id_col="track_id", t="time")``.
    """
    keep = (np.asarray(track_id) >= 0) & np.all(np.isfinite(lla[:, :2]), axis=1)
    x, y = to_projected(lla[keep, 0], lla[keep, 1], crs)
    rx, ry = to_projected(raw_lla[keep, 0], raw_lla[keep, 1], crs)
    ts = np.asarray(time_s, dtype=float)[keep]
    movers = gpd.GeoDataFrame(
        {
            "time_s": ts,
            "time": pd.to_datetime(EPOCH) + pd.to_timedelta(ts, unit="s"),
            "track_id": np.asarray(track_id)[keep].astype(np.int64),
            "camera_id": np.asarray(camera_id, dtype=object)[keep],
            "sigma_m": np.asarray(sigma_m, dtype=float)[keep],
            "raw_x": np.asarray(rx),
            "raw_y": np.asarray(ry),
        },
        geometry=gpd.points_from_xy(x, y),
        crs=crs,
    )
    movers = movers.sort_values(["track_id", "time_s"]).reset_index(drop=True)
    rows = []
    for tid, g in movers.groupby("track_id", sort=True):
        xy = np.column_stack([g.geometry.x, g.geometry.y])
        length = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
        dur = float(g.time_s.max() - g.time_s.min())
        rows.append(
            {
                "track_id": int(tid),
                "start_time": g.time.min(),
                "end_time": g.time.max(),
                "n_points": len(g),
                "length_m": length,
                "mean_speed_mps": length / dur if dur > 0 else 0.0,
                "geometry": shapely.LineString(xy) if len(xy) >= 2 else shapely.LineString([xy[0], xy[0]]),
            }
        )
    tracks = gpd.GeoDataFrame(
        rows,
        columns=["track_id", "start_time", "end_time", "n_points", "length_m", "mean_speed_mps", "geometry"],
        geometry="geometry",
        crs=crs,
    )
    return movers, tracks
