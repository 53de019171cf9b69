"""Reference feature database: GeoPackage schema, builders, query API (issue 5).

Nothing is implemented here yet; the package exists so the layout is fixed from the start.
"""
