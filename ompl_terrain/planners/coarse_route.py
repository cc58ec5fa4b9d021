"""The coarse route over a whole region: a grid search on a mosaic's decimated view.

The first phase of the out-of-core plan (:mod:`ompl_terrain.run.mosaic_plan`): on the
:class:`~ompl_terrain.terrain.overview.DecimatedView` (8 m cells: a 20 x 20 km mosaic is
6.25 M of them) the same backward Dijkstra as the corridor's
(:func:`~ompl_terrain.planners.heuristics.grid_costs`, steady-state edge times from the
cells' mean elevations) gives every cell its time to the goal; the route is the descent of
that field from the start's cell. A cell is passable when at least
:data:`~ompl_terrain.planners.corridor.COARSE_FREE_SHARE` of its fine cells are valid and
free. The fine cells' mean slope is not a wall: a block steeper on average than the vehicle
climbs at steady state (9.6 degrees for the default car) can still be crossed along its
contours, and a quarter of ``slovenia_hill``'s blocks are; the edge times between the blocks'
mean elevations wall the coarse steps it cannot climb.

The route only places the fine search's windows: every motion is still searched and checked
over the full-resolution map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ompl_terrain.errors import ProblemError
from ompl_terrain.planners.corridor import COARSE_FREE_SHARE
from ompl_terrain.planners.heuristics import EDGE_STEADY_SPEED, grid_costs, ground_table
from ompl_terrain.terrain.overview import DecimatedView
from ompl_terrain.vehicle.params import VehicleParams


@dataclass(frozen=True)
class CoarseRoute:
    """The fastest coarse route, start to goal."""

    xy: np.ndarray
    """``(n, 2)`` points (m, the mosaic's CRS): the start, the centres of the coarse cells
    the route crosses, the goal."""
    time_s: float
    """Its steady-state travel time on the coarse grid (s)."""
    cells: int
    """Coarse cells of the grid searched."""

    @property
    def length_m(self) -> float:
        """Horizontal length of the route (m)."""
        return float(np.hypot(*np.diff(self.xy, axis=0).T).sum())

    def arc_lengths(self) -> np.ndarray:
        """Distance (m) along the route to each of its points."""
        return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.xy, axis=0).T))])


def passable_cells(view: DecimatedView) -> np.ndarray:
    """Boolean grid of the view's cells a coarse route may cross (see the module doc)."""
    free = np.nan_to_num(view.valid_share) * (1.0 - np.nan_to_num(view.obstacle_share))
    return free >= COARSE_FREE_SHARE


def _filled(elevation_m: np.ndarray) -> np.ndarray:
    """Elevations with each NaN cell given its nearest valid cell's (impassable cells still
    need finite heights for the edge times of their neighbours)."""
    missing = ~np.isfinite(elevation_m)
    if not missing.any():
        return np.ascontiguousarray(elevation_m, dtype=np.float64)
    if missing.all():
        return np.zeros(elevation_m.shape)
    idx = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
    return np.ascontiguousarray(elevation_m[tuple(idx)], dtype=np.float64)


def cell_of(view: DecimatedView, x: float, y: float) -> tuple[int, int]:
    """``(row, col)`` of the view's cell holding map point ``(x, y)`` (south-up rows)."""
    rows, cols = view.shape
    i = int(math.floor((y - view.origin_y_m) / view.cell_m))
    j = int(math.floor((x - view.origin_x_m) / view.cell_m))
    if not (0 <= i < rows and 0 <= j < cols):
        raise ProblemError(f"point ({x:.2f}, {y:.2f}) is off the mosaic (its coarse grid "
                           f"spans x [{view.origin_x_m:.0f}, "
                           f"{view.origin_x_m + cols * view.cell_m:.0f}), y "
                           f"[{view.origin_y_m:.0f}, {view.origin_y_m + rows * view.cell_m:.0f}))")
    return i, j


def descend(cost_s: np.ndarray, i: int, j: int) -> list[tuple[int, int]]:
    """Cells from ``(i, j)`` down the cost field ``cost_s`` (a Dijkstra's times to its goal,
    where the cost is 0) to the goal: each step to the 8-neighbour of least cost, which on
    such a field is always lower than the cell's own."""
    rows, cols = cost_s.shape
    out = [(i, j)]
    while cost_s[i, j] > 0.0:
        best, nxt = cost_s[i, j], None
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < rows and 0 <= b < cols and cost_s[a, b] < best:
                    best, nxt = cost_s[a, b], (a, b)
        if nxt is None:  # (a plateau cannot happen with positive edge times; be safe)
            break
        i, j = nxt
        out.append(nxt)
    return out


def coarse_route(view: DecimatedView, vehicle: VehicleParams, start_xy: tuple[float, float],
                 goal_xy: tuple[float, float]) -> CoarseRoute | None:
    """The fastest route on ``view`` from ``start_xy`` to ``goal_xy`` (m, the mosaic's CRS),
    or None when the coarse grid connects them by no passable cells (the start's and the
    goal's own cells count as passable)."""
    si, sj = cell_of(view, *start_xy)
    gi, gj = cell_of(view, *goal_xy)
    passable = passable_cells(view)
    passable[si, sj] = passable[gi, gj] = True
    to_goal = grid_costs(_filled(view.elevation_m), passable, view.cell_m, vehicle, gi, gj,
                         EDGE_STEADY_SPEED, ground=ground_table(vehicle))
    time_s = float(to_goal[si, sj])
    if not math.isfinite(time_s):
        return None
    cells = descend(to_goal, si, sj)
    centres = np.array([(view.origin_x_m + (j + 0.5) * view.cell_m,
                         view.origin_y_m + (i + 0.5) * view.cell_m) for i, j in cells])
    xy = np.vstack([np.array(start_xy, float), centres[1:-1], np.array(goal_xy, float)]) \
        if len(cells) > 2 else np.array([start_xy, goal_xy], float)
    return CoarseRoute(xy=xy, time_s=time_s, cells=int(to_goal.size))
