"""The map's gradient bound (:meth:`~ompl_terrain.terrain.map.TerrainMap.max_gradient_within`)
over a window of cells only, from the elevations it depends on: the same ``float32`` values
there, bit for bit, at the cost of the window rather than the map.

A search confined to a corridor (:mod:`ompl_terrain.planners.corridor`) reads the bound only
near the corridor, often a small share of the map.

Why the values are the same: the whole-map bound at cell ``(i, j)`` is the maximum of the
padded patch grid ``P`` over rows ``i - h .. i + h`` (``h = size // 2``, clamped to ``P``'s
rows ``0 .. rows``) and the same columns, and ``P[k]`` is the patch of elevation rows
``clamp(k - 1, 0, rows - 2)`` and the next. Here ``P`` is rebuilt over rows ``k0 .. k1`` =
``i0 - h .. i1 + h`` (clamped) from elevation rows ``k0 - 1 .. k1`` (clamped): its first and
last rows are the map's own where the window meets the map's edge, and otherwise a row of
the sub-grid's own edge padding that no window cell reaches.
"""

from __future__ import annotations

import numpy as np

from ompl_terrain.terrain.gradient_patch import patch_gradient_bound
from ompl_terrain.terrain.window_max import window_max

CellWindow = tuple[int, int, int, int]
"""``(row0, row1, col0, col1)``: the cells ``[row0, row1) x [col0, col1)`` of a map."""


def window_size(radius_m: float, resolution_m: float) -> int:
    """The square window (cells of the padded patch grid, odd) whose maximum bounds the
    gradient within ``radius_m`` (m) of a cell of ``resolution_m`` (m): a point within the
    radius lies on patches ``half = ceil(radius / res) + 1`` rows either side of the cell's
    own, and the window ``2 half + 3`` covers them (one patch more than needed)."""
    half = int(np.ceil(radius_m / resolution_m)) + 1
    return 2 * half + 3


def _span(lo: int, hi: int, h: int, n: int) -> tuple[int, int, int, int]:
    """Along one axis of ``n`` cells, for window cells ``[lo, hi)`` and half-size ``h``:
    ``(k0, k1, e0, e1)``, the rows of ``P`` the maxima read and the elevation rows those
    patches need (the ranges clamped to the map)."""
    k0, k1 = max(lo - h, 0), min(hi + h, n + 1)
    return k0, k1, max(k0 - 1, 0), min(k1 + 1, n)


def gradient_bound_block(elevation_m: np.ndarray, resolution_m: float, size: int,
                         window: CellWindow) -> np.ndarray:
    """``float32`` ``(row1 - row0, col1 - col0)``: the whole-map gradient bound of window
    ``size`` (:func:`window_size`) over the cells of ``window``, exactly (see the module's
    docstring); ``elevation_m`` (m, at ``resolution_m`` m) has at least two rows and two
    columns, and the window at least one cell, within the map."""
    rows, cols = elevation_m.shape
    r0, r1, c0, c1 = window
    h = size // 2
    k0, k1, e0, e1 = _span(r0, r1, h, rows)
    m0, m1, f0, f1 = _span(c0, c1, h, cols)
    sub = np.ascontiguousarray(elevation_m[e0:e1, f0:f1])
    sub.setflags(write=False)  # (as the map's own grid: the kernel compiled once)
    patch = patch_gradient_bound(sub, float(resolution_m))[k0 - e0: k1 - e0, m0 - f0: m1 - f0]
    patch = np.ascontiguousarray(patch)
    patch.setflags(write=False)
    return window_max(patch, size)[r0 - k0: r1 - k0, c0 - m0: c1 - m0]


def window_of(mask: np.ndarray, margin_cells: int) -> CellWindow | None:
    """The smallest window holding every True cell of ``mask`` (a boolean grid), widened by
    ``margin_cells`` on each side within the grid; None when no cell is True."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    n_rows, n_cols = mask.shape
    return (max(int(rows[0]) - margin_cells, 0), min(int(rows[-1]) + 1 + margin_cells, n_rows),
            max(int(cols[0]) - margin_cells, 0), min(int(cols[-1]) + 1 + margin_cells, n_cols))
