"""Plumbing shared by the grid heuristics' backward searches: the 8-neighbourhood, the
goal cell, the heap, and running a search in batches so that OMPL's termination condition is
checked every few milliseconds while a grid is built."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ompl_terrain.terrain.map import TerrainMap

# Row and column offsets of the 8 neighbours.
DI = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
DJ = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


class HeuristicInterrupted(Exception):
    """The caller's ``should_stop`` returned True while a heuristic grid was being built."""


# Grid-search steps between two calls of should_stop: a few milliseconds of work.
POPS_PER_BATCH = 8192


def _stop_if_asked(should_stop: Callable[[], bool] | None) -> None:
    if should_stop is not None and should_stop():
        raise HeuristicInterrupted("time limit reached while building the heuristic grid")


def drain(batch: Callable[[int], int], size: int, should_stop: Callable[[], bool] | None
          ) -> None:
    """Call ``batch(size) -> size`` until the queue is empty (size 0), checking
    ``should_stop`` in between (OMPL's termination condition: the grid counts against the
    planner's limit)."""
    while size > 0:
        _stop_if_asked(should_stop)
        size = batch(size)


def full(shape: tuple[int, ...], value: float, should_stop: Callable[[], bool] | None
         ) -> np.ndarray:
    """``np.full(shape, value)``, filled a few MB at a time with ``should_stop`` checked in
    between: first writes fault pages in at about 0.6 GB/s on these machines, so the 350 MB
    momentum grid of a 2 km map takes 0.6 s to fill."""
    out = np.empty(shape)
    rows = out.reshape(shape[0], -1)
    step = max(1, (1 << 19) // max(rows.shape[1], 1))  # rows per 4 MB
    for r in range(0, shape[0], step):
        _stop_if_asked(should_stop)
        rows[r:r + step] = value
    return out


def start_heap(n_cells: int, goal_index: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid searches' heap, holding the goal. Lazy deletion pushes a cell at most once
    per neighbour that becomes final, so 8 per cell always fits (np.empty: only the part in
    use becomes resident)."""
    hf = np.empty(n_cells * 8 + 16)
    hi = np.empty(n_cells * 8 + 16, dtype=np.int64)
    hf[0] = 0.0
    hi[0] = goal_index
    return hf, hi


def passable_and_goal(terrain: TerrainMap, goal_xy: tuple[float, float],
                      region: np.ndarray | None = None) -> tuple[np.ndarray, int, int]:
    """``(passable, goal row, goal col)``: the cells a grid search may enter (valid and free
    of obstacles, inside ``region`` when one is given, and the goal's cell whatever it holds)
    and the goal's cell, clamped to the map. ``passable`` is ``uint8``: 0 where the search
    may not go, else ``1 +`` the cell's surface class (1 everywhere on a map without a
    surface layer), the encoding of :mod:`ompl_terrain.vehicle.surface`."""
    i, j = terrain.cell_of_local(*goal_xy)
    rows, cols = terrain.shape
    gi, gj = min(max(i, 0), rows - 1), min(max(j, 0), cols - 1)
    free = terrain.valid & ~terrain.obstacle
    if region is not None:
        free &= region
    ground = terrain.grids()[2]  # the kernels' grid: 0 invalid, 1 + class
    passable = np.ascontiguousarray(np.where(free, ground, 0), dtype=np.uint8)
    passable[gi, gj] = max(int(ground[gi, gj]), 1)  # (an invalid goal cell: class 0)
    return passable, gi, gj


