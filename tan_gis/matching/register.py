"""Frame → reference DB → absolute fix: the hierarchy of modules and the logic layer (pure).

1. The frame is rectified onto the ground with the prior pose (in the DB's CRS) and the
   extraction chain turns it into features, placed where the prior says.
2. **Modules**, in the order of the accuracy they give: ``intersections`` (polygon-based pattern
   matching, :mod:`~tan_gis.matching.intersections`), then ``lines`` (coarse chamfer search of
   road centrelines, shorelines and vegetation edges, :func:`~tan_gis.matching.lines.search_lines`).
   The logic layer skips a module the frame has no evidence for (fewer than 3 intersections; no
   line samples) and stops at the first confident hypothesis. With ``parallel=True`` both run
   at once in threads (OpenCV and numpy release the GIL), within ``time_budget_s``.
3. **Consistency**: a hypothesis is refused when it is ambiguous (a second, different
   hypothesis — a coarse peak, or a basin probe restarted 15 m off the winner — with nearly as
   many inliers and a robust cost less than 1.5 times the winner's, or any cost within 15 %: a
   self-similar grid; costs compared above a noise floor; the DB's building footprints, taken
   into the frame's image edges, and against an imagery DB the vegetation edges may then break
   the tie), when equally good fits scatter
   along one basin (a road slid along itself), when the frame shows almost none of the DB
   lines in its view or a rival place shows twice the winner's share of them, when the line
   evidence does not support it,
   or when the fine alignment moves it far or leaves large residuals.
4. **Fine stage**: robust chamfer alignment of all the frame's line samples to the DB lines
   (:func:`~tan_gis.matching.lines.refine_lines`); its Jacobian gives the covariance. An
   alignment constrained in one direction only (one straight road) is refused — unless the
   DB's outlines (its buildings and land parcels; an imagery DB's vegetation edges, where it
   has neither), scanned along that direction against the
   frame's image edges, stand out at one place (the outline resolver, :func:`_resolve_along`),
   which then sets the position along it; a frame of too little line evidence for the lines
   alone is fixed only so.
5. The ground correction moves the prior camera position and heading into the fix.
"""

from __future__ import annotations

import math
import time
import weakref
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import shapely

from tan_gis._errors import CameraModelError, ValidationError
from tan_gis.camera.ground import CameraModel
from tan_gis.camera.ground import footprint as ground_footprint
from tan_gis.features.extract import FeatureSet, extract_features
from tan_gis.frames.crs import from_projected, to_projected
from tan_gis.frames.pose import Pose
from tan_gis.imagery.classify import Classification, classify_with_model
from tan_gis.imagery.dem import DEM
from tan_gis.imagery.model import work_image
from tan_gis.imagery.onboard import rectify_frame, single_threaded
from tan_gis.imagery.raster import GeoImage, percentile_stretch
from tan_gis.imagery.ridge_mask import shadow_robust_road_classification
from tan_gis.matching.edges import EdgeMap, edge_map, outline_contrast, outline_contrasts, outline_samples
from tan_gis.matching.intersections import IntersectionSet, match_intersections
from tan_gis.matching.lines import (
    DistanceField,
    LineFit,
    distance_field,
    line_evidence,
    polish_lines,
    refine_lines,
    sample_lines,
    search_lines,
)
from tan_gis.matching.result import FailedRegistration, Registration, Rigid2D
from tan_gis.progress import ProgressCallback, report
from tan_gis.refdb.query import Region
from tan_gis.refdb.schema import (
    BUILDINGS,
    INTERSECTIONS,
    PARCELS,
    ROAD_CENTRELINES,
    SHORELINES,
    VEGETATION_EDGES,
    WATER_BODIES,
)
from tan_gis.refdb.topology import grid_north_offset_deg

__all__ = ["RegistrationParams", "register_features", "register_frame"]

LINE_LAYERS = (ROAD_CENTRELINES, SHORELINES)
IMAGERY_SOURCE_PREFIX = "imagery:"  # ``source`` of DB features the imagery builder drew


