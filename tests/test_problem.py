"""TerrainProblem: the OMPL spaces, propagator, validity, goal, objective, re-simulation, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_terrain.errors import OmplTerrainError, ProblemError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.ompl_glue.space import set_state, state_values
from ompl_terrain.run.plan import plan
from ompl_terrain.run.resimulate import resimulate
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.propagate import propagate
from ompl_terrain.vehicle.status import OK

V = VehicleParams()


def make_map(n: int = 60, res: float = 1.0, slope_deg: float = 0.0, name: str = "test"):
    """Flat (or tilted up towards +x) map with an obstacle block and an invalid block."""
    x = (np.arange(n) + 0.5) * res
    elev = np.tile(math.tan(math.radians(slope_deg)) * x, (n, 1))
    obst = np.zeros((n, n), bool)
    obst[10:20, 40:42] = True  # rows = y 10..20 m, cols = x 40..42 m
    valid = np.ones((n, n), bool)
    valid[50:55, 5:10] = False  # y 50..55, x 5..10
    return TerrainMap(elev, obst, valid, res, name=name)


FLAT = make_map()


def problem(terrain=FLAT, start=(5.0, 5.0, 0.0), goal=(50.0, 50.0), vehicle=None,
            **kw) -> TerrainProblem:
    return TerrainProblem(terrain, V if vehicle is None else vehicle, start, goal, **kw)


# --- construction and OMPL wiring ------------------------------------------------------------
def test_problem_exposes_settings_and_ompl_objects():
    p = problem(start=(5.0, 5.0, 3 * math.pi, 1.5), goal=(50.0, 40.0, 0.5),
                goal_heading_tolerance_rad=0.3)
    assert p.start[:2] == (5.0, 5.0) and p.start[3] == 1.5
    assert abs(p.start[2]) == pytest.approx(math.pi)  # wrapped into SE(2)'s [-pi, pi]
    assert p.goal == (50.0, 40.0, 0.5)
    assert p.terrain is FLAT and p.vehicle == V
    np.testing.assert_array_equal(p.params, V.as_array())
    si = p.space_information
    assert si.getStateSpace().getDimension() == p.state_space.getDimension() == 4
    assert si.getPropagationStepSize() == pytest.approx(0.1)
    assert (si.getMinControlDuration(), si.getMaxControlDuration()) == (2, 30)
    assert p.simple_setup.getProblemDefinition().getStartStateCount() == 1
    space = p.state_space
    assert space.getSubspaceCount() == 2
    assert space.hasDefaultProjection()


def test_default_step_keeps_half_a_cell_per_step():
    fine = make_map(n=40, res=0.5)
    p = problem(fine, start=(2.0, 2.0, 0.0), goal=(15.0, 15.0))
    assert p.propagation_step_s * V.max_speed_m_s <= 0.5 * fine.resolution_m + 1e-12
    assert problem(propagation_step_s=0.05).propagation_step_s == 0.05


def test_state_bounds_are_map_extent_and_speed_range():
    p = problem()
    si = p.space_information
    st = p.state_space.allocState()
    set_state(st, 59.9, 0.1, 1.0, V.max_speed_m_s)
    assert si.satisfiesBounds(st)
    set_state(st, 60.5, 5.0, 0.0, 0.0)
    assert not si.satisfiesBounds(st)
    set_state(st, 5.0, 5.0, 0.0, -V.max_reverse_speed_m_s - 0.1)
    assert not si.satisfiesBounds(st)
    assert state_values(st) == pytest.approx((5.0, 5.0, 0.0, -V.max_reverse_speed_m_s - 0.1))


# --- propagator -----------------------------------------------------------------------------
def _states(p, *values):
    out = []
    for v in values:
        st = p.state_space.allocState()
        set_state(st, *v)
        out.append(st)
    return out


def _control(p, steer, u):
    c = p.space_information.allocControl()
    c[0] = steer
    c[1] = u
    return c


def test_propagator_is_the_compiled_kernel():
    p = problem()
    start, result = _states(p, (5.0, 5.0, 0.2, 1.0), (0.0, 0.0, 0.0, 0.0))
    c = _control(p, 0.3, 0.7)
    p.propagator(start, c, 0.1, result)
    elev, obst, valid, res = FLAT.grids()
    st, x, y, yaw, v = propagate(elev, obst, valid, res, p.params, 5.0, 5.0, 0.2, 1.0,
                                          0.3, 0.7, 0.1)
    assert st == OK
    assert state_values(result) == pytest.approx((x, y, yaw, v), abs=1e-12)


def test_warm_up_compiles_the_kernels_solve_calls():
    """After warm_up, a solve compiles nothing more: warm_up called the propagator's and the
    checker's kernels with the types OMPL's callbacks pass them. A fresh process, because
    numba's dispatchers keep their compiled signatures for the process's lifetime."""
    import subprocess
    import sys
    import textwrap

    code = textwrap.dedent("""
        from ompl_terrain.run.plan import plan
        from ompl_terrain.ompl_glue.problem import TerrainProblem
        from ompl_terrain.terrain.synthetic import flat
        from ompl_terrain.terrain import queries
        from ompl_terrain.vehicle.propagate import motion_failed, propagate
        kernels = (propagate, motion_failed, queries.is_free,
                   queries.max_slope_rad)
        problem = TerrainProblem(flat(width_m=30.0, height_m=30.0), None, (5.0, 5.0, 0.0),
                                 (25.0, 25.0), max_pose_slope_deg=30.0)
        problem.warm_up()
        after_warm_up = [len(k.signatures) for k in kernels]
        plan(problem, "rrt", time_limit_s=0.3, seed=1)
        print(after_warm_up, [len(k.signatures) for k in kernels])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True).stdout.split("\n")[-2]
    assert out == "[1, 1, 1, 1] [1, 1, 1, 1]", out


