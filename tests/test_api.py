"""The top-level Python API the README shows."""

from __future__ import annotations

import ompl_terrain as ot


def test_scenario_plan_and_compare_return_what_the_cli_prints():
    scenario = ot.load_scenario("smoke")
    result = scenario.plan("hybrid_astar", time_limit_s=5.0)
    assert isinstance(result, ot.PlanResult)
    assert result.success and result.valid and result.max_deviation_m < 1e-6
    comparison = scenario.compare(planners=["hybrid_astar", "rrt"], runs=1, time_limit_s=3.0)
    rows = {row["planner"]: row for row in comparison.rows()}
    assert set(rows) == {"hybrid_astar", "rrt"}
    assert rows["hybrid_astar"]["success_rate"] == 1.0
    # the same travel time as the single plan: same scenario, seed and settings
    assert rows["hybrid_astar"]["median_travel_time_s"] == result.resim_travel_time_s
    assert "hybrid_astar" in comparison.table()


def test_problem_from_a_terrain_map():
    terrain = ot.load_scenario("smoke").terrain()
    problem = ot.TerrainProblem(terrain, ot.VehicleParams(), start=(8.0, 30.0, 0.0),
                                goal=(52.0, 30.0))
    result = ot.plan(problem, "hybrid_astar", time_limit_s=5.0, seed=1)
    assert result.success
    assert {"hybrid_astar", "rrt", "kpiece", "est"} <= {p.name for p in ot.available_planners()}
