"""Hybrid-A*'s default scheme, a first path first: the first search is weighted (its path
within its weight of the unweighted search's), the anytime steps then go down to weight 1,
never raise the travel time, and report the bound their completed admissible searches
prove."""

from __future__ import annotations

import ompl.base as ob
import pytest

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners import hybrid_astar
from ompl_terrain.planners.hybrid_astar import FIRST_SEARCH_WEIGHT, HybridAStar
from ompl_terrain.run.plan import plan
from ompl_terrain.scenario.files import load_scenario
from ompl_terrain.terrain import synthetic

# A small flat map with a wall and a gap: every search below runs to its end in well under
# a second.
WALL_KW = {"width_m": 60.0, "height_m": 40.0, "wall_x_m": 30.0, "gap_width_m": 8.0}
# The searches' costs are re-timed by the propagator: a relative slack for that rounding.
RETIME_REL = 1e-6


@pytest.fixture(scope="module")
def wall_problem() -> TerrainProblem:
    ps = synthetic.wall_with_gap_poses(**WALL_KW)
    return TerrainProblem(synthetic.wall_with_gap(**WALL_KW), None, ps["start"], ps["goal"])


def _plan(problem: TerrainProblem, **params):
    result = plan(problem, "hybrid_astar", time_limit_s=300.0, seed=1, planner_params=params,
                  smooth=False)
    assert result.status == "exact", result.reason
    return result


def test_the_default_first_search_is_weighted_and_within_its_weight(wall_problem):
    weight = FIRST_SEARCH_WEIGHT
    assert weight > 1.0  # the default first search is inflated
    first = _plan(wall_problem, heuristic="admissible", anytime=False, weight=weight)
    unweighted = _plan(wall_problem, heuristic="admissible", anytime=False, weight=1.0)
    # Weighted A* with an admissible heuristic: within w of the optimum, so of the
    # unweighted search's path (no faster than the optimum).
    assert first.resim_travel_time_s <= weight * unweighted.resim_travel_time_s \
        * (1 + RETIME_REL)
    assert first.stats["suboptimality_bound"] == weight
    assert unweighted.stats["suboptimality_bound"] == 1.0


def test_anytime_steps_go_down_to_weight_one_and_never_raise_the_travel_time(wall_problem):
    weights = [2.0, 1.5, 1.0]
    result = _plan(wall_problem, heuristic="admissible", anytime_heuristic="admissible",
                   anytime_weights=weights)
    first_weight = FIRST_SEARCH_WEIGHT
    steps = result.stats["anytime_steps"]
    assert [s["weight"] for s in steps] == [first_weight, *weights]
    assert all(s["status"] == "exact" for s in steps)
    best = [s["best_travel_time_s"] for s in steps]
    assert all(b <= a for a, b in zip(best, best[1:], strict=False))
    assert result.travel_time_s == pytest.approx(best[-1], abs=1e-9)
    # Each step's path is within its weight of the optimum, which is no slower than the
    # last (weight 1) step's best.
    for s in steps:
        assert s["travel_time_s"] <= s["weight"] * best[-1] * (1 + RETIME_REL)
    # Every search ran to its end with an admissible heuristic: after each step the bound
    # is the smallest weight so far.
    assert [s["suboptimality_bound"] for s in steps] == [first_weight, *weights]
    assert result.stats["suboptimality_bound"] == 1.0
    assert result.stats["anytime_complete"] is True
    # The solutions (the improvements only) carry the bound of the step that found them.
    improving = [s for k, s in enumerate(steps)
                 if k == 0 or s["travel_time_s"] < steps[k - 1]["best_travel_time_s"]]
    assert [(sol["weight"], sol["travel_time_s"], sol["suboptimality_bound"])
            for sol in result.stats["solutions"]] == [
        (s["weight"], s["travel_time_s"], s["suboptimality_bound"]) for s in improving]
    times = [sol["travel_time_s"] for sol in result.stats["solutions"]]
    assert all(b < a for a, b in zip(times, times[1:], strict=False))


def test_a_guided_first_search_proves_nothing_until_an_admissible_step_completes(
        wall_problem):
    result = _plan(wall_problem, anytime_heuristic="admissible", anytime_weights=[1.0])
    steps = result.stats["anytime_steps"]
    assert [(s["heuristic"], s["weight"]) for s in steps] == [
        ("terrain", FIRST_SEARCH_WEIGHT), ("admissible", 1.0)]
    assert [s["suboptimality_bound"] for s in steps] == [None, 1.0]
    assert result.stats["suboptimality_bound"] == 1.0
    # (Proven within 1, the first heuristic's unweighted search is not run.) The default
    # scheme's guidance grids prove no bound at any step; it ends with the first search's
    # heuristic unweighted, the previous scheme's first search, so no final path of that
    # scheme is lost.
    guided = _plan(wall_problem)
    assert [(s["heuristic"], s["weight"]) for s in guided.stats["anytime_steps"]] == [
        ("terrain", FIRST_SEARCH_WEIGHT), ("momentum", 1.0), ("terrain", 1.0)]
    assert all(s["suboptimality_bound"] is None for s in guided.stats["anytime_steps"])
    assert guided.stats["suboptimality_bound"] is None
    alone = _plan(wall_problem, anytime=False)  # the unweighted terrain search alone
    assert guided.travel_time_s <= alone.travel_time_s * (1 + RETIME_REL)


