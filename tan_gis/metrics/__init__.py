"""Road-extraction and localisation metrics (issue 4).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
