"""Hybrid-A*'s anytime mode: improvements only ever lower the travel time, the path returned
is the best found, and a termination condition or Ctrl-C that fires mid-search returns the
incumbent (the best path so far) instead of nothing."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import ompl.base as ob
import pytest

import ompl_terrain as ot
from ompl_terrain.planners.hybrid_astar import FIRST_SEARCH_WEIGHT, HybridAStar


@pytest.fixture(scope="module")
def smoke_problem():
    scenario = ot.load_scenario("smoke")
    return scenario.problem(scenario.case())


def test_improvements_never_raise_the_cost_and_the_best_is_returned(smoke_problem):
    result = ot.plan(smoke_problem, "hybrid_astar", time_limit_s=120.0, seed=1,
                     planner_params={"anytime_heuristic": "admissible",
                                     "anytime_weights": [2.0, 1.5, 1.2, 1.0]})
    assert result.status == "exact", result.reason
    solutions = result.stats["solutions"]
    times = [s["travel_time_s"] for s in solutions]
    assert all(b < a for a, b in zip(times, times[1:], strict=False))
    assert result.travel_time_s == pytest.approx(min(times), abs=1e-9)
    # All four weights ran to their end on this small map: the bound is the last one.
    assert result.stats["anytime_complete"] is True and result.stats["improving"] is False
    assert result.stats["suboptimality_bound"] == 1.0


def test_by_default_a_first_path_is_improved_with_the_momentum_guidance(smoke_problem):
    result = ot.plan(smoke_problem, "hybrid_astar", time_limit_s=120.0, seed=1)
    assert result.status == "exact", result.reason
    solutions = result.stats["solutions"]
    assert solutions[0]["heuristic"] == "terrain"
    assert all(s["heuristic"] == "momentum" for s in solutions[1:])
    times = [s["travel_time_s"] for s in solutions]
    assert all(b < a for a, b in zip(times, times[1:], strict=False))
    assert result.travel_time_s == pytest.approx(min(times), abs=1e-9)
    assert all(a["cpu_s"] <= b["cpu_s"] for a, b in zip(solutions, solutions[1:], strict=False))
    # No search with a guidance grid proves a bound; both ran to their end.
    assert result.stats["anytime_complete"] is True
    assert result.stats["suboptimality_bound"] is None
    # The path returned is as good as the momentum search alone finds (or better).
    alone = ot.plan(smoke_problem, "hybrid_astar", time_limit_s=120.0, seed=1,
                    planner_params={"heuristic": "momentum", "anytime": False})
    assert result.travel_time_s <= alone.travel_time_s + 1e-9


def test_an_improvement_that_outgrows_its_memory_cap_leaves_the_first_path():
    scenario = ot.load_scenario("quarry-floor-to-rim")
    problem = scenario.problem(scenario.case())
    # (An unweighted first search: after a weighted one, the terrain search at weight 1
    # would follow the capped one, within the cap.)
    result = ot.plan(problem, "hybrid_astar", time_limit_s=600.0, seed=1,
                     planner_params={"heuristic": "terrain", "weight": 1.0,
                                     "anytime_memory_mb": 9.0})
    assert result.status == "exact", result.reason
    assert result.stats["anytime_memory_capped"] == [1.0]
    assert result.stats["anytime_complete"] is False
    assert len(result.stats["solutions"]) == 1
    assert result.travel_time_s == pytest.approx(
        result.stats["solutions"][0]["travel_time_s"], abs=1e-9)
    # (the momentum search needs 22 MB, its grid 7.9 MB) A grid larger than the cap is not
    # even built.
    skipped = ot.plan(problem, "hybrid_astar", time_limit_s=600.0, seed=1,
                      planner_params={"heuristic": "terrain", "anytime_memory_mb": 0.5})
    assert "more than anytime_memory_mb" in skipped.stats["anytime_stopped"]
    # The first heuristic's weight-1 stage still runs, on the first search's grid (on the
    # 5 km tiled map the weighted first path had been the answer).
    assert [(s["heuristic"], s["weight"]) for s in skipped.stats["anytime_steps"]] == [
        ("terrain", FIRST_SEARCH_WEIGHT), ("terrain", 1.0)]
    assert skipped.travel_time_s <= skipped.stats["solutions"][0]["travel_time_s"] + 1e-9


def test_a_termination_condition_mid_search_returns_the_incumbent(smoke_problem):
    problem = smoke_problem
    ss = problem.simple_setup
    ss.clear()
    planner = HybridAStar(problem.space_information, problem, anytime=True)
    ss.setPlanner(planner)
    ss.setup()
    # Fires as soon as the first path is recorded: inside the improvement phase.
    ptc = ob.PlannerTerminationCondition(lambda: len(planner.solutions) >= 1)
    status = ss.solve(ptc)
    del ptc
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert ss.haveExactSolutionPath()
    stats = planner.search_statistics()
    assert len(stats["solutions"]) == 1
    assert stats["anytime_complete"] is False and stats["improving"] is False
    assert stats["suboptimality_bound"] is None  # the first path's guidance proves no bound
    durations = [float(d) for d in ss.getSolutionPath().getControlDurations()]
    assert sum(durations) == pytest.approx(stats["solutions"][0]["travel_time_s"], abs=1e-9)


SCENARIO = """
name = "anytime-quarry"
[terrain]
synthetic = "quarry"
[start]
x = 150.0
y = 150.0
[goal]
x = 270.0
y = 240.0
[planners.hybrid_astar]
# Improvements with the admissible grid: minutes of search on this map, so the interrupt
# lands among them.
anytime_heuristic = "admissible"
anytime_weights = [2.0, 1.5, 1.2, 1.0]
time_limit_s = 600.0
"""


def test_ctrl_c_writes_the_best_path_so_far_and_exits_130(tmp_path):
    path = tmp_path / "anytime.toml"
    path.write_text(SCENARIO)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ompl_terrain.cli.main", "plan", str(path),
                             "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    # The command makes its output folder just before it takes over Ctrl-C; a signal sent
    # earlier ends it with no summary, and getting there (imports, 2.6 s of an idle machine)
    # can take a busy one more than 12 s. Wait for the folder, then to 12 s (at least 2 s).
    while not out.exists() and proc.poll() is None and time.monotonic() - t0 < 600.0:
        time.sleep(0.1)
    # past the first path (about 1 s warm), inside the improvements
    time.sleep(max(2.0, 12.0 - (time.monotonic() - t0)))
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())["result"]
    assert summary["stats"]["interrupted"] is True
    if summary["status"] == "exact":  # (a machine too busy to find one in 12 s writes none)
        assert (out / "path.csv").exists() and (out / "path.gpkg").exists()
        assert summary["stats"]["improving"] is False
        assert summary["stats"]["anytime_complete"] is False


def test_a_search_that_finds_nothing_says_how_close_it_came():
    import numpy as np

    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.terrain.map import TerrainMap

    # The goal at (30, 10) sits inside a ring of obstacle cells 4 m out (x, y in 26..34).
    obstacle = np.zeros((20, 40), bool)
    obstacle[6:15, 26] = obstacle[6:15, 34] = True
    obstacle[6, 26:35] = obstacle[14, 26:35] = True
    terrain = TerrainMap(np.zeros((20, 40)), obstacle, np.ones((20, 40), bool), 1.0,
                         name="ring")
    problem = TerrainProblem(terrain, None, (5.0, 10.0, 0.0), (30.5, 10.5))
    result = ot.plan(problem, "hybrid_astar", time_limit_s=60.0, seed=0)
    assert result.status == "none" and "exhausted" in result.reason
    closest = result.stats["closest_approach_m"]
    # Outside the ring (its outer edges 4.5 m from the goal), the body's half width (0.7 m)
    # at least beyond it.
    assert 4.5 + 0.7 - 1e-9 <= closest < 8.0
    assert f"came within {closest:.1f} m" in result.reason
