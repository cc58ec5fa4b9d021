"""Hybrid-A* with the dynamic model (issue 5): oracles on small synthetic maps.

Every path is planned through ``plan(problem, "hybrid_astar", ...)``, so it is the
re-simulated path that is checked. Maps are kept small and, where a test is not about the
heuristic, the fast ``terrain`` guidance heuristic is used, so the whole file runs in well
under a minute on a loaded machine (after numba's cache is warm).
"""

from __future__ import annotations

import functools
import math

import footprint_check
import numpy as np
import pytest

from ompl_terrain.errors import ProblemError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners import heuristics
from ompl_terrain.run.plan import plan
from ompl_terrain.run.resimulate import resimulate
from ompl_terrain.run.result import PlanResult
from ompl_terrain.scenario.files import bundled_dir, load_scenario
from ompl_terrain.terrain import synthetic
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.params import VehicleParams

PRIMITIVE_M = 2.0
VEHICLE = VehicleParams()

# A small wall-with-gap field: start (16, 30), goal (64, 30), wall x in (38, 42), gap
# y in [41, 49] (the straight line is blocked).
WALL_KW = {"width_m": 80.0, "height_m": 60.0, "wall_x_m": 40.0, "gap_width_m": 8.0}


def _plan(problem: TerrainProblem, time_limit_s: float = 60.0, **params) -> PlanResult:
    return plan(problem, "hybrid_astar", time_limit_s=time_limit_s, seed=0,
                planner_params=params)


def _assert_exact(r: PlanResult) -> None:
    assert r.status == "exact", (r.status, r.reason)
    assert r.valid and r.controls is not None and r.controls.shape[0] > 0


# --- scenes (built once per session) -------------------------------------------------------
@functools.cache
def _wall() -> tuple[TerrainMap, dict]:
    return synthetic.wall_with_gap(**WALL_KW), synthetic.wall_with_gap_poses(**WALL_KW)


@functools.cache
def _hill() -> tuple[TerrainMap, dict]:
    return synthetic.switchback_hill(), synthetic.switchback_hill_poses()


def _problem(scene: str, vehicle: VehicleParams | None = None) -> TerrainProblem:
    if scene == "wall":
        terrain, ps = _wall()
        return TerrainProblem(terrain, vehicle, ps["start"], ps["goal"])
    if scene == "smoke":
        return TerrainProblem(synthetic.smoke(), vehicle, *_poses("smoke"))
    if scene == "quarry":
        sc = load_scenario(bundled_dir() / "quarry-floor-to-rim.toml")
        return sc.problem()
    if scene == "hill":
        terrain, ps = _hill()
        return TerrainProblem(terrain, vehicle, ps["start"], ps["goal"])
    raise ValueError(scene)


def _poses(name: str) -> tuple[tuple, tuple]:
    ps = synthetic.poses(name)
    return ps["start"], ps["goal"]


@functools.cache
def _solved(scene: str, heuristic: str = "terrain", dynamics: str = "paper") -> PlanResult:
    """One plan per (scene, heuristic, dynamics), shared by the tests that only read it."""
    return _plan(_problem(scene), heuristic=heuristic, dynamics=dynamics)


@functools.cache
def _solved_hill(torque_factor: float) -> PlanResult:
    vehicle = VEHICLE.replace(drive_torque_nm=torque_factor * VEHICLE.drive_torque_nm)
    return _plan(_problem("hill", vehicle), heuristic="terrain")


def _travel_heading(r: PlanResult) -> np.ndarray:
    """Direction of travel along the dense path (the yaw, flipped where reversing)."""
    return np.where(r.v >= 0.0, r.yaw, r.yaw + math.pi)


