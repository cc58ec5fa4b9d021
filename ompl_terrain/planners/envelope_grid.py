"""The search's bound on the terrain gradient within reach of a primitive.

The paper mode's search evaluates the envelope's wheels (tilt, steps, the roll that loads the
tyres) at every substep of a primitive, unless a bound on the terrain gradient proves their
answer cannot matter (:func:`ompl_terrain.vehicle.primitive.simulate_arc_stepped`), as Nav2's
Smac checks the full footprint only near obstacles. The body plane's slopes are mean height
differences over the wheelbase and the track, and a wheel's rise over a substep a height
difference over at most its travel, so each is at most the bound times its span (mean value
theorem). This module gives the bound per start cell.
"""

from __future__ import annotations

import math

import numpy as np

from ompl_terrain.terrain.gradient_window import CellWindow, window_of
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams


def wheel_reach_m(vehicle: VehicleParams) -> float:
    """Largest distance (m) from the centre of gravity to a wheel contact."""
    ahead = max(vehicle.wheelbase_m - vehicle.rear_to_cg_m, vehicle.rear_to_cg_m)
    return math.hypot(ahead, 0.5 * vehicle.track_width_m)


def gradient_bound_grid(terrain: TerrainMap, vehicle: VehicleParams,
                        primitive_length_m: float, window: CellWindow | None = None
                        ) -> np.ndarray:
    """``float32`` per cell: a bound on |∇z| (m/m) anywhere a wheel of a primitive starting
    in the cell can touch (the primitive's arc plus the wheels' reach plus the cell); with
    ``window`` (cells), over the window only and ``inf`` (no bound) elsewhere
    (:meth:`~ompl_terrain.terrain.map.TerrainMap.max_gradient_within`)."""
    reach = primitive_length_m + wheel_reach_m(vehicle) + math.sqrt(2.0) * \
        terrain.resolution_m
    return terrain.max_gradient_within(reach, window)


def substep_bound_grid(terrain: TerrainMap, vehicle: VehicleParams,
                       substep_m: float, window: CellWindow | None = None) -> np.ndarray:
    """``float32`` per cell: a bound on |∇z| (m/m) anywhere a wheel can touch over one
    substep (of horizontal arc ``substep_m``, m) that starts with the centre of gravity in
    the cell: the substep's chord plus the wheels' reach plus the cell. With the bound ``G``
    at the substep's start, the tilt at its end is at most ``G`` and a wheel's rise over it
    at most ``G`` times its travel (the mean value theorem, as for
    :func:`gradient_bound_grid`): the paper mode skips the wheels of a substep that ``G``
    proves within the tilt and step limits
    (:func:`ompl_terrain.vehicle.motion_paper._env_arc_paper`). ``window``: as for
    :func:`gradient_bound_grid`."""
    reach = substep_m + wheel_reach_m(vehicle) + math.sqrt(2.0) * terrain.resolution_m
    return terrain.max_gradient_within(reach, window)


def search_window(terrain: TerrainMap, vehicle: VehicleParams, region: np.ndarray | None,
                  primitive_length_m: float) -> CellWindow | None:
    """The cells whose bounds a search confined to ``region`` (a boolean mask over the map's
    cells: the corridor, outside which its heuristic is infinite; None: the whole map) reads:
    its nodes lie in the region, a child's braking to the arc's cap ends within the
    stopping distance at the top speed (level ground's deceleration, which the brakes also
    hold downhill), and its primitive within ``primitive_length_m`` after it; the box of
    the region widened by those and a cell. None without a region. Cells beyond are read
    as ``inf`` (no bound: the wheels checked), so a margin that fell short would cost time,
    never change a path."""
    if region is None:
        return None
    v_m_s = max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s)
    reach_m = primitive_length_m + v_m_s * v_m_s / (2.0 * vehicle.braking_decel_m_s2)
    return window_of(region, int(math.ceil(reach_m / terrain.resolution_m)) + 2)
