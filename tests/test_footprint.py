"""The body's footprint: exact against analytic geometry, swept between substeps, and the
clearance shortcut never changing a verdict.

Oracles: shapely's exact polygon-square intersection (an independent library), corridors of
known width, and motions drawn densely outside the kernel.
"""

from __future__ import annotations

import math

import footprint_check
import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from ompl_terrain.errors import VehicleParamsError
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.obstacles import clearance_m
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import propagate
from ompl_terrain.vehicle.status import INVALID_CELL, OBSTACLE, OFF_MAP, OK


def _world_polygon(vehicle: VehicleParams, x: float, y: float, yaw: float) -> Polygon:
    """The body at a pose, from the parameters alone (the independent checker's outline)."""
    return Polygon(footprint_check.body_outline(vehicle, x, y, yaw))


def _flat(shape: tuple[int, int], res: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.zeros(shape), np.zeros(shape, bool), np.ones(shape, bool)


# --- the static check against exact geometry ----------------------------------------------
@pytest.mark.parametrize("res", [1.0, 0.5, 0.2])
def test_rotated_rectangle_matches_exact_polygon_square_intersection(res):
    rng = np.random.default_rng(13)
    vehicle = VehicleParams()
    p = vehicle.as_array()
    hull = fp.body_hull(p)
    n = int(round(20 / res))
    _, _, valid = _flat((n, n), res)
    agree = hits = 0
    for _ in range(400):
        x, y = rng.uniform(7.0, 13.0, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        body = _world_polygon(vehicle, x, y, yaw)
        # One obstacle cell somewhere near the body: inside, outside or on its edge.
        i = int((y + rng.uniform(-2.0, 2.0)) / res)
        j = int((x + rng.uniform(-2.0, 2.0)) / res)
        obst = np.zeros((n, n), bool)
        obst[i, j] = True
        expected = body.intersects(box(j * res, i * res, (j + 1) * res, (i + 1) * res))
        st = fp.body_status(obst, valid, res, hull, x, y, math.cos(yaw), math.sin(yaw))
        assert (st == OBSTACLE) == expected, (x, y, yaw, i, j)
        assert st in (OK, OBSTACLE)
        agree += 1
        hits += expected
    assert agree == 400 and 50 < hits < 350  # both verdicts exercised


def test_convex_polygon_footprint_matches_exact_geometry():
    # A pentagon with a pointed nose, given in the rear-axle frame.
    poly = ((-0.4, -0.6), (1.4, -0.6), (2.1, 0.0), (1.4, 0.6), (-0.4, 0.6))
    vehicle = VehicleParams(footprint_polygon_m=poly)
    p = vehicle.as_array()
    assert p[fp.P_FOOT_N] == 5
    hull = fp.body_hull(p)
    rng = np.random.default_rng(5)
    res = 0.25
    _, _, valid = _flat((80, 80), res)
    for _ in range(300):
        x, y = rng.uniform(8.0, 12.0, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        i = int((y + rng.uniform(-2.2, 2.2)) / res)
        j = int((x + rng.uniform(-2.2, 2.2)) / res)
        obst = np.zeros((80, 80), bool)
        obst[i, j] = True
        expected = _world_polygon(vehicle, x, y, yaw).intersects(
            box(j * res, i * res, (j + 1) * res, (i + 1) * res))
        st = fp.body_status(obst, valid, res, hull, x, y, math.cos(yaw), math.sin(yaw))
        assert (st == OBSTACLE) == expected


def test_sweep_hull_covers_the_body_along_the_substep():
    """Every body position along a substep, drawn densely outside the kernel, lies inside the
    hull the kernel checks, and the hull adds only the sagitta's millimetres."""
    vehicle = VehicleParams()
    p = vehicle.as_array()
    for steer in (-vehicle.max_steering_rad, -0.2, 0.0, 0.35, vehicle.max_steering_rad):
        kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m, steer)
        for sigma in (0.25, -0.25, 0.1):
            hull = fp.sweep_hull(p, kappa, sigma)
            hull_poly = Polygon(hull[1:int(hull[0, 0]) + 1])
            assert hull_poly.is_valid and hull_poly.exterior.is_ccw
            swept = shapely.union_all([
                _world_polygon(vehicle, *advance_arc(0.0, 0.0, 0.0, t * sigma, kappa))
                for t in np.linspace(0.0, 1.0, 201)])
            assert hull_poly.buffer(1e-9).contains(swept)
            assert hull_poly.hausdorff_distance(shapely.convex_hull(swept)) < 0.01


# --- the body on the map ------------------------------------------------------------------
def test_off_map_and_invalid_cells_under_the_body_are_collisions():
    vehicle = VehicleParams()
    p = vehicle.as_array()
    res = 0.5
    _, obst, valid = _flat((40, 40), res)
    # The reference point is on the map, the front bumper 1.1 m ahead is not.
    assert fp.pose_status(obst, valid, res, p, 19.5, 10.0, 0.0) == OFF_MAP
    assert fp.pose_status(obst, valid, res, p, 18.5, 10.0, 0.0) == OK
    valid[21, 38] = False  # under the front left corner (x 19.6, y 10.7)
    assert fp.pose_status(obst, valid, res, p, 18.5, 10.0, 0.0) == INVALID_CELL
    assert fp.pose_status(obst, valid, res, p, 18.0, 10.0, 0.5 * math.pi) == OK
    assert fp.pose_status(obst, valid, res, p, 18.5, 10.0, 0.5 * math.pi) == INVALID_CELL
    # Without a footprint only the reference point counts.
    paper = VehicleParams.paper().as_array()
    assert fp.pose_status(obst, valid, res, paper, 19.5, 10.0, 0.0) == OK


def _corridor(width_m: float, res: float = 0.1, length_m: float = 40.0) -> TerrainMap:
    """A straight corridor along x from 8 to 22 m, ``width_m`` wide (a multiple of ``res``)
    about y = 5.3 + width_m / 2, walls of obstacle cells filling the map on both sides."""
    rows = int(round(12.0 / res))
    cols = int(round(length_m / res))
    obstacle = np.zeros((rows, cols), bool)
    lo = int(round(5.3 / res))  # the corridor spans y in [5.3, 5.3 + width_m]
    hi = int(round((5.3 + width_m) / res))
    x_in = int(round(8.0 / res))
    x_out = int(round(22.0 / res))
    obstacle[:lo, x_in:x_out] = True
    obstacle[hi:, x_in:x_out] = True
    return TerrainMap(np.zeros((rows, cols)), obstacle, np.ones((rows, cols), bool), res,
                      name=f"corridor-{width_m}")


def test_corridor_10_cm_wider_than_the_body_is_passable_and_narrower_is_not():
    corridor = _corridor(1.5)
    elev, obst, valid, res = corridor.grids()
    fits = VehicleParams(body_width_m=1.4)
    too_wide = VehicleParams(body_width_m=1.6)  # 20 cm wider than the one that fits
    # A circle of the body's area (a 12-gon, radius 1.0 m) around the centre of gravity.
    area = fits.body_length_m * fits.body_width_m
    r12 = math.sqrt(area / (6 * math.sin(2 * math.pi / 12)))
    circle = VehicleParams(footprint_polygon_m=tuple(
        (fits.rear_to_cg_m + r12 * math.cos(a), r12 * math.sin(a))
        for a in np.arange(12) * 2 * math.pi / 12))
    assert Polygon(circle.footprint_polygon_m).area == pytest.approx(area)
    results = {}
    for name, vehicle in (("fits", fits), ("too_wide", too_wide), ("circle", circle)):
        p = vehicle.as_array()
        # Straight through at full torque from 2 m/s at x = 4 m, beyond the corridor's end
        # at 22 m (the body's rear then at x - 1.1 m).
        st, x, _, _, _ = propagate(elev, obst, valid, res, p, 4.0, 6.05, 0.0, 2.0,
                                            0.0, 1.0, 6.0)
        results[name] = (st, x)
    assert results["fits"][0] == OK and results["fits"][1] > 23.2
    for name in ("too_wide", "circle"):
        st, x = results[name]
        assert st == OBSTACLE, name
        assert x < 8.0 + 1.2  # stopped at the entrance (front of the body at 8 m)
    # The same verdicts from the search's primitives.
    for vehicle, ok in ((fits, True), (too_wide, False)):
        st, *_ = simulate_arc(elev, obst, valid, res, vehicle.as_array(), 5.0, 6.05,
                                       0.0, 2.0, 1, 0.0, 20.0, 0.25, MODE_INTEGRATED)
        assert (st == OK) == ok


def test_search_threads_the_corridor_with_the_body_that_fits():
    corridor = _corridor(1.5, res=0.1, length_m=30.0)
    config = SearchConfig(heuristic="eq16", dynamics="integrated", allow_reverse=False)
    found = HybridAStarSearch(corridor, VehicleParams(), (4.0, 6.05, 0.0), (30.0, 6.05),
                              config=config).run()
    assert found.status == "exact"
    wide = HybridAStarSearch(corridor, VehicleParams(body_width_m=1.6), (4.0, 6.05, 0.0),
                             (30.0, 6.05), config=config).run()
    assert wide.status == "exhausted"


def test_a_single_cell_between_two_substeps_is_caught():
    """A fine map with one obstacle cell that the front corner sweeps over in the middle of
    a substep of a fast turn: the body at every substep's pose misses it, the kernel's sweep
    does not."""
    vehicle = VehicleParams(side_force_limit=False)
    p = vehicle.as_array()
    res = 0.02
    n = 1000
    elev, obst, valid = _flat((n, n), res)
    steer = vehicle.max_steering_rad
    kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m, steer)
    x0, y0, yaw0 = 8.0, 8.0, 0.3
    sub = [advance_arc(x0, y0, yaw0, k * 0.25, kappa) for k in range(9)]
    at_checks = shapely.union_all([_world_polygon(vehicle, *q) for q in sub])
    swept = shapely.union_all([
        _world_polygon(vehicle, *advance_arc(x0, y0, yaw0, s, kappa))
        for s in np.linspace(0.0, 2.0, 801)])
    gap = swept.difference(at_checks.buffer(1.5 * res))
    assert gap.area > 0.0
    gx, gy = gap.representative_point().coords[0]
    obst[int(gy / res), int(gx / res)] = True
    # Sampled at the substeps the body never touches the cell ...
    for q in sub:
        assert fp.pose_status(obst, valid, res, p, *q) == OK
    # ... swept, it does, at 5 m/s as at walking pace.
    for speed in (5.0, 1.0):
        st, *_ = simulate_arc(elev, obst, valid, res, p, x0, y0, yaw0, speed, 1,
                                       steer, 2.0, 0.25, MODE_INTEGRATED)
        assert st == OBSTACLE
    st, *_ = propagate(elev, obst, valid, res, p, x0, y0, yaw0, 2.0, steer, 1.0, 2.0)
    assert st == OBSTACLE


# --- the clearance shortcut -----------------------------------------------------------------
def test_the_clearance_shortcut_never_changes_a_verdict():
    rng = np.random.default_rng(3)
    vehicle = VehicleParams()
    p = vehicle.as_array()
    # Fine enough that the inscribed-circle shortcut can fire (res + res/sqrt(2) < 0.7 m).
    res = 0.25
    n = 120
    obst = rng.random((n, n)) < 0.004
    valid = np.ones((n, n), bool)
    valid[:, :4] = False
    clearance = clearance_m(obst, valid, res)
    fired_free = fired_blocked = 0
    kappas = [0.0, 0.3, -0.42]
    for _ in range(3000):
        x, y = rng.uniform(0.5, n * res - 0.5, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        hull = fp.sweep_hull(p, kappas[rng.integers(3)], 0.25 * rng.choice([-1, 1]))
        c, s = math.cos(yaw), math.sin(yaw)
        full = fp.body_status(obst, valid, res, hull, x, y, c, s)
        short = fp.sweep_status(obst, valid, clearance, res, p, hull, x, y, c, s)
        assert (full == OK) == (short == OK), (x, y, yaw)
        cl = clearance[int(y / res), int(x / res)]
        fired_free += cl > hull[0, 1] + math.sqrt(2) * res
        fired_blocked += cl + res / math.sqrt(2) < p[fp.P_FOOT_R_IN]
    assert fired_free > 100 and fired_blocked > 100


def test_search_results_are_the_same_with_and_without_the_shortcut():
    rng = np.random.default_rng(11)
    n = 90
    obstacle = rng.random((n, n)) < 0.04
    obstacle[5:10, 5:10] = False
    obstacle[78:85, 78:85] = False
    terrain = TerrainMap(np.zeros((n, n)), obstacle, np.ones((n, n), bool), 1.0, name="trees")
    outcomes = []
    for shortcut in (True, False):
        config = SearchConfig(heuristic="eq16", weight=1.5, clearance_shortcut=shortcut)
        search = HybridAStarSearch(terrain, VehicleParams(), (7.5, 7.5, 0.78), (81.5, 81.5),
                                   config=config)
        outcomes.append((search.run(), search.counters.copy()))
    (a, ka), (b, kb) = outcomes
    assert a.status == b.status == "exact"
    assert np.array_equal(ka, kb)
    assert a.cost_s == b.cost_s


# --- parameters -------------------------------------------------------------------------
@pytest.mark.parametrize("polygon, message", [
    (((0.0, 0.0), (1.0, 0.0)), "3 to 12 vertices"),
    (((-0.5, -0.5), (2.0, -0.5), (0.75, 0.0), (2.0, 0.5), (-0.5, 0.5)), "convex"),
    (((1.0, -0.5), (2.0, -0.5), (2.0, 0.5), (1.0, 0.5)), "centre of gravity"),
    (((0.0, 0.0), (1.0, 0.0), (2.0, 0.0)), "no area"),
    ("square", "list of [x, y] pairs"),
    (((0.0, math.nan), (1.0, 0.0), (1.0, 1.0)), "non-finite"),
])
def test_bad_polygons_are_refused_with_the_key_named(polygon, message):
    with pytest.raises(VehicleParamsError, match="footprint_polygon_m") as err:
        VehicleParams(footprint_polygon_m=polygon)
    assert message in str(err.value)


def test_footprint_keys_are_validated_and_switchable():
    with pytest.raises(VehicleParamsError, match="body_width_m"):
        VehicleParams(body_width_m=0.0)
    with pytest.raises(VehicleParamsError, match="footprint_check"):
        VehicleParams(footprint_check="yes")
    assert VehicleParams().profile == "envelope"
    assert VehicleParams(footprint_check=False).profile == "custom"
    assert VehicleParams.paper().as_array()[fp.P_FOOT_N] == 0
    assert VehicleParams().replace(profile="paper").footprint_check is False
    # Clockwise input is accepted and stored counter-clockwise.
    cw = VehicleParams(footprint_polygon_m=((-0.3, 0.6), (1.8, 0.6), (1.8, -0.6), (-0.3, -0.6)))
    poly = fp.body_polygon_m(cw)
    assert Polygon(poly).exterior.is_ccw
    assert fp.inscribed_radius_m(poly) == pytest.approx(0.6)


# --- outputs: the clearance and the figure ------------------------------------------------
def _wall_map(res: float = 0.5) -> TerrainMap:
    """60 m x 30 m, flat, obstacle cells for y >= 15 m."""
    rows, cols = int(30 / res), int(60 / res)
    obstacle = np.zeros((rows, cols), bool)
    obstacle[int(15 / res):, :] = True
    return TerrainMap(np.zeros((rows, cols)), obstacle, np.ones((rows, cols), bool), res,
                      name="wall")


def test_body_clearance_is_the_analytic_distance_to_a_wall():
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.run.resimulate import resimulate

    terrain = _wall_map()
    vehicle = VehicleParams()
    problem = TerrainProblem(terrain, vehicle, (5.0, 12.0, 0.0), (50.0, 12.0))
    res = resimulate(problem, np.array([[0.0, 1.0]]), np.array([4.0]), replay_step_s=math.inf)
    assert res.ok
    # Straight east at y = 12 m: the body's left side at 12.7 m, the wall at 15 m.
    assert np.allclose(res.body_clearance_m, 15.0 - 12.7, atol=1e-9)
    # Turned 30 deg: the front left corner is the highest point.
    yaw = math.radians(30.0)
    top = 1.1 * math.sin(yaw) + 0.7 * math.cos(yaw)
    from ompl_terrain.vehicle.clearance import body_clearance_m

    _, obst, valid, r = terrain.grids()
    got = body_clearance_m(obst, valid, r, vehicle, np.array([20.0]), np.array([12.0]),
                           np.array([yaw]))
    assert got[0] == pytest.approx(15.0 - 12.0 - top, abs=1e-9)
    # Overlapping: 0; nothing within reach: inf.
    assert body_clearance_m(obst, valid, r, vehicle, np.array([20.0]), np.array([14.5]),
                            np.array([0.0]))[0] == 0.0
    assert body_clearance_m(obst, valid, r, vehicle, np.array([20.0]), np.array([12.0]),
                            np.array([0.0]), reach_m=1.0)[0] == math.inf


def _brute_force_clearance(terrain, vehicle, x, y, yaw) -> float:
    """Least distance between the body and every blocked cell square, in plain numpy: the
    smallest vertex-to-edge distance either way (two disjoint convex polygons)."""

    corners = footprint_check.body_outline(vehicle, x, y, yaw)
    res = terrain.resolution_m
    ii, jj = np.nonzero(terrain.obstacle | ~terrain.valid)
    sq = np.stack([np.column_stack([jj, ii]), np.column_stack([jj + 1, ii]),
                   np.column_stack([jj + 1, ii + 1]), np.column_stack([jj, ii + 1])],
                  axis=1) * res  # (k, 4, 2)

    def point_to_edges(pts, a, b):  # pts (..., 2), edges a -> b (..., 2): distances
        ab = b - a
        t = np.clip(np.sum((pts - a) * ab, -1) / np.sum(ab * ab, -1), 0.0, 1.0)
        return np.linalg.norm(pts - (a + t[..., None] * ab), axis=-1)

    best = math.inf
    poly_a, poly_b = corners, np.roll(corners, -1, axis=0)
    for k in range(4):  # square corners against the body's edges
        p = sq[:, k][:, None, :]
        best = min(best, float(point_to_edges(p, poly_a[None], poly_b[None]).min()))
    sq_b = np.roll(sq, -1, axis=1)
    for c in corners:  # body corners against the squares' edges
        best = min(best, float(point_to_edges(c[None, None, :], sq, sq_b).min()))
    return best


def test_reported_clearance_matches_a_brute_force_distance():
    import ompl_terrain as ot
    from ompl_terrain.vehicle.clearance import body_clearance_m

    scenario = ot.load_scenario("smoke")
    result = scenario.plan("hybrid_astar", seed=1, time_limit_s=60.0)
    assert result.status == "exact"
    terrain = scenario.terrain()
    vehicle = scenario.case().vehicle
    _, obst, valid, res = terrain.grids()
    rows = np.linspace(0, len(result.x) - 1, 25).astype(int)
    got = body_clearance_m(obst, valid, res, vehicle, result.x[rows], result.y[rows],
                           result.yaw[rows])
    for k, value in zip(rows, got, strict=True):
        assert value == pytest.approx(
            _brute_force_clearance(terrain, vehicle, result.x[k], result.y[k], result.yaw[k]),
            abs=1e-9)
    # The path's minimum is over every 0.1 m, so at most the rows' own minimum.
    assert 0.0 < result.min_clearance_m <= got.min() + 1e-12
    assert result.to_dict()["min_clearance_m"] == result.min_clearance_m


def test_path_figure_draws_the_body_and_its_closest_approach():
    from matplotlib.collections import PolyCollection

    import ompl_terrain as ot
    from ompl_terrain.outputs.figures import path_figure

    scenario = ot.load_scenario("smoke")
    case = scenario.case()
    result = scenario.plan("hybrid_astar", seed=1, time_limit_s=60.0)
    fig = path_figure(scenario.terrain(), [result], start=case.start, goal=case.goal[:2],
                      vehicle=case.vehicle)
    polys = [c for c in fig.axes[0].collections if isinstance(c, PolyCollection)]
    labels = [c.get_label() for c in polys]
    assert "vehicle body" in labels
    assert any(lab.startswith("closest approach") for lab in labels)
    body = polys[labels.index("vehicle body")]
    assert len(body.get_paths()) >= 10


def test_scenario_vehicle_table_sets_the_footprint(tmp_path):
    from ompl_terrain.errors import ScenarioError
    from ompl_terrain.scenario.files import load_scenario

    text = """
name = "body"
[terrain]
synthetic = "smoke"
[vehicle]
body_width_m = 1.6
footprint_polygon_m = [[-0.4, -0.8], [1.9, -0.8], [2.2, 0.0], [1.9, 0.8], [-0.4, 0.8]]
[start]
x = 8.0
y = 30.0
[goal]
x = 52.0
y = 30.0
"""
    path = tmp_path / "body.toml"
    path.write_text(text)
    vehicle = load_scenario(path).case().vehicle
    assert len(vehicle.footprint_polygon_m) == 5 and vehicle.body_width_m == 1.6
    path.write_text(text.replace("[2.2, 0.0]", "[0.5, 0.0]"))
    with pytest.raises(ScenarioError, match="footprint_polygon_m.*convex"):
        load_scenario(path)


def test_every_motion_the_baselines_can_keep_is_body_clear():
    """RRT, KPIECE1 and EST keep a propagation step only when the validity checker accepts
    its end state: for random steps near obstacles, every accepted one has, by the
    independent rasterised check at 5 cm steps, no obstacle cell under the body."""
    from types import SimpleNamespace

    import ompl_terrain as ot
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.ompl_glue.space import set_state, state_values

    scenario = ot.load_scenario("smoke")
    terrain = scenario.terrain()
    vehicle = VehicleParams()
    case = scenario.case()
    problem = TerrainProblem(terrain, vehicle, case.start, case.goal[:2])
    space = problem.state_space
    start, result = space.allocState(), space.allocState()
    control = problem.control_space.allocControl()
    rng = np.random.default_rng(7)
    kept = refused = 0
    clearance = terrain.clearance_m()
    while kept < 40 or refused < 40:
        x, y = rng.uniform(5.0, 55.0, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        if not 1.0 < clearance[int(y), int(x)] < 4.0 or \
                fp.pose_status(*terrain.grids()[1:], problem.params, x, y, yaw) != OK:
            continue
        v = float(rng.uniform(-1.5, 4.0))
        steer, u = float(rng.uniform(-0.7, 0.7)), float(rng.choice([-1.0, 1.0]))
        set_state(start, x, y, yaw, v)
        control[0], control[1] = steer, u
        problem.propagator(start, control, 1.0, result)
        if not problem.validity_checker(result):
            refused += 1
            continue
        kept += 1
        path = SimpleNamespace(x=[x], y=[y], yaw=[yaw], v=[v], controls=np.array([[steer, u]]),
                               durations=np.array([1.0]))
        check = footprint_check.cells_under_body(terrain, vehicle, path)
        assert check["blocked_cells"] == 0 and check["off_map"] == 0, (x, y, yaw, v, steer, u)
        assert state_values(result)[0] == state_values(result)[0]  # not NaN
