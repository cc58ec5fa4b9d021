"""Grid cell checks of the vehicle's reference point: off the map, invalid (nodata) or an
obstacle, at a point and over a substep (with the cell a diagonal step cuts through).

Positions are local metres (see :mod:`ompl_terrain.terrain.queries`); the statuses are
:mod:`ompl_terrain.vehicle.status`'.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import cell_index as _cell_index
from ompl_terrain.vehicle.status import INVALID_CELL, OBSTACLE, OFF_MAP, OK


@njit(cache=True)
def cell_status(obstacle: np.ndarray, valid: np.ndarray, res: float, x: float, y: float) -> int:
    """OK, OFF_MAP, INVALID_CELL or OBSTACLE for the vehicle's reference point at ``(x, y)``."""
    nrows, ncols = obstacle.shape
    i, j = _cell_index(res, nrows, ncols, x, y)
    if i < 0:
        return OFF_MAP
    if not valid[i, j]:
        return INVALID_CELL
    if obstacle[i, j]:
        return OBSTACLE
    return OK


@njit(cache=True, inline="always")
def _side_cells(res: float, i0: int, j0: int, i1: int, j1: int, x0: float, y0: float,
                x1: float, y1: float) -> tuple[int, int, int, int]:
    """The cells a short segment passes through on its way between two diagonal neighbours.

    Substeps are shorter than a cell, so consecutive checked points lie in the same or in
    neighbouring cells; a diagonal step crosses a third cell, and one through (or within
    rounding of) the shared corner counts as touching both, so the answer cannot flip with
    the last bit of a coordinate. Returns two cells ``(i, j, i', j')`` (the same one twice
    when only one is crossed), or ``-1`` indices when the step is not diagonal.
    """
    if i0 < 0 or i1 < 0 or i0 == i1 or j0 == j1:
        return -1, -1, -1, -1
    tx = (max(j0, j1) * res - x0) / (x1 - x0)
    ty = (max(i0, i1) * res - y0) / (y1 - y0)
    if tx < ty - 1e-9:
        return i0, j1, i0, j1
    if ty < tx - 1e-9:
        return i1, j0, i1, j0
    return i0, j1, i1, j0


@njit(cache=True, inline="always")
def _side_status(obstacle: np.ndarray, valid: np.ndarray, ia: int, ja: int, ib: int,
                 jb: int) -> int:
    if ia < 0:
        return OK
    if not (valid[ia, ja] and valid[ib, jb]):
        return INVALID_CELL
    if obstacle[ia, ja] or obstacle[ib, jb]:
        return OBSTACLE
    return OK


# (Called, not inlined: eight call sites, each a copy to compile.)
@njit(cache=True, _nrt=False, error_model="numpy")
def _substep_status(obstacle: np.ndarray, valid: np.ndarray, res: float, nrows: int,
                    ncols: int, pi: int, pj: int, px: float, py: float, x: float,
                    y: float) -> tuple[int, int, int]:
    """Status of a substep from ``(px, py)`` in cell ``(pi, pj)`` to ``(x, y)``: its end cell
    and the cell a diagonal step cuts through. Returns ``(status, i, j)``, the end cell."""
    i, j = _cell_index(res, nrows, ncols, x, y)
    if i < 0:
        return OFF_MAP, i, j
    if not valid[i, j]:
        return INVALID_CELL, i, j
    if obstacle[i, j]:
        return OBSTACLE, i, j
    ia, ja, ib, jb = _side_cells(res, pi, pj, i, j, px, py, x, y)
    return _side_status(obstacle, valid, ia, ja, ib, jb), i, j


@njit(cache=True, inline="always")
def segment_status(obstacle: np.ndarray, valid: np.ndarray, res: float, x0: float, y0: float,
                   x1: float, y1: float) -> int:
    """:func:`cell_status` at ``(x1, y1)`` and of the cell a diagonal step from ``(x0, y0)``
    cuts through (so a motion cannot clip an obstacle's corner between two checks)."""
    nrows, ncols = obstacle.shape
    i0, j0 = _cell_index(res, nrows, ncols, x0, y0)
    st, _, _ = _substep_status(obstacle, valid, res, nrows, ncols, i0, j0, x0, y0, x1, y1)
    return st
