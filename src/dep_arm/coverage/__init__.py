"""Reach-space coverage: which targets of the task space short-circuit DEP can reach."""

from dep_arm.coverage.map import CoverageMap, coverage_map, coverage_maps

__all__ = ["CoverageMap", "coverage_map", "coverage_maps"]
