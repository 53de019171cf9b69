"""Automatic correspondences: DB road intersections found in each camera frame.

For every camera frame the reference DB's road centrelines are drawn into the image through
the current model (nominal, or corrected by earlier frames) as a road mask, widths from the
road class. Finding where the image really shows that road pattern gives the correspondences:

1. a coarse shift per camera: the whole mask, downsampled to ≥ ``coarse_gsd_m``, correlated
   (``cv2.matchTemplate``, normalised) with the image over ± ``search_m``; roads are dark, so
   the template is the inverted mask;
2. around each DB intersection predicted in the frame, a ``template_m`` window of the mask is
   correlated with the image over a few pixels around the coarse shift; peaks that are weak
   (score below ``min_score``) or ambiguous (a second peak, away from the first, within
   ``ambiguity`` of it: the street grid is self-similar) are rejected;
3. RANSAC on a 2-D similarity per camera (``cv2.estimateAffinePartial2D``) between predicted
   and found positions rejects matches inconsistent with the others.

Hand-written rather than the feature chain (:func:`tan_gis.features.extract.extract_features`
on rectified frames) because template matching of the rendered DB is two orders of magnitude
faster per frame and directly gives sub-pixel image positions of DB intersections.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import geopandas as gpd
import numpy as np
import shapely
from numpy.typing import NDArray

from tan_gis._errors import ValidationError
from tan_gis.camera.ground import CameraModel, gsd_at_pixel, world_to_pixel
from tan_gis.frames.crs import transformer
from tan_gis.frames.pose import Pose
from tan_gis.sim.world import ROAD_CLASSES
from tan_gis.wami.calibrate import Correspondences

__all__ = ["MapFeatures", "MatchParams", "frame_correspondences", "map_features", "road_response"]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MatchParams:
    """Parameters of the correspondence search (metres on the ground where it says so).

    Attributes
    ----------
    search_m : float
        Largest expected geo-coding error of the current model (coarse search radius).
    template_m : float
        Side of the window around each intersection.
    fine_search_px : int
        Search radius of the fine match around the coarse shift, pixels.
    min_score : float
        Minimum normalised correlation of a match.
    ambiguity : float
        A second peak (≥ ``template_m / 4`` away) scoring above ``ambiguity × best`` rejects it.
    max_points : int
        Intersections tried per camera frame (spread over the image).
    ransac_px : float
        RANSAC inlier threshold, pixels.
    coarse_gsd_m : float
        GSD of the coarse search.
    default_width_m : float
        Road width where the class is unknown.
    tophat_m : float
        When > 0, match against the grey-level black top-hat of the frame (closing minus frame,
        structuring element ``tophat_m`` across: thin dark structures, i.e. roads) instead of the
        grey levels, with the road mask as template. Removes the large-scale contrast of land
        cover (forest, water, fields) that dilutes the correlation of frames with few roads
        (the 5 km footprints); 0 keeps plain grey levels.
    coarse_crop_m : float
        The whole-frame template of the coarse search is the frame less a border of
        ``max(search_m, coarse_crop_m)``: a small search radius (pass 2's 15 m) keeps the template
        of a wide one and only restricts the shifts tried. A template grown to almost the whole
        frame correlates far lower (0.07–0.12 instead of ~0.4 on the quick demo's frames, at the
        right shift) and failed the score test in every camera but one.
    """

    search_m: float = 120.0
    template_m: float = 160.0
    fine_search_px: int = 4
    min_score: float = 0.35
    ambiguity: float = 0.9
    max_points: int = 40
    ransac_px: float = 1.5
    coarse_gsd_m: float = 2.0
    default_width_m: float = 7.0
    tophat_m: float = 0.0
    coarse_crop_m: float = 120.0


@dataclass(frozen=True, eq=False)
class MapFeatures:
    """DB roads and intersections in WGS84 for projection into frames.

    Attributes
    ----------
    intersections_lla : (M, 3) ndarray
        (lat_deg, lon_deg, h_m) of every DB intersection.
    lines_lla : list of (K, 3) ndarray
        Road centrelines as WGS84 vertex arrays.
    widths_m : (L,) ndarray
        Carriageway width of each centreline.
    """

    intersections_lla: Array
    lines_lla: list[Array]
    widths_m: Array


def map_features(
    intersections: gpd.GeoDataFrame,
    centrelines: gpd.GeoDataFrame,
    *,
    height_m: float = 0.0,
    step_m: float = 5.0,
    default_width_m: float = 7.0,
) -> MapFeatures:
    """Reference DB layers (any projected CRS) as WGS84 arrays; centrelines resampled every ``step_m``."""
    to_ll = transformer(intersections.crs, 4326)
    xy = shapely.get_coordinates(np.asarray(intersections.geometry.array, dtype=object))
    lon, lat = to_ll.transform(xy[:, 0], xy[:, 1]) if len(xy) else (np.empty(0), np.empty(0))
    inter = np.column_stack([lat, lon, np.full(len(xy), height_m)])
    to_ll2 = transformer(centrelines.crs, 4326)
    lines, widths = [], []
    cls = centrelines["road_class"].to_numpy() if "road_class" in centrelines else [""] * len(centrelines)
    for g, c in zip(
        shapely.segmentize(np.asarray(centrelines.geometry.array, dtype=object), step_m), cls, strict=True
    ):
        c2 = shapely.get_coordinates(g)
        if len(c2) < 2:
            continue
        # Keep every few vertices: the DB samples its splines every ~1 m.
        keep = np.unique(np.r_[np.arange(0, len(c2), max(1, int(step_m))), len(c2) - 1])
        lo, la = to_ll2.transform(c2[keep, 0], c2[keep, 1])
        lines.append(np.column_stack([la, lo, np.full(keep.size, height_m)]))
        widths.append(ROAD_CLASSES.get(str(c), {}).get("width_m", default_width_m))
    return MapFeatures(inter, lines, np.asarray(widths, dtype=float))


def road_mask(
    camera: CameraModel, pose: Pose, feats: MapFeatures, gsd_m: float, scale: float = 1.0
) -> NDArray[np.uint8]:
    """The DB roads drawn into a camera frame through ``pose`` (255 on roads), at ``scale`` of its size."""
    w, h = max(1, round(camera.width * scale)), max(1, round(camera.height * scale))
    mask = np.zeros((h, w), np.uint8)
    if not feats.lines_lla:
        return mask
    sizes = np.array([len(a) for a in feats.lines_lla])
    px = (world_to_pixel(camera, pose, np.vstack(feats.lines_lla)) + 0.5) * scale - 0.5
    # Per line, its finite points only (a line partly behind the camera keeps the rest), lines of
    # fewer than 2 points and lines wholly more than 50 px outside the frame dropped; all of it
    # by segment reductions over the stacked points, then one cv2.polylines call per thickness.
    # (A Python loop per DB line cost 0.1 s per 2048² frame at 5 km.) Drawing order does not
    # matter: anti-aliased coverage of the same colour composes commutatively.
    finite = np.all(np.isfinite(px), axis=1)
    line = np.repeat(np.arange(sizes.size), sizes)[finite]
    p = px[finite]
    counts = np.bincount(line, minlength=sizes.size)
    has = counts > 0
    if not has.any():
        return mask
    starts = np.r_[0, np.cumsum(counts)[:-1]][has]
    lo = np.full((sizes.size, 2), np.inf)
    hi = np.full((sizes.size, 2), -np.inf)
    lo[has] = np.minimum.reduceat(p, starts, axis=0)
    hi[has] = np.maximum.reduceat(p, starts, axis=0)
    keep = (counts >= 2) & (hi[:, 0] >= -50) & (hi[:, 1] >= -50) & (lo[:, 0] <= w + 50) & (lo[:, 1] <= h + 50)
    shift = 4
    pts = np.round(p * (1 << shift)).astype(np.int32)
    parts = np.split(pts, np.cumsum(counts)[:-1])
    thick = np.maximum(1, np.round(np.asarray(feats.widths_m, dtype=float) / gsd_m * scale)).astype(int)
    for t in np.unique(thick[keep]):
        sel = np.nonzero(keep & (thick == t))[0]
        cv2.polylines(
            mask, [parts[i] for i in sel], False, 255, thickness=int(t), lineType=cv2.LINE_AA, shift=shift
        )
    return mask


def road_response(gray: NDArray[np.uint8], gsd_m: float, tophat_m: float) -> NDArray[np.float32]:
    """Grey-level black top-hat of a frame: thin dark structures (roads) as bright ones.

    ``closing(gray) − gray`` with a square structuring element ``tophat_m`` metres across
    (``2 round(tophat_m / gsd_m / 2) + 1`` pixels, at least 3): dark structures narrower than
    the element (roads) come out with their contrast, wider ones (forest, water, fields) and
    the land-cover contrast between them vanish. A square element because it is separable in
    OpenCV (~0.2 s on 10 Mpx); an ellipse is 20× slower.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The frame, 0 where there is no data (left 0).
    gsd_m : float
        Ground sample distance of the frame, metres per pixel.
    tophat_m : float
        Side of the structuring element on the ground, metres (> 0).

    Returns
    -------
    (H, W) ndarray of float32
    """
    if not (gsd_m > 0 and tophat_m > 0):
        raise ValidationError(f"road_response: need gsd_m > 0 and tophat_m > 0, got {gsd_m}, {tophat_m}")
    k = max(3, 2 * round(tophat_m / gsd_m / 2) + 1)
    img = cv2.morphologyEx(gray, cv2.MORPH_BLACKHAT, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    out = np.asarray(img, dtype=np.float32)
    out[gray == 0] = 0
    return out


def _peak(score: NDArray[Any], exclude_px: float) -> tuple[float, float, float, float]:
    """Best peak (col, row) with parabolic sub-pixel refinement, its score and the second-best score."""
    _, best, _, (c, r) = cv2.minMaxLoc(score)
    dc = dr = 0.0
    if 0 < c < score.shape[1] - 1:
        a, b, d = score[r, c - 1], score[r, c], score[r, c + 1]
        den = a - 2 * b + d
        dc = 0.5 * (a - d) / den if den < 0 else 0.0
    if 0 < r < score.shape[0] - 1:
        a, b, d = score[r - 1, c], score[r, c], score[r + 1, c]
        den = a - 2 * b + d
        dr = 0.5 * (a - d) / den if den < 0 else 0.0
    rr, cc = np.ogrid[: score.shape[0], : score.shape[1]]
    far = (rr - r) ** 2 + (cc - c) ** 2 > exclude_px**2
    second = float(score[far].max()) if far.any() else -1.0
    return c + dc, r + dr, float(best), second


def frame_correspondences(
    gray: NDArray[np.uint8],
    camera: CameraModel,
    camera_index: int,
    frame_index: int,
    pose: Pose,
    feats: MapFeatures,
    params: MatchParams | None = None,
    *,
    rng: np.random.Generator | None = None,
) -> Correspondences:
    """DB intersections found in one camera frame.

    Parameters
    ----------
    gray : (height, width) ndarray of uint8
        The frame (grey levels; 0 where there is no data).
    camera, pose : CameraModel, Pose
        The current model of this camera (nominal or corrected) and the pose to use (recorded,
        or corrected): DB features are projected through them.
    camera_index, frame_index : int
        Stored in the correspondences.
    feats : MapFeatures
        The DB roads and intersections.
    params : MatchParams, optional
    rng : numpy Generator, optional
        Picks the intersections when there are more than ``params.max_points`` (seed 0).

    Returns
    -------
    Correspondences
        Image positions of DB intersections (possibly none).
    """
    p = MatchParams() if params is None else params
    rng = np.random.default_rng(0) if rng is None else rng
    empty = Correspondences.concat([])
    gsd = gsd_at_pixel(
        camera, pose, height_m=float(feats.intersections_lla[0, 2]) if len(feats.intersections_lla) else 0.0
    )
    if not np.isfinite(gsd) or len(feats.intersections_lla) == 0:
        return empty
    if p.tophat_m > 0:
        img = road_response(gray, gsd, p.tophat_m)
    else:
        img = gray.astype(np.float32)
    polarity = 0.0 if p.tophat_m > 0 else 255.0
    # 1. coarse shift of the whole frame
    scale = min(1.0, gsd / p.coarse_gsd_m)
    m_small = road_mask(camera, pose, feats, gsd, scale).astype(np.float32)
    small = cv2.resize(img, (m_small.shape[1], m_small.shape[0]), interpolation=cv2.INTER_AREA)
    cell = gsd / scale
    s = int(np.ceil(p.search_m / cell))
    b = max(s, int(np.ceil(p.coarse_crop_m / cell)))  # template border (see MatchParams)
    if m_small.shape[0] <= 2 * b + 8 or m_small.shape[1] <= 2 * b + 8:
        b = s  # a frame too small for the border: the template of its own radius
        if m_small.shape[0] <= 2 * s + 8 or m_small.shape[1] <= 2 * s + 8:
            return empty
    tmpl = np.abs(polarity - m_small[b:-b, b:-b])
    if float(tmpl.std()) < 1.0:
        return empty
    sc = cv2.matchTemplate(small, tmpl, cv2.TM_CCOEFF_NORMED)[b - s : b + s + 1, b - s : b + s + 1]
    c0, r0, best, second = _peak(sc, max(3.0, p.template_m / 4 / (gsd / scale)))
    if best < p.min_score * 0.5 or second > 0.97 * best:
        logger.info("camera %s frame %d: no coarse match (score %.2f)", camera.name, frame_index, best)
        return empty
    shift = np.array([(c0 - s) / scale, (r0 - s) / scale])
    # 2. fine matches around intersections
    pred = world_to_pixel(camera, pose, feats.intersections_lla)
    half = int(np.ceil(p.template_m / gsd / 2))
    fs = p.fine_search_px + int(np.ceil(1.0 / scale))
    margin = half + fs + 2
    at = pred + shift
    ok = (
        np.all(np.isfinite(at), axis=1)
        & (at[:, 0] > margin)
        & (at[:, 1] > margin)
        & (at[:, 0] < camera.width - 1 - margin)
        & (at[:, 1] < camera.height - 1 - margin)
    )
    idx = np.nonzero(ok)[0]
    if idx.size == 0:
        return empty
    if idx.size > p.max_points:
        idx = np.sort(rng.choice(idx, p.max_points, replace=False))
    mask = road_mask(camera, pose, feats, gsd).astype(np.float32)
    found, used = [], []
    for j in idx:
        pc, pr = np.round(pred[j]).astype(int)
        t = np.abs(polarity - mask[pr - half : pr + half + 1, pc - half : pc + half + 1])
        if t.shape != (2 * half + 1, 2 * half + 1) or float(t.std()) < 1.0:
            continue
        ac, ar = int(round(pc + shift[0])), int(round(pr + shift[1]))
        win = img[ar - half - fs : ar + half + fs + 1, ac - half - fs : ac + half + fs + 1]
        nodata = gray[ar - half - fs : ar + half + fs + 1, ac - half - fs : ac + half + fs + 1] == 0
        if win.shape != (2 * (half + fs) + 1, 2 * (half + fs) + 1) or float(np.mean(nodata)) > 0.05:
            continue
        score = cv2.matchTemplate(win, t, cv2.TM_CCOEFF_NORMED)
        c, r, best, second = _peak(score, max(2.0, half / 4))
        if best < p.min_score or second > p.ambiguity * best:
            continue
        # The template centred at (pc, pr) matched at window offset (c, r): the feature moved by
        # (ac - fs + c - pc, ar - fs + r - pr).
        found.append(pred[j] + np.array([ac - fs + c - pc, ar - fs + r - pr]))
        used.append(j)
    if len(used) < 3:
        return empty
    src = pred[used].astype(np.float32)
    dst = np.asarray(found, dtype=np.float32)
    _, inl = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC, ransacReprojThreshold=p.ransac_px)
    if inl is None:
        return empty
    keep = inl.ravel().astype(bool)
    if keep.sum() < 3:
        return empty
    sel = np.asarray(used)[keep]
    return Correspondences(
        np.full(sel.size, camera_index),
        np.full(sel.size, frame_index),
        dst[keep].astype(np.float64),
        feats.intersections_lla[sel],
    )


def sequence_correspondences(
    frames: Sequence[tuple[int, int, NDArray[np.uint8]]],
    cameras: Sequence[CameraModel],
    poses: Sequence[Pose],
    feats: MapFeatures,
    params: MatchParams | None = None,
) -> Correspondences:
    """Correspondences of many frames: ``frames`` holds (frame_index, camera_index, grey image)."""
    rng = np.random.default_rng(0)
    parts = [
        frame_correspondences(g, cameras[ci], ci, fi, poses[fi], feats, params, rng=rng)
        for fi, ci, g in frames
    ]
    return Correspondences.concat(parts)
