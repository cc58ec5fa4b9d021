"""A coarse route on a downsampled grid, and the corridor around it that the Hybrid-A* searches.

On a large map the guidance grid is the first path's largest cost: a Dijkstra over every cell
of the map (0.45 s per million cells), most of them nowhere near the route. The hierarchical
step here plans first on a coarse grid (``cell_m`` cells: 1/64 of the cells at 8 m on a 1 m
map) with the steady-state guidance's edge times (:mod:`ompl_terrain.planners.heuristics`),
follows that grid's cost downhill from the start to the goal, and widens the route by
``half_width_m`` on each side. The planner then builds its guidance grids only over that
corridor and prunes every state outside it (an infinite heuristic), so the grid's work and
the search's both scale with the route's length instead of the map's area.

The corridor is a restriction, never a claim: the search still checks every motion over the
full-resolution map. When the corridor holds no route (its grid does not reach the start, or
the search exhausts it), :class:`~ompl_terrain.planners.hybrid_astar.HybridAStar` widens it
(doubling its half width) and finally searches the whole map.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from scipy import ndimage

from ompl_terrain.planners.grid_search import DI, DJ
from ompl_terrain.planners.heuristics import EDGE_STEADY_SPEED, grid_costs, ground_table
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams

COARSE_FREE_SHARE = 0.25
"""A coarse cell is passable when at least this share of its fine cells is valid and free:
permissive on purpose (a 3 m gap in an 8 m cell of trees stays open), because a corridor
through a coarse gap that the fine grid cannot pass is detected and widened, while a gap the
coarse grid closes would only make the route longer."""


def coarse_grid(terrain: TerrainMap, factor: int) -> tuple[np.ndarray, np.ndarray]:
    """``(elevation_m, passable)`` of ``terrain`` in blocks of ``factor`` x ``factor`` cells
    (the mean elevation of a block's valid cells; the last row and column of blocks may be
    partial)."""
    rows, cols = terrain.shape
    r, c = -(-rows // factor), -(-cols // factor)
    pad = ((0, r * factor - rows), (0, c * factor - cols))
    free = np.pad(terrain.valid & ~terrain.obstacle, pad)
    valid = np.pad(terrain.valid, pad)
    elev = np.pad(terrain.elevation_m, pad, mode="edge")
    blocks = (r, factor, c, factor)
    n_valid = valid.reshape(blocks).sum(axis=(1, 3))
    z_sum = np.where(valid, elev, 0.0).reshape(blocks).sum(axis=(1, 3))
    z_all = elev.reshape(blocks).mean(axis=(1, 3))
    elevation = np.where(n_valid > 0, z_sum / np.maximum(n_valid, 1), z_all)
    n_fine = np.pad(np.ones(terrain.shape, bool), pad).reshape(blocks).sum(axis=(1, 3))
    passable = free.reshape(blocks).sum(axis=(1, 3)) >= COARSE_FREE_SHARE * n_fine
    return np.ascontiguousarray(elevation), passable


def _block_majority(codes: np.ndarray, factor: int) -> np.ndarray:
    """The most frequent class code of each ``factor`` x ``factor`` block (``uint8``)."""
    rows, cols = codes.shape
    r, c = -(-rows // factor), -(-cols // factor)
    padded = np.pad(codes, ((0, r * factor - rows), (0, c * factor - cols)), mode="edge")
    blocks = padded.reshape(r, factor, c, factor)
    counts = np.stack([(blocks == k).sum(axis=(1, 3)) for k in range(int(codes.max()) + 1)])
    return counts.argmax(axis=0).astype(np.uint8)


def coarse_route(terrain: TerrainMap, vehicle: VehicleParams, start_xy: tuple[float, float],
                 goal_xy: tuple[float, float], cell_m: float = 8.0
                 ) -> tuple[list[tuple[int, int]], int] | None:
    """The coarse route from the start to the goal, as fine-grid ``(row, col)`` block corners
    with the block size: ``(cells, factor)``. None when the coarse grid finds no route (the
    caller then searches the whole map)."""
    res = terrain.resolution_m
    factor = max(1, int(round(cell_m / res)))
    elevation, passable = coarse_grid(terrain, factor)
    rows, cols = elevation.shape
    si, sj = _clamped_cell(terrain, start_xy, factor, rows, cols)
    gi, gj = _clamped_cell(terrain, goal_xy, factor, rows, cols)
    passable[si, sj] = passable[gi, gj] = True
    codes = passable.astype(np.uint8)
    if terrain.surfaces is not None:
        # Each block drives as the class most of its cells hold.
        codes = np.where(passable, _block_majority(terrain.surfaces.codes, factor) + 1, 0)
    cost = grid_costs(elevation, codes, res * factor, vehicle, gi, gj, EDGE_STEADY_SPEED,
                      ground=ground_table(vehicle, terrain))
    if not math.isfinite(cost[si, sj]):
        return None
    # Down the cost from the start: every settled cell but the goal has a neighbour of lower
    # cost (its Dijkstra parent), so the walk ends at the goal in at most rows * cols steps.
    route = [(si, sj)]
    i, j = si, sj
    while (i, j) != (gi, gj):
        best, nxt = cost[i, j], None
        for di, dj in zip(DI, DJ, strict=True):
            a, b = i + int(di), j + int(dj)
            if 0 <= a < rows and 0 <= b < cols and cost[a, b] < best:
                best, nxt = cost[a, b], (a, b)
        if nxt is None:  # (a plateau of equal costs cannot occur with positive edge times)
            return None
        i, j = nxt
        route.append(nxt)
    return [(a * factor, b * factor) for a, b in route], factor


def corridor_mask(terrain: TerrainMap, route: list[tuple[int, int]], factor: int,
                  half_width_m: float, points_xy: tuple[tuple[float, float], ...] = ()
                  ) -> np.ndarray:
    """Boolean mask over ``terrain``'s cells within about ``half_width_m`` of the coarse
    ``route`` (whole coarse blocks, so up to one block wider), plus the cells of
    ``points_xy`` (the start and goal)."""
    rows, cols = terrain.shape
    r, c = -(-rows // factor), -(-cols // factor)
    on_route = np.zeros((r, c), bool)
    for i, j in route:
        on_route[i // factor, j // factor] = True
    radius = max(1, int(math.ceil(half_width_m / (terrain.resolution_m * factor))))
    yy, xx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    disk = xx * xx + yy * yy <= radius * radius
    wide = ndimage.binary_dilation(on_route, structure=disk)
    mask = np.repeat(np.repeat(wide, factor, axis=0), factor, axis=1)[:rows, :cols]
    mask = np.ascontiguousarray(mask)
    for x, y in points_xy:
        i, j = terrain.cell_of_local(x, y)
        mask[min(max(i, 0), rows - 1), min(max(j, 0), cols - 1)] = True
    return mask


def _clamped_cell(terrain: TerrainMap, xy: tuple[float, float], factor: int, rows: int,
                  cols: int) -> tuple[int, int]:
    i, j = terrain.cell_of_local(*xy)
    return min(max(i // factor, 0), rows - 1), min(max(j // factor, 0), cols - 1)


def corridors(terrain: TerrainMap, vehicle: VehicleParams, start_xy: tuple[float, float],
              goal_xy: tuple[float, float], half_width_m: float, cell_m: float,
              min_map_cells: int) -> Iterator[tuple[float | None, np.ndarray | None]]:
    """The regions to search in turn, ``(half_width_m, mask)``: corridors around the coarse
    route of half widths ``half_width_m``, 2x that, 4x that, ... while narrower than the map,
    then ``(None, None)``, the whole map. Only ``(None, None)`` when corridors are off
    (``half_width_m`` 0), the map has fewer than ``min_map_cells`` cells, or the coarse grid
    finds no route."""
    rows, cols = terrain.shape
    if half_width_m > 0 and rows * cols >= min_map_cells:
        found = coarse_route(terrain, vehicle, start_xy, goal_xy, cell_m)
        if found is not None:
            route, factor = found
            span_m = max(rows, cols) * terrain.resolution_m
            width = half_width_m
            while width < span_m:
                yield width, corridor_mask(terrain, route, factor, width, (start_xy, goal_xy))
                width *= 2.0
    yield None, None
