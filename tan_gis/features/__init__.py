"""Feature graph: masks → intersections, centreline splines, water and forest outlines;
OSM/vector readers (issue 4).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
