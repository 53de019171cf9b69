"""WAMI rig calibration, mover detection and tracking, geo-correction (issue 8).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