def test_obstacle_leaves_offending_pose_and_motion_stops_before_it():
    # The reference point alone (the paper's check): the pose it stops at is the obstacle's.
    p = problem(vehicle=VehicleParams(footprint_check=False))
    # Heading east at 4 m/s towards the obstacle block at x = 40..42 m, y = 10..20 m.
    start, result = _states(p, (36.0, 15.0, 0.0, 4.0), (0.0, 0.0, 0.0, 0.0))
    c = _control(p, 0.0, 1.0)
    for _ in range(20):
        p.propagator(start, c, 0.1, result)
        x, y, yaw, v = state_values(result)
        if not p.validity_checker(result):
            break
        set_state(start, x, y, yaw, v)
    assert FLAT.is_obstacle(x, y)
    assert p.validity_checker(result) is False
    # OMPL's propagateWhileValid checks every step and stops at the last valid one.
    start2, result2 = _states(p, (36.0, 15.0, 0.0, 4.0), (0.0, 0.0, 0.0, 0.0))
    si = p.space_information
    steps = si.propagateWhileValid(start2, c, 30, result2)
    assert 0 < steps < 30
    x2, y2, _, _ = state_values(result2)
    assert 38.0 < x2 < 40.0 and p.validity_checker(result2) is True


def test_the_body_stops_before_its_front_meets_the_obstacle():
    p = problem()  # the default 2.2 m body: its front is 1.1 m ahead of the reference point
    start, result = _states(p, (34.0, 15.0, 0.0, 4.0), (0.0, 0.0, 0.0, 0.0))
    c = _control(p, 0.0, 1.0)
    steps = p.space_information.propagateWhileValid(start, c, 30, result)
    assert 0 < steps < 30
    x, _, _, _ = state_values(result)
    assert 38.0 - 1.1 < x < 40.0 - 1.1 and p.validity_checker(result) is True
    # One more step sweeps the body into the block: the propagator marks the state invalid
    # even where the reference point is still on free ground.
    p.propagator(result, c, 0.1, start)
    assert not p.validity_checker(start)
    # The validity checker itself sees the body at the state's heading.
    set_state(start, 39.0, 15.0, 0.0, 0.0)
    assert not FLAT.is_obstacle(39.0, 15.0) and p.validity_checker(start) is False
    set_state(start, 39.0, 25.0, 0.0, 0.0)  # beside the block (y 10..20): clear
    assert p.validity_checker(start) is True