@dataclass(frozen=True)
class RegistrationParams:
    """Thresholds of the association (metres, degrees); defaults tuned on the benchmark worlds.

    Attributes
    ----------
    search_sigmas : float
        The search region is this many prior σ around the prior (localised search).
    min_distinct_polygon : int
        An intersection hypothesis needs this many more vertices than the best different one,
        or it is ambiguous.
    min_line_distinctiveness : float
        ``(best − background) / (second − background)`` of the coarse line search.
    min_line_score : float
        Mean DB-line proximity (0–1) of the frame's line samples at the hypothesis.
    max_refine_shift_m : float
        The fine stage may move a hypothesis by at most this much, metres. 10 (8 until the
        fourteenth round): world seed 19, strong change, #6 is a dark-ridge fit 0.3 m from
        the truth whose coarse hypothesis lay 8.8 m off (its 4 m cells); over world seeds 5,
        7, 9, 11, 13, 17, 19 and 23 × 3 epochs × three DBs (1080 frames) 10 m and 12 m change
        that frame only, on every DB.
    max_sigma_h_m : float
        Refuse fixes whose horizontal 1-σ exceeds this, metres: a degenerate, one-direction
        alignment, or one pinned only weakly (5 → 0.8 m after a fix of world seed 11, same
        epoch, that claimed 1.0 m and was 25 m off along its road; right fixes on the benchmark
        worlds and the Vegas tile claim 0.1–0.67 m).
    min_inlier_fraction : float
        Fraction of the frame's line samples within 2 m of a DB line after the fine stage.
    backed_inlier_fraction : float
        A fix with fewer inliers than this fraction of its samples (but ``min_inlier_fraction``
        at least) must be backed from the DB's side: the frame must show ``backed_db_explained``
        of the DB lines in its view, and the view hold ``min_line_samples // 2`` DB samples. 0 (the default, and the colour pass's) switches the band
        off; the dark-ridge pass sets it (``ridge_backed_min_inlier_fraction``).
    backed_db_explained : float
        The share of the DB lines in view (``min_db_explained``'s measure) that backs a fix of
        the ``backed_inlier_fraction`` band.
    max_rival_fraction : float
        Refuse when another hypothesis (more than ``distinct_m`` away) fits this fraction of the
        best's inlier samples after the fine stage ...
    min_rival_cost_ratio : float
        ... unless its robust cost (sum of squared distances truncated at 3 m) is at least this
        many times the best's.
    min_cost_margin : float
        Refuse also when another place's robust cost is less than this many times the best's,
        whatever its inlier count.
    distinct_m : float
        Fits further apart than this are different places, metres.
    probe_m : float
        The best fit is restarted this far off along east and north (both ways) to find a
        rival basin the coarse stage missed, metres (0: no probes).
    sample_step_m : float
        Spacing of the line samples.
    cost_floor_m2 : float
        Expected squared residual of a sample at the right place (extraction noise, metres²),
        added per sample to every robust cost before costs are compared: two near-perfect fits
        (0.2 vs 0.4 m² per sample) are equally good explanations, not one twice as good.
    min_db_explained : float
        Refuse when fewer than this fraction of the DB line samples inside the moved footprint
        lie within 2 m of a frame line (the frame shows almost nothing of what the DB has there).
    rival_explained_ratio : float
        Refuse when a distinct rival fit with at least ``max_rival_fraction`` of the winner's
        inliers shows this many times the winner's share of the DB lines in view (the share of
        ``min_db_explained``; the rival's at least that too): the frame's lines fit both places,
        but the winner's holds roads the frame does not show and the rival's holds what it
        shows. World seed 19, same epoch, #7: a 660 m dark-ridge road fitted 167 m off (326
        inliers, robust cost 99 m², 23 % of the DB in view) while the truth fitted 307 inliers at
        215 m² (cost 2.2× the winner's, so no ambiguity by the lines) and showed 59 %; over world
        seeds 5, 7, 9, 11, 13, 17, 19 and 23 × 3 epochs the right fixes' rivals reached at most
        1.69× their winner's share. 0 switches it off.
    max_basin_spread_m : float
        Refuse when fits as good as the best (robust cost within ``min_cost_margin``) end up to
        this far from it but within ``distinct_m`` (metres): the frame's lines slide along the
        DB's in a flat valley, whatever the Jacobian's covariance says.
    min_line_samples : int
        No fix from fewer line samples than this (300 m of road or shore at 2 m): a short
        stretch fits some place by chance.
    min_samples_per_radius : float
        ... nor from fewer than this many samples per metre of search radius: the wider the
        search, the more places a short stretch fits by chance (a 186-sample frame of world
        seed 5, other season, searched over 282 m, fitted 200 m off with 183 inliers; right
        fixes on the benchmark worlds have 1.5 samples per metre of radius or more).
    polish_max_m : float
        The accepted fit is polished on exact distances to the DB lines
        (:func:`~tan_gis.matching.lines.polish_lines`) and the polish kept when it moves the
        fix by at most this much, metres (0: no polish).
    vegetation_tiebreak : bool
        When the lines are refused as ambiguous, run the association once more with the
        vegetation edges of the frame and of the DB's imagery-drawn vegetation edges added, and
        take its fix when it passes every check and lies within ``distinct_m`` of a place the
        lines fitted (imagery DBs of world seeds 7, 5, 9, 11 × 3 epochs, cached features:
        71 → 92 fixes of 180 frames, no false fix added; ``docs/registration.md``). Not used
        with a vector DB: a map's forest outlines are not the image chain's vegetation class
        (with them the rule took a fix 15 m off). The second run costs about as much as the
        first, on ambiguous frames only.
    prior_arbitration : bool
        When the lines are refused as ambiguous, weigh the winner and each rival by the prior
        (:func:`_posterior_log_odds`: the Gaussian density of its position and heading under
        ``sigma_h_m`` and ``sigma_yaw_deg``) times a tempered likelihood of its robust cost,
        and accept the winner when its posterior odds against every rival reach
        ``min_posterior_odds``, the basin probes included. It only ever *accepts* the winner
        the data chose (most inliers, then the lowest cost); it never picks a rival. Cached
        features of world seeds 7, 5, 9, 11 × vector and imagery DB × 3 epochs (360 frames):
        161 → 162 fixes, false fixes 1 → 1 at 100:1 (the fix gained: seed 11, vector DB, same
        epoch, decided by the prior); at 12:1, the smallest round threshold above every wrong
        winner of seeds 7 and 5, 168 fixes but a new false fix on held-out seed 11
        (``docs/registration.md``). It trusts ``sigma_h_m``: a prior whose σ understates its
        error makes a repeat look unlikely that is not. Off by default: one fix gained (3.4 m
        off) in 360 frames does not outweigh a threshold only 2.3× above the worst wrong
        winner measured.
    min_posterior_odds : float
        Posterior odds the winner needs against every rival under ``prior_arbitration`` (on
        the 360 cached frames the wrong winners reach at most 43:1; the prior alone gives at
        most e^4.5 ≈ 90:1 against a repeat inside a 3 σ search when the truth is at the centre).
    residual_corr_m : float
        Length along the lines over which the residuals of one fit are taken as correlated,
        metres: the likelihood counts ``n_samples * sample_step_m / residual_corr_m``
        independent samples (at a wrong place whole roads are off together, not sample by
        sample).
    vegetation_evidence : bool
        When the lines are refused for want of evidence (too few line samples, no fit, not
        ambiguity), run the association once more with the frame's vegetation edges and the
        DB's imagery-drawn ones added to the lines, under ``vegetation_min_inlier_fraction``:
        field and forest edges are line evidence of their own where roads are few (the Bali
        orthophoto: one road through rice fields; same imagery 0 → 4 fixes of 15). Imagery DBs
        only, as for ``vegetation_tiebreak``; the second run costs about as much as the first,
        on such frames only.
    vegetation_min_inlier_fraction : float
        ``min_inlier_fraction`` of a fix from ``vegetation_evidence``: vegetation edges follow
        the season and the light, so the fix must fit tightly (Bali, same imagery: the right
        fixes 0.83–0.93 of their samples within 2 m of a DB line, a fix 54 m off 0.62).
    ridge_min_inlier_fraction : float
        ``min_inlier_fraction`` of a fix from the dark-ridge road evidence
        (``register_frame(ridge_fallback=True)``), whose lines are fewer and noisier than the
        colour classes': on the benchmark worlds (seeds 7, 11 and 5 × 3 epochs, vector DB)
        its right fixes have 0.78–1.0 of their samples within 2 m of a DB line, with one
        exception of 0.52–0.69 per seed and epoch, and every fix more than 4 m off 0.55–0.75
        (``docs/registration.md``); that was 0.8. With the shadow-robust road of the fallback
        (:func:`~tan_gis.imagery.ridge_mask.shadow_robust_road_classification`) frames whose
        road is not all in the DB fitted 74–77 %: at 0.75, seeds 7, 11, 5 and 9 × 3 epochs ×
        vector and imagery DB (360 frames) gained 8 strong-change fixes (errors 0.6–1.2 m), no
        false fix, the largest strong-change error 1.8 m.
    ridge_backed_min_inlier_fraction : float
        A dark-ridge fix with fewer than ``ridge_min_inlier_fraction`` of its samples on DB lines
        but at least this fraction is taken when the frame shows ``backed_db_explained`` (half)
        of the DB lines in its view, of at least ``min_line_samples // 2`` DB samples: the frame's ridge road holds dark bars that are not roads
        (hedges, shadowed field edges), but the roads the DB has there are there. World seeds
        5, 7, 9, 11, 13, 17, 19 and 23 × 3 epochs × vector and imagery DB (720 frames) with the
        ridge inlier test at 0.60: the fits of 0.60–0.75 that passed every other check were six
        right ones (0.70–0.74 inliers, 0.53–0.92 of the DB in view shown, 0.3–0.7 m off) and one
        100 m off (seed 13 strong change #4, imagery DB: a street-grid block over, 0.73 inliers,
        0.28 shown). ``ridge_min_inlier_fraction`` (or more) switches the band off.
    ridge_min_samples_per_radius : float
        ``min_samples_per_radius`` of a fix from the dark-ridge road evidence: its few noisy
        lines fit a wrong stretch of road by chance more often, the wider the search. World seeds
        5, 7, 9, 11, 13, 17, 19 and 23 × 3 epochs × vector and imagery DB (720 frames): at 1.0 two
        false fixes against the imagery DB under the strong change (seed 19 #1: 218 samples for
        a 212 m search, 97 m off; seed 13 #14: 5.8 m off); at 1.2 neither, for five right
        strong-change fixes refused (1.1–1.2 samples per metre; ``docs/registration.md``).
    building_tiebreak : bool
        When the lines are refused as ambiguous and the region has a ``buildings`` layer (a
        vector DB from OSM or a cadastre), take the DB's building outlines into the frame at
        the winner and at each close rival, and measure how well they run along the frame's
        image edges (:func:`~tan_gis.matching.edges.outline_contrast`); the placement that
        stands out by ``min_building_ratio`` and ``min_building_contrast`` is taken as the
        winner — the data's winner or a rival, which then passes every check a winner does. A
        town grid repeats; its buildings do not. Benchmark worlds (seeds 7, 11, 5 × same epoch /
        other season / strong change, vector DB, 15 frames each): 41/27/9 → 44/32/11 of 45
        fixes each, no false fix (``docs/registration.md``).
    min_building_contrast : float
        The picked placement's contrast must reach this (1: outlines no sharper than the
        frame's average pixel; right placements on the benchmark worlds 2.3–3.7, one block
        over 0.9–2.2).
    min_building_ratio : float
        ... and this many times every other candidate's (a wrong winner whose rivals were
        wrong too scored 1.45 against 1.19). 1.3: a right placement under the strong change
        scored 2.25 against 1.67 (world seed 7, #11); 1.4 → 1.3 on seeds 7/11/5/9 × 3 epochs
        (180 frames, vector DB): +2 strong-change fixes (0.27 m, 0.51 m), the other counts
        the same, no false fix.
    min_building_samples : int
        Every candidate needs this many outline samples (0.5 m apart) inside the frame, or the
        buildings do not decide (200 m of outline: a few houses at a frame's edge decide nothing).
    building_tolerance_m : float
        Radius of the maximum filter over the frame's gradient magnitude, metres: an outline
        this far off its roof edge still finds it (footprints under roofs, relief displacement
        of tall buildings). 0 on the benchmark worlds, which render roofs flat on the ground: 1 m
        raised the rivals' contrast more than the right placements' (ratios 1.27–1.36 where
        they were 1.66–1.77) and resolved fewer frames.
    outline_resolve : bool
        The outline resolver (:func:`_resolve_along`): when the lines pin a fit across one
        axis only (refused as constrained in one direction, sliding, or ambiguous along the
        road), or the frame has too little line evidence for the lines alone
        (``min_line_samples``, ``min_samples_per_radius``) but at least
        ``outline_min_line_samples``, scan the DB's outlines (buildings and land parcels, the
        optional ``parcels`` layer) along that axis, and take the placement where they run
        along the frame's image edges by ``min_building_contrast`` and ``min_building_ratio``
        over every placement more than ``outline_peak_m`` away (of the winner and of every
        close rival). A frame of too little line evidence is fixed only so. Fixes have the
        module ``outlines`` and ``details["outline_resolve"]``. World seeds 7, 11, 5 and 9 × 3
        epochs (vector DB with buildings and parcels): see ``docs/registration.md``.
    vegetation_outlines : bool
        A DB with neither building footprints nor land parcels (an imagery DB) gives the
        outline resolver its imagery-drawn vegetation edges (field and forest boundaries) to
        scan instead, under the same tests. Not the building tie-break: there a wrong place
        stood out as clearly as the right ones do (world seed 7, strong change, #13: all
        candidates 145–281 m off, the best at 2.49 and 2.6 × the next). Imagery DBs of world
        seeds 5, 7, 9, 11, 13, 17, 19 and 23 × 3 epochs (360 frames): strong change 75 → 79
        fixes, other season 108 → 109, no false fix; of 27 placements 26 were 0.1–0.8 m off
        and one 422 m (seed 5, strong change, #8: the vegetation tie-break's run, refused as
        far from every place the lines fitted) (``docs/registration.md``, fourteenth round).
    outline_scan_m : float
        Half-length of the scan along the axis, metres (capped at the search radius).
    outline_peak_m : float
        Placements nearer than this to the peak (metres) are its own shoulder, not rivals;
        also the least of how far the lines may then move it along the axis. 5 m let a
        secondary peak 3.7 m from the truth win (seed 9, other season, #12: 3.8 m off, σ 0.5 m
        claimed).
    outline_move_sigmas : float
        How far the lines, refined from the outlines' placement, may move it along the axis,
        in σ of their disagreement: ``outline_move_sigmas · √(σ_u² + outline_sigma_m²)`` with
        ``σ_u`` the lines' own 1-σ along the axis (the fit's covariance), clipped to
        ``[outline_peak_m, 2 · outline_peak_m]``. Lines that pin the axis loosely (a fit
        refused at σ 0.9 m) may then disagree by more than the peak's shoulder without that
        refusing the outlines (world seed 7, strong change, #0: the lines 3.3 m off along the
        road, the outlines 0.6 m); 0 keeps ``outline_peak_m``.
    outline_sigma_m : float
        1-σ of the resolved position along the axis, metres (the fit's covariance there).
    outline_theta_deg : float
        Headings within ± this (degrees) of the fit's are scanned too: a fit along one road is
        not sure of its heading to half a degree, which blurs outlines 150 m away.
    outline_min_line_samples : int
        Fewest line samples (2 m apart) for the resolver to place a frame with too little line
        evidence for the lines alone (75: 150 m of road or shore).
    outline_across_m : float
        Across the axis the outlines must agree with the lines: their best placement across
        (± 6 m) may lie at most this far (metres) from the lines' fit.
    """

    search_sigmas: float = 3.0
    min_distinct_polygon: int = 2
    min_line_distinctiveness: float = 1.0
    min_line_score: float = 0.25
    max_refine_shift_m: float = 10.0
    max_sigma_h_m: float = 0.8
    min_inlier_fraction: float = 0.3
    backed_inlier_fraction: float = 0.0
    backed_db_explained: float = 0.5
    max_rival_fraction: float = 0.9
    min_rival_cost_ratio: float = 1.5
    min_cost_margin: float = 1.15
    distinct_m: float = 5.0
    probe_m: float = 15.0
    sample_step_m: float = 2.0
    cost_floor_m2: float = 0.25
    min_db_explained: float = 0.1
    rival_explained_ratio: float = 2.0
    max_basin_spread_m: float = 2.0
    min_line_samples: int = 150
    min_samples_per_radius: float = 1.0
    polish_max_m: float = 1.0
    vegetation_tiebreak: bool = True
    prior_arbitration: bool = False
    min_posterior_odds: float = 100.0
    residual_corr_m: float = 50.0
    vegetation_evidence: bool = True
    vegetation_min_inlier_fraction: float = 0.8
    ridge_min_inlier_fraction: float = 0.75
    ridge_backed_min_inlier_fraction: float = 0.65
    ridge_min_samples_per_radius: float = 1.2
    building_tiebreak: bool = True
    min_building_contrast: float = 2.0
    min_building_ratio: float = 1.3
    outline_resolve: bool = True
    vegetation_outlines: bool = True
    outline_scan_m: float = 60.0
    outline_peak_m: float = 2.5
    outline_sigma_m: float = 0.5
    outline_theta_deg: float = 1.0
    outline_min_line_samples: int = 75
    outline_across_m: float = 1.5
    outline_move_sigmas: float = 3.0
    min_building_samples: int = 400
    building_tolerance_m: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.min_posterior_odds) and self.min_posterior_odds >= 1.0):
            raise ValidationError(
                f"min_posterior_odds must be a finite number >= 1 (odds of the winner against a "
                f"rival), got {self.min_posterior_odds!r}"
            )
        if not (np.isfinite(self.residual_corr_m) and self.residual_corr_m > 0):
            raise ValidationError(
                f"residual_corr_m must be a finite length > 0 metres, got {self.residual_corr_m!r}"
            )
        if not (np.isfinite(self.min_building_ratio) and self.min_building_ratio >= 1.0):
            raise ValidationError(
                f"min_building_ratio must be a finite number >= 1 (the picked placement's contrast "
                f"over every other's), got {self.min_building_ratio!r}"
            )
        if not (np.isfinite(self.min_building_contrast) and self.min_building_contrast > 0.0):
            raise ValidationError(
                f"min_building_contrast must be a finite number > 0 (1 = the frame's mean gradient), "
                f"got {self.min_building_contrast!r}"
            )
        if not (isinstance(self.min_building_samples, int) and self.min_building_samples >= 1):
            raise ValidationError(
                f"min_building_samples must be a whole number >= 1 of outline samples, got {self.min_building_samples!r}"
            )
        for name, what in (
            ("building_tolerance_m", "length >= 0 metres"),
            ("outline_move_sigmas", "number >= 0 of standard deviations"),
            ("outline_theta_deg", "angle >= 0 degrees"),
            ("ridge_min_samples_per_radius", "number >= 0 of samples per metre"),
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValidationError(f"{name} must be a finite {what}, got {value!r}")
        for name in ("outline_scan_m", "outline_peak_m", "outline_sigma_m", "outline_across_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValidationError(f"{name} must be a finite length > 0 metres, got {value!r}")
        if not (
            np.isfinite(self.rival_explained_ratio)
            and (self.rival_explained_ratio == 0 or self.rival_explained_ratio >= 1)
        ):
            raise ValidationError(
                f"rival_explained_ratio must be 0 (off) or a finite ratio >= 1, got {self.rival_explained_ratio!r}"
            )
        if not (isinstance(self.outline_min_line_samples, int) and self.outline_min_line_samples >= 1):
            raise ValidationError(
                f"outline_min_line_samples must be a whole number >= 1 of line samples, "
                f"got {self.outline_min_line_samples!r}"
            )
        for name in (
            "min_inlier_fraction",
            "backed_inlier_fraction",
            "backed_db_explained",
            "vegetation_min_inlier_fraction",
            "ridge_min_inlier_fraction",
            "ridge_backed_min_inlier_fraction",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValidationError(
                    f"{name} must be a fraction in [0, 1] of the line samples, got {value!r}"
                )


@dataclass(frozen=True)
class _DBSide:
    """What the association needs of a region's DB, whatever the frame: its line geometries
    (road centrelines and shorelines, or water outlines), its imagery-drawn vegetation edges,
    and its intersections with grid azimuths (true azimuths + the grid convergence)."""

    lines: list[shapely.Geometry]
    vegetation: list[shapely.Geometry]
    intersections: IntersectionSet
    building_outlines: np.ndarray  # (N, 2) metres, every 0.5 m along the footprints' rings
    outlines: np.ndarray  # (N, 2) metres: the buildings' samples, then the land parcels' (resolver)
    vegetation_outlines: np.ndarray  # (N, 2) metres, every 0.5 m along `vegetation` (resolver)


# Per loaded region, kept as long as the Region object lives (keyed by identity: a Region's
# layers are not modified after loading). ~3 ms per frame of GeoDataFrame access, JSON parsing
# of the branch azimuths and pyproj convergence, the same for every frame of a region.
_DB_SIDES: weakref.WeakKeyDictionary[Region, _DBSide] = weakref.WeakKeyDictionary()


def _db_side(region: Region) -> _DBSide:
    """The region's :class:`_DBSide`, made on first use."""
    got = _DB_SIDES.get(region)
    if got is None:
        db_pts = region.layers[INTERSECTIONS]
        if len(db_pts):
            conv = grid_north_offset_deg(
                region.crs, db_pts.geometry.x.to_numpy(), db_pts.geometry.y.to_numpy()
            )
            d_int = IntersectionSet.from_frame(db_pts, azimuth_offset_deg=conv)
        else:
            d_int = IntersectionSet(np.empty((0, 2)), ())
        bld = outline_samples(_layer_geoms(region.layers, BUILDINGS), BUILDING_STEP_M)
        veg = _imagery_vegetation(region.layers)
        got = _DBSide(
            _line_geoms(region.layers),
            veg,
            d_int,
            bld,
            np.concatenate([bld, outline_samples(_layer_geoms(region.layers, PARCELS), BUILDING_STEP_M)]),
            sample_lines(veg, BUILDING_STEP_M) if veg else np.empty((0, 2)),
        )
        _DB_SIDES[region] = got
    return got


def _layer_geoms(layers: dict[str, Any], name: str) -> list[shapely.Geometry]:
    return layers[name].geometry.to_list() if name in layers and len(layers[name]) else []


def _imagery_vegetation(layers: dict[str, Any]) -> list[shapely.Geometry]:
    """The DB's vegetation edges drawn from imagery (``source`` ``imagery:…``), the only ones
    the frame's vegetation edges are comparable with: a map's forest polygons are not the
    image chain's vegetation class (grass, crops, trees)."""
    if VEGETATION_EDGES not in layers or not len(layers[VEGETATION_EDGES]):
        return []
    gdf = layers[VEGETATION_EDGES]
    if "source" not in gdf.columns:
        return []
    keep = gdf["source"].astype(str).str.startswith(IMAGERY_SOURCE_PREFIX).to_numpy()
    return list(gdf.geometry[keep])


def _line_geoms(layers: dict[str, Any]) -> list[shapely.Geometry]:
    out: list[shapely.Geometry] = []
    for name in LINE_LAYERS:
        if name in layers and len(layers[name]):
            out.extend(layers[name].geometry.to_list())
    if (
        WATER_BODIES in layers
        and len(layers[WATER_BODIES])
        and not (SHORELINES in layers and len(layers[SHORELINES]))
    ):
        out.extend(g.boundary for g in layers[WATER_BODIES].geometry)
    return out


BUILDING_STEP_M = 0.5  # spacing of the building outline samples (about two frame pixels at 0.3 m)
WIDE_CLIP_M = 8.0
WIDE_TOL_M = 0.05  # the wide stage stops at 5 cm steps, the tight one at 1 cm
TIGHT_TOL_M = 0.01
SAME_BASIN_M = 0.5  # wide-stage ends closer than this share one tight fit
FIELD_MARGIN_M = (
    32.0  # a basin probe 15 m off still has the 16 m a fit needs (was 40 m: same fits, 8 % more cells)
)
FIELD_RES_M = 0.5
POLISH_SPACING_M = (
    0.5  # DB resampling of the polish (distances across the local direction: exact on straight stretches)
)


def _field_for(
    samples: np.ndarray, db_lines: list[shapely.Geometry], start: Rigid2D, fields: list[DistanceField]
) -> DistanceField | None:
    """A distance field (0.5 m cells, distances to 8 m) that covers the samples moved by ``start``
    with room for the fit to move: one of ``fields`` when it does, else a new one (appended).
    Both stages of a fit, and the basin probes around it, share one field."""
    if len(samples) < 10 or not db_lines:
        return None
    moved = start.apply(samples)
    for f in fields:
        if f.covers(moved, 2.0 * WIDE_CLIP_M):  # room to move 8 m and still see 8 m
            return f
    x0, y0 = moved.min(axis=0) - FIELD_MARGIN_M
    x1, y1 = moved.max(axis=0) + FIELD_MARGIN_M
    # cells aligned to a fixed lattice: the same DB line draws the same way in every field
    x0, y0 = np.floor(x0 / FIELD_RES_M) * FIELD_RES_M, np.floor(y0 / FIELD_RES_M) * FIELD_RES_M
    f = distance_field(db_lines, (x0, y0, x1, y1), FIELD_RES_M, max_m=WIDE_CLIP_M)
    fields.append(f)
    return f


def _refine(
    samples: np.ndarray,
    db_lines: list[shapely.Geometry],
    start: Rigid2D,
    step_m: float,
    fields: list[DistanceField] | None = None,
    done: list[tuple[Rigid2D, LineFit]] | None = None,
) -> LineFit | None:
    """Wide basin (distances truncated at 8 m), then tight (3 m), from ``start``.

    ``done`` memoises the fits of one frame by the end of their wide stage: a start whose wide
    stage ends within ``SAME_BASIN_M`` of an earlier one's (a basin probe that rolls back into
    the winner's basin, two coarse peaks of one place) gets the earlier tight fit, not a new one.
    """
    field = _field_for(samples, db_lines, start, [] if fields is None else fields)
    if field is None:
        return None
    wide = _wide(samples, start, step_m, field)
    if wide is None:
        return None
    for w, f in done or []:
        if (
            np.hypot(w.tx - wide.tx, w.ty - wide.ty) < SAME_BASIN_M
            and abs(w.theta_rad - wide.theta_rad) < 1e-3
        ):
            return f
    fit = refine_lines(samples, db_lines, wide, step_m=step_m, field=field, tol_m=TIGHT_TOL_M)
    if fit is not None and done is not None:
        done.append((wide, fit))
    return fit


def _wide(samples: np.ndarray, start: Rigid2D, step_m: float, field: DistanceField) -> Rigid2D | None:
    """The wide-basin stage (distances truncated at 8 m) on every other sample, to 5 cm: it
    only has to bring the fit into the tight stage's basin (half the samples, a third of the
    iterations of a fit to 1 mm)."""
    sub = samples[::2]
    wide = refine_lines(sub, [], start, step_m=2 * step_m, clip_m=WIDE_CLIP_M, field=field, tol_m=WIDE_TOL_M)
    return None if wide is None else wide.correction


def _close_rivals(
    fit: LineFit, rivals: list[LineFit], floor: float, best_cost: float, p: RegistrationParams
) -> list[LineFit]:
    """The rivals that make the winner ``fit`` ambiguous (see :func:`_rival_and_spread`)."""
    c = fit.correction
    dist = [float(np.hypot(f.correction.tx - c.tx, f.correction.ty - c.ty)) for f in rivals]
    return [
        f
        for f, d in zip(rivals, dist, strict=True)
        if d > p.distinct_m
        and (
            (
                f.inliers >= p.max_rival_fraction * fit.inliers
                and f.cost_m2 + floor < p.min_rival_cost_ratio * best_cost
            )
            or f.cost_m2 + floor < p.min_cost_margin * best_cost
        )
    ]


def _building_pick(
    fit: LineFit,
    close: list[LineFit],
    record: dict[str, Any],
    db_outlines: np.ndarray,
    edges: EdgeMap | None,
    p: RegistrationParams,
) -> LineFit | None:
    """The building tie-break (:attr:`RegistrationParams.building_tiebreak`): of the winner
    ``fit`` and its ``close`` rivals, the one at which the DB's building outlines
    (``db_outlines``, ``(N, 2)`` metres) run along the frame's image edges clearly better than at
    every other (:func:`~tan_gis.matching.edges.outline_contrast`), or None when none does or
    the frame and DB have too little of them in common. ``record`` gets the contrasts and
    sample counts, and why nothing was picked."""
    if edges is None or not len(db_outlines) or not close:
        record["reason"] = "no building outlines in the DB" if not len(db_outlines) else "no edge map"
        return None
    cands = [fit, *close]
    scores = [outline_contrast(edges, db_outlines, f.correction) for f in cands]
    contrast = [g for g, _ in scores]
    counts = [n for _, n in scores]
    record.update(contrast=contrast, samples=counts)
    if min(counts) < p.min_building_samples:
        record["reason"] = (
            f"too few building outline samples in view ({min(counts)} < {p.min_building_samples})"
        )
        return None
    best = int(np.argmax(contrast))
    others = max(g for k, g in enumerate(contrast) if k != best)
    if contrast[best] < p.min_building_contrast or contrast[best] < p.min_building_ratio * others:
        record["reason"] = (
            f"no placement stands out: contrast {contrast[best]:.2f} against {others:.2f} "
            f"({p.min_building_contrast:g} and {p.min_building_ratio:g}× needed)"
        )
        return None
    record["picked"] = "winner" if best == 0 else "rival"
    return cands[best]


def _rival_explains_more(
    fit: LineFit,
    rivals: list[LineFit],
    explained: float,
    samples: np.ndarray,
    frame_lines: list[shapely.Geometry],
    db_lines: list[shapely.Geometry],
    view: shapely.Geometry,
    p: RegistrationParams,
    details: dict[str, Any],
) -> str:
    """Why the winner ``fit`` is refused for a rival that shows more of the DB (or ""): a rival
    more than ``distinct_m`` away with at least ``max_rival_fraction`` of its inliers whose
    place has ``rival_explained_ratio`` times the share of its DB lines (in the moved footprint
    ``view``) near a frame line that the winner's place has (``explained``). The frame's lines
    fit both; the winner's place holds roads the frame does not show, the rival's what it
    shows. ``details["refine"]["rival_explained"]`` gets the rivals' shares."""
    shares: list[float] = []
    done: list[Rigid2D] = []
    w = fit.correction
    for f in rivals:
        c = f.correction
        if (
            f.inliers < p.max_rival_fraction * fit.inliers
            or np.hypot(c.tx - w.tx, c.ty - w.ty) <= p.distinct_m
        ):
            continue
        if any(np.hypot(c.tx - o.tx, c.ty - o.ty) <= p.distinct_m for o in done):
            continue  # one place, one measurement
        done.append(c)
        share = line_evidence(
            samples, frame_lines, db_lines, c, view, step_m=p.sample_step_m
        ).backward_fraction
        shares.append(float(share))
        if share >= p.min_db_explained and share >= p.rival_explained_ratio * explained:
            details["refine"]["rival_explained"] = shares
            return (
                f"ambiguous: a place {np.hypot(c.tx - w.tx, c.ty - w.ty):.0f} m away fits {f.inliers} of the "
                f"winner's {fit.inliers} line samples and shows {100 * share:.0f} % of the DB lines in its "
                f"view, the winner's place {100 * explained:.0f} % ({p.rival_explained_ratio:g}× needed)"
            )
    details["refine"]["rival_explained"] = shares
    return ""


def _lines_move_max_m(var_along_m2: float, p: RegistrationParams) -> float:
    """How far (metres) the lines, refined from the outline resolver's placement, may move it
    along the axis: ``outline_move_sigmas`` σ of the disagreement of the lines (their variance
    along the axis ``var_along_m2``, m²) and the outlines (``outline_sigma_m``), within
    ``[outline_peak_m, 2 · outline_peak_m]`` — the more loosely the lines pin the axis
    themselves, the farther their own basin may lie from the outlines' placement."""
    sigma = float(np.sqrt(max(var_along_m2, 0.0))) if np.isfinite(var_along_m2) else np.inf
    return float(
        np.clip(
            p.outline_move_sigmas * np.hypot(sigma, p.outline_sigma_m), p.outline_peak_m, 2 * p.outline_peak_m
        )
    )


def _slide_turn(f: LineFit, fits: list[LineFit], u: np.ndarray, p: RegistrationParams) -> float:
    """How the heading turns (radians per metre) as the fit ``f`` slides along its weak axis
    ``u``: a road that curves one way (an arc) fits as well turned about its centre, so the
    equally good fits along it (``fits``, the winner and its rivals) differ in heading in
    proportion to their distance along the axis. Least squares through ``f`` over the fits that
    lie along the axis (across it within a fifth of their distance along it, plus
    ``outline_across_m``); 0 when none does (a straight road: its rivals share its heading)."""
    c = f.correction
    nrm = np.array([-u[1], u[0]])
    d = np.array([[g.correction.tx - c.tx, g.correction.ty - c.ty] for g in fits if g is not f]).reshape(
        -1, 2
    )
    if not len(d):
        return 0.0
    dth = np.array([g.correction.theta_rad - c.theta_rad for g in fits if g is not f])
    along, across = d @ u, np.abs(d @ nrm)
    keep = (np.abs(along) > p.outline_peak_m) & (across <= 0.2 * np.abs(along) + p.outline_across_m)
    if not keep.any():
        return 0.0
    return float(np.sum(along[keep] * dth[keep]) / np.sum(along[keep] ** 2))


def _slide_path(c: Rigid2D, u: np.ndarray, kappa: float, shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translations ``(tx, ty)`` (metres, each ``(M,)``) of the correction ``c`` slid by
    ``shifts`` (metres) along the axis ``u`` of a road turning ``kappa`` radians per metre: the
    rotation about the arc's centre to second order, ``s u + (κ s² / 2) n`` with ``n`` the
    axis turned 90° anticlockwise (a straight line when ``kappa`` is 0)."""
    bend = 0.5 * kappa * shifts**2
    return c.tx + shifts * u[0] - bend * u[1], c.ty + shifts * u[1] + bend * u[0]


def _resolve_along(
    fit: LineFit,
    rivals: list[LineFit],
    samples: np.ndarray,
    db_lines: list[shapely.Geometry],
    outlines: np.ndarray,
    edges: EdgeMap | None,
    fields: list[DistanceField],
    memo: list[tuple[Rigid2D, LineFit]],
    sigma_h_m: float,
    p: RegistrationParams,
    record: dict[str, Any],
) -> LineFit | None:
    """The outline resolver (:attr:`RegistrationParams.outline_resolve`).

    The lines pin the winner ``fit`` across its weak axis only (one road, a river beside it, a
    road slid along itself onto equally good places), or rivals (``rivals``: those that make it
    ambiguous) fit as well elsewhere. Each candidate — the winner and every rival — is scanned
    along its own weak axis (its covariance's major axis; ± ``outline_scan_m``, capped at the
    search radius, every metre, the heading within ± ``outline_theta_deg``) for where the DB's
    outlines (buildings and land parcels, ``outlines`` ``(N, 2)`` metres) run along the frame's
    image edges (:func:`~tan_gis.matching.edges.outline_contrasts`). The best placement must
    reach ``min_building_contrast`` and ``min_building_ratio`` times every placement more than
    ``outline_peak_m`` from it, of any candidate. It is refined on a four times finer grid, the
    lines are refined from there (they may move it along the axis by at most
    ``outline_move_sigmas`` σ of their disagreement, within ``outline_peak_m`` and twice it: the
    along-axis position stays the outlines', the across-axis one becomes the lines'), and the
    fit's variance along the axis becomes ``outline_sigma_m``². None when
    nothing stands out; ``record`` gets the contrasts and why.
    """
    if edges is None:
        record["reason"] = "no edge map"
        return None
    step = np.radians(p.outline_theta_deg / 2)
    reach = min(p.outline_scan_m, p.search_sigmas * sigma_h_m)
    shifts = np.arange(-reach, reach + 1e-9, 1.0)
    ths = np.arange(-2, 3) * step
    tt, sg = np.meshgrid(ths, shifts, indexing="ij")
    # only outlines that some scanned placement can bring into the edge map's core count: those
    # within the reach (plus the heading's sweep) of the core under each candidate's fit
    rows, cols = edges.core.shape
    corners = np.array([(~edges.to_pixel) @ (x, y) for x, y in ((0, 0), (cols, 0), (0, rows), (cols, rows))])
    mid = corners.mean(axis=0)
    half = float(np.max(np.hypot(*(corners - mid).T)))
    px_m = float(np.hypot(edges.to_pixel.a, edges.to_pixel.d))  # pixels per metre
    margin_m = reach + half * np.radians(p.outline_theta_deg) + 5.0
    gap = edges.gap_px / px_m  # metres (the edge map keeps it for the frame's next scan)
    cands: list[tuple[LineFit, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]] = []
    every = [fit, *rivals]
    for f in every:
        cov = f.covariance[1:, 1:]
        if not np.isfinite(cov).all():
            continue
        u = np.linalg.eigh(cov)[1][:, 1]  # the weak axis (largest variance)
        c = f.correction
        kappa = _slide_turn(f, every, u, p)  # heading change per metre along the axis
        centre = c.apply(mid[None, :])[0]  # the edge map's middle in the DB under this fit
        near = outlines[np.hypot(outlines[:, 0] - centre[0], outlines[:, 1] - centre[1]) <= half + margin_m]
        back = c.inverse().apply(near)  # prior placement
        tp = edges.to_pixel
        col = tp.a * back[:, 0] + tp.b * back[:, 1] + tp.c
        row = tp.d * back[:, 0] + tp.e * back[:, 1] + tp.f
        ci = np.clip(np.floor(col).astype(np.intp), 0, cols - 1)
        ri = np.clip(np.floor(row).astype(np.intp), 0, rows - 1)
        off = np.hypot(
            np.maximum(np.maximum(-col, col - cols), 0), np.maximum(np.maximum(-row, row - rows), 0)
        )
        near = near[gap[ri, ci] + off / px_m <= margin_m]
        g, n = outline_contrasts(
            edges,
            near[::4],
            c.theta_rad + (tt + kappa * sg).ravel(),
            *_slide_path(c, u, kappa, sg.ravel()),
            (c.cx, c.cy),
        )  # fmt: skip  (every 2 m of outline on the coarse grid)
        g = np.where(n >= p.min_building_samples / 4, g, np.nan).reshape(tt.shape)
        prof = np.nanmax(np.where(np.isfinite(g), g, -np.inf), axis=0)  # the best heading's
        px, py = _slide_path(c, u, kappa, shifts)  # the map's middle per shift
        where = centre[None, :] + np.column_stack([px - c.tx, py - c.ty])
        cands.append((f, u, g, prof, where, near, kappa))
    if not cands or not any(np.isfinite(cd[3]).any() for cd in cands):
        record["reason"] = f"too few outline samples in view (< {p.min_building_samples})"
        return None
    i = max(range(len(cands)), key=lambda m: float(np.max(cands[m][3])))
    f, u, g, prof, where, outlines, kappa = cands[i]
    k = int(np.argmax(prof))
    other = 0.0
    for _, _, _, pr, wh, _, _ in cands:  # every placement of any candidate away from the peak
        far = np.hypot(*(wh - where[k]).T) > p.outline_peak_m
        if far.any():
            other = max(other, float(np.max(pr[far])))
    c = f.correction
    j = int(np.nanargmax(g[:, k]))
    fth = ths[j] + kappa * shifts[k] + np.arange(-4, 5) * step / 4
    fss = shifts[k] + np.arange(-6, 7) * 0.25
    ft, fs_ = np.meshgrid(fth, fss, indexing="ij")
    fg, fn = outline_contrasts(
        edges,
        outlines,
        c.theta_rad + ft.ravel(),
        *_slide_path(c, u, kappa, fs_.ravel()),
        (c.cx, c.cy),
    )
    fg = np.where(fn >= p.min_building_samples, fg, np.nan)
    if not np.isfinite(fg).any():
        record["reason"] = f"too few outline samples in view ({int(fn.max())} < {p.min_building_samples})"
        return None
    m = int(np.nanargmax(fg))
    best, dth, s = float(fg[m]), float(ft.ravel()[m]), float(fs_.ravel()[m])
    record.update(
        candidate=i, candidates=len(cands), shift_m=s, dtheta_deg=float(np.degrees(dth)), contrast=best,
        other=other, axis=[float(u[0]), float(u[1])], turn_deg_per_100m=float(np.degrees(kappa) * 100),
    )  # fmt: skip
    if best < p.min_building_contrast or best < p.min_building_ratio * other:
        record["reason"] = (
            f"no placement stands out: contrast {best:.2f} against {other:.2f} "
            f"({p.min_building_contrast:g} and {p.min_building_ratio:g}× needed)"
        )
        return None
    sx, sy = _slide_path(c, u, kappa, np.array([s]))
    start = Rigid2D(c.theta_rad + dth, float(sx[0]), float(sy[0]), c.cx, c.cy)
    r = _refine(samples, db_lines, start, p.sample_step_m, fields, memo)
    if r is None:
        record["reason"] = "the lines do not refine at the placement"
        return None
    along = float(np.array([r.correction.tx - start.tx, r.correction.ty - start.ty]) @ u)
    record["lines_along_m"] = along
    tol = _lines_move_max_m(float(u @ f.covariance[1:, 1:] @ u), p)
    record["lines_move_max_m"] = tol
    if abs(along) > tol:
        record["reason"] = f"the lines move the placement {along:.1f} m along the axis (at most {tol:.1f} m)"
        return None
    # the along-axis position is the outlines', the across-axis one the lines'
    corr = Rigid2D(
        r.correction.theta_rad, r.correction.tx - along * u[0], r.correction.ty - along * u[1], c.cx, c.cy
    )
    nrm = np.array([-u[1], u[0]])
    # across the axis the lines place the frame; the outlines must agree there too (a rival on
    # a parallel line — a river's far bank — keeps an outline peak along the axis)
    across = np.arange(-6.0, 6.01, 0.5)
    xg, _ = outline_contrasts(
        edges, outlines, np.full(across.size, corr.theta_rad), corr.tx + across * nrm[0], corr.ty + across * nrm[1],
        (c.cx, c.cy),
    )  # fmt: skip
    t_best = float(across[int(np.nanargmax(xg))]) if np.isfinite(xg).any() else 0.0
    record["outlines_across_m"] = t_best
    if abs(t_best) > p.outline_across_m:
        record["reason"] = f"the outlines place the frame {t_best:.1f} m across the lines' fit"
        return None
    # at the fix itself (the lines' heading and place across the axis) the outlines must still
    # run along the image edges as the scan claimed
    at_fix = float(xg[int(np.argmin(np.abs(across)))])
    record["contrast_at_fix"] = at_fix
    if not at_fix >= p.min_building_contrast:
        record["reason"] = (
            f"at the refined fix the outlines' contrast is {at_fix:.2f} ({p.min_building_contrast:g} needed)"
        )
        return None
    cf = r.covariance.copy()
    cf[1:, 1:] = float(nrm @ cf[1:, 1:] @ nrm) * np.outer(nrm, nrm) + p.outline_sigma_m**2 * np.outer(u, u)
    cf[0, 1:] = cf[1:, 0] = 0.0
    record["picked"] = "winner" if i == 0 else "rival"
    return LineFit(corr, cf, r.rms_m, r.inliers, r.n_samples, r.cost_m2)


def _posterior_log_odds(
    fit: LineFit,
    rival: LineFit,
    centre: tuple[float, float],
    *,
    sigma_h_m: float,
    sigma_yaw_deg: float,
    floor: float,
    p: RegistrationParams,
) -> tuple[float, float]:
    """Log prior odds and log likelihood ratio of the winner ``fit`` against ``rival`` (nats).

    Prior: each fit's position (the corrected ``centre``, metres) and heading correction
    (``theta_rad``) under an isotropic Gaussian centred on the prior (``centre``, heading
    correction 0) with 1-σ ``sigma_h_m`` and ``sigma_yaw_deg``; the log odds are half the
    difference of the squared Mahalanobis distances, rival's minus winner's.

    Likelihood: the truncated squared residuals of a fit as Gaussian with their own scale
    (its maximum-likelihood value, ``(cost_m2 + floor) / n``), whose profile log-likelihood is
    ``-(n_eff / 2) log(cost_m2 + floor)`` up to a constant shared by both fits (the same
    samples). ``n_eff = n_samples * sample_step_m / residual_corr_m`` counts stretches of line,
    not samples: a 2 m sample spacing would claim odds of e^20 from a 10 % cost difference,
    which the benchmark's ambiguous frames (the truth often the costlier fit) contradict.
    The noise floor ``floor`` (m², :attr:`RegistrationParams.cost_floor_m2` per sample)
    keeps two near-perfect fits equal.
    """
    yaw = np.radians(sigma_yaw_deg)

    def m2(f: LineFit) -> float:
        x, y = f.correction.apply(np.array([centre]))[0]
        return float(
            ((x - centre[0]) ** 2 + (y - centre[1]) ** 2) / sigma_h_m**2 + (f.correction.theta_rad / yaw) ** 2
        )

    log_prior = 0.5 * (m2(rival) - m2(fit))
    n_eff = max(fit.n_samples * p.sample_step_m / p.residual_corr_m, 1.0)
    log_lik = 0.5 * n_eff * float(np.log((rival.cost_m2 + floor) / (fit.cost_m2 + floor)))
    return log_prior, log_lik


def _rival_and_spread(
    fit: LineFit, rivals: list[LineFit], floor: float, best_cost: float, p: RegistrationParams
) -> tuple[LineFit | None, float]:
    """The strongest rival of the winner ``fit`` among ``rivals`` (or None), and the spread of
    the fits as good as the winner inside its basin (metres); costs compared above ``floor``.

    A rival is another place (more than ``distinct_m`` away) that keeps nearly as many inliers
    *and* whose robust cost (sum of truncated squared distances) is not clearly higher: equal
    inlier counts at two places with one fit three times tighter is not an ambiguity. Or one
    whose robust cost is within ``min_cost_margin`` of the winner's, whatever the inlier counts
    (counts at a 2 m threshold differ by chance). The spread is the multi-start scatter inside
    the winner's basin: an empirical check of the covariance, which a flat valley (a road slid
    along itself by a few metres at equal cost) fools. Both only grow as rivals are added.
    """
    c = fit.correction
    dist = [float(np.hypot(f.correction.tx - c.tx, f.correction.ty - c.ty)) for f in rivals]
    close = _close_rivals(fit, rivals, floor, best_cost, p)
    rival = max(close, key=lambda f: f.inliers) if close else None
    same = [d for f, d in zip(rivals, dist, strict=True) if f.cost_m2 + floor < p.min_cost_margin * best_cost]
    return rival, max([d for d in same if d <= p.distinct_m], default=0.0)


def register_features(
    features: dict[str, Any],
    region: Region,
    centre: tuple[float, float],
    *,
    sigma_h_m: float,
    sigma_yaw_deg: float,
    params: RegistrationParams | None = None,
    parallel: bool = False,
    time_budget_s: float | None = None,
    footprint: shapely.Geometry | None = None,
    image: GeoImage | None = None,
    cache: dict[str, Any] | None = None,
) -> tuple[Rigid2D, dict[str, Any]] | FailedRegistration:
    """Associate frame features (layers in the region's CRS, placed by the prior) with the DB.

    Road centrelines and shorelines decide. When they are refused as ambiguous (two places fit
    almost equally) and the region has building footprints and ``image`` is given, the place at
    which the footprints' outlines run along the frame's image edges clearly better than at the
    others is taken (the building tie-break, ``RegistrationParams.building_tiebreak``; a fix it
    decided has ``"buildings"`` among its modules). When they stay ambiguous and the DB has
    vegetation edges drawn from imagery, the association is run
    once more with the vegetation edges of the frame and of the DB added (the vegetation
    tie-break, ``RegistrationParams.vegetation_tiebreak``); its fix is taken only when it passes
    every check and lies within ``distinct_m`` of one of the places the lines alone fitted.
    When they are refused for want of evidence instead (too few samples, no fit, a failed
    check), the vegetation edges join the lines as evidence of their own
    (``RegistrationParams.vegetation_evidence``), under a stricter inlier test; a fix from them
    has ``"vegetation"`` among its modules and ``details["vegetation_evidence"]``.

    Parameters
    ----------
    features : dict of str to GeoDataFrame
        The frame's ``intersections`` and line layers (as :func:`extract_features` gives them).
    region : Region
        DB features around the prior.
    centre : (float, float)
        Centre of rotation, metres (the prior's nadir point).
    sigma_h_m, sigma_yaw_deg : float
        Prior horizontal and heading 1-σ.
    footprint : shapely Polygon, optional
        The frame's ground footprint under the prior (metres, the region's CRS), for the
        DB → frame diagnostic ``details["refine"]["db_in_view_explained"]``; default the convex
        hull of the frame's line samples.
    image : GeoImage, optional
        The image the features were extracted on (the frame placed by the prior), for the
        building tie-break (:attr:`RegistrationParams.building_tiebreak`); without it, or
        without a ``buildings`` layer in the region, ambiguities stay refused.
    cache : dict, optional
        Kept by the caller across calls on the same ``image`` (another feature set of the same
        frame, as :func:`register_frame`'s dark-ridge pass): holds the image's edge map, made
        once. Given with another image object, it is emptied first.

    Returns
    -------
    (Rigid2D, dict) or FailedRegistration
        The correction and its diagnostics (``modules``, ``matches``, ``residual_m``,
        ``covariance`` over (theta, tx, ty); ``tiebreak`` when the vegetation decided), or why
        there is none.
    """
    p = params or RegistrationParams()
    if image is not None and image.crs is not None and region.crs is not None and image.crs != region.crs:
        raise ValidationError(
            f"register_features: the frame image {image.name} is in {image.crs.name}, the region in "
            f"{region.crs.name}; give the image the features were extracted on, in the region's CRS"
        )
    t0 = time.perf_counter()
    frame_lines = _line_geoms(features)
    db = _db_side(region)
    db_lines = db.lines
    kw: dict[str, Any] = dict(
        sigma_h_m=sigma_h_m, sigma_yaw_deg=sigma_yaw_deg, p=p, parallel=parallel,
        time_budget_s=time_budget_s, footprint=footprint, d_int=db.intersections, shared={},
        image=image, db_outlines=db.building_outlines,
        outlines=db.vegetation_outlines if p.vegetation_outlines and not len(db.outlines) else db.outlines,
        edge_cache=_cache_for(cache, image),
    )  # fmt: skip
    out = _associate(features, region, centre, frame_lines, db_lines, **kw)
    if not isinstance(out, FailedRegistration):
        return out
    db_veg = db.vegetation
    frame_veg = _layer_geoms(features, VEGETATION_EDGES)
    if not out.details.get("ambiguous_lines"):
        if p.vegetation_evidence and db_veg and frame_veg:
            return _with_vegetation_evidence(
                out, features, region, centre, frame_lines + frame_veg, db_lines + db_veg, kw, t0
            )
        return out
    if not (p.vegetation_tiebreak and db_veg and frame_veg):
        return out
    if not _budget_left(kw, t0):
        out.details["tiebreak"] = {"reason": "time budget exceeded"}
        return out
    veg = _associate(features, region, centre, frame_lines + frame_veg, db_lines + db_veg, **kw)
    if isinstance(veg, FailedRegistration):
        out.details["tiebreak"] = {"reason": veg.reason}
        return out
    corr, details = veg
    fix = corr.apply(np.array([centre]))[0]
    places = out.details.get("fits", [])
    gap = min((float(np.hypot(f["x"] - fix[0], f["y"] - fix[1])) for f in places), default=np.inf)
    if gap > p.distinct_m:
        out.details["tiebreak"] = {
            "reason": f"the vegetation fit lies {gap:.1f} m from every place the lines fitted"
        }
        return out
    details["tiebreak"] = {"lines_refusal": out.reason, "gap_m": gap, "places": len(places)}
    details["modules"] = (*details["modules"], "vegetation")
    return corr, details


def _cache_for(cache: dict[str, Any] | None, image: GeoImage | None) -> dict[str, Any]:
    """:func:`register_features`' ``cache``, emptied when it was kept for another image (a
    fresh dict when there is none)."""
    if cache is None:
        return {}
    if cache.get("image") is not image:
        cache.clear()
        cache["image"] = image
    return cache


def _budget_left(kw: dict[str, Any], t0: float) -> bool:
    """Give a second association run (the keyword arguments ``kw`` of :func:`_associate`) what
    the first, started at ``t0`` (``time.perf_counter``), left of ``kw["time_budget_s"]``, in
    place; False when nothing is left."""
    if kw["time_budget_s"] is None:
        return True
    kw["time_budget_s"] -= time.perf_counter() - t0
    return bool(kw["time_budget_s"] > 0)


def _with_vegetation_evidence(
    out: FailedRegistration,
    features: dict[str, Any],
    region: Region,
    centre: tuple[float, float],
    frame_lines: list[shapely.Geometry],
    db_lines: list[shapely.Geometry],
    kw: dict[str, Any],
    t0: float,
) -> tuple[Rigid2D, dict[str, Any]] | FailedRegistration:
    """:attr:`RegistrationParams.vegetation_evidence`: the association once more on the lines
    with the vegetation edges (``frame_lines``, ``db_lines``: both added), under the stricter
    :attr:`RegistrationParams.vegetation_min_inlier_fraction`, after the lines alone gave
    ``out`` for want of evidence."""
    p: RegistrationParams = kw["p"]
    kw = dict(
        kw, p=replace(p, min_inlier_fraction=max(p.min_inlier_fraction, p.vegetation_min_inlier_fraction))
    )
    if not _budget_left(kw, t0):
        return out
    veg = _associate(features, region, centre, frame_lines, db_lines, **kw)
    if isinstance(veg, FailedRegistration):
        return FailedRegistration(
            f"{out.reason}; with the vegetation edges: {veg.reason}",
            out.modules,
            details={**out.details, "vegetation_evidence": {"reason": veg.reason}},
        )
    corr, details = veg
    details["vegetation_evidence"] = {"lines_refusal": out.reason}
    details["modules"] = (*details["modules"], "vegetation")
    return corr, details


def _associate(
    features: dict[str, Any],
    region: Region,
    centre: tuple[float, float],
    frame_lines: list[shapely.Geometry],
    db_lines: list[shapely.Geometry],
    *,
    sigma_h_m: float,
    sigma_yaw_deg: float,
    p: RegistrationParams,
    parallel: bool,
    time_budget_s: float | None,
    footprint: shapely.Geometry | None,
    d_int: IntersectionSet,
    shared: dict[str, Any],
    edge_cache: dict[str, Any],
    image: GeoImage | None,
    db_outlines: np.ndarray,
    outlines: np.ndarray,
) -> tuple[Rigid2D, dict[str, Any]] | FailedRegistration:
    """:func:`register_features` on the given frame and DB lines (metres, the region's CRS).

    ``d_int`` are the region's intersections (grid azimuths); ``shared`` keeps the intersection
    module's outcome (and the frame's edge map) for a second run on the same frame (the
    vegetation tie-break changes only the lines: the same frame and DB intersections give the
    same polygons). ``image`` is the frame the features were extracted on and
    ``db_outlines`` the region's building outline samples (``(N, 2)`` metres), for the building
    tie-break, and ``outlines`` those and its land parcels' (what the outline resolver scans)."""
    t0 = time.perf_counter()

    def edges() -> EdgeMap | None:
        if "edges" not in shared:  # made once per frame, and only when a tie-break needs it
            key = f"edges {p.building_tolerance_m!r}"
            if image is not None and len(outlines) and key not in edge_cache:
                edge_cache[key] = edge_map(image, tolerance_m=p.building_tolerance_m)
            shared["edges"] = edge_cache[key] if image is not None and len(outlines) else None
        got: EdgeMap | None = shared["edges"]
        return got

    radius = p.search_sigmas * sigma_h_m
    yaw_range = p.search_sigmas * sigma_yaw_deg
    details: dict[str, Any] = {}
    modules: list[str] = []
    samples = sample_lines(frame_lines, p.sample_step_m)
    # Frame intersections: grid azimuths of the frame CRS (= the region's CRS). DB azimuths are
    # from true North: grid = true + convergence.
    if "f_int" not in shared:
        shared["f_int"] = IntersectionSet.from_frame(
            features.get(INTERSECTIONS, region.layers[INTERSECTIONS].iloc[:0])
        )
    f_int: IntersectionSet = shared["f_int"]

    def run_intersections() -> tuple[list[Rigid2D] | None, str]:
        if "intersections" in shared:  # a second run on the same frame
            h, why, info = shared["intersections"]
            if info is not None:
                details["intersections"] = dict(info)
            return (None if h is None else list(h)), why
        out = _run_intersections()
        shared["intersections"] = (out[0], out[1], details.get("intersections"))
        return out

    def _run_intersections() -> tuple[list[Rigid2D] | None, str]:
        if len(f_int) < 3:
            return None, f"{len(f_int)} intersections in the frame (3 needed)"
        best, second = match_intersections(
            f_int, d_int, centre, radius_m=radius + 10.0, yaw_range_deg=yaw_range
        )
        details["intersections"] = {
            "frame": len(f_int),
            "db": len(d_int),
            "best": best.size if best else 0,
            "second": second.size if second else 0,
        }
        if best is None:
            return None, "no polygon of 3 compatible intersections"
        if second is not None and best.size - second.size < p.min_distinct_polygon:
            return (
                None,
                f"ambiguous intersections: {best.size} vs {second.size} matched at two places (self-similar grid?)",
            )
        details["intersections"]["rms_m"] = best.rms_m
        return [best.correction] + ([second.correction] if second is not None else []), ""

    def run_lines() -> tuple[list[Rigid2D] | None, str]:
        if len(samples) < 20:
            return None, f"{len(samples)} line samples in the frame"
        hyp = search_lines(samples, db_lines, centre, radius_m=radius, yaw_range_deg=yaw_range)
        if hyp is None:
            return None, "no DB lines within the search region"
        details["lines"] = {
            "score": hyp.score,
            "second": hyp.second,
            "background": hyp.background,
            "distinctiveness": hyp.distinctiveness,
        }
        if hyp.score < p.min_line_score:
            return None, f"line evidence does not fit the DB (score {hyp.score:.2f} < {p.min_line_score})"
        if hyp.distinctiveness < p.min_line_distinctiveness:
            return (
                None,
                f"ambiguous line match (distinctiveness {hyp.distinctiveness:.2f} < {p.min_line_distinctiveness})",
            )
        # the peaks nearly as good as the best go to the fine stage, which arbitrates
        floor = hyp.background + (hyp.score - hyp.background) / 1.3
        return [rig for s, rig in hyp.candidates if s >= floor] or [hyp.correction], ""

    plan = [("intersections", run_intersections), ("lines", run_lines)]
    if len(f_int) < 3:  # the logic layer: no module without evidence
        plan = plan[1:]
    reasons: list[str] = []
    hypothesis: list[Rigid2D] | None = None
    if parallel and len(plan) > 1:
        with ThreadPoolExecutor(max_workers=len(plan)) as pool:
            futures = {name: pool.submit(fn) for name, fn in plan}
            for name, fut in futures.items():
                try:
                    remaining = (
                        None
                        if time_budget_s is None
                        else max(time_budget_s - (time.perf_counter() - t0), 0.01)
                    )
                    h, why = fut.result(timeout=remaining)
                except FutureTimeout:
                    h, why = None, "time budget exceeded"
                modules.append(name)
                if h is not None:
                    hypothesis = (hypothesis or []) + h
                else:
                    reasons.append(f"{name}: {why}")
    else:
        # Every module with evidence proposes; all proposals are then verified together by the
        # fine stage (an intersection polygon alone can match one block over in a town grid,
        # which the line evidence exposes as a rival).
        for name, fn in plan:
            if time_budget_s is not None and time.perf_counter() - t0 > time_budget_s:
                reasons.append(f"{name}: time budget exceeded")
                break
            h, why = fn()
            modules.append(name)
            if h is not None:
                hypothesis = (hypothesis or []) + h
            else:
                reasons.append(f"{name}: {why}")
    if hypothesis is None:
        return FailedRegistration("; ".join(reasons) or "no usable features", tuple(modules), details=details)
    need = max(p.min_line_samples, int(np.ceil(p.min_samples_per_radius * radius)))
    # too little line evidence for the lines alone; with the DB's outlines (and the frame's
    # image) the fine stage may still run, but its fit then stands only if the outline
    # resolver places it (an outline peak along the lines is independent evidence)
    outlines_needed = (
        len(samples) < need
        and p.outline_resolve
        and len(samples) >= p.outline_min_line_samples
        and len(outlines) > 0
        and image is not None
    )
    if len(samples) < need and not outlines_needed:
        # a short stretch of road fits somewhere by chance (Vegas: 90 samples fitted 15 m off)
        return FailedRegistration(
            f"too little line evidence to verify a fix: {len(samples)} line samples in the frame "
            f"({need} needed for a {radius:.0f} m search, {p.sample_step_m:g} m apart)",
            tuple(modules),
            details=details,
        )
    # Fine stage on all line evidence, for each hypothesis; the fine fit arbitrates between
    # hypotheses the coarse stage could not tell apart.
    modules.append("refine")
    fits: list[tuple[LineFit, float]] = []
    fields: list[DistanceField] = []  # shared by the fits that fall on the same ground
    memo: list[tuple[Rigid2D, LineFit]] = []  # fits by where their wide stage ended
    for start in hypothesis:
        f = _refine(samples, db_lines, start, p.sample_step_m, fields, memo)
        if f is not None:
            fits.append((f, float(np.hypot(f.correction.tx - start.tx, f.correction.ty - start.ty))))
    if not fits:
        return FailedRegistration("too few line samples to refine the fix", tuple(modules), details=details)
    fits.sort(key=lambda fm: (fm[1] > p.max_refine_shift_m, -fm[0].inliers, fm[0].cost_m2))
    buildings: dict[str, Any] = {}
    resolved_by_outlines = False
    for attempt in range(2):  # a second pass when the buildings pick a rival over the winner
        fit, moved = fits[0]
        rivals = [f for f, m in fits[1:] if m <= p.max_refine_shift_m]
        floor = p.cost_floor_m2 * fit.n_samples
        best_cost = fit.cost_m2 + floor
        # Early refusal: the probes below only add rivals (the winner is the coarse hypotheses'
        # best whatever they find), so a frame already refused without them — a rival among the
        # hypotheses' fits, a spread already too wide, or a winner that fails a check of its
        # own — is refused with them too, and they are not run (the same decisions, a third of
        # the fits saved on refused frames).
        rival, spread = _rival_and_spread(fit, rivals, floor, best_cost, p)
        if rival is None or not p.building_tiebreak:
            break
        record: dict[str, Any] = {}
        close = _close_rivals(fit, rivals, floor, best_cost, p)
        pick = _building_pick(fit, close, record, db_outlines, edges(), p)
        buildings["rivals" if attempt == 0 else "after_swap"] = record
        if pick is fit:
            rival = None
            buildings["decided"] = True
            break
        if pick is None or attempt == 1:
            break
        # the buildings place the frame at a rival: it becomes the winner, and every check
        # below (and the probes) runs on it as on any winner
        i = next(k for k, (f, _) in enumerate(fits) if f is pick)
        fits.insert(0, fits.pop(i))
        buildings["swapped"] = True
    sigma_h = (
        float(np.sqrt(np.max(np.linalg.eigvalsh(fit.covariance[1:, 1:]))))
        if np.isfinite(fit.covariance).all()
        else np.inf
    )
    arbitration: dict[str, Any] = {}

    def arbitrate() -> LineFit | None:
        """The prior's arbitration of an ambiguity: None when the winner's posterior odds reach
        ``min_posterior_odds`` against every rival, else the strongest rival (unchanged)."""
        close = _close_rivals(fit, rivals, floor, best_cost, p)
        odds = [
            _posterior_log_odds(
                fit, f, centre, sigma_h_m=sigma_h_m, sigma_yaw_deg=sigma_yaw_deg, floor=floor, p=p
            )
            for f in close
        ]
        worst = min(range(len(odds)), key=lambda i: sum(odds[i]))
        ok = sum(odds[worst]) >= np.log(p.min_posterior_odds)
        arbitration.update(
            rivals=len(close),
            log_prior_odds=odds[worst][0],
            log_likelihood_ratio=odds[worst][1],
            log_posterior_odds=sum(odds[worst]),
            accepted=bool(ok),
        )
        return None if ok else rival

    own_failure = (
        spread > p.max_basin_spread_m
        or moved > p.max_refine_shift_m
        or fit.inliers < p.min_inlier_fraction * fit.n_samples
        or not sigma_h <= p.max_sigma_h_m
    )
    if p.prior_arbitration and rival is not None and not own_failure:
        rival = arbitrate()
    refused = rival is not None or own_failure
    n_hyp_rivals = len(rivals)
    if not refused and p.probe_m > 0:
        # Probe the basin: restart from the fit moved by ±probe_m along both axes. Another local
        # minimum there (a road slid along itself onto a cross-road pattern that fits as well)
        # is a rival the coarse peaks may have missed: the frame cannot tell the two apart.
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            c0 = fit.correction
            start = Rigid2D(c0.theta_rad, c0.tx + dx * p.probe_m, c0.ty + dy * p.probe_m, c0.cx, c0.cy)
            f = _refine(samples, db_lines, start, p.sample_step_m, fields, memo)
            if f is not None:
                rivals.append(f)
        rival, spread = _rival_and_spread(fit, rivals, floor, best_cost, p)
        if rival is not None and p.building_tiebreak:
            # the probes' rivals weighed by the buildings too (accepting the winner only)
            record = {}
            close = _close_rivals(fit, rivals, floor, best_cost, p)
            if _building_pick(fit, close, record, db_outlines, edges(), p) is fit:
                rival = None
                buildings["decided"] = True
            buildings["probes"] = record
        if p.prior_arbitration and rival is not None:  # the probes' rivals weighed too
            rival = arbitrate()
    slide = rival is not None or spread > p.max_basin_spread_m or not sigma_h <= p.max_sigma_h_m
    if (
        p.outline_resolve
        and (slide or outlines_needed)
        and len(outlines)
        and moved <= p.max_refine_shift_m
        # the outlines resolve a fit of full evidence only (not one of the backed band: the
        # resolver's scan is the association's dearest step, and placed none of the band)
        and fit.inliers >= max(p.min_inlier_fraction, p.backed_inlier_fraction) * fit.n_samples
    ):
        record = {}
        resolved = _resolve_along(
            fit, _close_rivals(fit, rivals, floor, best_cost, p), samples, db_lines, outlines, edges(),
            fields, memo, sigma_h_m, p, record,
        )  # fmt: skip
        details["outline_resolve"] = record
        if resolved is not None:
            fit, rival, spread = resolved, None, 0.0
            sigma_h = float(np.sqrt(np.max(np.linalg.eigvalsh(fit.covariance[1:, 1:]))))
            refused = False
            resolved_by_outlines = True
    if outlines_needed and not resolved_by_outlines:
        return FailedRegistration(
            f"too little line evidence to verify a fix: {len(samples)} line samples in the frame "
            f"({need} needed for a {radius:.0f} m search, {p.sample_step_m:g} m apart), and the "
            f"DB's outlines did not place it ({details.get('outline_resolve', {}).get('reason', 'not run')})",
            tuple(modules),
            details=details,
        )
    if buildings:
        details["buildings"] = buildings
    if arbitration:
        details["prior_arbitration"] = arbitration
        # the lines were ambiguous before the prior spoke: should a later check refuse the
        # winner, the vegetation tie-break may still resolve the frame (as without the prior)
        details["ambiguous_lines"] = True
    details["fits"] = [
        {
            "x": float(f.correction.apply(np.array([centre]))[0, 0]),
            "y": float(f.correction.apply(np.array([centre]))[0, 1]),
            "theta_rad": f.correction.theta_rad,
            "inliers": f.inliers,
            "cost_m2": f.cost_m2,
        }
        for f in [fit, *rivals]
    ]
    explained, n_db = float("nan"), 0  # not needed (nor measured) on a frame already refused
    if not refused:
        view = footprint if footprint is not None else shapely.MultiPoint(samples).convex_hull
        ev = line_evidence(samples, frame_lines, db_lines, fit.correction, view, step_m=p.sample_step_m)
        explained, n_db = ev.backward_fraction, ev.n_backward
    details["refine"] = {
        "moved_m": moved,
        "rms_m": fit.rms_m,
        "inliers": fit.inliers,
        "samples": fit.n_samples,
        "sigma_h_m": sigma_h,
        "hypotheses": len(hypothesis),
        "cost_m2": fit.cost_m2,
        "rival_inliers": rival.inliers if rival is not None else 0,
        "rival_cost_m2": rival.cost_m2 if rival is not None else float("nan"),
        "db_in_view_explained": explained,
        "db_in_view_samples": n_db,
        "probes": len(rivals) - n_hyp_rivals,
        "basin_spread_m": spread,
    }
    if rival is not None:
        details["ambiguous_lines"] = True  # what the vegetation tie-break may resolve
        return FailedRegistration(
            f"ambiguous: two places fit the DB almost equally ({fit.inliers} vs {rival.inliers} line samples, "
            f"robust cost {fit.cost_m2:.0f} vs {rival.cost_m2:.0f} m²)",
            tuple(modules),
            details=details,
        )
    if spread > p.max_basin_spread_m:
        return FailedRegistration(
            f"the fit slides along the DB lines: equally good fits {spread:.1f} m apart",
            tuple(modules),
            details=details,
        )
    if p.rival_explained_ratio > 0 and not refused and np.isfinite(explained):
        why = _rival_explains_more(fit, rivals, explained, samples, frame_lines, db_lines, view, p, details)
        if why:
            return FailedRegistration(why, tuple(modules), details=details)
    if explained < p.min_db_explained:  # False when not measured
        return FailedRegistration(
            f"the frame shows {100 * explained:.0f} % of the DB lines in its view "
            f"({n_db} DB samples; {p.min_db_explained:.0%} needed)",
            tuple(modules),
            details=details,
        )
    if moved > p.max_refine_shift_m:
        return FailedRegistration(
            f"the fine alignment moved the hypothesis {moved:.1f} m: inconsistent",
            tuple(modules),
            details=details,
        )
    if fit.inliers < p.min_inlier_fraction * fit.n_samples:
        return FailedRegistration(
            f"only {fit.inliers} of {fit.n_samples} line samples fit the DB after alignment",
            tuple(modules),
            details=details,
        )
    if not sigma_h <= p.max_sigma_h_m:
        return FailedRegistration(
            f"the alignment is constrained in one direction only (σ {sigma_h:.1f} m > {p.max_sigma_h_m} m)",
            tuple(modules),
            details=details,
        )
    if fit.inliers < p.backed_inlier_fraction * fit.n_samples and not (
        n_db >= p.min_line_samples // 2 and explained >= p.backed_db_explained
    ):
        # the band's backing needs DB lines in view to be shown (with none, the share is 1)
        return FailedRegistration(
            f"only {fit.inliers} of {fit.n_samples} line samples fit the DB after alignment "
            f"({p.backed_inlier_fraction:.0%} needed, or {p.min_inlier_fraction:.0%} where the frame "
            f"shows {p.backed_db_explained:.0%} of at least {p.min_line_samples // 2} DB line samples in its "
            f"view: {100 * explained:.0f} % of {n_db})",
            tuple(modules),
            details=details,
        )
    if (
        p.polish_max_m > 0 and not resolved_by_outlines
    ):  # polished on the lines, a resolved fit would slide back
        # the accepted fit once more on distances to the DB lines themselves (no raster bias);
        # it only refines the position: every decision above was taken on the raster fit
        pol = polish_lines(
            samples, db_lines, fit.correction, step_m=p.sample_step_m, spacing_m=POLISH_SPACING_M
        )
        if pol is not None:
            dm = float(np.hypot(pol.correction.tx - fit.correction.tx, pol.correction.ty - fit.correction.ty))
            details["refine"]["polished_m"] = dm
            if dm <= p.polish_max_m and pol.inliers >= fit.inliers * 0.95:
                fit = pol
    details.pop("ambiguous_lines", None)  # resolved by the prior
    if buildings.get("decided"):
        modules.append("buildings")  # the lines were ambiguous: the buildings decided
    if resolved_by_outlines:
        modules.append("outlines")  # the lines slid: the map's outlines placed the frame along them
    details.update(
        modules=tuple(modules), matches=fit.inliers, residual_m=fit.rms_m, covariance=fit.covariance
    )
    return fit.correction, details


def _is_finite(value: Any) -> bool:
    """Whether ``value`` is a finite real number (a Python or numpy scalar)."""
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def register_frame(
    frame: GeoImage,
    camera: CameraModel,
    prior: Pose,
    region: Region,
    *,
    sigma_h_m: float = 50.0,
    sigma_yaw_deg: float = 5.0,
    height_m: float | None = None,
    dem: DEM | None = None,
    classification: Classification | None = None,
    params: RegistrationParams | None = None,
    parallel: bool = False,
    time_budget_s: float | None = None,
    seed: int = 0,
    work_gsd_m: float | None = None,
    anchor: str = "fallback",
    anchor_iter: int = 3,
    ridge_road: bool = False,
    ridge_fallback: bool = True,
    progress: ProgressCallback | None = None,
) -> Registration | FailedRegistration:
    """Register one onboard frame to the reference DB.

    Parameters
    ----------
    frame : GeoImage
        The frame's pixels (``read_plain_image``), of the camera's size.
    camera : CameraModel
        Its pinhole or CAHVOR model.
    prior : Pose
        Prior pose (WGS84 degrees, ellipsoidal metres, body roll/pitch/yaw degrees).
    region : Region
        DB features around the prior (``ReferenceDB.load_region``); wide enough for the
        footprint plus ``search_sigmas × sigma_h_m``.
    sigma_h_m, sigma_yaw_deg : float
        Prior 1-σ: horizontal position (metres) and heading (degrees).
    height_m, dem : float or DEM
        The ground (exactly one): flat ellipsoidal height, or a terrain model.
    work_gsd_m : float, optional
        Grid the rectified frame is extracted on, metres per pixel (finer frames are
        area-averaged to it; default :data:`tan_gis.settings.extract_work_gsd_m`, 0.3 m).
        Coarser grids extract faster (1024 × 768 frames at 300 m, rectification included:
        median 0.57 s CPU at 0.3 m, 0.32 s at 0.45 m, 0.23 s at 0.6 m) but, on 225 frames of
        the benchmark worlds, gave 86 fixes instead of 88 with coarser medians, and at 0.6 m
        one false fix (``docs/registration.md``), so the default stays the extraction's.
    anchor : {"fallback", "fixed", "warm", "standardised", "off"}
        Against an imagery DB (``region.models`` not empty) and without ``classification``,
        the frame is classified with the classifier of the DB tile under its prior footprint
        (:meth:`~tan_gis.refdb.query.Region.model_for`,
        :func:`~tan_gis.imagery.classify.classify_with_model`) and its road mask uses the
        tile's scene context, so frame and DB call the same pixels road: ``"fixed"`` the
        stored centres; ``"warm"`` ``anchor_iter`` FCM iterations on the frame's pixels from
        the stored centres (class table kept); ``"standardised"`` the stored centres on the
        frame's own feature standardisation; ``"fallback"`` as ``"fixed"`` and, when that gives
        no fix, the frame's own classifier (a second extraction and association, counted in
        ``details["timing"]["features_ms"]`` and ``["association_ms"]``);
        ``"off"`` the frame's own classifier (as
        against a vector DB, which has no models). Default ``"fallback"``: on the benchmark
        worlds (seeds 7 and 11, held out: 15 frames per case, same epoch / other season /
        strong change) fixes 15/12/1 and 12/11/0 against 15/11/1 and 12/9/0 with the frame's
        own classifier, with no false fix (the own classifier's seed-11 other-season false
        fix is gone); ``"fixed"`` alone 14/11/0 and 9/6/0 (more ambiguous refusals), ``"warm"``
        and ``"standardised"`` worse (and ``"standardised"`` one false fix); see
        ``docs/registration.md``.
    anchor_iter : int
        FCM iterations of ``anchor="warm"``.
    ridge_road : bool
        Grey frames: add the width-tested ridge road to the road mask
        (:func:`~tan_gis.features.extract.extract_features` ``ridge_road``; opt-in). SpaceNet
        Vegas, 15 frames against the labelled-vector DB: 2 → 4 fixes, no false fix
        (``benchmarks/results.md``, ``ridge road`` rows).
    ridge_fallback : bool
        When the colour classes give no fix (and no ``classification`` is given), extract the
        frame once more with the road taken from its tone — dark bars of road width, of the
        tone with the cloud shadows divided out and where the colour is neutral, and water
        where it is blue (:func:`~tan_gis.imagery.ridge_mask.shadow_robust_road_classification`;
        a grey frame's dark bars of its plain tone) — and associate those lines and shores, under the stricter ``params.ridge_min_inlier_fraction``
        (or ``ridge_backed_min_inlier_fraction`` where the frame shows half of the DB lines in its
        view), with the DB's roads
        and, when they give no fix and the DB has them (an imagery DB,
        :attr:`~tan_gis.refdb.query.Region.ridge`), with the DB's own dark-ridge roads. This is
        for frames whose colours changed (season, low sun, cloud shadows), and for roads the
        colour classes miss in frame and DB alike (dark asphalt in grey imagery). Its
        extractions and associations count in ``details["timing"]``, and a fix from it has
        ``"ridge"`` among its ``modules``, ``details["evidence"] == "dark ridge"`` and
        ``details["ridge_against"]`` ``"roads"`` or ``"ridge roads"``. Default on. On the
        benchmark worlds (seeds 7, 11 and 5, vector DB, 15 frames per case: same epoch /
        other season / strong change), fixes rose from 33/18/1 to 36/21/7 with no false fix
        (the inlier threshold was chosen on these frames) with the plain tone's dark bars; the
        shadow-divided, neutral-gated ridge and the blue water then took the strong-change
        frames of seeds 7, 11, 5 and 9 (held out) from 4/3/4/2 to 6/13/9/8 of 15, the other
        season's from 11/12/9/11 to 13/15/13/12, with no false fix (``docs/registration.md``).

    Returns
    -------
    Registration or FailedRegistration
        Either carries ``details["timing"]``: ``features_ms`` (rectification and extraction) and
        ``association_ms`` (association, fine stage and checks), wall milliseconds, and the same
        as process CPU time, ``features_cpu_ms`` and ``association_cpu_ms`` (on a shared machine
        the wall time also counts other processes' turns), and ``details["anchor"]``: the DB
        tile whose classifier the frame was classified with and the mode (and ``fell_back``
        when ``"fallback"`` then used the frame's own classifier), or None.

    Raises
    ------
    ValidationError
        When ``sigma_h_m`` or ``sigma_yaw_deg`` is not a finite number > 0, ``height_m`` is not
        finite, ``work_gsd_m`` is not a positive number, or ``anchor`` is not one of its values.
    CameraModelError
        When the frame is not of the camera's size.
    """
    t0 = time.perf_counter()
    c0 = time.process_time()
    for name, value, what in (
        ("sigma_h_m", sigma_h_m, "the prior's horizontal 1-σ, metres"),
        ("sigma_yaw_deg", sigma_yaw_deg, "the prior's heading 1-σ, degrees"),
    ):
        if not (_is_finite(value) and value > 0):
            raise ValidationError(
                f"register_frame: {name} ({what}) must be a finite number > 0, got {value!r}"
            )
    if height_m is not None and not _is_finite(height_m):
        raise ValidationError(
            f"register_frame: height_m (the flat ground's ellipsoidal height) must be a finite number of "
            f"metres, got {height_m!r}"
        )
    if work_gsd_m is not None and not (np.isfinite(work_gsd_m) and work_gsd_m > 0):
        raise ValidationError(
            f"register_frame: work_gsd_m must be a positive number of metres per pixel (or None for "
            f"the default grid), got {work_gsd_m!r}"
        )
    if anchor not in ("fixed", "warm", "standardised", "fallback", "off"):
        raise ValidationError(
            "register_frame: anchor must be 'fixed', 'warm', 'standardised', 'fallback' or 'off', "
            f"got {anchor!r}"
        )
    # the feature step on one core: the libraries' worker threads add CPU time, not speed, to
    # its many small calls (imagery.onboard.single_threaded; docs/registration.md)
    with single_threaded():
        report(progress, "register", 0.0, "rectifying the frame")
        try:
            rect = rectify_frame(frame, camera, prior, height_m=height_m, dem=dem, crs=region.crs)
        except CameraModelError:
            raise  # a frame of another size than the camera's: bad input, not "no fix"
        except ValueError as e:
            return FailedRegistration(f"the frame cannot be put on the ground with the prior: {e}")
        report(progress, "register", 0.2, "extracting features")
        try:  # the ground the frame covers under the prior, for the DB → frame direction
            view: shapely.Geometry | None = ground_footprint(
                camera, prior, height_m=height_m, dem=dem, crs=region.crs
            )
        except ValueError:
            view = None
        # anchored extraction: the classifier (and scene context) of the imagery-DB tile under the
        # prior footprint, so that frame and DB name the same pixels road
        tile = (
            region.model_for(view)
            if classification is None and anchor != "off" and view is not None
            else None
        )
        anchored: dict[str, Any] | None = None
        fs: FeatureSet | None = None
        if tile is not None:
            # the frame's own 2–98 % stretch first, as the DB's imagery was stretched before its
            # model was fitted (an unstretched frame sits in other feature units: world seed 7's
            # ortho spans DN 29–155, so DN / 255 puts every tone off the stored centres)
            stretched = GeoImage(
                percentile_stretch(rect.data, rect.valid),
                rect.valid,
                rect.transform,
                rect.crs,
                rect.gsd_m,
                rect.name,
            )
            work = work_image(stretched, work_gsd_m)
            try:
                cls = classify_with_model(
                    work,
                    tile.model,
                    warm_iter=anchor_iter if anchor == "warm" else 0,
                    restandardise=anchor == "standardised",
                    seed=seed,
                )
            except ValidationError:  # a grey frame against a colour model: the frame's own fit
                cls = None
            if cls is not None:
                fs = extract_features(
                    work,
                    classification=cls,
                    seed=seed,
                    context=tile.model.scene_context(),
                    ridge_road=ridge_road,
                )
                anchored = {"tile": tile.tile, "source": tile.source, "mode": anchor}
        own = fs is None
        if fs is None:
            fs = extract_features(
                rect, classification=classification, seed=seed, work_gsd_m=work_gsd_m, ridge_road=ridge_road
            )
    cx, cy = to_projected(prior.lat_deg, prior.lon_deg, region.crs)
    centre = (float(cx), float(cy))
    t_features, c_features = time.perf_counter(), time.process_time()
    report(progress, "register", 0.6, "associating with the DB")

    # the edge map of the image the frame's own classes ran on (work_image(rect); rect itself
    # with a given classification), made once for every pass on it: the colour classes' and
    # the dark ridge's
    rect_cache: dict[str, Any] = {}

    def associate(
        feats: FeatureSet,
        db: Region = region,
        with_params: RegistrationParams | None = params,
        cache: dict[str, Any] | None = None,
    ) -> tuple[Rigid2D, dict[str, Any]] | FailedRegistration:
        return register_features(
            dict(feats.layers),
            db,
            centre,
            sigma_h_m=sigma_h_m,
            sigma_yaw_deg=sigma_yaw_deg,
            params=with_params,
            parallel=parallel,
            time_budget_s=time_budget_s,
            footprint=view,
            image=feats.image,
            cache=cache,
        )

    out = associate(fs, cache=rect_cache if own else None)
    # where the time goes: rectification + extraction (both extractions when the fallback
    # runs), association + fine stage (both associations)
    feat_s, feat_c = t_features - t0, c_features - c0
    if isinstance(out, FailedRegistration) and anchor == "fallback" and not own:
        # no fix from the anchored features: the frame's own classifier, as without models
        t_a, c_a = time.perf_counter(), time.process_time()
        with single_threaded():
            fs = extract_features(rect, seed=seed, work_gsd_m=work_gsd_m, ridge_road=ridge_road)
        t_b, c_b = time.perf_counter(), time.process_time()
        feat_s, feat_c = feat_s + (t_b - t_a), feat_c + (c_b - c_a)
        own = True
        out = associate(fs, cache=rect_cache)
        if anchored is not None:
            anchored["fell_back"] = True
    evidence = "classes"
    if isinstance(out, FailedRegistration) and ridge_fallback and classification is None:
        # the colour classes gave no fix: the road from the frame's tone alone (dark bars of
        # road width), whose lines must then fit the DB more tightly
        t_a, c_a = time.perf_counter(), time.process_time()
        with single_threaded():
            colour = fs
            # the colour pass's own working image when it ran on the frame's own classes
            work = colour.image if own else work_image(rect, work_gsd_m)
            fs = extract_features(work, classification=shadow_robust_road_classification(work), seed=seed)
            # the tone gives roads and water, no vegetation: the colour pass's vegetation edges
            # go with them, for the vegetation tie-break of an ambiguous dark-ridge fit (imagery
            # DBs; world seeds 7, 11, 5, 9, other season and strong change: one frame gained)
            fs = replace(fs, layers={**fs.layers, VEGETATION_EDGES: colour.layers[VEGETATION_EDGES]})
        t_b, c_b = time.perf_counter(), time.process_time()
        feat_s, feat_c = feat_s + (t_b - t_a), feat_c + (c_b - c_a)
        p = params or RegistrationParams()
        full = max(p.min_inlier_fraction, p.ridge_min_inlier_fraction)
        strict = replace(
            p,
            # at least ridge_backed_min_inlier_fraction, and below `full` backed by the DB's side
            min_inlier_fraction=min(full, max(p.min_inlier_fraction, p.ridge_backed_min_inlier_fraction)),
            backed_inlier_fraction=full,
            min_samples_per_radius=max(p.min_samples_per_radius, p.ridge_min_samples_per_radius),
        )

        # against the DB's roads first; then, for an imagery DB, against its own dark-ridge
        # roads (the same tone-only chain on the DB imagery), which hold the roads its colour
        # classes missed — asphalt darker than any road cluster (SpaceNet Vegas)
        ridge_cache = rect_cache if own else {}
        out_r = associate(fs, region, strict, ridge_cache)
        against = "roads"
        reason = f"from the dark-ridge road: {out_r.reason}" if isinstance(out_r, FailedRegistration) else ""
        ridge_details: dict[str, Any] = (
            {"ridge": out_r.details} if isinstance(out_r, FailedRegistration) else {}
        )
        if isinstance(out_r, FailedRegistration) and region.ridge is not None and len(region.ridge):
            out_r = associate(fs, region.ridge, strict, ridge_cache)
            against = "ridge roads"
            if isinstance(out_r, FailedRegistration):
                reason += f"; against the DB's dark-ridge roads: {out_r.reason}"
                ridge_details["ridge_db"] = out_r.details
        if isinstance(out_r, FailedRegistration):
            out = FailedRegistration(
                f"{out.reason}; {reason}", (*out.modules, "ridge"), details={**out.details, **ridge_details}
            )
        else:
            out = out_r
            out[1]["modules"] = (*out[1]["modules"], "ridge")
            out[1]["ridge_against"] = against
            evidence = "dark ridge"
    t1, c1 = time.perf_counter(), time.process_time()
    ms = 1000.0 * (t1 - t0)
    timing = {
        "features_ms": 1000.0 * feat_s,
        "association_ms": 1000.0 * ((t1 - t0) - feat_s),
        "features_cpu_ms": 1000.0 * feat_c,
        "association_cpu_ms": 1000.0 * ((c1 - c0) - feat_c),
    }
    if isinstance(out, FailedRegistration):
        report(progress, "register", 1.0, f"no fix: {out.reason}")
        return FailedRegistration(
            out.reason, out.modules, ms, {**out.details, "timing": timing, "anchor": anchored}
        )
    corr, details = out
    details["timing"] = timing
    details["anchor"] = anchored
    details["evidence"] = evidence
    xy = corr.apply(np.array([[cx, cy]]))[0]
    lat, lon = from_projected(xy[0], xy[1], region.crs)
    cov3 = np.asarray(details.pop("covariance"))
    # Position covariance: translation block, plus the rotation's lever arm is nil at the centre.
    enu = np.zeros((3, 3))
    enu[:2, :2] = cov3[1:, 1:]
    enu[2, 2] = sigma_h_m**2  # altitude is not observed by a planar fit: the prior's
    yaw = (prior.yaw_deg - np.degrees(corr.theta_rad) + 180.0) % 360.0 - 180.0
    report(progress, "register", 1.0, f"fix moved {corr.shift_m:.1f} m")
    return Registration(
        lat_deg=float(lat),
        lon_deg=float(lon),
        alt_m=prior.alt_m,
        yaw_deg=float(yaw),
        roll_deg=prior.roll_deg,
        pitch_deg=prior.pitch_deg,
        covariance_enu_m2=enu,
        sigma_yaw_deg=float(np.degrees(np.sqrt(max(cov3[0, 0], 0.0)))),
        correction=corr,
        matches=int(details.pop("matches")),
        residual_m=float(details.pop("residual_m")),
        modules=tuple(details.pop("modules")),
        time_ms=ms,
        details=details,
    )