def _flat_time_from_rest_s(distance_m: float, vehicle: VehicleParams) -> float:
    """Analytic time to drive ``distance_m`` on flat ground at full torque from rest.

    m dv/dt = A - b v², A = 4 M_m / r - m g ξ / r  =>  x(t) = (m/b) ln cosh(k t),
    k = sqrt(A b) / m, so t = arccosh(exp(x b / m)) / k.
    """
    m, b = vehicle.mass_kg, vehicle.drag_kg_per_m
    a = vehicle.n_driven_wheels * vehicle.drive_torque_nm / vehicle.wheel_radius_m \
        - m * vehicle.gravity_m_s2 * vehicle.rolling_resistance_m / vehicle.wheel_radius_m
    k = math.sqrt(a * b) / m
    return math.acosh(math.exp(distance_m * b / m)) / k


# --- flat ground: straight, analytic time --------------------------------------------------
@pytest.mark.parametrize("heuristic", ["eq16", "terrain"])
def test_flat_straight_ahead_is_straight_and_analytically_timed(heuristic):
    terrain = synthetic.flat(width_m=130.0, height_m=30.0)
    start, goal = (10.0, 15.0, 0.0), (110.0, 15.0)
    r = _plan(TerrainProblem(terrain, None, start, goal), heuristic=heuristic)
    _assert_exact(r)
    assert float(np.max(np.abs(r.y - start[1]))) < 0.5
    # The goal disc has a 2 m radius: the path stops ~98 m out; time it over its real length.
    length = r.path_length_2d_m
    assert 97.0 <= length <= 100.0 + 1e-6
    v_terminal = VEHICLE.terminal_speed_m_s(0.0)
    expected = _flat_time_from_rest_s(length, VEHICLE)
    assert r.resim_travel_time_s == pytest.approx(expected, abs=PRIMITIVE_M / v_terminal)
    # Full torque from rest, forward only, no steering: nothing to lose.
    assert np.all(r.controls[:, 0] == 0.0) and np.all(r.controls[:, 1] == 1.0)


# --- wall with a gap ----------------------------------------------------------------------
# Collisions are checked at the ends of 0.25 m substeps and, when a substep crosses diagonally
# between cells, in the cell it cuts through (dynamics.segment_status): a motion cannot clip an
# obstacle cell's corner between two checks.


@pytest.mark.parametrize("heuristic", [
    "eq16", "obstacle",
    # This path once cut the corner (42, 41) of the wall by 3 cm, at (41.90, 40.97).
    "terrain",
])
def test_wall_with_gap_goes_through_the_gap_without_touching_an_obstacle(heuristic):
    terrain, ps = _wall()
    r = _solved("wall", heuristic)
    _assert_exact(r)
    # Dense re-simulated points are a propagation step apart (< 0.5 m; the wall is 4 m thick).
    assert float(np.max(np.hypot(np.diff(r.x), np.diff(r.y)))) < 0.55
    assert all(terrain.is_free(x, y) for x, y in zip(r.x, r.y, strict=True))
    gx, gy = ps["gap_xy"]
    crossing = np.flatnonzero(np.diff(np.sign(r.x - gx)) != 0)
    assert crossing.size >= 1
    for i in crossing:
        assert abs(r.y[i] - gy) <= 0.5 * ps["gap_width_m"]
    assert float(np.max(r.y)) > gy - 0.5 * ps["gap_width_m"]  # it went up to the gap


def test_resimulation_flags_a_motion_that_clips_an_obstacle_corner():
    """Deterministic: a straight full-torque drive whose line crosses the corner of the one
    obstacle cell [10, 11) x [10, 11) for 0.14 m, between two substep ends, replayed as
    Hybrid-A* paths are (one propagation per control)."""
    obst = np.zeros((20, 20), dtype=bool)
    obst[10, 10] = True
    terrain = TerrainMap(np.zeros(obst.shape), obst, np.ones(obst.shape, bool), 1.0,
                         name="one-cell")
    c = math.cos(0.25 * math.pi)
    start = np.array([10.9 - 2.05 * c, 10.0 - 2.05 * c])  # enters the cell 2.05 m out
    # The reference point's own corner check (the body would meet the cell sooner).
    problem = TerrainProblem(terrain, VehicleParams(footprint_check=False),
                             (*start, 0.25 * math.pi), (18.0, 18.0))
    res = resimulate(problem, np.array([[0.0, 1.0]]), np.array([3.0]), replay_step_s=math.inf)
    end = res.boundary_states[-1, :2]
    line = start + np.linspace(0.0, 1.0, 20001)[:, None] * (end - start)
    if all(terrain.is_free(x, y) for x, y in line):  # (not an AssertionError: not the bug)
        raise RuntimeError("set-up broken: the motion no longer crosses the obstacle cell")
    assert not res.ok