def test_stall_under_drive_is_rejected():
    steep = make_map(slope_deg=15.0)  # steeper than the 9.6 deg the car can climb
    p = problem(steep, start=(5.0, 30.0, 0.0), goal=(50.0, 30.0), max_pose_slope_deg=30.0)
    start, result = _states(p, (5.0, 30.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    p.propagator(start, _control(p, 0.0, 1.0), 0.1, result)  # uphill from rest: stall
    assert math.isnan(state_values(result)[0])
    assert p.validity_checker(result) is False
    p.propagator(start, _control(p, 0.0, -1.0), 0.1, result)  # reverse downhill: moves
    assert p.validity_checker(result) is True and state_values(result)[3] < 0.0
    p.propagator(start, _control(p, 0.0, 0.0), 0.1, result)  # no command: stays put, valid
    assert state_values(result) == pytest.approx((5.0, 30.0, 0.0, 0.0))
    assert p.validity_checker(result) is True


# --- validity -------------------------------------------------------------------------------
def test_validity_checker_returns_python_bools():
    p = problem()
    (st,) = _states(p, (5.0, 5.0, 0.0, 0.0))
    assert p.validity_checker(st) is True
    for bad in ((41.0, 15.0), (7.0, 52.0), (-0.1, 5.0), (5.0, 60.0), (math.nan, 5.0)):
        set_state(st, bad[0], bad[1], 0.0, 0.0)
        assert p.validity_checker(st) is False, bad
    assert p.is_valid_position(5.0, 5.0) is True


def test_pose_slope_limit():
    hill = make_map(slope_deg=8.0)
    with pytest.raises(ProblemError, match="slope"):
        problem(hill, max_pose_slope_deg=5.0)
    p = problem(hill, max_pose_slope_deg=10.0)
    assert p.is_valid_position(30.0, 30.0)
    p.validity_checker.max_slope_rad = math.radians(7.0)
    assert not p.is_valid_position(30.0, 30.0)


# --- goal -----------------------------------------------------------------------------------
def test_goal_region_position_and_heading():
    p = problem(goal=(50.0, 50.0, 0.0), goal_tolerance_m=3.0,
                goal_heading_tolerance_rad=math.radians(20))
    g = p.goal_region
    assert p.is_goal(52.0, 50.0, math.radians(10))
    assert not p.is_goal(52.0, 50.0, math.radians(30))
    assert not p.is_goal(53.5, 50.0, 0.0)
    (st,) = _states(p, (52.0, 50.0, math.radians(10), 2.0))
    assert g.isSatisfied(st) and g.distanceGoal(st) == pytest.approx(2.0)
    set_state(st, 50.5, 50.0, math.radians(40), 0.0)
    assert not g.isSatisfied(st) and g.distanceGoal(st) > 3.0
    for _ in range(200):
        g.sampleGoal(st)
        x, y, yaw, v = state_values(st)
        assert p.is_goal(x, y, yaw) and 0.0 <= v <= V.max_speed_m_s


def test_goal_any_heading_by_default():
    p = problem(goal=(50.0, 50.0))
    assert p.is_goal(51.0, 50.0, -2.5)
    assert p.goal_tolerance_m == 2.0


def test_a_goal_heading_without_a_tolerance_is_refused():
    """Issue 34 item 11: the heading was silently ignored (any heading reached the goal),
    where a scenario's goal.yaw_deg without yaw_tolerance_deg is refused."""
    with pytest.raises(ProblemError, match="goal_heading_tolerance_rad is not set"):
        problem(goal=(50.0, 50.0, 1.0))
    p = problem(goal=(50.0, 50.0, 1.0), goal_heading_tolerance_rad=0.5)
    assert p.is_goal(51.0, 50.0, 1.2) and not p.is_goal(51.0, 50.0, -2.5)


# --- objective -------------------------------------------------------------------------------
def test_objective_heuristic_is_eq16_and_control_cost_is_time():
    hill = make_map(slope_deg=5.0)
    p = problem(hill)
    z0, z1 = hill.elevation_at(10.0, 20.0), hill.elevation_at(50.0, 50.0)
    d3 = math.sqrt(40.0**2 + 30.0**2 + (z1 - z0) ** 2)
    assert p.heuristic_s(10.0, 20.0) == pytest.approx(d3 / V.max_speed_m_s)
    obj = p.objective
    a, b = _states(p, (10.0, 20.0, 0.0, 2.0), (50.0, 50.0, 0.0, 2.0))
    assert obj.motionCostHeuristic(a, b).value() == pytest.approx(d3 / V.max_speed_m_s)
    assert obj.motionCost(a, b).value() == pytest.approx(d3 / 2.0)
    assert obj.controlCost(_control(p, 0.0, 1.0), 7).value() == pytest.approx(0.7)
    assert obj.stateCost(a).value() == 0.0


def test_travel_time_of_a_control_path():
    import ompl.control as oc

    p = problem()
    si = p.space_information
    path = oc.PathControl(si)
    a, b, c = _states(p, (5.0, 5.0, 0.0, 0.0), (6.0, 5.0, 0.0, 1.0), (8.0, 5.0, 0.0, 1.0))
    path.append(a)
    path.append(b, _control(p, 0.0, 1.0), 1.2)
    path.append(c, _control(p, 0.0, 1.0), 0.8)
    assert p.travel_time_of(path) == pytest.approx(2.0)


# --- re-simulation --------------------------------------------------------------------------
def _chain(p, controls, durations):
    """Planner-style boundary states from the OMPL propagator, step by step."""
    si = p.space_information
    step = si.getPropagationStepSize()
    cur, nxt = _states(p, p.start, p.start)
    states = [state_values(cur)]
    for (d, u), dur in zip(controls, durations, strict=True):
        for _ in range(round(dur / step)):
            p.propagator(cur, _control(p, d, u), step, nxt)
            set_state(cur, *state_values(nxt))
        states.append(state_values(cur))
    return np.array(states)


def test_resimulation_reproduces_propagator_and_reports_path_metrics():
    p = problem(start=(5.0, 30.0, 0.0), goal=(25.0, 30.0), goal_tolerance_m=3.0)
    controls = np.array([[0.0, 1.0], [0.0, 1.0]])
    durations = np.array([3.0, 1.5])
    states = _chain(p, controls, durations)
    r = resimulate(p, controls, durations, states)
    assert r.ok and r.reason is None and r.status_code == OK
    assert r.max_deviation_m < 1e-9
    assert r.travel_time_s == pytest.approx(4.5)
    assert r.dense.shape[1] == 8 and r.dense[0, 0] == 0.0
    assert r.path_length_2d_m == pytest.approx(states[-1, 0] - 5.0, rel=1e-9)
    assert r.path_length_3d_m == pytest.approx(r.path_length_2d_m)
    assert r.max_slope_deg == pytest.approx(0.0, abs=1e-9)
    assert r.reaches_goal == p.is_goal(*states[-1, :3])
    # A deliberately shifted planner state shows up as deviation.
    shifted = states.copy()
    shifted[1, 1] += 0.25
    assert resimulate(p, controls, durations, shifted).max_deviation_m == pytest.approx(0.25)


def test_resimulation_flags_collisions_and_slope_violations():
    p = problem(start=(36.0, 15.0, 0.0), goal=(55.0, 15.0))
    r = resimulate(p, np.array([[0.0, 1.0]]), np.array([8.0]))
    assert not r.ok and not r.reaches_goal
    assert "obstacle" in r.reason and r.failed_control_index == 0
    hill = make_map(slope_deg=6.0)
    ph = problem(hill, max_pose_slope_deg=7.0, start=(5.0, 30.0, 0.0), goal=(50.0, 30.0))
    r = resimulate(ph, np.array([[0.0, 1.0]]), np.array([2.0]))
    assert r.ok and r.max_slope_deg == pytest.approx(6.0, abs=1e-6)
    ph.max_pose_slope_deg = 5.0
    r = resimulate(ph, np.array([[0.0, 1.0]]), np.array([2.0]))
    assert not r.ok and "max_pose_slope_deg" in r.reason


# --- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    ({"start": (-1.0, 5.0, 0.0)}, "start .* off the map"),
    ({"start": (5.0, 61.0, 0.0)}, "start .* off the map"),
    ({"start": (41.0, 15.0, 0.0)}, "start .* obstacle"),
    ({"start": (7.0, 52.0, 0.0)}, "start .* invalid"),
    ({"goal": (70.0, 5.0)}, "goal .* off the map"),
    ({"goal": (41.0, 15.0)}, "goal .* obstacle"),
    ({"goal": (7.0, 52.0)}, "goal .* invalid"),
    ({"goal": (5.0, 5.0)}, "goal equals start"),
    ({"goal": (6.5, 5.0)}, "goal equals start"),
    ({"start": (math.nan, 5.0, 0.0)}, "non-finite"),
    ({"start": (5.0, 5.0, math.inf)}, "non-finite"),
    ({"goal": (50.0, math.nan)}, "non-finite"),
    ({"goal": (50.0, 50.0, math.nan)}, "non-finite"),
    ({"goal_tolerance_m": math.nan}, "goal_tolerance_m"),
    ({"goal_tolerance_m": 0.0}, "goal_tolerance_m"),
    ({"goal_heading_tolerance_rad": math.nan, "goal": (50.0, 50.0, 0.0)},
     "goal_heading_tolerance_rad"),
    ({"goal_heading_tolerance_rad": 0.3}, "no heading"),
    ({"max_pose_slope_deg": math.nan}, "max_pose_slope_deg"),
    ({"propagation_step_s": -0.1}, "propagation_step_s"),
    ({"propagation_step_s": math.nan}, "propagation_step_s"),
    ({"min_control_steps": 0}, "min_control_steps"),
    ({"min_control_steps": 5, "max_control_steps": 3}, "max_control_steps"),
    ({"start": (5.0, 5.0)}, "start must have"),
    ({"goal": "50,50"}, "goal must be"),
    ({"start": (5.0, 5.0, 0.0, 9.0)}, "start speed"),
    ({"start": None}, "required"),
])
def test_bad_input_raises_problem_error(kwargs, match):
    with pytest.raises(ProblemError, match=match):
        problem(**kwargs)


