"""Data association of frame features with the reference DB: intersections, splines, outlines,
consistency (issue 6).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