# --- the hill: detour with the paper's torque, direct with 2.2x (paper Fig. 9) -------------
def _uphill_stats(r: PlanResult, limit_rad: float) -> tuple[float, float, float]:
    """(fraction of path length, longest stretch (m)) on directional uphill slopes above
    ``limit_rad``, and the steepest directional uphill slope met (rad)."""
    terrain, _ = _hill()
    heading = _travel_heading(r)
    slope = np.array([terrain.slope_along_rad(x, y, h)
                      for x, y, h in zip(r.x, r.y, heading, strict=True)])
    ds = np.hypot(np.diff(r.x), np.diff(r.y))
    steep = slope[1:] > limit_rad
    longest = run = 0.0
    for d, s in zip(ds, steep, strict=True):
        run = run + d if s else 0.0
        longest = max(longest, run)
    return float(ds[steep].sum() / ds.sum()), longest, float(slope.max())


def test_hill_default_torque_avoids_the_direct_climb():
    _, ps = _hill()
    r = _solved_hill(1.0)
    _assert_exact(r)
    straight = math.dist(ps["start"][:2], ps["goal"])
    limit = VEHICLE.max_climbable_slope_rad()  # 9.58 deg at steady state
    frac, longest, _ = _uphill_stats(r, limit)
    # Momentum may carry it over short steep bits (hairpins, road edges), never up the face.
    assert frac < 0.05, frac
    assert longest < 10.0, longest
    assert r.path_length_2d_m > 1.5 * straight


def test_hill_torque_x2_2_goes_almost_directly():
    _, ps = _hill()
    r = _solved_hill(2.2)  # 143 N m per wheel
    _assert_exact(r)
    straight = math.dist(ps["start"][:2], ps["goal"])
    assert r.path_length_2d_m <= 1.1 * straight
    # ... and it does climb the face, far steeper than the default vehicle could.
    _, longest, steepest = _uphill_stats(r, VEHICLE.max_climbable_slope_rad())
    assert steepest > VEHICLE.max_climbable_slope_rad() + math.radians(3.0)
    assert longest > 30.0


# --- admissibility of the obstacle-aware heuristic -----------------------------------------
@pytest.mark.parametrize("scene", ["wall", "smoke"])
def test_obstacle_heuristic_keeps_the_optimum_with_fewer_expansions(scene):
    """An admissible heuristic may not cost travel time: the obstacle-aware path is at most
    2 % slower than the plain eq16 path, with no more expansions. (It may be faster: Hybrid-A*
    keeps the first node to reach a cell/heading key, so the plain search's path is optimal
    only up to that merging, and another expansion order can keep a better representative;
    on the wall map the obstacle search can find a path one primitive shorter, 3 % faster.)"""
    plain = _solved(scene, "eq16")
    aware = _solved(scene, "obstacle")
    _assert_exact(plain)
    _assert_exact(aware)
    assert aware.resim_travel_time_s <= 1.02 * plain.resim_travel_time_s
    assert aware.expanded_nodes <= plain.expanded_nodes


