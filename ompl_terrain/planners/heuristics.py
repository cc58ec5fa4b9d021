"""Grid heuristics for the Hybrid-A*: backward 2D searches from the goal over the map.

Each returns a float64 grid ``h[row, col]`` (seconds) that the search combines with the
paper's eq. 16 by ``max``:

* ``obstacle_heuristic`` — admissible. Shortest 8-connected distance to the goal through
  cells that are valid and obstacle-free, divided by v_max. Diagonal moves are allowed even
  between two diagonal obstacles (a more permissive grid only lowers the bound), the octile
  metric is divided by its worst-case excess over the Euclidean distance (1/cos 22.5°), and a
  slack of the goal tolerance plus two cells is subtracted, so h stays below the time of any
  continuous path.
* ``admissible_terrain_heuristic`` — admissible, and aware of terrain the vehicle cannot
  climb. As ``obstacle_heuristic`` over 3D step lengths, with one more kind of wall: a grid
  step uphill so steep that the vehicle, entering it at v_max, would stop before its end
  (closed-form stopping distance (m/2b) ln(1 + b v_max² / |A(θ)|) shorter than the step).
  No speed bound above v_max is provable on any slope (momentum), so the step time is its
  3D length / v_max.
* ``terrain_heuristic`` — a guidance heuristic, *not* admissible. The time to the goal if the
  vehicle drove each grid step at its steady-state full-torque speed on that step's slope
  (capped at v_max); uphill steps steeper than the vehicle can climb at steady state are walls,
  and so are steps the envelope forbids by tip-over, wheel step or side slip
  (:mod:`ompl_terrain.planners.step_tilt`).
  It knows the walls a quarry has, so it cuts expansions sharply; weigh the travel-time loss.
* ``momentum_heuristic`` — a guidance heuristic over (cell, speed), *not* admissible: a
  ``(rows, cols, MOMENTUM_SPEED_NODES)`` grid of the time to the goal from each cell entered
  at each speed node, driving every grid step at full torque with the longitudinal model's
  closed form (:mod:`ompl_terrain.planners.momentum_grid`). The search looks it up at the
  child's speed (``search_core.heuristic_s`` interpolates linearly). It knows the
  acceleration from rest and the momentum that carries the vehicle over short steep runs,
  which the steady-state grid gets wrong on a real DTM: along the ISPRS samp53 path,
  per-metre steady-state times sum to 395 s against the 269 s the vehicle drives, because
  the speed only relaxes over m/2b = 5 m and does not follow each metre's slope.

The searches run in batches (:mod:`ompl_terrain.planners.grid_search`) so that a build
stops within milliseconds when the planner's time is up.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable

import numpy as np
from numba import njit

from ompl_terrain.planners.bucket_queue import BucketQueue, bucket_pop, bucket_push
from ompl_terrain.planners.grid_search import (
    DI,
    DJ,
    POPS_PER_BATCH,
    drain,
    passable_and_goal,
)
from ompl_terrain.planners.momentum_grid import momentum_heuristic
from ompl_terrain.planners.step_tilt import cells_to_check, step_pose_status
from ompl_terrain.terrain.gradient_window import window_of
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle import surface as sf
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.status import OK
from ompl_terrain.vehicle.surface import kernel_params, surface_table

_OCTILE_EXCESS = 1.0 / math.cos(math.pi / 8.0)

EDGE_DISTANCE = 0
EDGE_STEADY_SPEED = 1
EDGE_ADMISSIBLE = 2


@njit(cache=True)
def _edge_time_s(model: int, dz: float, run: float, vmax: float, p_drive: float,
                 p_mg: float, p_roll: float, p_drag: float, max_climb_tan: float,
                 p_mass: float) -> float:
    """Time (s) to drive a grid step of horizontal length ``run`` (m) rising ``dz`` (m) on
    ground of rolling-resistance coefficient ``p_roll`` at speeds up to ``vmax`` (m/s)."""
    if model == EDGE_DISTANCE:
        return run / vmax
    length = math.sqrt(run * run + dz * dz)
    # sin θ = dz / length and cos θ = run / length (no trigonometry: these are most of a
    # grid step's time).
    if model == EDGE_ADMISSIBLE:
        if dz > 0.0:
            a_n = p_drive - p_mg * (dz + p_roll * run) / length
            # Stops short of the step's end even entering at v_max: a wall.
            if a_n < 0.0 and p_mass / (2.0 * p_drag) * math.log1p(
                    p_drag * vmax * vmax / -a_n) < length:
                return math.inf
        return length / vmax
    if dz > max_climb_tan * run:
        return math.inf
    a_n = p_drive - p_mg * (dz + p_roll * run) / length
    if a_n <= 0.0:
        return math.inf
    v = math.sqrt(a_n / p_drag)
    if v > vmax:
        v = vmax
    return length / v


@njit(cache=True, error_model="numpy")
def _dijkstra_batch(elevation_m: np.ndarray, passable: np.ndarray, res: float, model: int,
                    vmax: float, p_drive: float, p_mg: float, ground: np.ndarray,
                    p_drag: float, max_climb_tan: float, p_mass: float, p: np.ndarray,
                    tilt_walls: bool, check: np.ndarray, di: np.ndarray, dj: np.ndarray,
                    cost: np.ndarray, done: np.ndarray, inv_width_per_s: float,
                    max_cost_s: float, heads: np.ndarray, node_of: np.ndarray,
                    next_of: np.ndarray, state: np.ndarray, max_pops: int) -> np.ndarray:
    """Up to ``max_pops`` steps of a backward Dijkstra, cost[c] = cheapest time from cell c
    to the goal cell; the state (``cost``, ``done``, the bucket queue ``heads``/``node_of``/
    ``next_of``/``state`` of :mod:`~ompl_terrain.planners.bucket_queue`, buckets
    ``1 / inv_width_per_s`` s wide) is the caller's, so the search resumes where it stopped;
    a cost of ``max_cost_s`` or more is not kept (the cell stays unreached).
    Returns ``heads`` (reallocated when the queue grew). ``passable[c]`` is 0 for a cell the
    search may not enter, else 1 + its surface class, whose row of ``ground`` is
    ``(c_rr, speed cap m/s)``: a step is timed on the ground of the cell it starts from.
    With ``tilt_walls``, steps from the cells marked in ``check`` that the envelope of kernel
    parameters ``p`` forbids at the step's midpoint are walls too
    (:mod:`ompl_terrain.planners.step_tilt`).

    The grids are read as flat arrays, a neighbour at a fixed offset, and the map's edge is
    tested only on its border rows and columns. A tilt wall is asked about only for a step
    that would lower its cell's cost: a step that improves nothing changes nothing, wall or
    not, and most relaxations do not improve (about 1.5 pushes per cell against 4 steps),
    so the same grid costs about a third of the poses (``docs/benchmarks/first-path.md``)."""
    nrows, ncols = elevation_m.shape
    z = elevation_m.reshape(-1)
    free = passable.reshape(-1)
    cost_f = cost.reshape(-1)
    done_f = done.reshape(-1)
    walls_f = check.reshape(-1)
    offset = np.empty(8, np.int64)
    run_m = np.empty(8)
    for n in range(8):
        offset[n] = di[n] * ncols + dj[n]
        run_m[n] = res * (math.sqrt(2.0) if di[n] != 0 and dj[n] != 0 else 1.0)
    for _ in range(max_pops):
        c = bucket_pop(heads, node_of, next_of, state)
        if c < 0:
            break
        if done_f[c]:
            continue  # a stale entry: the cell was final from an earlier, cheaper one
        done_f[c] = True
        i = c // ncols
        j = c - i * ncols
        border = i == 0 or i == nrows - 1 or j == 0 or j == ncols - 1
        f = cost_f[c]
        zc = z[c]
        for n in range(8):
            if border:
                a = i + di[n]
                b = j + dj[n]
                if a < 0 or a >= nrows or b < 0 or b >= ncols:
                    continue
            q = c + offset[n]
            if done_f[q] or not free[q]:
                continue
            # The vehicle drives from q towards c: that step's rise, on q's ground.
            k = int(free[q]) - 1
            t = _edge_time_s(model, zc - z[q], run_m[n], min(vmax, ground[k, 1]), p_drive,
                             p_mg, ground[k, 0], p_drag, max_climb_tan, p_mass)
            nf = f + t
            if not (nf < cost_f[q] and nf < max_cost_s):
                continue
            if tilt_walls and walls_f[q]:
                a = q // ncols
                b = q - a * ncols
                # (the vehicle's own μ without a layer: surface_at returns it first)
                mu = sf.surface_at(p, passable, a, b)[1]
                if step_pose_status(p, elevation_m, res, a, b, i, j, mu) != OK:
                    continue
            cost_f[q] = nf
            heads = bucket_push(heads, node_of, next_of, state, inv_width_per_s, nf, q)
    return heads


def _run(terrain: TerrainMap, vehicle: VehicleParams, goal_xy: tuple[float, float],
         model: int, should_stop: Callable[[], bool] | None = None,
         region: np.ndarray | None = None) -> np.ndarray:
    passable, gi, gj = passable_and_goal(terrain, goal_xy, region)
    # The steady-speed guidance knows the envelope's tilt walls; the admissible grids do not
    # (a wall judged at one pose per grid step is no proof).
    p = kernel_params(vehicle, terrain) if model == EDGE_STEADY_SPEED else None
    # (The Dijkstra asks for the walls of passable cells only: in a corridor, their box.)
    window = None if region is None else window_of(passable != 0, 0)
    return grid_costs(terrain.elevation_m, passable, terrain.resolution_m, vehicle, gi, gj,
                      model, should_stop, ground_table(vehicle, terrain), p,
                      None if p is None else cells_to_check(terrain, p, window))


def ground_table(vehicle: VehicleParams, terrain: TerrainMap | None = None) -> np.ndarray:
    """``(n, 2)`` rows ``(c_rr, speed cap m/s)`` of the map's surface classes (one row, the
    vehicle's own ξ / r, without a layer): the grids' ground, indexed as ``passable - 1``."""
    if terrain is None or terrain.surfaces is None:
        return np.array([[vehicle.rolling_resistance_m / vehicle.wheel_radius_m, math.inf]])
    table = surface_table(vehicle, terrain.surfaces.classes)
    return np.ascontiguousarray(np.column_stack([table[:, 0] / vehicle.wheel_radius_m,
                                                 table[:, 2]]))


def grid_costs(elevation_m: np.ndarray, passable: np.ndarray, res: float,
               vehicle: VehicleParams, gi: int, gj: int, model: int,
               should_stop: Callable[[], bool] | None = None,
               ground: np.ndarray | None = None,
               walls_p: np.ndarray | None = None,
               walls_check: np.ndarray | None = None) -> np.ndarray:
    """Cheapest time (s) from every cell of a grid (``res`` m cells) to cell ``(gi, gj)``
    over ``passable`` cells, each 8-connected step timed by edge model ``model``
    (``EDGE_*``): the backward Dijkstra every grid heuristic and the corridor's coarse
    searches run, on a bucket queue (:mod:`~ompl_terrain.planners.bucket_queue`; the same
    costs as a heap), which leaves a cell costing its ``max_cost_s`` (10⁶ s, less on fine
    maps) or more unreached (infinite). ``passable`` is boolean, or ``uint8`` with the
    surface classes (0 impassable, else 1 + the row of ``ground``, :func:`ground_table`;
    None: the vehicle's own ground). The admissible model takes the fastest class present
    everywhere (the least rolling resistance and no speed cap): a lower bound whatever a
    cell holds. ``walls_p`` (kernel
    parameters, :func:`~ompl_terrain.vehicle.surface.kernel_params`; None: no such walls)
    also walls off the steps its envelope forbids by tilt, step or side slip, on steps from
    the cells ``walls_check`` marks (:func:`~ompl_terrain.planners.step_tilt.cells_to_check`).
    """
    rows, cols = elevation_m.shape
    if ground is None:
        ground = ground_table(vehicle)
    passable = np.ascontiguousarray(passable, dtype=np.uint8)
    if model == EDGE_ADMISSIBLE:
        # The fastest class on the map (the least rolling resistance among the classes
        # present), everywhere, and no speed cap.
        present = np.bincount(passable.ravel(), minlength=len(ground) + 1)[1:] > 0
        c_rr = float(ground[present, 0].min()) if present.any() else float(ground[:, 0].min())
        ground = np.array([[c_rr, math.inf]])
        passable = np.minimum(passable, 1)
    # The steepest steady climb of the vehicle's own ground (on other classes the step's
    # net force, which the edge model also checks, decides).
    climb_tan = math.tan(vehicle.max_climbable_slope_rad()) if len(ground) == 1 else math.inf
    cost = np.full((rows, cols), np.inf)
    cost[gi, gj] = 0.0
    done = np.zeros((rows, cols), dtype=np.bool_)
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    # Buckets a little narrower than the cheapest step (an orthogonal one at v_max: no model
    # drives a step faster), so that rounding cannot put a cell in its predecessor's bucket.
    queue = BucketQueue(rows * cols, 0.999 * res / vmax, gi * cols + gj)
    # Read-only as the map's own grids are, whoever made the array (a coarse grid, its
    # negation): one compiled kernel for every caller, not one per writeable flag.
    elevation_m = elevation_m.view()
    elevation_m.setflags(write=False)
    args = (elevation_m, passable, res, model, vmax, vehicle.drive_force_n,
            vehicle.mass_kg * vehicle.gravity_m_s2, np.ascontiguousarray(ground, np.float64),
            vehicle.drag_kg_per_m, climb_tan, vehicle.mass_kg,
            vehicle.as_array() if walls_p is None else walls_p, walls_p is not None,
            np.zeros((1, 1), np.uint8) if walls_check is None else walls_check, DI, DJ,
            cost, done, 1.0 / queue.width_s, queue.max_cost_s)

    def batch(_pending: int) -> int:
        queue.heads = _dijkstra_batch(*args, queue.heads, queue.node_of, queue.next_of,
                                      queue.state, POPS_PER_BATCH)
        return queue.pending

    drain(batch, queue.pending, should_stop)
    return cost


def obstacle_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                       goal_xy: tuple[float, float], goal_tolerance_m: float,
                       should_stop: Callable[[], bool] | None = None,
                       region: np.ndarray | None = None) -> np.ndarray:
    """Admissible time lower bound (s) per cell: obstacle-aware distance / v_max (see above).
    ``region`` (a mask of cells, None for all) limits the search to those cells: the bound
    then holds for paths inside the region only."""
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    t = _run(terrain, vehicle, goal_xy, EDGE_DISTANCE, should_stop, region)
    slack_s = (goal_tolerance_m + 2.0 * terrain.resolution_m) / vmax
    return np.where(np.isfinite(t), np.maximum(t / _OCTILE_EXCESS - slack_s, 0.0), np.inf)


def admissible_terrain_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                                 goal_xy: tuple[float, float], goal_tolerance_m: float,
                                 should_stop: Callable[[], bool] | None = None,
                                 region: np.ndarray | None = None) -> np.ndarray:
    """Admissible time lower bound (s) per cell, with unclimbable steps as walls (see above);
    ``region`` as in :func:`obstacle_heuristic`."""
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    t = _run(terrain, vehicle, goal_xy, EDGE_ADMISSIBLE, should_stop, region)
    slack_s = (goal_tolerance_m + 2.0 * terrain.resolution_m) / vmax
    return np.where(np.isfinite(t), np.maximum(t / _OCTILE_EXCESS - slack_s, 0.0), np.inf)


def terrain_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                      goal_xy: tuple[float, float],
                      should_stop: Callable[[], bool] | None = None,
                      region: np.ndarray | None = None) -> np.ndarray:
    """Guidance estimate (s) per cell at steady-state speed on each slope (not admissible);
    ``region`` as in :func:`obstacle_heuristic`."""
    return _run(terrain, vehicle, goal_xy, EDGE_STEADY_SPEED, should_stop, region)


HEURISTICS = ("eq16", "obstacle", "admissible", "terrain", "momentum")
"""Heuristic names: eq16 alone, or max(eq16, a grid): obstacle and admissible (both
admissible; admissible also walls off unclimbable steps), terrain and momentum (guidance,
not admissible; momentum is a grid over (cell, speed))."""

ADMISSIBLE_HEURISTICS = ("eq16", "obstacle", "admissible")

# Grid value for cells the terrain guidance deems unreachable at steady state: large but
# finite, so the search still reaches them by momentum when nothing else works.
UNREACHABLE_GUIDANCE_S = 1.0e6


def build_heuristic_grid(kind: str, terrain: TerrainMap, vehicle: VehicleParams,
                         goal_xy: tuple[float, float], goal_tolerance_m: float,
                         guidance_scale: float = 1.0,
                         should_stop: Callable[[], bool] | None = None,
                         region: np.ndarray | None = None) -> np.ndarray | None:
    """The grid for heuristic ``kind`` (None for ``eq16``), in seconds per cell.

    ``region`` (a boolean mask over the map's cells; None: the whole map) is the corridor the
    search may use (:mod:`ompl_terrain.planners.corridor`): the grid search stays inside it,
    and every cell outside it gets an infinite value, which the search prunes. With a region,
    ``eq16`` gets a grid too (zeros inside), so that the region binds it as well.

    ``guidance_scale`` multiplies a guidance grid (``terrain`` or ``momentum``): below 1 the
    search trusts it less and explores around its corridor (shortcuts the grid walls off).
    ``should_stop`` is polled every few milliseconds; when it returns True the build stops
    with :class:`~ompl_terrain.planners.grid_search.HeuristicInterrupted`.
    """
    if kind == "eq16":
        if region is None:
            return None
        grid = np.zeros(terrain.shape)
    elif kind == "obstacle":
        grid = obstacle_heuristic(terrain, vehicle, goal_xy, goal_tolerance_m, should_stop,
                                  region)
    elif kind == "admissible":
        grid = admissible_terrain_heuristic(terrain, vehicle, goal_xy, goal_tolerance_m,
                                            should_stop, region)
    elif kind in ("terrain", "momentum"):
        grid = terrain_heuristic(terrain, vehicle, goal_xy, should_stop, region) \
            if kind == "terrain" else momentum_heuristic(terrain, vehicle, goal_xy,
                                                         should_stop=should_stop,
                                                         region=region)
        # In place: on a 2 km map the momentum grid is 350 MB, and np.where's temporaries
        # (the product, the result) took peak memory past the 1.5 GB target.
        if guidance_scale != 1.0:
            grid *= guidance_scale
        grid[np.isinf(grid)] = UNREACHABLE_GUIDANCE_S
    else:
        raise ValueError(f"unknown heuristic {kind!r}; allowed: {', '.join(HEURISTICS)}")
    if region is not None:
        grid[~region] = np.inf
    return grid


def cached_heuristic_grid(kind: str, terrain: TerrainMap, vehicle: VehicleParams,
                          goal_xy: tuple[float, float], goal_tolerance_m: float,
                          guidance_scale: float = 1.0,
                          should_stop: Callable[[], bool] | None = None,
                          region: np.ndarray | None = None) -> tuple[np.ndarray | None, bool]:
    """``(grid, hit)``: :func:`build_heuristic_grid`'s grid from the map's own cache
    (``terrain.grid_cache``, shared by every planner and ``plan()`` call on that map object),
    built and stored on a miss. The key is everything else the grid depends on: kind,
    vehicle, goal, tolerance, guidance scale and region. An interrupted build raises
    :class:`~ompl_terrain.planners.grid_search.HeuristicInterrupted` and stores nothing."""
    region_key = None if region is None else hashlib.blake2b(
        np.packbits(region).tobytes(), digest_size=16).hexdigest()
    key = ("heuristic", kind, vehicle, round(goal_xy[0], 9), round(goal_xy[1], 9),
           float(goal_tolerance_m), float(guidance_scale), region_key)
    return terrain.grid_cache.get(key, lambda: build_heuristic_grid(
        kind, terrain, vehicle, goal_xy, goal_tolerance_m, guidance_scale, should_stop, region))
