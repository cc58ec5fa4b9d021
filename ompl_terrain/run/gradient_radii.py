"""The radii (m) whose terrain-gradient bounds a Hybrid-A* search asks of its map.

``ompl-terrain prepare`` caches those bounds per tile
(:mod:`ompl_terrain.terrain.tile_grids`) before any plan has run, so it must know the radii:
they follow from the vehicle (its wheels' reach), the search's parameters (primitive and
substep lengths) and the resolution. Rather than restate those formulas, this runs the
planner itself once on a small flat map and records the radii it asks for.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.run.plan import plan
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams

PROBE_SIDE_M = 60.0
"""Side of the flat probe map (m): room for a short plan of the default car."""


def search_radii(vehicle: VehicleParams, resolution_m: float,
                 planner_params: Mapping[str, object] | None = None) -> tuple[float, ...]:
    """The radii (m, sorted) of the gradient bounds Hybrid-A* with ``planner_params`` asks
    for on a map of ``resolution_m``, found by planning across a flat probe map."""
    cells = max(int(round(PROBE_SIDE_M / resolution_m)), 8)
    asked: set[float] = set()

    def record(_terrain: TerrainMap, radius_m: float) -> None:
        asked.add(round(float(radius_m), 6))
        return None

    flat = TerrainMap(np.zeros((cells, cells)), np.zeros((cells, cells), bool),
                      np.ones((cells, cells), bool), resolution_m, name="probe")
    flat = dataclasses.replace(flat, gradient_source=record)
    side = cells * resolution_m
    problem = TerrainProblem(flat, vehicle, (0.3 * side, 0.5 * side, 0.0),
                             (0.7 * side, 0.5 * side), goal_tolerance_m=2.0)
    plan(problem, "hybrid_astar", time_limit_s=30.0, seed=0, smooth=False,
         planner_params={"anytime": False, **(planner_params or {})})
    return tuple(sorted(asked))