def _boxes_map() -> tuple[TerrainMap, list[tuple[float, float, float, float]]]:
    """A 40 x 30 m flat map with two box obstacles (cell aligned)."""
    # (x0, y0, x1, y1), clear of the map edges (the visibility graph below ignores them)
    boxes = [(14.0, 4.0, 18.0, 22.0), (26.0, 9.0, 30.0, 26.0)]
    obst = np.zeros((30, 40), dtype=bool)
    for x0, y0, x1, y1 in boxes:
        obst[int(y0):int(y1), int(x0):int(x1)] = True
    return TerrainMap(np.zeros(obst.shape), obst, np.ones(obst.shape, bool), 1.0,
                      name="two-boxes"), boxes


def _visible(a: np.ndarray, b: np.ndarray, boxes, eps: float = 1e-6) -> bool:
    """Whether segment a-b stays out of every box's open interior (grazing is fine)."""
    t = np.linspace(0.0, 1.0, 400)[:, None]
    pts = a + t * (b - a)
    for x0, y0, x1, y1 in boxes:
        inside = (pts[:, 0] > x0 + eps) & (pts[:, 0] < x1 - eps) \
            & (pts[:, 1] > y0 + eps) & (pts[:, 1] < y1 - eps)
        if inside.any():
            return False
    return True


