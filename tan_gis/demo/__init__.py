"""The main job on the embedded default world: ``tan demo`` runs every stage that exists."""

from tan_gis.demo.pipeline import DemoResult, run_demo

__all__ = ["DemoResult", "run_demo"]
