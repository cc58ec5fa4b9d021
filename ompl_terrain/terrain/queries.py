"""Compiled terrain queries over plain grids (the hot path of every planner).

Grid convention used by every kernel in this package:

* ``elevation_m[i, j]`` is the bare-ground elevation at the centre of cell ``(i, j)``;
  row ``i = 0`` is the **southern** edge (arrays are stored south-up, unlike north-up
  GeoTIFFs), column ``j = 0`` the western edge.
* Coordinates are **local metres** from the grid's lower-left (south-west) corner:
  the centre of cell ``(i, j)`` is at ``x = (j + 0.5) * res``, ``y = (i + 0.5) * res``.
* Elevation between cell centres is bilinear; within half a cell of the border it is
  clamped to the outermost centres, so every point inside the map has a finite value.

All functions are numba ``njit(cache=True)``: call them from other kernels or from Python.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _bilinear_setup(nrows: int, ncols: int, res: float, x: float, y: float):
    # Continuous index of (x, y) relative to cell centres, clamped to the grid of centres.
    fx = x / res - 0.5
    fy = y / res - 0.5
    if fx < 0.0:
        fx = 0.0
    elif fx > ncols - 1:
        fx = float(ncols - 1)
    if fy < 0.0:
        fy = 0.0
    elif fy > nrows - 1:
        fy = float(nrows - 1)
    j0 = min(int(fx), ncols - 2) if ncols > 1 else 0
    i0 = min(int(fy), nrows - 2) if nrows > 1 else 0
    tx = fx - j0
    ty = fy - i0
    return i0, j0, tx, ty


@njit(cache=True, inline="always")
def elevation_at(elevation_m: np.ndarray, res: float, x: float, y: float) -> float:
    """Bilinear bare-ground elevation (m) at local point ``(x, y)`` (m)."""
    nrows, ncols = elevation_m.shape
    i0, j0, tx, ty = _bilinear_setup(nrows, ncols, res, x, y)
    i1 = min(i0 + 1, nrows - 1)
    j1 = min(j0 + 1, ncols - 1)
    z00 = elevation_m[i0, j0]
    z01 = elevation_m[i0, j1]
    z10 = elevation_m[i1, j0]
    z11 = elevation_m[i1, j1]
    return (z00 * (1.0 - tx) + z01 * tx) * (1.0 - ty) + (z10 * (1.0 - tx) + z11 * tx) * ty


@njit(cache=True)
def elevations_at(elevation_m: np.ndarray, res: float, xs: np.ndarray, ys: np.ndarray
                  ) -> np.ndarray:
    """:func:`elevation_at` (m) at each local point ``(xs[k], ys[k])`` (m)."""
    out = np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        out[k] = elevation_at(elevation_m, res, xs[k], ys[k])
    return out


@njit(cache=True, inline="always")
def gradient_at(elevation_m: np.ndarray, res: float, x: float, y: float) -> tuple[float, float]:
    """Gradient ``(dz/dx, dz/dy)`` (m/m) of the bilinear surface at local ``(x, y)``.

    Exact for a tilted plane. Outside the grid of centres (the outer half cell) the
    surface is clamped flat in the clamped direction, so that component is zero.
    """
    nrows, ncols = elevation_m.shape
    i0, j0, tx, ty = _bilinear_setup(nrows, ncols, res, x, y)
    i1 = min(i0 + 1, nrows - 1)
    j1 = min(j0 + 1, ncols - 1)
    z00 = elevation_m[i0, j0]
    z01 = elevation_m[i0, j1]
    z10 = elevation_m[i1, j0]
    z11 = elevation_m[i1, j1]
    gx = ((z01 - z00) * (1.0 - ty) + (z11 - z10) * ty) / res
    gy = ((z10 - z00) * (1.0 - tx) + (z11 - z01) * tx) / res
    fx = x / res - 0.5
    fy = y / res - 0.5
    if fx < 0.0 or fx > ncols - 1:
        gx = 0.0
    if fy < 0.0 or fy > nrows - 1:
        gy = 0.0
    return gx, gy


@njit(cache=True)
def directional_slope_rad(
    elevation_m: np.ndarray, res: float, x: float, y: float, heading_rad: float
) -> float:
    """Slope angle (rad) of the terrain along ``heading_rad`` at ``(x, y)``; uphill positive."""
    gx, gy = gradient_at(elevation_m, res, x, y)
    return math.atan(gx * math.cos(heading_rad) + gy * math.sin(heading_rad))


@njit(cache=True)
def max_slope_rad(elevation_m: np.ndarray, res: float, x: float, y: float) -> float:
    """Steepest slope angle (rad) of the terrain at ``(x, y)`` in any direction."""
    gx, gy = gradient_at(elevation_m, res, x, y)
    return math.atan(math.sqrt(gx * gx + gy * gy))


@njit(cache=True)
def inside_map(nrows: int, ncols: int, res: float, x: float, y: float) -> bool:
    """Whether local ``(x, y)`` lies inside the extent ``[0, ncols*res) x [0, nrows*res)``."""
    return 0.0 <= x < ncols * res and 0.0 <= y < nrows * res


@njit(cache=True, inline="always")
def cell_index(res: float, nrows: int, ncols: int, x: float, y: float) -> tuple[int, int]:
    """Cell ``(i, j)`` under local ``(x, y)`` of a ``nrows`` x ``ncols`` grid, or
    ``(-1, -1)`` off the map.

    Scalars only, so hot loops can index the masks themselves: a call of a helper that takes
    the arrays costs ~20 ns in numba (array reference counting), more than the check itself.
    """
    fi = y / res
    fj = x / res
    if not (0.0 <= fj < ncols and 0.0 <= fi < nrows):
        return -1, -1
    return int(fi), int(fj)


@njit(cache=True)
def cell_of(res: float, x: float, y: float) -> tuple[int, int]:
    """Cell ``(row, col)`` containing local ``(x, y)``; may be outside the grid."""
    return int(math.floor(y / res)), int(math.floor(x / res))


@njit(cache=True)
def is_free(obstacle: np.ndarray, valid: np.ndarray, res: float, x: float, y: float) -> bool:
    """Whether the vehicle may stand at local ``(x, y)``: inside, valid cell, no obstacle."""
    nrows, ncols = obstacle.shape
    if not (0.0 <= x < ncols * res and 0.0 <= y < nrows * res):
        return False
    i = int(y / res)
    j = int(x / res)
    return valid[i, j] != 0 and not obstacle[i, j]


@njit(cache=True)
def directional_slopes_rad(elevation_m: np.ndarray, res: float, xs: np.ndarray,
                           ys: np.ndarray, headings_rad: np.ndarray) -> np.ndarray:
    """:func:`directional_slope_rad` (rad, uphill positive) at each local point
    ``(xs[k], ys[k])`` (m) along ``headings_rad[k]``."""
    out = np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        out[k] = directional_slope_rad(elevation_m, res, xs[k], ys[k], headings_rad[k])
    return out
