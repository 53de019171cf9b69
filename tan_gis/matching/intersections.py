"""Intersections: descriptor compatibility and polygon-based point-pattern matching (pure).

Frame intersections (positions under the prior, metres in the DB CRS; branch azimuths in
degrees clockwise from the CRS's grid north) are associated with DB intersections in three steps:

1. **Candidates** (localised and directional search): a DB intersection within the prior's
   search radius whose branches agree with the frame's after one common rotation within the
   prior's yaw uncertainty — every frame branch within ``branch_tol_deg`` of a distinct DB branch,
   the DB allowed one branch more (a branch the frame missed, e.g. occluded or off the image).
2. **Pairs** (the sides of the polygon): two candidates are kept together when their frame and
   DB separations agree (``side_tol_m`` plus ``side_tol_frac``) and the pair's bearing turns by
   the same rotation as both candidates' branches.
3. **Polygons**: each consistent pair gives a rigid motion; the candidates it carries within
   ``inlier_m`` (one-to-one) are its polygon. A hypothesis needs at least ``min_polygon``
   (default 3) vertices. Hypotheses are clustered by translation; the best and the best
   *different* one are both returned, so the caller can refuse an ambiguous scene
   (a self-similar grid shifted by one block).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tan_gis.matching.result import Rigid2D

__all__ = ["IntersectionHypothesis", "IntersectionSet", "match_intersections"]


@dataclass(frozen=True)
class IntersectionSet:
    """Intersections as arrays: ``xy`` ``(N, 2)`` metres, ``azimuths`` a list of N arrays of
    branch azimuths (degrees clockwise from grid north)."""

    xy: NDArray[np.float64]
    azimuths: tuple[NDArray[np.float64], ...]

    @staticmethod
    def from_frame(gdf: object, *, azimuth_offset_deg: NDArray[np.float64] | float = 0.0) -> IntersectionSet:
        """From an ``intersections`` layer (``branch_azimuths_deg`` JSON lists); the offset
        is added to every azimuth (e.g. grid − true North, to turn true azimuths into grid)."""
        import geopandas as gpd

        assert isinstance(gdf, gpd.GeoDataFrame)
        if len(gdf) == 0:
            return IntersectionSet(np.empty((0, 2)), ())
        xy = np.column_stack([gdf.geometry.x.to_numpy(), gdf.geometry.y.to_numpy()])
        off = np.broadcast_to(np.asarray(azimuth_offset_deg, dtype=float), (len(gdf),))
        az = tuple(
            (np.asarray(json.loads(a) if isinstance(a, str) else a, dtype=float) + o) % 360.0
            for a, o in zip(gdf["branch_azimuths_deg"], off, strict=True)
        )
        return IntersectionSet(xy, az)

    def __len__(self) -> int:
        return len(self.xy)


@dataclass(frozen=True)
class IntersectionHypothesis:
    """A polygon of matched intersections and the rigid motion it implies.

    ``pairs`` are (frame index, DB index); ``rms_m`` the residual after a least-squares fit of
    all its vertices.
    """

    correction: Rigid2D
    pairs: tuple[tuple[int, int], ...]
    rms_m: float

    @property
    def size(self) -> int:
        return len(self.pairs)


def _wrap(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def _branch_rotation(fa: NDArray[np.float64], da: NDArray[np.float64], tol: float) -> float | None:
    """Rotation (deg, added to frame azimuths) under which every frame branch meets a distinct DB
    branch within ``tol``; the best such rotation, or None."""
    if len(fa) == 0 or len(da) < len(fa) or len(da) > len(fa) + 1:
        return None
    best: tuple[float, float] | None = None
    for delta in _wrap(da[None, :] - fa[:, None]).ravel():  # try aligning each pair of branches
        diff = np.abs(_wrap(fa[:, None] + delta - da[None, :]))
        nearest = diff.argmin(axis=1)
        if len(set(nearest.tolist())) < len(fa) or diff.min(axis=1).max() > tol:
            continue
        refined = float(delta + np.mean(_wrap(da[nearest] - fa - delta)))
        err = float(np.abs(_wrap(fa + refined - da[nearest])).mean())
        if best is None or err < best[1]:
            best = (refined, err)
    return None if best is None else best[0]


def _branch_rotations(
    frame_az: tuple[NDArray[np.float64], ...],
    db_az: tuple[NDArray[np.float64], ...],
    fi: NDArray[np.intp],
    dj: NDArray[np.intp],
    tol: float,
) -> NDArray[np.float64]:
    """:func:`_branch_rotation` of many (frame ``fi[k]``, DB ``dj[k]``) pairs at once, NaN where
    there is none: the pairs are grouped by their branch counts and each group is one array
    operation over (pair, trial rotation, frame branch, DB branch) — the per-pair loop was most
    of the intersection module's time (~3000 pairs per frame in a town)."""
    out = np.full(len(fi), np.nan)
    if len(fi) == 0:
        return out
    nf = np.array([len(frame_az[i]) for i in range(len(frame_az))], dtype=int)[fi]
    nd = np.array([len(db_az[j]) for j in range(len(db_az))], dtype=int)[dj]
    ok = (nf > 0) & (nd >= nf) & (nd <= nf + 1)
    for a, b in {(int(x), int(y)) for x, y in zip(nf[ok], nd[ok], strict=True)}:
        sel = np.flatnonzero(ok & (nf == a) & (nd == b))
        F = np.stack([frame_az[i] for i in fi[sel]])  # (P, a)
        D = np.stack([db_az[j] for j in dj[sel]])  # (P, b)
        delta = _wrap(D[:, None, :] - F[:, :, None]).reshape(len(sel), a * b)  # (P, K)
        diff = np.abs(
            _wrap(F[:, None, :, None] + delta[:, :, None, None] - D[:, None, None, :])
        )  # (P, K, a, b)
        nearest = diff.argmin(axis=3)  # (P, K, a)
        dmin = diff.min(axis=3)
        distinct = (nearest[..., :, None] == nearest[..., None, :]).sum(axis=(-1, -2)) == a
        valid = distinct & (dmin.max(axis=2) <= tol)
        Dn = np.take_along_axis(D[:, None, :], nearest, axis=2)  # (P, K, a)
        refined = delta + _wrap(Dn - F[:, None, :] - delta[:, :, None]).mean(axis=2)
        err = np.abs(_wrap(F[:, None, :] + refined[:, :, None] - Dn)).mean(axis=2)
        err = np.where(valid, err, np.inf)
        k = err.argmin(axis=1)
        best = refined[np.arange(len(sel)), k]
        out[sel] = np.where(np.isfinite(err[np.arange(len(sel)), k]), best, np.nan)
    return out


