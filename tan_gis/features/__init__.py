"""Feature graph: masks → intersections, centreline splines, water and forest outlines;
OSM/vector readers.

- :mod:`~tan_gis.features.extract` — the whole chain, :func:`extract_features` → ``FeatureSet``;
- :mod:`~tan_gis.features.skeleton`, :mod:`~tan_gis.features.roads` — skeleton graph, spur
  pruning, junction revision, gap joining, branch azimuths, centreline B-splines;
- :mod:`~tan_gis.features.io` — OSM and vector line readers.

See ``docs/extraction.md``.
"""