def test_start_on_a_slope_beyond_the_vehicle():
    steep = make_map(slope_deg=15.0)
    with pytest.raises(ProblemError, match="maximum climbable slope"):
        problem(steep, start=(5.0, 30.0, 0.0), goal=(50.0, 30.0))
    problem(steep, start=(5.0, 30.0, 0.0), goal=(50.0, 30.0), max_pose_slope_deg=20.0)


def test_problem_errors_are_package_errors_and_wrong_types():
    with pytest.raises(OmplTerrainError):
        TerrainProblem("map.tif", start=(1, 1, 0), goal=(2, 2))  # type: ignore[arg-type]
    with pytest.raises(ProblemError, match="vehicle"):
        TerrainProblem(FLAT, {"mass_kg": 3}, (5, 5, 0), (50, 50))  # type: ignore[arg-type]


def test_a_start_heading_of_pi_is_within_ompl_bounds():
    # OMPL's SO(2) bounds reject +π: a scenario's yaw_deg = 180 once made every OMPL planner
    # report "no valid start state".
    p = TerrainProblem(FLAT, VehicleParams(), (20.0, 20.0, math.pi), (50.0, 20.0, math.pi),
                       goal_heading_tolerance_rad=math.pi)
    assert -math.pi <= p.start[2] < math.pi and -math.pi <= p.goal[2] < math.pi
    assert p.space_information.satisfiesBounds(p._start_state)
    result = plan(p, "rrt", time_limit_s=0.5, seed=1)
    assert "no valid start" not in result.reason
