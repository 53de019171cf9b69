"""Data association of frame features with the reference DB → an absolute fix with covariance.

- :mod:`~tan_gis.matching.intersections` — descriptor compatibility and polygon-based
  point-pattern matching of road intersections;
- :mod:`~tan_gis.matching.lines` — coarse chamfer search and fine robust alignment of road
  centrelines, shorelines and vegetation edges;
- :mod:`~tan_gis.matching.register` — the hierarchy, the logic layer, consistency checks and
  the pose update (:func:`register_frame`);
- :mod:`~tan_gis.matching.result` — :class:`Registration` / :class:`FailedRegistration`;
- :mod:`~tan_gis.matching.io` — frames and priors from files, DB regions, fix outputs.

See ``docs/registration.md``.
"""

from tan_gis.matching.register import RegistrationParams, register_features, register_frame
from tan_gis.matching.result import FailedRegistration, Registration, Rigid2D

__all__ = [
    "FailedRegistration",
    "Registration",
    "RegistrationParams",
    "Rigid2D",
    "register_features",
    "register_frame",
]
