"""The ``tan`` command line: one command per module, no logic (each calls one library function)."""
