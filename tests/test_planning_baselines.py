"""plan() with OMPL control planners: open field, wall with a gap, enclosed start, seeds, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import ompl.util as ou
import pytest

from ompl_terrain.errors import ProblemError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.ompl_glue.runtime import set_ompl_log_level
from ompl_terrain.planners.registry import available_planners
from ompl_terrain.run.plan import plan
from ompl_terrain.run.result import PlanResult
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams

N = 200  # 200 m x 200 m at 1 m
V = VehicleParams()
BASELINES = ("rrt", "kpiece", "est")
WALL_X = (99.0, 101.0)
GAP_Y = (90.0, 110.0)


def _field(wall: bool) -> TerrainMap:
    obst = np.zeros((N, N), bool)
    if wall:
        obst[:, 99:101] = True
        obst[90:110, 99:101] = False
    return TerrainMap(np.zeros((N, N)), obst, np.ones((N, N), bool), 1.0,
                      name="wall-gap" if wall else "open")


PROBLEMS = {
    "open": TerrainProblem(_field(False), start=(20.0, 20.0, 0.0), goal=(180.0, 180.0)),
    "wall": TerrainProblem(_field(True), start=(40.0, 40.0, 0.0), goal=(160.0, 160.0)),
}


def _enclosed() -> TerrainProblem:
    n = 100
    obst = np.zeros((n, n), bool)
    obst[40:61, 40] = obst[40:61, 60] = True
    obst[40, 40:61] = obst[60, 40:61] = True
    terrain = TerrainMap(np.zeros((n, n)), obst, np.ones((n, n), bool), 1.0, name="box")
    return TerrainProblem(terrain, start=(50.0, 50.0, 0.0), goal=(90.0, 90.0))


def _check_solution(problem: TerrainProblem, r: PlanResult) -> None:
    assert r.status == "exact" and r.success and r.valid, r.reason
    assert r.invalid_reason is None
    # Within its limit (plus a batch's lag): how fast the path comes depends on the CPU the
    # machine gives, so it is no test (EST took 33.8 s on a 3x oversubscribed machine).
    assert r.compute_time_s <= r.time_limit_s + 1.0
    # Re-simulation reproduces the planner's own states and reaches the goal.
    assert r.max_deviation_m < 1e-6
    assert r.resim_travel_time_s == pytest.approx(r.travel_time_s, abs=1e-9)
    assert problem.is_goal(r.x[-1], r.y[-1], r.yaw[-1], slack=1e-6)
    assert r.goal_distance_m <= problem.goal_tolerance_m + 1e-6
    # Travel time is positive and consistent with path length / speed.
    assert r.travel_time_s > 0.0
    assert r.travel_time_s == pytest.approx(float(r.durations.sum()))
    assert r.path_length_2d_m / r.travel_time_s <= V.max_speed_m_s + 1e-9
    mean_speed = np.trapezoid(np.abs(r.v), r.t) / r.t[-1]
    assert r.path_length_2d_m / r.travel_time_s == pytest.approx(mean_speed, rel=0.02)
    assert r.travel_time_s >= problem.heuristic_s(*problem.start[:2]) - \
        problem.goal_tolerance_m / V.max_speed_m_s
    sx, sy = problem.start[:2]
    straight = math.hypot(problem.goal[0] - sx, problem.goal[1] - sy) - problem.goal_tolerance_m
    assert r.path_length_2d_m >= straight - 1e-6
    assert r.path_length_3d_m == pytest.approx(r.path_length_2d_m)  # flat ground
    assert r.max_slope_deg == pytest.approx(0.0, abs=1e-9)
    # Path arrays, one entry per propagation step; the planner's own arrays alongside.
    m = r.t.shape[0]
    for arr in (r.x, r.y, r.z, r.yaw, r.v, r.steer, r.torque):
        assert arr.shape == (m,) and np.isfinite(arr).all()
    assert np.all(np.diff(r.t) > 0)
    assert r.states.shape == (r.n_controls + 1, 4) and r.controls.shape == (r.n_controls, 2)
    assert np.all(np.abs(r.steer) <= V.max_steering_rad + 1e-12)
    assert np.all(np.abs(r.torque) <= 1.0)
    assert np.all((r.v >= -V.max_reverse_speed_m_s - 1e-9) & (r.v <= V.max_speed_m_s + 1e-9))
    assert r.graph_vertices and r.graph_vertices > r.n_controls
    assert r.path_control.getControlCount() == r.n_controls
    assert problem.travel_time_of(r.path_control) == pytest.approx(r.travel_time_s)
    for x, y in zip(r.x, r.y, strict=True):
        assert problem.terrain.is_free(x, y)
    json.dumps(r.to_dict())


# EST needs about 20 s of CPU for its first path on either field, whatever the seed: the
# wall (the harder field) stays in the default run, the open field is a slow duplicate.
@pytest.mark.parametrize("field,planner", [
    pytest.param(f, p, id=f"{f}-{p}",
                 marks=[pytest.mark.slow] if (f, p) == ("open", "est") else [])
    for f in ("open", "wall") for p in BASELINES])
def test_baseline_reaches_the_goal(field, planner):
    problem = PROBLEMS[field]
    # RRT, KPIECE1 and EST return at their first exact solution, and with a fixed seed they
    # find the same one after the same iterations: the limit is only a safety net. (With
    # 30 s, EST failed on a busy machine that gave it less CPU than it needs.)
    r = plan(problem, planner, time_limit_s=600.0, seed=1)
    assert r.planner == planner and r.seed == 1
    _check_solution(problem, r)
    if field == "wall":  # it went through the gap
        in_wall = (r.x >= WALL_X[0]) & (r.x < WALL_X[1])
        assert in_wall.any()
        assert np.all((r.y[in_wall] >= GAP_Y[0]) & (r.y[in_wall] < GAP_Y[1]))


def test_enclosed_start_gives_none_for_every_planner():
    problem = _enclosed()
    limit = 1.0
    names = [i.name for i in available_planners()]
    assert set(BASELINES) <= set(names)
    for name in names:
        r = plan(problem, name, time_limit_s=limit, seed=0)
        assert r.status == "none", (name, r.status, r.reason)
        assert r.reason and not r.success and not r.valid
        assert r.x is None and r.travel_time_s is None
        assert r.compute_time_s < limit + 5.0  # terminated (not a timing-precision check)
        json.dumps(r.to_dict())
        if name in BASELINES:
            assert "time limit reached" in r.reason


def test_enclosed_start_approximate_when_asked():
    problem = _enclosed()
    r = plan(problem, "rrt", time_limit_s=0.5, seed=0, allow_approximate=True)
    assert r.status == "approximate" and r.valid and not r.success
    assert r.goal_distance_m > problem.goal_tolerance_m
    assert np.all((r.x > 40.0) & (r.x < 61.0) & (r.y > 40.0) & (r.y < 61.0))


def test_same_seed_same_path_different_seed_different_path():
    problem = PROBLEMS["wall"]
    # RRT stops at its first exact solution (1.2-1.6 s of CPU here): the limit is a safety
    # net, so the three runs succeed however little CPU a busy machine gives them.
    a = plan(problem, "rrt", time_limit_s=600.0, seed=7)
    b = plan(problem, "rrt", time_limit_s=600.0, seed=7)
    c = plan(problem, "rrt", time_limit_s=600.0, seed=8)
    assert a.success and b.success and c.success
    np.testing.assert_array_equal(a.controls, b.controls)
    np.testing.assert_array_equal(a.durations, b.durations)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.graph_vertices == b.graph_vertices
    assert a.controls.shape != c.controls.shape or not np.array_equal(a.controls, c.controls)


def test_seed_none_is_drawn_and_reported():
    # KPIECE1 stops at its first exact solution (0.2-2.5 s of CPU over a dozen drawn seeds):
    # with a safety-net limit both runs of the seed finish, whatever CPU each one gets (with
    # 30 s, one could time out on a busy machine and the other not).
    r = plan(PROBLEMS["wall"], "kpiece", time_limit_s=600.0)
    assert isinstance(r.seed, int) and 0 <= r.seed < 2**32
    again = plan(PROBLEMS["wall"], "kpiece", time_limit_s=600.0, seed=r.seed)
    assert again.status == r.status
    if r.success:
        np.testing.assert_array_equal(r.controls, again.controls)


def test_results_survive_a_later_solve():
    problem = PROBLEMS["wall"]
    first = plan(problem, "rrt", time_limit_s=600.0, seed=3)  # (its first path: 1.7 s of CPU)
    n = first.path_control.getStateCount()
    plan(problem, "kpiece", time_limit_s=30.0, seed=4)
    assert first.path_control.getStateCount() == n
    last = first.path_control.getState(n - 1)
    assert last[0].getX() == pytest.approx(first.states[-1, 0])


@pytest.mark.parametrize("kwargs, match", [
    ({"time_limit_s": 0.0}, "time_limit_s"),
    ({"time_limit_s": -1.0}, "time_limit_s"),
    ({"time_limit_s": math.nan}, "time_limit_s"),
    ({"time_limit_s": math.inf}, "time_limit_s"),
    ({"time_limit_s": "10"}, "time_limit_s"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"seed": True}, "seed"),
    ({"planner": "rrt*"}, "unknown planner 'rrt\\*'; available planners: .*rrt"),
])
def test_bad_plan_input_raises_before_planning(kwargs, match):
    kwargs = {"planner": "rrt", **kwargs}
    with pytest.raises(ProblemError, match=match):
        plan(PROBLEMS["open"], **kwargs)
    with pytest.raises(ProblemError, match="TerrainProblem"):
        plan("problem", "rrt")  # type: ignore[arg-type]


def test_log_level_switch():
    set_ompl_log_level("info")
    assert ou.getLogLevel() == ou.LOG_INFO
    set_ompl_log_level("none")
    assert ou.getLogLevel() == ou.LOG_NONE
    set_ompl_log_level()
    assert ou.getLogLevel() == ou.LOG_WARN
    with pytest.raises(ProblemError, match="log level"):
        set_ompl_log_level("loud")
