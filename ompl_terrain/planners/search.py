"""Hybrid-A* over (x, y, ψ, v) with simulated travel time as cost, independent of OMPL.

:class:`HybridAStarSearch` sets up the compiled search (:mod:`search_core`), runs it in
batches so a caller can stop it (OMPL's termination condition), and turns the goal node back
into a sequence of controls ``(δ, u, duration)`` that the time-domain propagator replays.
The OMPL planner class in :mod:`ompl_terrain.planners.hybrid_astar` wraps it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from ompl_terrain.errors import ProblemError
from ompl_terrain.planners import open_set
from ompl_terrain.planners import search_core as core
from ompl_terrain.planners.analytic import ReedsSheppShot, drive_shot
from ompl_terrain.planners.envelope_grid import (
    gradient_bound_grid,
    search_window,
    substep_bound_grid,
)
from ompl_terrain.planners.heuristics import HEURISTICS
from ompl_terrain.planners.replay_repair import (
    SPEED_LIMITED,
    arc_between,
    braked_arc,
    braked_end,
)
from ompl_terrain.planners.state_table import StateTable, TableLayout, claim_slot, key_parts
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.braking import arc_speed_cap_of, simulate_brake, simulate_stop
from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER, SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import propagate_control
from ompl_terrain.vehicle.status import OK, STATUS_NAMES
from ompl_terrain.vehicle.surface import kernel_params

DYNAMICS_MODES = {"paper": MODE_PAPER, "integrated": MODE_INTEGRATED}
RETIME_REPAIR_MODES = ("weighted", "always", "never")
"""Values of ``SearchConfig.retime_repair``."""
# Analytic expansion shoots only from nodes this close to the goal (m; a long curve rarely
# survives real terrain and costs milliseconds to read back and drive), proportionally more
# often the closer they are.
_SHOT_RANGE_M = 50.0


@dataclass(frozen=True)
class SearchConfig:
    """Hybrid-A* settings. The search itself is the paper's plain algorithm by default (no
    extra penalties); only the heuristic defaults to the terrain guidance (``heuristic``)."""

    primitive_length_m: float = 2.0
    """Horizontal arc length p of every motion primitive (m)."""
    n_steering: int = 5
    """Steering angles per direction, spread evenly over [-δ_max, δ_max] (odd keeps δ = 0)."""
    allow_reverse: bool = True
    """Expand reverse primitives as well as forward ones."""
    heading_bins: int = 72
    """Heading bins of the closed-set key (72 = 5°)."""
    velocity_bin_m_s: float = 0.0
    """Velocity bin of the closed-set key (m/s); 0 leaves velocity out of the key."""
    dynamics: str = "paper"
    """``"paper"`` (one slope per primitive, closed form) or ``"integrated"`` (per substep)."""
    substep_m: float = SUBSTEP_M
    """Collision-check spacing along a primitive, and the integration substep in integrated
    mode (m). The default is the propagator's substep, so integrated-mode paths replay
    exactly; a quarter cell on a 1 m map, so a primitive cannot clip a cell corner unseen."""
    weight: float = 1.0
    """Heuristic weight w (f = g + w h); with an admissible heuristic the path is then at most
    w times the optimum. The search's default is 1 (the paper's plain algorithm); the
    Hybrid-A* planner's is 3 (``hybrid_astar.FIRST_SEARCH_WEIGHT``): its first search is
    inflated for a fast first path, which the anytime mode then improves at
    ``anytime_weights`` down to 1. With ``anytime = false`` it is the planner's only
    search: set 1 there for the unweighted one."""
    direction_change_penalty_s: float = 0.0
    """Extra time (s) added at each change of direction, beyond the simulated stop."""
    reverse_multiplier: float = 1.0
    """Multiplier on the travel time of reverse primitives (1 = physics only)."""
    heuristic: str = "terrain"
    """The first search's heuristic: ``"eq16"`` (3D distance / v_max, the paper's plain
    algorithm), ``"obstacle"`` or ``"admissible"`` (max with an admissible grid search:
    obstacles; obstacles and steps unclimbable even at v_max), ``"terrain"`` (max with a grid
    at steady-state speeds) or ``"momentum"`` (max with a grid over (cell, speed) at full
    torque; the two guidance grids are not admissible). The default is ``"terrain"``, the
    fastest to a first path on every map measured (1 s on the 1 km ``slovenia_hill`` corner
    to corner, where ``"momentum"`` floods: 17 s); the anytime mode then improves it with
    ``anytime_heuristic``. See the README and :mod:`ompl_terrain.planners.heuristics`."""
    min_speed_m_s: float = 0.2
    """A primitive ending slower than this (m/s) counts as a stall: a margin that keeps plans
    off the knife edge where the search's model and the propagator disagree."""
    anytime: bool = True
    """Anytime mode ("a first path fast, then better ones"): after the first solution, keep
    searching while time remains with ``anytime_heuristic`` at each weight of
    ``anytime_weights``, returning the best path found (each improvement is recorded in the
    statistics as ``solutions``, with its time). The planner stops early once every one of
    those searches has run to its end."""
    anytime_heuristic: str = "momentum"
    """The improvement searches' heuristic. ``"momentum"`` (the default) is about 1 % better
    than ``"terrain"`` on real maps (speed carried over crests, which the steady-state grid
    does not know) but floods on large ones, so its searches are capped by
    ``anytime_memory_mb``; an admissible one (``"admissible"``) proves a bound."""
    anytime_weights: tuple[float, ...] = (1.0,)
    """Weights of the anytime mode's successive searches (each >= 1, decreasing); with an
    admissible ``anytime_heuristic``, for example (2, 1.5, 1.2, 1), each completed search
    proves the path within its weight of the optimum."""
    anytime_memory_mb: float = 768.0
    """Memory cap of each improvement search's node arrays (MB): one that reaches it stops,
    and the best path so far stands. (The first search has no cap: it is the answer.)"""
    corridor_half_width_m: float = 64.0
    """Hierarchical planning on large maps (:mod:`ompl_terrain.planners.corridor`): the band
    of coarse routes within ``corridor_margin`` of the fastest on a ``corridor_cell_m`` grid,
    widened by this much on each side (m), bounds the first path's guidance grid and search;
    when it holds no path, margin and width are doubled, then the whole map is searched. The
    anytime improvements search the whole map. 0 searches the whole map at once."""
    corridor_cell_m: float = 8.0
    """Cell size of the coarse grid the corridor's routes are planned on (m)."""
    corridor_margin: float = 0.02
    """The corridor's band holds every coarse route at most this fraction slower than the
    coarse grid's fastest (doubled with the half width at each widening)."""
    corridor_min_map_cells: int = 250_000
    """Maps with fewer cells than this are searched whole. Measured corner to corner on
    ``slovenia_hill`` (``tests/benchmarks/bench_scale.py``, first path's CPU, whole map ->
    corridor): 500 m crop 0.19 -> 0.15 s, 1 km 0.74-0.81 -> 0.52-0.57 s, 2 km tiled 3.2 ->
    2.4 s, 5 km tiled 8.0 s, the same travel times; on the bundled 300 m maps the grid is a
    few hundredths of a second and the corridor would save nothing."""
    fallback_integrated: bool = True
    """With ``dynamics="paper"``: when the path found does not replay over the real terrain,
    search again with ``"integrated"`` in the time that is left."""
    retime: bool = True
    """Re-time the found path over the real terrain before returning it (see :func:`retime`):
    the returned controls then drive the vehicle along the planned primitives."""
    retime_repair: str = "weighted"
    """When a primitive of the found path fails on a speed-dependent limit in re-timing (the
    paper model's speeds are not the replay's), drive the arc before it again with its end
    braked (:func:`~ompl_terrain.planners.replay_repair.braked_arc`) rather than refuse
    the path, which ``fallback_integrated`` then searches again: ``"weighted"`` (the
    default) repairs a weighted search's path only (the anytime mode's first search; at
    weight 1 the integrated search's path is the better answer, ISPRS samp53 surfaces
    269.43 s against the repaired 270.06 s), ``"always"`` at weight 1 too (a first path
    that is the answer, where the second search costs more than the brake: the mosaic
    planner's legs), ``"never"`` refuses."""
    replay_retry: bool = True
    """When re-timing still refuses the path (the integrated fallback's included), search
    once more, integrated, with a margin (:mod:`ompl_terrain.planners.replay_margin`: 5 %
    less grip, a stall margin 0.3 m/s higher) rather than answer "no path"."""
    guidance_scale: float = 1.0
    """Multiplier on the guidance grid, ``terrain`` or ``momentum`` (0 < scale <= 1): lower
    explores more around the guided corridor and finds shortcuts it walls off, at the cost of
    expansions."""
    batch_expansions: int = 4096
    """Expansions per compiled batch between termination checks (adapted to ~5 ms)."""
    analytic_every: int = 0
    """Analytic expansion (0 = off, the paper's algorithm): a Reeds–Shepp shot to the goal
    from the node expanded last, driven with the dynamic model and accepted when it drives
    into the goal region (:mod:`ompl_terrain.planners.analytic`); tried every
    ``analytic_every · d / 50 m`` expansions from nodes at d < 50 m from the goal (none
    from farther)."""
    clearance_shortcut: bool = True
    """Skip the cell and body checks that the map's clearance proves would pass (and fail
    bodies it proves blocked). Off checks every substep in full: the same results, slower
    (for tests and measurements)."""

    def __post_init__(self) -> None:
        self._check_types()
        checks = [
            ("primitive_length_m", self.primitive_length_m > 0, "> 0"),
            # (the node record keeps the steering index in an int8)
            ("n_steering", 1 <= self.n_steering <= 127
             and int(self.n_steering) == self.n_steering, "an integer in [1, 127]"),
            ("heading_bins", 4 <= self.heading_bins <= 3600
             and int(self.heading_bins) == self.heading_bins, "an integer in [4, 3600]"),
            ("velocity_bin_m_s", self.velocity_bin_m_s >= 0, ">= 0"),
            ("dynamics", self.dynamics in DYNAMICS_MODES, f"one of {sorted(DYNAMICS_MODES)}"),
            ("retime_repair", self.retime_repair in RETIME_REPAIR_MODES,
             f"one of {list(RETIME_REPAIR_MODES)}"),
            ("substep_m", 0 < self.substep_m <= self.primitive_length_m,
             "in (0, primitive_length_m]"),
            ("weight", self.weight >= 1.0, ">= 1"),
            ("direction_change_penalty_s", self.direction_change_penalty_s >= 0, ">= 0"),
            ("reverse_multiplier", self.reverse_multiplier >= 1.0, ">= 1"),
            ("heuristic", self.heuristic in HEURISTICS, f"one of {sorted(HEURISTICS)}"),
            ("anytime_heuristic", self.anytime_heuristic in HEURISTICS,
             f"one of {sorted(HEURISTICS)}"),
            ("anytime_memory_mb", self.anytime_memory_mb > 0, "> 0"),
            ("corridor_half_width_m", self.corridor_half_width_m >= 0, ">= 0"),
            ("corridor_cell_m", self.corridor_cell_m > 0, "> 0"),
            ("corridor_margin", self.corridor_margin >= 0, ">= 0"),
            ("corridor_min_map_cells", self.corridor_min_map_cells >= 0
             and int(self.corridor_min_map_cells) == self.corridor_min_map_cells,
             "an integer >= 0"),
            ("batch_expansions", self.batch_expansions >= 1, ">= 1"),
            ("analytic_every", self.analytic_every >= 0
             and int(self.analytic_every) == self.analytic_every, "an integer >= 0"),
            ("min_speed_m_s", self.min_speed_m_s >= 0, ">= 0"),
            ("guidance_scale", 0 < self.guidance_scale <= 1, "in (0, 1]"),
            ("anytime_weights", len(self.anytime_weights) > 0
             and all(w >= 1.0 for w in self.anytime_weights)
             and list(self.anytime_weights) == sorted(self.anytime_weights, reverse=True),
             "a non-empty decreasing sequence of weights >= 1"),
        ]
        for name, ok, allowed in checks:
            if not ok:
                raise ProblemError(
                    f"hybrid_astar parameter {name}={getattr(self, name)!r} must be {allowed}")
        object.__setattr__(self, "anytime_weights", tuple(float(w) for w in self.anytime_weights))
        # Integral floats (72.0) are accepted; np.linspace and the compiled key need ints.
        object.__setattr__(self, "n_steering", int(self.n_steering))
        object.__setattr__(self, "heading_bins", int(self.heading_bins))
        object.__setattr__(self, "analytic_every", int(self.analytic_every))
        object.__setattr__(self, "corridor_min_map_cells", int(self.corridor_min_map_cells))

    def _check_types(self) -> None:
        """Reject a value of the wrong type (``weight="2"``, ``allow_reverse=1``, NaN) with an
        error naming the parameter, before any range check compares it."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("float", "int"):
                ok = _is_number(value)
                expected = "a finite number"
            elif f.type == "bool":
                ok = isinstance(value, (bool, np.bool_))
                expected = "true or false"
            elif f.type == "str":
                ok = isinstance(value, str)
                expected = "a string"
            else:  # the tuple of anytime weights
                ok = isinstance(value, (tuple, list)) and all(_is_number(w) for w in value)
                expected = "a list of numbers"
            if not ok:
                raise ProblemError(f"hybrid_astar parameter {f.name}={value!r} must be {expected}")


def _is_number(value: object) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)) and math.isfinite(value))


@dataclass
class Segment:
    """One control of the returned path: hold ``(steering_rad, torque_command)`` for a time."""

    steering_rad: float
    torque_command: float
    duration_s: float
    end_state: tuple[float, float, float, float]
    """``(x, y, ψ, v)`` after the segment, as the search computed it (v signed)."""
    inserted: bool = False
    """Added by :func:`retime` (a brake to an arc's speed cap the search did not plan)."""


@dataclass
class SearchOutcome:
    """What a search run produced."""

    status: str
    """``"exact"`` (goal reached), ``"exhausted"`` (no path at this resolution),
    ``"timeout"`` or ``"memory"`` (the search's memory cap reached)."""
    segments: list[Segment] = field(default_factory=list)
    """The path as the search computed it (its dynamics mode, its substep)."""
    cost_s: float = math.nan
    """Travel time of the path as the search's dynamics model computed it (s)."""
    moves: list[tuple[str, float, int, float]] = field(default_factory=list)
    """The path as manoeuvres ``(kind, steering_rad, direction, arc_m)``, kind ``"stop"``
    (brake to rest; arc 0) or ``"drive"`` (full torque over ``arc_m``, a primitive or a
    segment of the analytic shot): what :func:`retime` replays."""


class _Arrays:
    """The search's growable arrays (node records, heap, state table)."""

    def __init__(self, capacity: int, layout: TableLayout) -> None:
        self.nodes = np.empty(capacity, dtype=core.NODE_DTYPE)
        self.heap = np.empty(capacity, dtype=np.uint64)
        self.table = StateTable(layout)
        self.layout = layout.as_array()

    def grow(self, counters: np.ndarray, room: int) -> None:
        """Grow whichever of nodes, heap and table cannot take ``room`` more entries."""
        # In place (realloc, which moves large blocks by remapping pages, not copying them):
        # copying hundreds of MB of nodes took 13 % of a large search's wall time. Nothing
        # else holds a view of these arrays while the search runs.
        if int(counters[core.K_NODES]) + room > self.nodes.shape[0]:
            # 1.5x rather than 2x: less slack in the largest array of a big search.
            self.nodes.resize(self.nodes.shape[0] * 3 // 2 + room, refcheck=False)
        if int(counters[core.K_HEAP]) + room > self.heap.shape[0]:
            self.heap.resize(self.heap.shape[0] * 2, refcheck=False)
        self.table.ensure(int(counters[core.K_PAGES]) + room)

    @property
    def nbytes(self) -> int:
        own = sum(a.nbytes for a in self.__dict__.values() if isinstance(a, np.ndarray))
        return own + self.table.nbytes


class HybridAStarSearch:
    """One Hybrid-A* query: a map, a vehicle, a start pose and a goal region (local metres);
    ``region``, the corridor outside which ``heuristic_grid`` is infinite (or None), limits
    the gradient bounds to it (:func:`~ompl_terrain.planners.envelope_grid.search_window`)."""

    def __init__(
        self,
        terrain: TerrainMap,
        vehicle: VehicleParams,
        start: tuple[float, float, float],
        goal_xy: tuple[float, float],
        *,
        goal_tolerance_m: float = 2.0,
        goal_yaw_rad: float | None = None,
        goal_yaw_tolerance_rad: float | None = None,
        config: SearchConfig | None = None,
        heuristic_grid: np.ndarray | None = None,
        initial_capacity: int = 1 << 16,
        region: np.ndarray | None = None,
    ) -> None:
        self.terrain = terrain
        self.vehicle = vehicle
        self.config = config or SearchConfig()
        self.params = kernel_params(vehicle, terrain)
        self.start = (float(start[0]), float(start[1]), float(start[2]))
        self.goal_xy = (float(goal_xy[0]), float(goal_xy[1]))
        self.goal_yaw_rad = goal_yaw_rad
        self.goal_yaw_tolerance_rad = goal_yaw_tolerance_rad
        self.steering_rad = np.linspace(-vehicle.max_steering_rad, vehicle.max_steering_rad,
                                        self.config.n_steering) \
            if self.config.n_steering > 1 else np.zeros(1)
        self.cfg = self._config_vector(goal_tolerance_m, goal_yaw_rad, goal_yaw_tolerance_rad,
                                       heuristic_grid is not None)
        grid = heuristic_grid if heuristic_grid is not None else np.zeros((1, 1))
        # The kernel takes (rows, cols, speed nodes): a per-cell grid is one speed node.
        self.grid_h = grid[:, :, None] if grid.ndim == 2 else grid
        self.primitives = core.primitive_table(self.params, self.steering_rad,
                                               self.config.primitive_length_m,
                                               self.config.substep_m)
        self.hulls = core.hull_table(self.params, self.steering_rad,
                                     self.config.primitive_length_m, self.config.substep_m)
        window = search_window(terrain, vehicle, region, self.config.primitive_length_m)
        self.grad_bound = gradient_bound_grid(terrain, vehicle, self.config.primitive_length_m,
                                              window)
        self.substep_bound = substep_bound_grid(terrain, vehicle, self.config.substep_m, window)
        self._scratch_f32 = np.empty(1, dtype=np.float32)
        self.arrays = _Arrays(initial_capacity, TableLayout.for_map(
            terrain.shape, self.config.heading_bins, self.config.velocity_bin_m_s > 0))
        self.counters = np.zeros(core.N_COUNTERS, dtype=np.int64)
        self.search_time_s = 0.0
        self._shot = ReedsSheppShot(terrain, vehicle) if self.config.analytic_every > 0 \
            else None
        self.shots = 0
        self.shot_hits = 0
        self._outcome: SearchOutcome | None = None
        self._push_start()

    def _config_vector(self, tol: float, yaw: float | None, yaw_tol: float | None,
                       use_grid: bool) -> np.ndarray:
        c = self.config
        cfg = np.zeros(core.N_CONFIG)
        cfg[core.C_ARC_M] = c.primitive_length_m
        cfg[core.C_SUBSTEP_M] = c.substep_m
        cfg[core.C_MODE] = DYNAMICS_MODES[c.dynamics]
        cfg[core.C_HEADING_BINS] = c.heading_bins
        cfg[core.C_VBIN_M_S] = c.velocity_bin_m_s
        cfg[core.C_GOAL_X], cfg[core.C_GOAL_Y] = self.goal_xy
        cfg[core.C_GOAL_Z] = self.terrain.elevation_at(*self.goal_xy)
        cfg[core.C_GOAL_TOL_M] = tol
        cfg[core.C_GOAL_YAW] = yaw if yaw is not None else 0.0
        cfg[core.C_GOAL_YAW_TOL] = yaw_tol if (yaw is not None and yaw_tol is not None) else -1.0
        cfg[core.C_WEIGHT] = c.weight
        cfg[core.C_VMAX] = max(self.vehicle.max_speed_m_s, self.vehicle.max_reverse_speed_m_s)
        cfg[core.C_DIR_CHANGE_PENALTY_S] = c.direction_change_penalty_s
        cfg[core.C_REVERSE_MULTIPLIER] = c.reverse_multiplier
        cfg[core.C_ALLOW_REVERSE] = 1.0 if c.allow_reverse else 0.0
        cfg[core.C_USE_GRID_H] = 1.0 if use_grid else 0.0
        cfg[core.C_MIN_SPEED_M_S] = c.min_speed_m_s
        return cfg

    def _push_start(self) -> None:
        a, k = self.arrays, self.counters
        x, y, yaw = self.start
        a.nodes[0] = (x, y, yaw, 0.0, 0.0, -1, 1, self.config.n_steering // 2, 0, 0)
        k[core.K_NODES] = 1
        i, j, local = key_parts(x, y, yaw, 0.0, 1, self.terrain.resolution_m,
                                self.config.heading_bins, self.config.velocity_bin_m_s)
        slot, k[core.K_PAGES] = claim_slot(a.table.tile_dir, a.layout, 0, i, j, local)
        a.table.pool[slot] = 0
        h = core.heuristic_s(self.terrain.elevation_m, self.terrain.resolution_m, self.cfg,
                             self.grid_h, x, y, 0.0)
        k[core.K_HEAP] = open_set.push(a.heap, 0, open_set.make_key(self.config.weight * h, 0))

    # --- running ------------------------------------------------------------------------
    def run(self, should_stop: Callable[[], bool] | None = None,
            target_batch_s: float = 0.005, memory_limit_bytes: float = math.inf
            ) -> SearchOutcome:
        """Search until the goal, exhaustion, ``should_stop()`` returning True (status
        ``"timeout"``) or the node arrays outgrowing ``memory_limit_bytes`` (status
        ``"memory"``), checked between batches sized to take about ``target_batch_s``."""
        if self._outcome is not None:
            return self._outcome
        elev, obst, valid, res = self.terrain.grids()
        clearance = self.terrain.clearance_m() if self.config.clearance_shortcut \
            else np.empty((0, 0), dtype=np.float32)
        a, k = self.arrays, self.counters
        budget = min(self.config.batch_expansions, 256)
        next_shot = self.config.analytic_every
        while True:
            if should_stop is not None and should_stop():
                return SearchOutcome("timeout")
            if self._shot is not None:
                if k[core.K_EXPANDED] >= next_shot:
                    node = int(k[core.K_LAST_EXPANDED])
                    d = self._distance_to_goal_m(node)
                    if d <= _SHOT_RANGE_M:
                        self._outcome = self._try_shot(node)
                        if self._outcome is not None:
                            return self._outcome
                    next_shot = k[core.K_EXPANDED] + max(1, int(
                        self.config.analytic_every * min(1.0, d / _SHOT_RANGE_M)))
                budget = max(1, min(budget, int(next_shot - k[core.K_EXPANDED])))
            t0 = time.perf_counter()
            code = core.search_batch(
                elev, obst, valid, clearance, self.grad_bound, self.substep_bound, res,
                self.params, self.cfg, self.primitives, self.hulls, self.grid_h, a.nodes, a.heap,
                a.table.tile_dir, a.table.pool, a.layout, k,
                self._scratch_f32, self._scratch_f32.view(np.uint32), budget)
            elapsed = time.perf_counter() - t0
            self.search_time_s += elapsed
            if code == core.BATCH_NEED_ROOM:
                a.grow(k, 2 * len(self.steering_rad))
                if a.nbytes > memory_limit_bytes:
                    return SearchOutcome("memory")
            elif code == core.BATCH_GOAL:
                self._outcome = self._build_outcome(int(k[core.K_GOAL_NODE]))
                return self._outcome
            elif code == core.BATCH_EXHAUSTED:
                self._outcome = SearchOutcome("exhausted")
                return self._outcome
            elif elapsed > 0:
                # Keep batches near target_batch_s so termination is checked often.
                scale = target_batch_s / elapsed
                budget = int(min(max(budget * min(max(scale, 0.5), 2.0), 16),
                                 self.config.batch_expansions * 64))

    # --- analytic expansion ---------------------------------------------------------------
    def _shot_goal(self, x: float, y: float) -> tuple[float, float, float]:
        """The pose a shot aims at: the goal centre, with the goal's heading when it has one,
        else the bearing from ``(x, y)`` to the goal (so an open approach is straight)."""
        gx, gy = self.goal_xy
        yaw = self.goal_yaw_rad if self.goal_yaw_tolerance_rad is not None \
            else math.atan2(gy - y, gx - x)
        return gx, gy, yaw

    def _distance_to_goal_m(self, node: int) -> float:
        rec = self.arrays.nodes[node]
        return math.hypot(float(rec["x"]) - self.goal_xy[0], float(rec["y"]) - self.goal_xy[1])

    def _try_shot(self, node: int) -> SearchOutcome | None:
        """A Reeds–Shepp shot from ``node`` to the goal: the search's outcome when it drives
        into the goal region, else None."""
        self.shots += 1
        rec = self.arrays.nodes[node]
        x, y, yaw = float(rec["x"]), float(rec["y"]), float(rec["yaw"])
        state = (x, y, yaw, float(rec["v"]), int(rec["dir"]),
                 float(self.steering_rad[rec["steer"]]))
        driven = drive_shot(self._shot, self.terrain, state, self._shot_goal(x, y),
                            DYNAMICS_MODES[self.config.dynamics], self.config.substep_m,
                            self.config.min_speed_m_s, self.config.primitive_length_m)
        if driven is None:
            return None
        ex, ey, eyaw, _ = driven[-1][5]
        if not core.is_goal(self.cfg, ex, ey, eyaw):
            return None
        self.shot_hits += 1
        segments, moves = self._chain(node)
        for kind, steer, d, arc_m, t, end in driven:
            segments.append(Segment(steer, float(-d if kind in ("stop", "brake") else d), t,
                                    end))
            moves.append((kind, steer, d, arc_m))
        cost = float(rec["g"]) + sum(t for _, _, _, _, t, _ in driven)
        return SearchOutcome("exact", segments, cost, moves)

    def _build_outcome(self, goal_node: int) -> SearchOutcome:
        segments, moves = self._chain(goal_node)
        return SearchOutcome("exact", segments, float(self.arrays.nodes["g"][goal_node]), moves)

    def _chain(self, goal_node: int
               ) -> tuple[list[Segment], list[tuple[str, float, int, float]]]:
        """The segments and manoeuvres from the start to ``goal_node``, re-driven."""
        a = self.arrays
        chain = []
        n = goal_node
        parent_of = a.nodes["parent"]
        while n >= 0:
            chain.append(n)
            n = int(parent_of[n])
        chain.reverse()
        elev, obst, valid, res = self.terrain.grids()
        segments: list[Segment] = []
        moves: list[tuple[str, float, int, float]] = []
        mode = DYNAMICS_MODES[self.config.dynamics]
        # (The chain's fields as Python lists, read once: a record's fields one by one cost
        # more than re-driving its primitive.)
        rec = a.nodes[np.array(chain, dtype=np.int64)]
        xs, ys, yaws, vs = (rec[k].tolist() for k in ("x", "y", "yaw", "v"))
        dirs, steers = rec["dir"].tolist(), rec["steer"].tolist()
        steering = self.steering_rad.tolist()
        for k in range(1, len(chain)):
            d0, d1 = dirs[k - 1], dirs[k]
            x, y, yaw, v = xs[k - 1], ys[k - 1], yaws[k - 1], vs[k - 1]
            steer1 = steering[steers[k]]
            if d1 != d0 and v > 0.0:
                steer0 = steering[steers[k - 1]]
                st, x, y, yaw, t_stop = simulate_stop(
                    elev, obst, valid, res, self.params, x, y, yaw, v, d0, steer0,
                    self.config.substep_m)
                segments.append(Segment(steer0, float(-d0), t_stop, (x, y, yaw, 0.0)))
                moves.append(("stop", steer0, d0, 0.0))
                v = 0.0
            cap = float(self.primitives[core.T_VCAP, 0 if d1 > 0 else 1, steers[k]])
            if v > cap:
                # Slowed to the arc's side-force cap along the current arc first (the search
                # did the same, see search_core).
                steer0 = steering[steers[k - 1]]
                st, x, y, yaw, t_brake = simulate_brake(
                    elev, obst, valid, res, self.params, x, y, yaw, v, d0, steer0,
                    self.config.substep_m, cap)
                assert st == OK, "a stored braking no longer simulates"
                segments.append(Segment(steer0, float(-d0), t_brake, (x, y, yaw, cap * d0)))
                moves.append(("brake", steer0, d0, cap))
                v = cap
            st, x1, y1, yaw1, v1, t1, _ = simulate_arc(
                elev, obst, valid, res, self.params, x, y, yaw, v, d1, steer1,
                self.config.primitive_length_m, self.config.substep_m, mode)
            assert st == OK, "a stored edge no longer simulates"
            segments.append(Segment(steer1, float(d1), t1, (x1, y1, yaw1, v1 * d1)))
            moves.append(("drive", steer1, d1, self.config.primitive_length_m))
        return segments, moves

    # --- reporting ----------------------------------------------------------------------
    def expanded_xy(self, max_points: int | None = None) -> np.ndarray:
        """``(n, 2)`` local positions (m) of expanded nodes, regularly subsampled to at most
        ``max_points``."""
        a = self.arrays
        n = int(self.counters[core.K_NODES])
        closed = np.flatnonzero(a.nodes["flag"][:n] == core.FLAG_CLOSED)
        if max_points is not None and closed.size > max_points:
            closed = closed[:: int(math.ceil(closed.size / max_points))]
        return np.column_stack([a.nodes["x"][closed], a.nodes["y"][closed]])


    def statistics(self) -> dict[str, float | int]:
        """Expanded nodes, generated children, pruned children by reason, open-set peak,
        search time (s) and the memory the search arrays hold (bytes)."""
        k = self.counters
        return {
            "expanded_nodes": int(k[core.K_EXPANDED]),
            "generated_children": int(k[core.K_GENERATED]),
            "stored_nodes": int(k[core.K_NODES]),
            "pruned_stall": int(k[core.K_PRUNE_STALL]),
            "pruned_obstacle": int(k[core.K_PRUNE_OBSTACLE]),
            "pruned_off_map": int(k[core.K_PRUNE_OFFMAP]),
            "pruned_invalid_cell": int(k[core.K_PRUNE_INVALID]),
            "pruned_cannot_stop": int(k[core.K_PRUNE_CANNOT_STOP]),
            "pruned_runaway": int(k[core.K_PRUNE_RUNAWAY]),
            "pruned_side_force": int(k[core.K_PRUNE_LATERAL]),
            "pruned_tip_over": int(k[core.K_PRUNE_TIP_OVER]),
            "pruned_step": int(k[core.K_PRUNE_STEP]),
            "pruned_surface_cap": int(k[core.K_PRUNE_SURFACE_CAP]),
            "pre_brakes": int(k[core.K_PRE_BRAKES]),
            "pruned_unreachable": int(k[core.K_PRUNE_UNREACHABLE]),
            "pruned_closed": int(k[core.K_PRUNE_CLOSED]),
            "pruned_worse": int(k[core.K_PRUNE_WORSE]),
            "replaced_open": int(k[core.K_REPLACED]),
            "open_set_peak": int(k[core.K_HEAP_PEAK]),
            "search_time_s": self.search_time_s,
            "search_memory_bytes": self.arrays.nbytes,
            "analytic_shots": self.shots,
            "analytic_hits": self.shot_hits,
            "closest_approach_m": self.closest_approach_m(),
        }

    def closest_approach_m(self) -> float:
        """2-D distance (m) from the goal centre of the closest node the search reached (how
        close a search that found nothing came)."""
        n = int(self.counters[core.K_NODES])
        if n == 0:
            return math.nan
        nodes = self.arrays.nodes[:n]
        gx, gy = self.goal_xy
        return float(np.sqrt(np.min((nodes["x"] - gx) ** 2 + (nodes["y"] - gy) ** 2)))


def retime(terrain: TerrainMap, vehicle: VehicleParams, start: tuple[float, float, float],
           outcome: SearchOutcome, dt_max_s: float, repair: bool = True
           ) -> tuple[list[Segment], str | None]:
    """Re-time a found path with the time-domain propagator that will replay it.

    The search's durations come from its own dynamics mode (the paper's one slope per
    primitive is several percent off from rest on a slope) and its own substeps, so replayed
    open loop they drift off the planned primitives within a few dozen. Here each manoeuvre
    gets the duration for which :func:`~ompl_terrain.vehicle.propagate.propagate_control`,
    stepped at ``dt_max_s`` exactly as re-simulation steps it, covers the primitive's arc
    (or, for a stop, comes to rest), chaining the true speeds from the start. Returns
    ``(segments, None)``, or ``(segments so far, reason)`` when a manoeuvre fails on the real
    terrain (a stall or a collision the search's model did not see). Where the true speed at
    the start of an arc is above the arc's side-force cap (the paper mode's one slope per
    primitive can misjudge it), a brake to the cap along the current arc is inserted first
    (``Segment.inserted``). With ``repair``, a primitive that fails on a speed-dependent
    limit (a side force, a wheel unloaded, a surface cap) is retried after the arc before it
    is driven again with its end braked, on the same circle
    (:func:`~ompl_terrain.planners.replay_repair.braked_arc`; the brake ``inserted``). A
    braking the search planned after a primitive on its circle (to the next arc's cap, or
    a stop) is re-timed with that primitive so that it ends where the search's ended
    (:func:`~ompl_terrain.planners.replay_repair.braked_end`), not wherever the replay's
    speed takes it.
    """
    elev, obst, valid, res = terrain.grids()
    p = kernel_params(vehicle, terrain)
    x, y, yaw = start
    v = 0.0
    out: list[Segment] = []
    last_steer = 0.0
    # The last primitive's place in ``out``, its start state and (δ, direction, arc, guess):
    # what a repair drives again.
    last_drive: tuple[int, tuple[float, float, float, float],
                      tuple[float, int, float, float]] | None = None
    planned_end = (x, y, yaw, 0.0)  # the search's state after the last manoeuvre
    for (kind, steer, direction, arc_m), guess in zip(outcome.moves, outcome.segments,
                                                      strict=True):
        if kind == "drive" and v * direction > 0.0:
            cap = arc_speed_cap_of(p, direction, steer)
            if abs(v) > cap:
                # The true speed here is above the arc's side-force cap (the paper mode's one
                # slope per primitive misjudged it): brake to the cap along the current arc
                # first, as the search does where it sees the need.
                u = float(-direction)
                st, duration = time_to_drive(
                    elev, obst, valid, res, p, x, y, yaw, v, last_steer, u, 0.0, dt_max_s,
                    0.1, cap)
                if st != OK:
                    return out, f"brake {len(out)}: {STATUS_NAMES[st]}"
                st, x, y, yaw, v = propagate_control(
                    elev, obst, valid, res, p, x, y, yaw, v, last_steer, u, duration, dt_max_s)
                if st != OK:
                    return out, f"brake {len(out)}: {STATUS_NAMES[st]}"
                out.append(Segment(last_steer, u, duration, (x, y, yaw, v), inserted=True))
        last_steer = steer
        # A "brake" move slows to the speed in its arc_m slot (the next arc's cap).
        braking = kind in ("stop", "brake")
        u = float(-direction) if braking else float(direction)
        arc = 0.0 if braking else arc_m * direction
        target = arc_m if kind == "brake" else 0.0
        if braking and last_drive is not None and last_drive[0] == len(out) - 1 \
                and last_drive[2][:2] == (steer, direction):
            # The braking after a primitive on its circle: re-timed with it, to end where
            # the search's ended (replay_repair.braked_end), not wherever the replay's speed
            # takes it.
            _, before, (_, _, arc0_m, guess0_s) = last_drive
            total_m = arc0_m + arc_between(p, steer, planned_end, guess.end_state) * direction
            fit = braked_end(elev, obst, valid, res, p, before, steer, direction, arc0_m,
                             guess0_s, total_m, target, dt_max_s)
            if fit is not None:
                out.pop()
                out += [Segment(s_, u_, t_, e_) for s_, u_, t_, e_ in fit]
                x, y, yaw, v = fit[-1][3]
                last_drive = None
                planned_end = guess.end_state
                continue
        st, duration = time_to_drive(elev, obst, valid, res, p, x, y, yaw, v, steer,
                                              u, arc, dt_max_s, guess.duration_s, target)
        if st == OK:
            st, x1, y1, yaw1, v1 = propagate_control(elev, obst, valid, res, p, x, y, yaw, v,
                                                     steer, u, duration, dt_max_s)
        if st != OK and kind == "drive" and st in SPEED_LIMITED and repair \
                and last_drive is not None and last_drive[0] == len(out) - 1:
            # Faster here than the search had it (its paper model's speeds, or a drift of the
            # replay over thousands of primitives): the arc before, its end braked
            # (replay_repair).
            _, before, prev = last_drive
            fixed = braked_arc(elev, obst, valid, res, p, before, prev,
                               (steer, direction, arc_m, guess.duration_s), dt_max_s)
            if fixed is not None:
                out.pop()
                (s0, u0, t0, e0), (s1, u1, t1, e1), (_, _, duration, (x1, y1, yaw1, v1)) = fixed
                out.append(Segment(s0, u0, t0, e0))
                out.append(Segment(s1, u1, t1, e1, inserted=True))
                x, y, yaw, v = e1  # (where the failing primitive now starts)
                st = OK
        if st != OK:
            return out, f"{kind} {len(out)}: {STATUS_NAMES[st]}"
        last_drive = (len(out), (x, y, yaw, v), (steer, direction, arc_m, guess.duration_s)) \
            if kind == "drive" else None
        x, y, yaw, v = x1, y1, yaw1, v1
        planned_end = guess.end_state
        out.append(Segment(steer, u, duration, (x, y, yaw, v)))
    return out, None
