"""API consistency (issue 16, part): one default planner, the planner class exported, and
one-line reprs that print no arrays."""

from __future__ import annotations

import ompl_terrain as ot
from ompl_terrain.planners.hybrid_astar import HybridAStar


def test_plan_defaults_to_hybrid_astar_like_scenario_plan():
    scenario = ot.load_scenario("smoke")
    result = ot.plan(scenario.problem(), time_limit_s=30.0, seed=1, smooth=False)
    assert result.planner == "hybrid_astar" and result.status == "exact"
    assert scenario.plan(time_limit_s=30.0, smooth=False).planner == "hybrid_astar"


def test_hybrid_astar_is_exported():
    assert ot.HybridAStar is HybridAStar and "HybridAStar" in ot.__all__


def test_reprs_are_one_short_line():
    scenario = ot.load_scenario("smoke")
    terrain = scenario.terrain()
    text = repr(terrain)
    rows, cols = terrain.shape
    assert text.startswith("TerrainMap(") and f"{cols} x {rows} cells" in text
    assert "\n" not in text and len(text) < 200 and "array" not in text
    result = ot.plan(scenario.problem(), time_limit_s=30.0, seed=1, smooth=False)
    text = repr(result)
    assert text.startswith("PlanResult(hybrid_astar: exact, travel ")
    assert "\n" not in text and len(text) < 200 and "array" not in text
    assert "\n" not in repr(scenario.problem()) and len(repr(scenario.problem())) < 300
