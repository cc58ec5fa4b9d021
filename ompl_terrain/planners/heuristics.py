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
  (capped at v_max); uphill steps steeper than the vehicle can climb at steady state are walls.
  It knows the walls a quarry has, so it cuts expansions sharply; weigh the travel-time loss.
* ``momentum_heuristic`` — a guidance heuristic over (cell, speed), *not* admissible: a
  ``(rows, cols, MOMENTUM_SPEED_NODES)`` grid of the time to the goal from each cell entered
  at each speed node, driving every grid step at full torque with the longitudinal model's
  closed form (see :func:`_momentum_batch`). The search looks it up at the child's speed
  (``search_core.heuristic_s`` interpolates linearly). It knows the acceleration from rest and
  the momentum that carries the vehicle over short steep runs, which the steady-state grid
  gets wrong on a real DTM: along the ISPRS samp53 path, per-metre steady-state times sum to
  395 s against the 269 s the vehicle drives, because the speed only relaxes over
  m/2b = 5 m and does not follow each metre's slope.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numba import njit

from ompl_terrain.planners.search_core import heap_pop, heap_push
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.longitudinal import net_force_cs
from ompl_terrain.vehicle.params import P_DRAG, P_MASS, VehicleParams

_OCTILE_EXCESS = 1.0 / math.cos(math.pi / 8.0)
_DI = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DJ = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)

EDGE_DISTANCE = 0
EDGE_STEADY_SPEED = 1
EDGE_ADMISSIBLE = 2


@njit(cache=True)
def _edge_time_s(model: int, dz: float, run: float, vmax: float, p_drive: float,
                 p_mg: float, p_roll: float, p_drag: float, max_climb_tan: float,
                 p_mass: float) -> float:
    """Time (s) to drive a grid step of horizontal length ``run`` (m) rising ``dz`` (m)."""
    if model == EDGE_DISTANCE:
        return run / vmax
    if model == EDGE_ADMISSIBLE:
        length = math.sqrt(run * run + dz * dz)
        if dz > 0.0:
            theta = math.atan2(dz, run)
            a_n = p_drive - p_mg * (math.sin(theta) + p_roll * math.cos(theta))
            # Stops short of the step's end even entering at v_max: a wall.
            if a_n < 0.0 and p_mass / (2.0 * p_drag) * math.log1p(
                    p_drag * vmax * vmax / -a_n) < length:
                return math.inf
        return length / vmax
    if dz > max_climb_tan * run:
        return math.inf
    theta = math.atan2(dz, run)
    a_n = p_drive - p_mg * (math.sin(theta) + p_roll * math.cos(theta))
    if a_n <= 0.0:
        return math.inf
    v = math.sqrt(a_n / p_drag)
    if v > vmax:
        v = vmax
    return math.sqrt(run * run + dz * dz) / v


@njit(cache=True)
def _dijkstra_batch(elevation_m: np.ndarray, passable: np.ndarray, res: float, model: int,
                    vmax: float, p_drive: float, p_mg: float, p_roll: float, p_drag: float,
                    max_climb_tan: float, p_mass: float, di: np.ndarray, dj: np.ndarray,
                    cost: np.ndarray, done: np.ndarray, hf: np.ndarray, hi: np.ndarray,
                    size: int, max_pops: int) -> int:
    """Up to ``max_pops`` steps of a backward Dijkstra, cost[c] = cheapest time from cell c
    to the goal cell; the state (``cost``, ``done``, the heap ``hf``/``hi`` of ``size``
    entries) is the caller's, so the search resumes where it stopped. Returns the heap size
    (0: finished)."""
    nrows, ncols = elevation_m.shape
    for _ in range(max_pops):
        if size == 0:
            break
        f, c, size = heap_pop(hf, hi, size)
        i = c // ncols
        j = c - i * ncols
        if done[i, j]:
            continue
        done[i, j] = True
        for n in range(8):
            a = i + di[n]
            b = j + dj[n]
            if a < 0 or a >= nrows or b < 0 or b >= ncols or done[a, b] or not passable[a, b]:
                continue
            run = res * (math.sqrt(2.0) if di[n] != 0 and dj[n] != 0 else 1.0)
            # The vehicle drives from (a, b) towards (i, j): that step's rise.
            dz = elevation_m[i, j] - elevation_m[a, b]
            t = _edge_time_s(model, dz, run, vmax, p_drive, p_mg, p_roll, p_drag,
                             max_climb_tan, p_mass)
            nf = f + t
            if nf < cost[a, b]:
                cost[a, b] = nf
                size = heap_push(hf, hi, size, nf, a * ncols + b)
    return size