def _shortest_free_path_m(boxes, goal: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Exact shortest obstacle-avoiding (point robot) path length from each point to
    ``goal``: Dijkstra over the visibility graph of the box corners."""
    corners = [np.array(c) for x0, y0, x1, y1 in boxes
               for c in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))]
    nodes = [*corners, goal]
    n = len(nodes)
    dist = np.full(n, np.inf)
    dist[-1] = 0.0
    done = np.zeros(n, bool)
    for _ in range(n):
        u = int(np.argmin(np.where(done, np.inf, dist)))
        done[u] = True
        for w in range(n):
            if not done[w] and _visible(nodes[u], nodes[w], boxes):
                dist[w] = min(dist[w], dist[u] + float(np.linalg.norm(nodes[u] - nodes[w])))
    out = np.empty(len(points))
    for k, p in enumerate(points):
        out[k] = min(float(np.linalg.norm(p - nodes[i])) + dist[i]
                     for i in range(n) if np.isfinite(dist[i]) and _visible(p, nodes[i], boxes))
    return out


# The grids that claim admissibility ("admissible" is the terrain-aware one, where present).
ADMISSIBLE_GRIDS = [k for k in ("obstacle", "admissible") if k in heuristics.HEURISTICS]


@pytest.mark.parametrize("kind", ADMISSIBLE_GRIDS)
def test_admissible_grids_never_exceed_the_geometric_lower_bound_of_any_cell(kind):
    """h_grid(cell) <= (shortest free path from the cell to the goal region) / v_max, the
    lower bound of the travel time of any path (speed <= v_max), for every free cell."""
    terrain, boxes = _boxes_map()
    goal, tol = (36.0, 15.0), 2.0
    grid = heuristics.build_heuristic_grid(kind, terrain, VEHICLE, goal, tol)
    rows, cols = np.nonzero(~terrain.obstacle)
    centres = np.column_stack([cols + 0.5, rows + 0.5])
    shortest = _shortest_free_path_m(boxes, np.array(goal), centres)
    # Any point of the cell is within half a diagonal of its centre (1-Lipschitz distance).
    lower = np.maximum(shortest - tol - math.sqrt(0.5), 0.0) / VEHICLE.max_speed_m_s
    h = grid[rows, cols]
    assert np.all(np.isfinite(h))
    assert np.all(h <= lower + 1e-9), float(np.max(h - lower))
    # ... and it is informative: behind the boxes it is well above eq. 16.
    eq16 = np.maximum(np.hypot(centres[:, 0] - goal[0], centres[:, 1] - goal[1]) - tol,
                      0.0) / VEHICLE.max_speed_m_s
    assert float(np.max(h - eq16)) > 1.0


@pytest.mark.parametrize("start", [(4.0, 15.0, 0.0), (6.0, 27.0, -0.5 * math.pi),
                                   (21.0, 3.0, 0.5 * math.pi), (22.0, 26.0, math.pi)])
def test_obstacle_grid_below_the_plain_optimum_from_several_starts(start):
    """The grid at every node of the plain (eq16, weight 1) optimum stays below the time the
    optimum still needs from there (and so at the start, below the optimal cost)."""
    terrain, _ = _boxes_map()
    goal, tol = (36.0, 15.0), 2.0
    grid = heuristics.obstacle_heuristic(terrain, VEHICLE, goal, tol)
    r = _plan(TerrainProblem(terrain, None, start, goal), heuristic="eq16", weight=1.0)
    _assert_exact(r)
    remaining_s = r.resim_travel_time_s - np.concatenate([[0.0], np.cumsum(r.durations)])
    for (x, y, _, _), t_left in zip(r.states, remaining_s, strict=True):
        i, j = terrain.cell_of_local(x, y)
        assert grid[i, j] <= t_left + 1e-9
    i, j = terrain.cell_of_local(start[0], start[1])
    assert grid[i, j] <= r.resim_travel_time_s
    # Every dense point: the grid is below the remaining path length at v_max as well.
    ds = np.hypot(np.diff(r.x), np.diff(r.y))
    left_m = np.concatenate([np.cumsum(ds[::-1])[::-1], [0.0]])
    cells = [terrain.cell_of_local(x, y) for x, y in zip(r.x, r.y, strict=True)]
    h = np.array([grid[i, j] for i, j in cells])
    assert np.all(h <= left_m / VEHICLE.max_speed_m_s + 1e-9)


@pytest.mark.parametrize("kind", ADMISSIBLE_GRIDS)
@pytest.mark.parametrize(("scene", "torque_factor"), [("hill", 1.0), ("hill", 2.2),
                                                      ("quarry", 1.0)])
def test_admissible_grids_below_the_time_left_along_real_paths_on_slopes(kind, scene,
                                                                         torque_factor):
    """On slopes and walls: wherever a found path passes, the time it still needs to reach
    the goal bounds the optimum from there, so it bounds an admissible grid from above."""
    if scene == "hill":
        vehicle = VEHICLE.replace(drive_torque_nm=torque_factor * VEHICLE.drive_torque_nm)
        problem = _problem("hill", vehicle)
        r = _solved_hill(torque_factor)
    else:
        problem = _problem(scene)
        vehicle = problem.vehicle
        r = _solved(scene, "terrain", "paper")
    _assert_exact(r)
    grid = heuristics.build_heuristic_grid(kind, problem.terrain, vehicle, problem.goal[:2],
                                           problem.goal_tolerance_m)
    t_left = r.t[-1] - r.t
    cells = [problem.terrain.cell_of_local(x, y) for x, y in zip(r.x, r.y, strict=True)]
    h = np.array([grid[i, j] for i, j in cells])
    assert np.all(h <= t_left + 1e-9), float(np.max(h - t_left))
    assert h[0] > 0.5 * math.dist(problem.start[:2], problem.goal[:2]) / vehicle.max_speed_m_s


# --- no path, time limit ------------------------------------------------------------------
@pytest.mark.parametrize("heuristic", ["eq16", "obstacle"])
def test_enclosed_start_exhausts_the_search_space(heuristic):
    n = 40
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    ring = np.abs(np.hypot(xx - 20.0, yy - 20.0) - 8.0) <= 1.0
    terrain = TerrainMap(np.zeros((n, n)), ring, np.ones((n, n), bool), 1.0, name="ring")
    r = _plan(TerrainProblem(terrain, None, (20.0, 20.0, 0.0), (35.0, 35.0)),
              time_limit_s=60.0, heuristic=heuristic)
    assert r.status == "none"
    assert "exhausted" in r.reason, r.reason
    assert r.stats["search_outcome"] == "exhausted"
    assert r.compute_time_s < 20.0  # generous: ~0.2 s on an idle core


def test_time_limit_is_honoured_on_a_large_map():
    # 1000 x 1000 m flat field, goal 960 m away, unweighted eq16: far more than 0.2 s of
    # search (the weighted first search's straight line there takes less).
    terrain = synthetic.flat(width_m=1000.0, height_m=1000.0)
    problem = TerrainProblem(terrain, None, (20.0, 500.0, 0.0), (980.0, 500.0))
    r = _plan(problem, time_limit_s=0.2, heuristic="eq16", weight=1.0)
    assert r.status == "none"
    assert "time limit" in r.reason, r.reason
    # (How far the search got in 0.2 s depends on the CPU the machine gives: a loaded one
    # spends it all before the first expansion, so the node count is not checked.)
    # The limit is checked every ~5 ms of search; 0.3 s is the spec, + 0.25 s of slack
    # because this machine is shared and loaded.
    assert r.compute_time_s < 0.3 + 0.25, r.compute_time_s


@pytest.mark.parametrize("heuristic", ["momentum", "admissible"])
def test_time_limit_is_honoured_while_the_heuristic_grid_is_built(heuristic):
    # 2000 x 1000 m: the momentum grid alone takes over a second here, the admissible grid
    # a few tenths; the limit counts from the start of solve and covers both.
    terrain = synthetic.flat(width_m=2000.0, height_m=1000.0)
    problem = TerrainProblem(terrain, None, (20.0, 500.0, 0.0), (1980.0, 500.0))
    # Unweighted: the weighted first search's straight run across the field can end within
    # 0.2 s on a fast machine once the admissible grid is built.
    r = _plan(problem, time_limit_s=0.2, heuristic=heuristic, weight=1.0)
    assert r.status == "none"
    assert "time limit" in r.reason, r.reason
    assert r.compute_time_s < 0.3 + 0.25, r.compute_time_s
    if heuristic == "momentum":
        assert "while building the heuristic grid" in r.reason, r.reason


# --- re-simulation, goal region, primitives -----------------------------------------------
RESIM_CASES = [(s, d) for s in ("smoke", "quarry") for d in ("paper", "integrated")]


@pytest.mark.parametrize(("scene", "dynamics"), RESIM_CASES)
def test_paths_replay_exactly(scene, dynamics):
    r = _solved(scene, "terrain", dynamics)
    _assert_exact(r)
    # The requested model, or (paper) its fallback to the integrated one when the paper
    # model's path did not replay: the weighted first search's route on the quarry does not.
    assert r.stats["dynamics"] == dynamics or (
        dynamics == "paper" and r.stats.get("fallback") == "integrated"), r.stats["dynamics"]
    assert r.max_deviation_m < 1e-6
    assert r.resim_travel_time_s == pytest.approx(r.travel_time_s, abs=1e-6)
    problem = _problem(scene)
    assert all(problem.terrain.is_free(x, y) for x, y in zip(r.x, r.y, strict=True))


@pytest.mark.parametrize(("scene", "dynamics"), RESIM_CASES)
def test_path_ends_in_the_goal_region(scene, dynamics):
    r = _solved(scene, "terrain", dynamics)
    problem = _problem(scene)
    gx, gy, _ = problem.goal
    assert math.hypot(r.x[-1] - gx, r.y[-1] - gy) <= problem.goal_tolerance_m + 1e-6
    assert r.goal_distance_m <= problem.goal_tolerance_m + 1e-6
    # ... and not before: A* stops at the first node in the region.
    xs, ys = r.states[:-1, 0], r.states[:-1, 1]
    assert np.all(np.hypot(xs - gx, ys - gy) > problem.goal_tolerance_m)


def _check_primitives(r: PlanResult) -> int:
    """Every drive control covers exactly one 2 m horizontal arc; every other control is a
    stop (brakes to rest) or brakes to the side-force speed cap of the arc that follows.
    Returns the number of stops."""
    stops = 0
    controls = list(zip(r.controls, r.states[:-1], r.states[1:], strict=True))
    for k, ((delta, u), s0, s1) in enumerate(controls):
        if u * s0[3] < 0.0:
            # (re-timed by bisection to 1e-9 s: "rest" is a speed of ~1e-9 m/s)
            if abs(s1[3]) < 1e-6:  # a stop before a change of direction: brakes to rest
                stops += 1
                continue
            # Braking to the next arc's cap: sqrt(a_lat,max * r_N) at its steering.
            next_delta = float(controls[k + 1][0][0])
            cap = VEHICLE.arc_speed_cap_m_s(next_delta, reverse=s0[3] < 0)
            assert abs(s1[3]) == pytest.approx(cap, abs=1e-6) and abs(s0[3]) > cap
            continue
        assert u == math.copysign(1.0, s1[3])
        kappa = curvature_per_m(VEHICLE.wheelbase_m, VEHICLE.rear_to_cg_m, float(delta))
        chord = math.hypot(s1[0] - s0[0], s1[1] - s0[1])
        if kappa == 0.0:
            arc = chord
            assert math.remainder(s1[2] - s0[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        else:
            turn = math.remainder(s1[2] - s0[2], 2 * math.pi)
            arc = abs(turn / kappa)
            assert chord == pytest.approx(2.0 * abs(math.sin(0.5 * turn) / kappa), abs=1e-6)
        assert arc == pytest.approx(PRIMITIVE_M, abs=1e-6)
    return stops


@pytest.mark.parametrize(("scene", "dynamics"), RESIM_CASES)
def test_path_states_are_2m_primitives(scene, dynamics):
    _check_primitives(_solved(scene, "terrain", dynamics))


@pytest.mark.parametrize("width_m, vehicle", [
    (4, VehicleParams(footprint_check=False)),  # the reference point turns on a 3.9 m circle
    (5, VehicleParams()),  # the 2.2 m x 1.4 m body needs a metre more (none in 4 m: a test)
], ids=["point-4m", "body-5m"])
def test_three_point_turn_in_a_corridor_stops_and_reverses(width_m, vehicle):
    # A corridor, goal behind, facing back.
    obst = np.ones((14, 40), dtype=bool)
    obst[2:2 + width_m, :] = False
    terrain = TerrainMap(np.zeros(obst.shape), obst, np.ones(obst.shape, bool), 1.0,
                         name="corridor")
    yc = 2.0 + 0.5 * width_m
    problem = TerrainProblem(terrain, vehicle, (20.0, yc, 0.0), (14.0, yc, math.pi),
                             goal_heading_tolerance_rad=0.35)
    r = _plan(problem, heuristic="terrain")
    _assert_exact(r)
    assert r.max_deviation_m < 1e-6
    assert _check_primitives(r) >= 1
    assert np.any(r.v < 0.0) and np.any(r.v > 0.0)
    assert abs(math.remainder(r.yaw[-1] - math.pi, 2 * math.pi)) <= 0.35 + 1e-6
    assert all(terrain.is_free(x, y) for x, y in zip(r.x, r.y, strict=True))
    if vehicle.footprint_check:
        assert footprint_check.cells_under_body(terrain, vehicle, r)["blocked_cells"] == 0


def test_no_three_point_turn_for_the_body_in_4_m():
    obst = np.ones((14, 40), dtype=bool)
    obst[4:8, :] = False
    terrain = TerrainMap(np.zeros(obst.shape), obst, np.ones(obst.shape, bool), 1.0,
                         name="corridor")
    problem = TerrainProblem(terrain, None, (20.0, 6.0, 0.0), (14.0, 6.0, math.pi),
                             goal_heading_tolerance_rad=0.35)
    assert _plan(problem, heuristic="terrain").status == "none"


# --- parameters ---------------------------------------------------------------------------
def test_unknown_parameter_lists_the_allowed_ones():
    with pytest.raises(ProblemError) as err:
        _plan(_problem("smoke"), heuristic="terrain", no_such_param=1)
    msg = str(err.value)
    assert "no_such_param" in msg and "allowed" in msg
    for name in ("weight", "heading_bins", "velocity_bin_m_s", "dynamics", "heuristic"):
        assert name in msg


@pytest.mark.parametrize(("name", "value"), [
    ("weight", 0.5), ("heading_bins", 3), ("heading_bins", 72.5), ("dynamics", "foo"),
    ("heuristic", "foo"), ("n_steering", 0), ("primitive_length_m", 0.0),
    ("velocity_bin_m_s", -0.5),
    # wrong types are named too, not a TypeError from a comparison
    ("weight", "2"), ("weight", float("nan")), ("allow_reverse", 1), ("heuristic", 3),
    ("anytime_weights", ["fast"]), ("heading_bins", True),
])
def test_bad_parameter_values_raise(name, value):
    with pytest.raises(ProblemError, match=name):
        _plan(_problem("smoke"), **{name: value})


def test_weighted_astar_stays_within_its_bound():
    optimal = _plan(_problem("wall"), heuristic="obstacle", weight=1.0)
    weighted = _plan(_problem("wall"), heuristic="obstacle", weight=2.0)
    _assert_exact(optimal)
    _assert_exact(weighted)
    assert weighted.resim_travel_time_s <= 2.0 * optimal.resim_travel_time_s
    assert weighted.expanded_nodes <= optimal.expanded_nodes
    assert weighted.stats["suboptimality_bound"] == 2.0


def test_velocity_bins_run_and_find_a_path():
    r = _plan(_problem("smoke"), heuristic="terrain", velocity_bin_m_s=0.5)
    _assert_exact(r)
    assert r.max_deviation_m < 1e-6
    assert r.stats["planner_params"]["velocity_bin_m_s"] == 0.5


def test_integral_float_heading_bins_are_accepted():
    r = _plan(_problem("smoke"), heuristic="terrain", heading_bins=36.0)
    _assert_exact(r)


# --- statistics ---------------------------------------------------------------------------
def test_statistics_after_plan():
    r = _solved("smoke", "terrain", "paper")
    s = r.stats
    assert r.expanded_nodes > 0 and s["expanded_nodes"] == r.expanded_nodes
    assert s["generated_children"] >= r.expanded_nodes
    pruned = {k: v for k, v in s.items() if k.startswith("pruned_")}
    assert {"pruned_stall", "pruned_obstacle", "pruned_off_map", "pruned_closed",
            "pruned_worse"} <= set(pruned)
    assert all(isinstance(v, int) and v >= 0 for v in pruned.values())
    assert s["pruned_obstacle"] > 0  # the shed and the tree
    assert s["open_set_peak"] > 0
    assert s["search_time_s"] > 0.0
    assert s["heuristic_time_s"] >= 0.0
    assert s["search_memory_bytes"] > 0
    # Every generated child is pruned (for one reason) or stored (new key or replacing a
    # worse open node); the start is stored without being generated.
    assert s["generated_children"] == sum(pruned.values()) + s["stored_nodes"] - 1


@pytest.mark.parametrize("options", [{}, {"dynamics": "integrated"}, {"anytime": True},
                                     {"heuristic": "eq16"}, {"heuristic": "terrain"}])
def test_setup_warm_up_runs_the_configured_search(options):
    # HybridAStar.setup compiles the kernels with a real query, outside solve's time limit
    from ompl_terrain.planners.search import SearchConfig
    from ompl_terrain.planners.warmup import warm_up
    from ompl_terrain.vehicle.params import VehicleParams

    config = SearchConfig(**options)
    outcomes = warm_up(config, VehicleParams())
    assert outcomes and all(o == "exact" for o in outcomes)
    # One query per heuristic the solve can use: the first search's and the improvements'.
    assert len(outcomes) == len({config.heuristic}
                                | ({config.anytime_heuristic} if config.anytime else set()))