def _fit_rigid(a: NDArray[np.float64], b: NDArray[np.float64], centre: tuple[float, float]) -> Rigid2D:
    """Least-squares rotation + translation taking points ``a`` to ``b`` (2D Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    theta = float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1]))
    cx, cy = centre
    c, s = np.cos(theta), np.sin(theta)
    # b = R (a - C) + C + t  →  t = cb - C - R (ca - C)
    d = ca - (cx, cy)
    t = cb - (cx, cy) - np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
    return Rigid2D(theta, float(t[0]), float(t[1]), cx, cy)


def match_intersections(
    frame: IntersectionSet,
    db: IntersectionSet,
    centre: tuple[float, float],
    *,
    radius_m: float,
    yaw_range_deg: float,
    branch_tol_deg: float = 15.0,
    side_tol_m: float = 3.0,
    side_tol_frac: float = 0.03,
    turn_tol_deg: float = 10.0,
    inlier_m: float = 3.0,
    min_polygon: int = 3,
    distinct_m: float = 10.0,
) -> tuple[IntersectionHypothesis | None, IntersectionHypothesis | None]:
    """Best and second-best (distinct) polygon hypotheses; ``(None, None)`` when none has
    ``min_polygon`` vertices. See the module docstring for the steps and tolerances (metres,
    degrees)."""
    if len(frame) < min_polygon or len(db) < min_polygon:
        return None, None
    # 1. candidates: within the radius, branches compatible under a rotation within the yaw range
    d2 = ((frame.xy[:, None, :] - db.xy[None, :, :]) ** 2).sum(-1)
    pi, pj = np.nonzero(d2 <= radius_m**2)
    rots = _branch_rotations(frame.azimuths, db.azimuths, pi, pj, branch_tol_deg)
    keep = np.isfinite(rots) & (np.abs(rots) <= yaw_range_deg + branch_tol_deg)
    if np.count_nonzero(keep) < min_polygon:
        return None, None
    cf, cd, cr = pi[keep], pj[keep], rots[keep]
    fa, da = frame.xy[cf], db.xy[cd]
    # 2. consistent pairs of candidates (vectorised over all pairs)
    a, b = np.triu_indices(len(cf), k=1)
    ok = (cf[a] != cf[b]) & (cd[a] != cd[b])
    a, b = a[ok], b[ok]
    vf, vd = fa[b] - fa[a], da[b] - da[a]
    lf, ld = np.hypot(*vf.T), np.hypot(*vd.T)
    ok = (np.abs(lf - ld) <= side_tol_m + side_tol_frac * ld) & (lf > 2 * inlier_m)
    # bearing turn of the side (deg, clockwise like azimuths) must agree with the branch rotations
    turn = _wrap(np.degrees(np.arctan2(vf[:, 1], vf[:, 0]) - np.arctan2(vd[:, 1], vd[:, 0])))
    ok &= np.abs(_wrap(turn - cr[a])) <= turn_tol_deg
    ok &= np.abs(_wrap(turn - cr[b])) <= turn_tol_deg
    ok &= np.abs(turn) <= yaw_range_deg + turn_tol_deg
    a, b = a[ok], b[ok]
    if len(a) == 0:
        return None, None
    # 3. each pair's rigid motion; its inliers among all candidates, one to one
    hyps: list[IntersectionHypothesis] = []
    seen: set[tuple[tuple[int, int], ...]] = set()
    for ia, ib in zip(a[:5000], b[:5000], strict=True):
        rig = _fit_rigid(fa[[ia, ib]], da[[ia, ib]], centre)
        err = np.hypot(*(rig.apply(fa) - da).T)
        order = np.argsort(err)
        used_f: set[int] = set()
        used_d: set[int] = set()
        members = []
        for k in order:
            if err[k] > inlier_m:
                break
            if cf[k] in used_f or cd[k] in used_d:
                continue
            used_f.add(int(cf[k]))
            used_d.add(int(cd[k]))
            members.append(int(k))
        if len(members) < min_polygon:
            continue
        key = tuple(sorted((int(cf[k]), int(cd[k])) for k in members))
        if key in seen:
            continue
        seen.add(key)
        fit = _fit_rigid(fa[members], da[members], centre)
        rms = float(np.sqrt(np.mean(np.sum((fit.apply(fa[members]) - da[members]) ** 2, axis=1))))
        hyps.append(IntersectionHypothesis(fit, key, rms))
    if not hyps:
        return None, None
    hyps.sort(key=lambda h: (-h.size, h.rms_m))
    best = hyps[0]
    second = next(
        (
            h
            for h in hyps[1:]
            if np.hypot(h.correction.tx - best.correction.tx, h.correction.ty - best.correction.ty)
            > distinct_m
        ),
        None,
    )
    return best, second