class HeuristicInterrupted(Exception):
    """The caller's ``should_stop`` returned True while a heuristic grid was being built."""


# Grid-search steps between two calls of should_stop: a few milliseconds of work.
_POPS_PER_BATCH = 8192


def _drain(batch: Callable[[int], int], size: int, should_stop: Callable[[], bool] | None
           ) -> None:
    """Call ``batch(size) -> size`` until the heap is empty, checking ``should_stop`` in
    between (OMPL's termination condition: the grid counts against the planner's limit)."""
    while size > 0:
        if should_stop is not None and should_stop():
            raise HeuristicInterrupted("time limit reached while building the heuristic grid")
        size = batch(size)


def _full(shape: tuple[int, ...], value: float, should_stop: Callable[[], bool] | None
          ) -> np.ndarray:
    """``np.full(shape, value)``, filled a few MB at a time with ``should_stop`` checked in
    between: first writes fault pages in at about 0.6 GB/s on these machines, so the 350 MB
    momentum grid of a 2 km map takes 0.6 s to fill."""
    out = np.empty(shape)
    rows = out.reshape(shape[0], -1)
    step = max(1, (1 << 19) // max(rows.shape[1], 1))  # rows per 4 MB
    for r in range(0, shape[0], step):
        if should_stop is not None and should_stop():
            raise HeuristicInterrupted("time limit reached while building the heuristic grid")
        rows[r:r + step] = value
    return out


def _start_heap(n_cells: int, goal_index: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid searches' heap, holding the goal. Lazy deletion pushes a cell at most once
    per neighbour that becomes final, so 8 per cell always fits (np.empty: only the part in
    use becomes resident)."""
    hf = np.empty(n_cells * 8 + 16)
    hi = np.empty(n_cells * 8 + 16, dtype=np.int64)
    hf[0] = 0.0
    hi[0] = goal_index
    return hf, hi


def _goal_cell(terrain: TerrainMap, goal_xy: tuple[float, float]) -> tuple[int, int]:
    i, j = terrain.cell_of_local(*goal_xy)
    rows, cols = terrain.shape
    return min(max(i, 0), rows - 1), min(max(j, 0), cols - 1)


def _run(terrain: TerrainMap, vehicle: VehicleParams, goal_xy: tuple[float, float],
         model: int, should_stop: Callable[[], bool] | None = None) -> np.ndarray:
    passable = terrain.valid & ~terrain.obstacle
    gi, gj = _goal_cell(terrain, goal_xy)
    passable = passable.copy()
    passable[gi, gj] = True
    mg = vehicle.mass_kg * vehicle.gravity_m_s2
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    rows, cols = terrain.shape
    cost = np.full((rows, cols), np.inf)
    cost[gi, gj] = 0.0
    done = np.zeros((rows, cols), dtype=np.bool_)
    hf, hi = _start_heap(rows * cols, gi * cols + gj)
    args = (terrain.elevation_m, passable, terrain.resolution_m, model, vmax,
            vehicle.drive_force_n, mg, vehicle.rolling_resistance_m / vehicle.wheel_radius_m,
            vehicle.drag_kg_per_m, math.tan(vehicle.max_climbable_slope_rad()), vehicle.mass_kg,
            _DI, _DJ, cost, done, hf, hi)
    _drain(lambda size: _dijkstra_batch(*args, size, _POPS_PER_BATCH), 1, should_stop)
    return cost


def obstacle_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                       goal_xy: tuple[float, float], goal_tolerance_m: float,
                       should_stop: Callable[[], bool] | None = None) -> np.ndarray:
    """Admissible time lower bound (s) per cell: obstacle-aware distance / v_max (see above)."""
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    t = _run(terrain, vehicle, goal_xy, EDGE_DISTANCE, should_stop)
    slack_s = (goal_tolerance_m + 2.0 * terrain.resolution_m) / vmax
    return np.where(np.isfinite(t), np.maximum(t / _OCTILE_EXCESS - slack_s, 0.0), np.inf)


def admissible_terrain_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                                 goal_xy: tuple[float, float], goal_tolerance_m: float,
                                 should_stop: Callable[[], bool] | None = None) -> np.ndarray:
    """Admissible time lower bound (s) per cell, with unclimbable steps as walls (see above)."""
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    t = _run(terrain, vehicle, goal_xy, EDGE_ADMISSIBLE, should_stop)
    slack_s = (goal_tolerance_m + 2.0 * terrain.resolution_m) / vmax
    return np.where(np.isfinite(t), np.maximum(t / _OCTILE_EXCESS - slack_s, 0.0), np.inf)


def terrain_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                      goal_xy: tuple[float, float],
                      should_stop: Callable[[], bool] | None = None) -> np.ndarray:
    """Guidance estimate (s) per cell at steady-state speed on each slope (not admissible)."""
    return _run(terrain, vehicle, goal_xy, EDGE_STEADY_SPEED, should_stop)


HEURISTICS = ("eq16", "obstacle", "admissible", "terrain", "momentum")
"""Heuristic names: eq16 alone, or max(eq16, a grid): obstacle and admissible (both
admissible; admissible also walls off unclimbable steps), terrain and momentum (guidance,
not admissible; momentum is a grid over (cell, speed))."""

ADMISSIBLE_HEURISTICS = ("eq16", "obstacle", "admissible")

# Grid value for cells the terrain guidance deems unreachable at steady state: large but
# finite, so the search still reaches them by momentum when nothing else works.
_UNREACHABLE_GUIDANCE_S = 1.0e6


def build_heuristic_grid(kind: str, terrain: TerrainMap, vehicle: VehicleParams,
                         goal_xy: tuple[float, float], goal_tolerance_m: float,
                         guidance_scale: float = 1.0,
                         should_stop: Callable[[], bool] | None = None) -> np.ndarray | None:
    """The grid for heuristic ``kind`` (None for ``eq16``), in seconds per cell.

    ``guidance_scale`` multiplies a guidance grid (``terrain`` or ``momentum``): below 1 the
    search trusts it less and explores around its corridor (shortcuts the grid walls off).
    ``should_stop`` is polled every few milliseconds; when it returns True the build stops
    with :class:`HeuristicInterrupted`.
    """
    if kind == "eq16":
        return None
    if kind == "obstacle":
        return obstacle_heuristic(terrain, vehicle, goal_xy, goal_tolerance_m, should_stop)
    if kind == "admissible":
        return admissible_terrain_heuristic(terrain, vehicle, goal_xy, goal_tolerance_m,
                                            should_stop)
    if kind in ("terrain", "momentum"):
        grid = terrain_heuristic(terrain, vehicle, goal_xy, should_stop) if kind == "terrain" \
            else momentum_heuristic(terrain, vehicle, goal_xy, should_stop=should_stop)
        # In place: on a 2 km map the momentum grid is 350 MB, and np.where's temporaries
        # (the product, the result) took peak memory past the 1.5 GB target.
        if guidance_scale != 1.0:
            grid *= guidance_scale
        grid[np.isinf(grid)] = _UNREACHABLE_GUIDANCE_S
        return grid
    raise ValueError(f"unknown heuristic {kind!r}; allowed: {', '.join(HEURISTICS)}")


class HeuristicCache:
    """Grids keyed by (map, vehicle, goal, tolerance, kind), kept by one planner object.

    Re-planning from a new start, or repeated benchmark runs, reuse the grid; any change of
    map content, vehicle, goal or tolerance is a different key.
    """

    def __init__(self, max_entries: int = 4, max_bytes: int = 512 * 2**20) -> None:
        """Keep at most ``max_entries`` grids, and beyond the newest one at most
        ``max_bytes`` in all (a momentum grid of a 2 km map is 350 MB), oldest out first."""
        self.max_entries = max_entries
        self.max_bytes = max_bytes
        self._grids: dict[tuple, np.ndarray | None] = {}
        self.hits = 0
        self.misses = 0

    def get(self, kind: str, terrain: TerrainMap, vehicle: VehicleParams,
            goal_xy: tuple[float, float], goal_tolerance_m: float,
            guidance_scale: float = 1.0, should_stop: Callable[[], bool] | None = None
            ) -> np.ndarray | None:
        """The cached grid, or a new one (:func:`build_heuristic_grid`; an interrupted build
        raises :class:`HeuristicInterrupted` and caches nothing)."""
        key = (kind, terrain.fingerprint(), vehicle, round(goal_xy[0], 9),
               round(goal_xy[1], 9), float(goal_tolerance_m), float(guidance_scale))
        if key in self._grids:
            self.hits += 1
            return self._grids[key]
        self.misses += 1
        while len(self._grids) >= self.max_entries:
            self._grids.pop(next(iter(self._grids)))
        grid = build_heuristic_grid(kind, terrain, vehicle, goal_xy, goal_tolerance_m,
                                    guidance_scale, should_stop)
        while self._grids and self.nbytes + _nbytes(grid) > self.max_bytes:
            self._grids.pop(next(iter(self._grids)))
        self._grids[key] = grid
        return grid

    @property
    def nbytes(self) -> int:
        """Bytes held by the cached grids."""
        return sum(_nbytes(g) for g in self._grids.values())

    def __len__(self) -> int:
        return len(self._grids)


def _nbytes(grid: np.ndarray | None) -> int:
    return 0 if grid is None else int(grid.nbytes)


# --- momentum-aware guidance over (cell, speed) ------------------------------------------
@njit(cache=True)
def _momentum_batch(elevation_m: np.ndarray, passable: np.ndarray, res: float, p: np.ndarray,
                    vmax: float, n_speeds: int, min_speed: float, di: np.ndarray,
                    dj: np.ndarray, cost: np.ndarray, best: np.ndarray, done: np.ndarray,
                    vmin: np.ndarray, hf: np.ndarray, hi: np.ndarray, size: int,
                    max_pops: int) -> int:
    """Up to ``max_pops`` steps of the search for the cost-to-go J[i, j, k] = ``cost`` (s)
    from cell (i, j) at speed k·vmax/(n_speeds − 1); the state arrays are the caller's (see
    :func:`momentum_heuristic`), so it resumes where it stopped. Returns the heap size.

    A backward Dijkstra over cells whose label is a vector over speeds. Each grid step is
    driven at full torque with the closed-form speed of the longitudinal model (v² relaxes
    towards A/b over the length m/2b, capped at v_max), so the estimate knows the
    acceleration from rest and the momentum that carries over short steep runs; the step
    time is 2s/(v0 + v1) and the next cell's cost is interpolated linearly in speed.
    Feasibility is tracked exactly in continuous speed: ``vmin[c]``, the lowest speed from
    which the goal is reachable from c, goes back through each step by the inverse of the
    closed form, v0² = (v1² − (A/b)(1 − E)) / E with E = e^(−2bs/m). A speed node at or
    above a step's entry limit is feasible even when the lower node it interpolates from is
    not (it then takes the upper node's value): snapping feasibility to nodes instead walls
    off runs a vehicle reaches at a speed between two nodes. A cell is final when popped
    with its lowest cost over speeds; it then updates its neighbours' vectors, so every
    cell's values come from cells final before it (no cycles, one pass).
    """
    nrows, ncols = elevation_m.shape
    m = p[P_MASS]
    b = p[P_DRAG]
    dv = vmax / (n_speeds - 1)
    for _ in range(max_pops):
        if size == 0:
            break
        f, c, size = heap_pop(hf, hi, size)
        i = c // ncols
        j = c - i * ncols
        if done[i, j] or f > best[i, j]:
            continue
        done[i, j] = True
        zb = elevation_m[i, j]
        for n in range(8):
            a = i + di[n]
            e_ = j + dj[n]
            if a < 0 or a >= nrows or e_ < 0 or e_ >= ncols or done[a, e_] \
                    or not passable[a, e_]:
                continue
            # The vehicle drives from (a, e_) into (i, j).
            run = res * (math.sqrt(2.0) if di[n] != 0 and dj[n] != 0 else 1.0)
            dz = zb - elevation_m[a, e_]
            s = math.sqrt(run * run + dz * dz)
            vt2 = net_force_cs(p, 1.0, run / s, dz / s) / b
            e = math.exp(-2.0 * b * s / m)
            # Lowest entry speed that leaves the step fast enough to go on from (i, j).
            v_need = max(vmin[i, j], min_speed)
            v0_need = math.sqrt(max((v_need * v_need - vt2 * (1.0 - e)) / e, 0.0))
            if v0_need > vmax:
                continue
            if v0_need < vmin[a, e_]:
                vmin[a, e_] = v0_need
            improved = False
            for k in range(n_speeds):
                v0 = k * dv
                if v0 < v0_need:
                    continue
                v1 = math.sqrt(max(vt2 * (1.0 - e) + v0 * v0 * e, v_need * v_need))
                if v1 >= vmax:
                    jb = cost[i, j, n_speeds - 1]
                    v1 = vmax
                else:
                    x = v1 / dv
                    k0 = int(x)
                    fr = x - k0
                    lo = cost[i, j, k0]
                    hi_ = cost[i, j, k0 + 1]
                    if lo == np.inf:
                        jb = hi_
                    elif hi_ == np.inf:
                        jb = lo
                    else:
                        jb = lo + fr * (hi_ - lo)
                if jb == np.inf:
                    continue
                cand = 2.0 * s / (v0 + v1) + jb
                if cand < cost[a, e_, k]:
                    cost[a, e_, k] = cand
                    if cand < best[a, e_]:
                        best[a, e_] = cand
                        improved = True
            if improved:
                size = heap_push(hf, hi, size, best[a, e_], a * ncols + e_)
    return size


MOMENTUM_SPEED_NODES = 11
"""Speed nodes of the momentum guidance: 0, 0.5, ..., 5 m/s for the default vehicle."""


def momentum_heuristic(terrain: TerrainMap, vehicle: VehicleParams,
                       goal_xy: tuple[float, float], n_speeds: int = MOMENTUM_SPEED_NODES,
                       min_speed_m_s: float = 0.2,
                       should_stop: Callable[[], bool] | None = None) -> np.ndarray:
    """Guidance estimate (s) per (row, col, speed node) at full torque with momentum (not
    admissible); speed node k is k · v_max / (n_speeds − 1), v_max the larger speed cap.
    Steps that would slow the vehicle below ``min_speed_m_s`` (the search's stall margin)
    are infeasible from that speed."""
    passable = (terrain.valid & ~terrain.obstacle).copy()
    gi, gj = _goal_cell(terrain, goal_xy)
    passable[gi, gj] = True
    vmax = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    rows, cols = terrain.shape
    n_speeds = int(n_speeds)
    cost = _full((rows, cols, n_speeds), np.inf, should_stop)
    best = np.full((rows, cols), np.inf)
    vmin = np.full((rows, cols), np.inf)
    cost[gi, gj, :] = best[gi, gj] = vmin[gi, gj] = 0.0
    done = np.zeros((rows, cols), dtype=np.bool_)
    hf, hi = _start_heap(rows * cols, gi * cols + gj)
    args = (terrain.elevation_m, passable, terrain.resolution_m, vehicle.as_array(), vmax,
            n_speeds, float(min_speed_m_s), _DI, _DJ, cost, best, done, vmin, hf, hi)
    # A momentum step does about 11 times a plain step's work: fewer per batch.
    _drain(lambda size: _momentum_batch(*args, size, _POPS_PER_BATCH // 8), 1, should_stop)
    return cost
