"""The band of near-fastest coarse routes on a downsampled grid, and the corridor around it
that the Hybrid-A* searches.

On a large map the guidance grid is the first path's largest cost: a Dijkstra over every cell
of the map (0.35 s per million cells), most of them nowhere near the route. The hierarchical
step here plans first on a coarse grid (``cell_m`` cells: 1/64 of the cells at 8 m on a 1 m
map) with the steady-state guidance's edge times (:mod:`ompl_terrain.planners.heuristics`):
two searches, from the goal and from the start, give each block the time of the fastest
coarse route through it, and the band is every block within ``margin`` of the fastest (the
"ellipse" of near-optimal routes), widened by ``half_width_m`` on each side. The planner then
builds its guidance grids only over that corridor and prunes every state outside it (an
infinite heuristic), so the grid's work and the search's both shrink with the band.

The corridor is a restriction, never a claim: the search still checks every motion over the
full-resolution map. When the corridor holds no route (its grid does not reach the start, or
the search exhausts it), :class:`~ompl_terrain.planners.hybrid_astar.HybridAStar` widens it
(doubling its margin and half width) and finally searches the whole map."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
from scipy import ndimage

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
    whole = pad == ((0, 0), (0, 0))  # (no partial blocks: np.pad would only copy)
    all_valid = whole and bool(terrain.valid.all())  # (padding adds invalid cells)
    free = terrain.valid & ~terrain.obstacle
    free = free if whole else np.pad(free, pad)
    valid = terrain.valid if whole else np.pad(terrain.valid, pad)
    elev = terrain.elevation_m if whole else np.pad(terrain.elevation_m, pad, mode="edge")
    blocks = (r, factor, c, factor)
    # (When every cell is valid, the same sums as over np.where(valid, elev, 0): the same
    # values, without that pass over the map; and every block counts factor² valid cells.)
    n_valid = np.full((r, c), factor * factor, dtype=np.intp) if all_valid \
        else valid.reshape(blocks).sum(axis=(1, 3))
    z_sum = (elev if all_valid else np.where(valid, elev, 0.0)).reshape(blocks).sum(axis=(1, 3))
    elevation = z_sum / np.maximum(n_valid, 1)
    empty = n_valid == 0
    if empty.any():  # (blocks of no valid cell: the mean of their edge-filled heights)
        elevation = np.where(empty, elev.reshape(blocks).mean(axis=(1, 3)), elevation)
    # The fine cells of each block: factor² but in the last row and column of blocks.
    n_fine = np.outer(np.minimum(rows - factor * np.arange(r), factor),
                      np.minimum(cols - factor * np.arange(c), factor))
    # (Without obstacles the free cells are the valid ones: their count is n_valid.)
    n_free = n_valid if not terrain.obstacle.any() else free.reshape(blocks).sum(axis=(1, 3))
    passable = n_free >= COARSE_FREE_SHARE * n_fine
    return np.ascontiguousarray(elevation), passable


def _block_majority(codes: np.ndarray, factor: int) -> np.ndarray:
    """The most frequent class code of each ``factor`` x ``factor`` block (``uint8``)."""
    rows, cols = codes.shape
    r, c = -(-rows // factor), -(-cols // factor)
    padded = np.pad(codes, ((0, r * factor - rows), (0, c * factor - cols)), mode="edge")
    blocks = padded.reshape(r, factor, c, factor)
    counts = np.stack([(blocks == k).sum(axis=(1, 3)) for k in range(int(codes.max()) + 1)])
    return counts.argmax(axis=0).astype(np.uint8)


def coarse_route_times(terrain: TerrainMap, vehicle: VehicleParams,
                       start_xy: tuple[float, float], goal_xy: tuple[float, float],
                       cell_m: float = 8.0) -> tuple[np.ndarray, float, int] | None:
    """``(through_s, best_s, factor)`` on the coarse grid of ``factor`` x ``factor`` blocks:
    per block c, the time T(start -> c) + T(c -> goal) (s) of the fastest coarse route from
    the start to the goal through it, and the fastest route's time T*. None when the coarse
    grid finds no route (the caller then searches the whole map). The blocks with
    ``through_s <= (1 + margin) best_s`` are the band of routes within ``margin`` of the
    coarse optimum.

    A band, not one route: the coarse grid averages the heights of a block and knows none
    of the fine tilt walls, so its best route is often not the fine one (on the 1 km
    ``slovenia_hill`` it takes another valley, 12 % slower for the vehicle); a band keeps
    every route near it. T(c -> goal) is the steady-state guidance's backward search;
    T(start -> c), the same search from the start over the mirrored heights (a step's rise
    on -z, driven backwards, is its rise on z driven forwards)."""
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
    ground = ground_table(vehicle, terrain)
    to_goal = grid_costs(elevation, codes, res * factor, vehicle, gi, gj, EDGE_STEADY_SPEED,
                         ground=ground)
    best_s = to_goal[si, sj]
    if not math.isfinite(best_s):
        return None
    from_start = grid_costs(np.ascontiguousarray(-elevation), codes, res * factor, vehicle,
                            si, sj, EDGE_STEADY_SPEED, ground=ground)
    # With surface classes the search from the start times each step on the ground of the
    # block it ends on (the backward search's convention: the block it starts from, seen
    # the other way round), so the two fastest times differ by a few per cent; the larger
    # keeps every block of both fastest routes in the band. (Equal without a layer.)
    best_s = max(float(best_s), float(from_start[gi, gj]))
    return to_goal + from_start, best_s, factor


def corridor_mask(terrain: TerrainMap, blocks: np.ndarray, factor: int,
                  half_width_m: float, points_xy: tuple[tuple[float, float], ...] = ()
                  ) -> np.ndarray:
    """Boolean mask over ``terrain``'s cells within about ``half_width_m`` of the coarse
    ``blocks`` (a boolean grid of ``factor`` x ``factor`` blocks; whole blocks, so up to one
    block wider), plus the cells of ``points_xy`` (the start and goal)."""
    rows, cols = terrain.shape
    radius = max(1, int(math.ceil(half_width_m / (terrain.resolution_m * factor))))
    # Every block within ``radius`` blocks of a marked one (a disc's dilation, by distance).
    wide = ndimage.distance_transform_edt(~blocks) <= radius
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
              min_map_cells: int, margin: float = 0.02
              ) -> Iterator[tuple[float | None, np.ndarray | None]]:
    """The regions to search in turn, ``(half_width_m, mask)``: the coarse band of routes
    within ``margin`` of the coarse optimum (:func:`coarse_route_times`) widened by
    ``half_width_m``, then with the margin and the width doubled, again and again while the
    width is narrower than the map, then ``(None, None)``, the whole map. Only
    ``(None, None)`` when corridors are off (``half_width_m`` 0), the map has fewer than
    ``min_map_cells`` cells, or the coarse grid finds no route."""
    rows, cols = terrain.shape
    found = None
    if half_width_m > 0 and rows * cols >= min_map_cells:
        found = coarse_route_times(terrain, vehicle, start_xy, goal_xy, cell_m)
    if found is not None:
        through_s, best_s, factor = found
        span_m = max(rows, cols) * terrain.resolution_m
        width_m, share = half_width_m, margin
        while width_m < span_m:
            # (the start's and goal's blocks are in every band: through_s there is at most
            # best_s)
            band = through_s <= (1.0 + share) * best_s
            mask = corridor_mask(terrain, band, factor, width_m, (start_xy, goal_xy))
            if mask.all():
                break
            yield width_m, mask
            width_m, share = 2.0 * width_m, 2.0 * share
    yield None, None
