"""Compile the Hybrid-A*'s kernels before a timed solve.

numba compiles a kernel on its first call: about 15 s for the search in a cold process, about
1 s from the on-disk cache. OMPL times a planner's ``solve`` against the limit but not its
``setup``, so :meth:`HybridAStar.setup <ompl_terrain.planners.hybrid_astar.HybridAStar.setup>`
calls :func:`warm_up`, which runs the configured search on a tiny map whose path must stop
and reverse, so that every kernel a ``solve`` can reach (arcs, braking, stops, the analytic
shot, each heuristic grid, the chain's re-drive and the re-timing) is compiled outside the
limit. It runs once per process for each configuration and vehicle (:func:`warm_up`
remembers them): its only lasting effect is the process's compiled kernels, and its outcomes
depend on its arguments alone, so a plan in legs, one search per leg, warms up once.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from ompl_terrain.planners.corridor import coarse_route_times
from ompl_terrain.planners.heuristics import build_heuristic_grid
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig, retime
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.braking import arc_speed_cap_of, simulate_brake, simulate_stop
from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.surface import kernel_params

REPLAY_STEP_S = 0.1
"""Re-timing's propagation step in the warm-up (s); any finite step compiles the same code."""

WARMED_KEYS = 16
"""(configuration, vehicle) pairs whose warm-up a process remembers (the oldest forgotten)."""

WarmUpFn = Callable[[SearchConfig, VehicleParams], list[str]]


def once_per_process(fn: WarmUpFn) -> WarmUpFn:
    """``fn`` run once per equal ``(config, vehicle)`` (both frozen, hashable dataclasses);
    later calls return a copy of the first call's outcomes. Arguments that cannot be hashed
    always run ``fn``: a plan in legs warms up once, not once per leg."""
    memo = functools.lru_cache(maxsize=WARMED_KEYS)(
        lambda config, vehicle: tuple(fn(config, vehicle)))

    @functools.wraps(fn)
    def wrapper(config: SearchConfig, vehicle: VehicleParams) -> list[str]:
        try:
            hash((config, vehicle))
        except TypeError:
            return fn(config, vehicle)
        return list(memo(config, vehicle))

    return wrapper


def reversing_corridor() -> tuple[TerrainMap, tuple[float, float, float],
                                  tuple[float, float, float]]:
    """A 40 m x 14 m map with a corridor 5 m wide on a gentle slope, and a start and goal
    (local m, rad) with the goal behind the start facing back: the path must stop and reverse
    (a three-point turn). A goal heading tolerance of about 0.35 rad makes it so."""
    obstacle = np.ones((14, 40), dtype=bool)
    obstacle[2:7, :] = False
    x = (np.arange(40) + 0.5)[None, :] * np.ones((14, 1))
    terrain = TerrainMap(0.02 * x, obstacle, np.ones(obstacle.shape, bool), 1.0,
                         name="compile-corridor")
    return terrain, (20.0, 4.5, 0.0), (14.0, 4.5, math.pi)


@once_per_process
def warm_up(config: SearchConfig, vehicle: VehicleParams) -> list[str]:
    """Run ``config``'s search (and, for the anytime mode, the one its improvements use)
    through the reversing corridor, chaining and re-timing the path as ``solve`` does.
    Returns each query's outcome (``"exact"`` unless the vehicle cannot make the turn)."""
    terrain, start, goal = reversing_corridor()
    tolerance_m = 2.0
    heuristics = {config.heuristic} | ({config.anytime_heuristic} if config.anytime else set())
    outcomes = []
    for heuristic in sorted(heuristics):
        grid = build_heuristic_grid(heuristic, terrain, vehicle, goal[:2], tolerance_m,
                                    config.guidance_scale)
        search = HybridAStarSearch(terrain, vehicle, start, goal[:2],
                                   goal_tolerance_m=tolerance_m, goal_yaw_rad=goal[2],
                                   goal_yaw_tolerance_rad=0.35, config=config,
                                   heuristic_grid=grid)
        outcome = search.run()
        if outcome.status == "exact" and config.retime:
            retime(terrain, vehicle, start, outcome, REPLAY_STEP_S)
            retime(terrain, vehicle, start, outcome, math.inf)
        outcomes.append(outcome.status)
    # The corridor's coarse routes (used on large maps only).
    coarse_route_times(terrain, vehicle, start[:2], goal[:2], config.corridor_cell_m)
    warm_up_motions(terrain, vehicle, config.substep_m)
    return outcomes


def warm_up_motions(terrain: TerrainMap, vehicle: VehicleParams, substep_m: float) -> None:
    """Compile the motion kernels a path on ``terrain`` may not reach (a stop is certain on
    the reversing corridor; braking for an arc's speed cap is not) by calling them directly:
    braking, a stop, an arc's speed cap (:func:`warm_up_braking`) and re-timing's drive
    (:func:`warm_up_retiming`)."""
    warm_up_braking(terrain, vehicle, substep_m)
    warm_up_retiming(terrain, vehicle)


def warm_up_braking(terrain: TerrainMap, vehicle: VehicleParams, substep_m: float) -> None:
    """Compile braking, a stop and an arc's speed cap, as Python calls them."""
    elev, obst, valid, res = terrain.grids()
    p = kernel_params(vehicle, terrain)
    simulate_brake(elev, obst, valid, res, p, 3.0, 4.5, 0.0, 3.0, 1, 0.0, substep_m, 1.0)
    simulate_stop(elev, obst, valid, res, p, 3.0, 4.5, 0.0, 3.0, 1, 0.0, substep_m)
    arc_speed_cap_of(p, 1, vehicle.max_steering_rad)


def warm_up_retiming(terrain: TerrainMap, vehicle: VehicleParams) -> None:
    """Compile re-timing's drive (:func:`~ompl_terrain.vehicle.drive_time.time_to_drive`,
    which runs OMPL's propagator)."""
    elev, obst, valid, res = terrain.grids()
    p = kernel_params(vehicle, terrain)
    time_to_drive(elev, obst, valid, res, p, 3.0, 4.5, 0.0, 3.0, 0.0, -1.0, 0.0, math.inf, 0.1,
                  1.0)