def test_a_stop_between_steps_reports_the_bound_of_the_completed_ones(wall_problem):
    problem = wall_problem
    ss = problem.simple_setup
    ss.clear()
    planner = HybridAStar(problem.space_information, problem, heuristic="admissible",
                          anytime_heuristic="admissible", anytime_weights=[2.0, 1.5, 1.0])
    ss.setPlanner(planner)
    ss.setup()
    # Fires once two searches (the first, at the default weight, and the one at 2) ended.
    ptc = ob.PlannerTerminationCondition(lambda: len(planner.steps) >= 2)
    status = ss.solve(ptc)
    del ptc
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    stats = planner.search_statistics()
    assert [s["weight"] for s in stats["anytime_steps"]] == [FIRST_SEARCH_WEIGHT, 2.0]
    assert stats["anytime_complete"] is False
    assert stats["suboptimality_bound"] == 2.0


def test_the_default_weight_is_inflated_only_when_improvements_follow(wall_problem):
    """Anytime (the default): the first search at FIRST_SEARCH_WEIGHT. One search alone
    (``anytime = false``) is the answer: weight 1 unless set. A weight set holds either way,
    whichever parameter comes first."""
    from ompl_terrain.planners.hybrid_astar import HybridAStar

    si = wall_problem.space_information
    assert HybridAStar(si, wall_problem).config.weight == FIRST_SEARCH_WEIGHT
    assert HybridAStar(si, wall_problem, anytime=False).config.weight == 1.0
    assert HybridAStar(si, wall_problem, anytime=False, weight=2.0).config.weight == 2.0
    planner = HybridAStar(si, wall_problem, weight=2.0)
    planner.set_params(anytime=False)
    assert planner.config.weight == 2.0
    planner = HybridAStar(si, wall_problem, anytime=False)
    planner.set_params(anytime=True)
    assert planner.config.weight == FIRST_SEARCH_WEIGHT


@pytest.fixture(scope="module")
def two_pits() -> tuple[TerrainProblem, dict]:
    """The bundled two pits without re-timing's repair: its weight-3 first path then needs
    the integrated fallback (the paper model's does not replay: a side force at arc 197), its
    weight-1 improvement does not (1,600 expansions)."""
    scenario = load_scenario("two-pits-passage")
    case = scenario.case(planners=["hybrid_astar"])
    return scenario.problem(case), {**case.planners[0].params, "retime_repair": "never"}


def test_after_a_first_fallback_the_improvement_retries_the_paper_model(two_pits,
                                                                        monkeypatch):
    problem, params = two_pits
    retried = _plan(problem, **params)
    steps = retried.stats["anytime_steps"]
    assert [s["dynamics"] for s in steps] == ["integrated", "paper"]
    assert steps[-1]["status"] == "exact"
    # PAPER_RETRY_BUDGET = 0 inherits the first search's fallback outright.
    monkeypatch.setattr(hybrid_astar, "PAPER_RETRY_BUDGET", 0.0)
    inherited = _plan(problem, **params)
    assert [s["dynamics"] for s in inherited.stats["anytime_steps"]] == ["integrated"] * 2
    # Known data: the weight-1 paper path is the faster one here; both replay.
    assert retried.travel_time_s < inherited.travel_time_s
    for result in (retried, inherited):
        assert result.resim_travel_time_s == pytest.approx(result.travel_time_s, rel=1e-6)


def test_a_paper_retry_past_its_budget_falls_back_to_a_replayable_path(two_pits,
                                                                      monkeypatch):
    problem, params = two_pits
    # Budget: once the first search's 528 expansions, below the 1,600 the weight-1 paper
    # search needs to finish: the attempt stops and the integrated search takes over.
    monkeypatch.setattr(hybrid_astar, "PAPER_RETRY_BUDGET", 1.0)
    result = _plan(problem, **params)
    steps = result.stats["anytime_steps"]
    assert [(s["dynamics"], s["status"]) for s in steps] == [("integrated", "exact")] * 2
    assert result.stats["anytime_complete"] is True
    assert result.resim_travel_time_s == pytest.approx(result.travel_time_s, rel=1e-6)
    assert result.travel_time_s == pytest.approx(steps[-1]["best_travel_time_s"], abs=1e-9)
