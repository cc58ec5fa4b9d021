"""Compile the Hybrid-A*'s kernels before a timed solve.

numba compiles a kernel on its first call: about 15 s for the search in a cold process, about
1 s from the on-disk cache. OMPL times a planner's ``solve`` against the limit but not its
``setup``, so :meth:`HybridAStar.setup <ompl_terrain.planners.hybrid_astar.HybridAStar.setup>`
calls :func:`warm_up`, which runs every kernel the configured search will run on a tiny flat
map. Once they are compiled it costs about a millisecond.
"""

from __future__ import annotations

import math

from ompl_terrain.planners.corridor import coarse_route
from ompl_terrain.planners.heuristics import build_heuristic_grid
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig, retime
from ompl_terrain.terrain.synthetic import flat
from ompl_terrain.vehicle import dynamics
from ompl_terrain.vehicle.params import VehicleParams


def warm_up(config: SearchConfig, vehicle: VehicleParams) -> list[str]:
    """Plan 9 m across a 16 m flat map with ``config`` (and, for the anytime mode, with the
    heuristic its improvements use), re-timing the path as ``solve`` does. Returns each
    query's outcome (``"exact"`` unless the vehicle cannot drive on flat ground at all)."""
    terrain = flat(width_m=16.0, height_m=16.0)
    start, goal, tolerance_m = (3.0, 8.0, 0.0), (12.0, 8.0), 2.0
    heuristics = {config.heuristic} | ({config.anytime_heuristic} if config.anytime else set())
    outcomes = []
    for heuristic in sorted(heuristics):
        grid = build_heuristic_grid(heuristic, terrain, vehicle, goal, tolerance_m,
                                    config.guidance_scale)
        search = HybridAStarSearch(terrain, vehicle, start, goal, goal_tolerance_m=tolerance_m,
                                   config=config, heuristic_grid=grid)
        outcome = search.run()
        if outcome.status == "exact" and config.retime:
            retime(terrain, vehicle, start, outcome, math.inf)
        outcomes.append(outcome.status)
    # The corridor's coarse route (used on large maps only).
    coarse_route(terrain, vehicle, start[:2], goal, config.corridor_cell_m)
    # A straight plan on flat ground never brakes for an arc's speed cap: compile the braking
    # the path's chain and its re-timing call, and the cap, here too.
    elev, obst, valid, res = terrain.grids()
    p = vehicle.as_array()
    dynamics.simulate_brake(elev, obst, valid, res, p, 3.0, 8.0, 0.0, 3.0, 1, 0.0,
                            config.substep_m, 1.0)
    dynamics.arc_speed_cap_of(p, 1, vehicle.max_steering_rad)
    dynamics.time_to_drive(elev, obst, valid, res, p, 3.0, 8.0, 0.0, 3.0, 0.0, -1.0, 0.0,
                           math.inf, 0.1, 1.0)
    return outcomes
