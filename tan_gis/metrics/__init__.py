"""Metrics: road extraction (completeness, correctness, quality, APLS-style); localisation errors follow."""

from tan_gis.metrics.roads import RoadScores, apls_like, score_roads

__all__ = ["RoadScores", "apls_like", "score_roads"]
