"""The planning margin (``ompl_terrain.vehicle.planning_margin``): the tightened vehicle, clear
errors, the OMPL propagator refusing a motion that clears a wall by less than the margin,
RRT planning with it (the grown body checked independently along the re-simulated path), and
Hybrid-A* unaffected."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from footprint_check import cells_under_body

import ompl_terrain as ot
from ompl_terrain.errors import ProblemError, VehicleParamsError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.ompl_glue.space import set_state
from ompl_terrain.run.plan import plan
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.planning_margin import PlanningMargin

V = VehicleParams()


def test_the_tightened_vehicle_grows_the_body_and_scales_the_step_limit():
    m = PlanningMargin(clearance_m=0.1, step_share=0.75)
    t = m.tightened(V)
    assert t.body_length_m == pytest.approx(V.body_length_m + 0.2)
    assert t.body_width_m == pytest.approx(V.body_width_m + 0.2)
    assert t.body_rear_overhang_m == pytest.approx(V.body_rear_overhang_m + 0.1)
    assert t.max_step_m == pytest.approx(0.75 * V.max_step_m)
    # Nothing else changes: the same dynamics.
    assert dataclasses.replace(t, body_length_m=V.body_length_m, body_width_m=V.body_width_m,
                               body_rear_overhang_m=V.body_rear_overhang_m,
                               max_step_m=V.max_step_m) == V


def test_a_polygon_footprint_is_grown_by_the_clearance_on_every_side():
    square = ((-0.5, -0.5), (1.5, -0.5), (1.5, 0.5), (-0.5, 0.5))  # 2 m x 1 m
    grown = PlanningMargin(0.25).tightened(VehicleParams(footprint_polygon_m=square))
    poly = shapely.Polygon(grown.footprint_polygon_m)
    assert poly.area == pytest.approx(2.5 * 1.5)  # mitred corners: still a rectangle
    assert poly.bounds == pytest.approx((-0.75, -0.75, 1.75, 0.75))


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"clearance_m": -0.1}, "clearance_m"), ({"clearance_m": math.nan}, "clearance_m"),
    ({"step_share": 0.0}, "step_share"), ({"step_share": 1.5}, "step_share")])
def test_a_bad_margin_is_refused_naming_the_field(kwargs, field):
    with pytest.raises(VehicleParamsError, match=f"planning_margin.{field}"):
        PlanningMargin(**kwargs)


def _wall_field() -> TerrainMap:
    """60 m x 40 m of level ground with a wall of obstacle cells along y in [20, 22) m."""
    obstacle = np.zeros((40, 60), bool)
    obstacle[20:22, 10:50] = True
    return TerrainMap(np.zeros((40, 60)), obstacle, np.ones((40, 60), bool), 1.0)


def test_a_start_closer_to_an_obstacle_than_the_margin_is_refused_clearly():
    terrain = _wall_field()
    y = 20.0 - V.body_width_m / 2 - 0.05  # the body 5 cm below the wall
    TerrainProblem(terrain, V, (30.0, y, 0.0), (55.0, 5.0))  # fine without a margin
    with pytest.raises(ProblemError, match="planning margin"):
        TerrainProblem(terrain, V, (30.0, y, 0.0), (55.0, 5.0),
                       planning_margin=PlanningMargin(0.1))
    with pytest.raises(ProblemError, match="planning_margin must be a PlanningMargin"):
        TerrainProblem(terrain, V, (30.0, 5.0, 0.0), (55.0, 5.0), planning_margin=0.1)


@pytest.mark.parametrize(("gap_m", "refused"), [(0.05, True), (0.15, False)])
def test_the_propagator_refuses_a_motion_closer_to_a_wall_than_the_margin(gap_m, refused):
    """Driving east along the wall with the body ``gap_m`` below it (computed from the body's
    half width): without a margin the motion is valid; with 0.1 m it is refused at 5 cm and
    kept at 15 cm."""
    terrain = _wall_field()
    y = 20.0 - V.body_width_m / 2 - gap_m
    for margin in (None, PlanningMargin(0.1)):
        p = TerrainProblem(terrain, V, (15.0, 5.0, 0.0), (55.0, 5.0), planning_margin=margin)
        start, result = p.state_space.allocState(), p.state_space.allocState()
        set_state(start, 20.0, y, 0.0, 2.0)
        control = p.space_information.allocControl()
        control[0], control[1] = 0.0, 1.0
        p.propagator(start, control, 1.0, result)
        assert p.validity_checker(result) == (margin is None or not refused)


def _gap_field() -> TerrainMap:
    """A wall across a 120 m x 60 m field at x in [59, 61) m with a 6 m gap (y 27..33)."""
    obstacle = np.zeros((60, 120), bool)
    obstacle[:, 59:61] = True
    obstacle[27:33, 59:61] = False
    return TerrainMap(np.zeros((60, 120)), obstacle, np.ones((60, 120), bool), 1.0)


def test_rrt_with_the_margin_keeps_the_grown_body_clear_along_its_path():
    """RRT through a 6 m gap with the 0.1 m margin (seeded; it returns at its first exact
    solution, the limit is a safety net): the path is valid when re-simulated with the
    vehicle itself, and a body 0.1 m larger on every side (built here from the parameters,
    rasterised independently) meets no blocked cell at any pose every 5 cm."""
    terrain = _gap_field()
    margin = PlanningMargin(0.1)
    problem = TerrainProblem(terrain, V, (20.0, 30.0, 0.0), (100.0, 30.0),
                             planning_margin=margin)
    r = plan(problem, "rrt", time_limit_s=600.0, seed=3, smooth=False)
    assert r.status == "exact" and r.valid, r.reason
    grown = dataclasses.replace(V, body_length_m=V.body_length_m + 0.2,
                                body_width_m=V.body_width_m + 0.2,
                                body_rear_overhang_m=V.body_rear_overhang_m + 0.1)
    # Replayed in the calls OMPL made (its propagation step): a brake force is set at each
    # substep's entry speed (vehicle/brake_law.py), so a control replayed in one call, its
    # substeps restarted elsewhere, brakes a little differently.
    check = cells_under_body(terrain, grown, r, replay_step_s=problem.propagation_step_s)
    assert check["blocked_cells"] == 0 and check["off_map"] == 0, check["first"]


def test_hybrid_astar_plans_with_the_vehicle_itself():
    scenario = ot.load_scenario("smoke")
    case = scenario.case()
    a = plan(scenario.problem(case), "hybrid_astar", seed=1, smooth=False)
    b = plan(scenario.problem(case, planning_margin=PlanningMargin(0.3, 0.5)), "hybrid_astar",
             seed=1, smooth=False)
    assert a.status == b.status == "exact"
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
