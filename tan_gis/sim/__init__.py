"""Simulation: procedural terrain (now); the procedural world and frame renderer follow (issue 3)."""

from tan_gis.sim.terrain import fractal_terrain

__all__ = ["fractal_terrain"]
