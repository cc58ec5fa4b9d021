"""Obstacle masks from a bare-ground DTM and a surface DSM (both in metres, same grid).

An obstacle cell is a valid cell whose surface stands more than a tolerance above the
ground (buildings, trees, vehicles). Two optional clean-ups follow, in this order:

1. :func:`remove_small` drops connected components (8-connected: diagonal neighbours join)
   smaller than a minimum area, to suppress isolated noisy returns;
2. :func:`inflate` grows the mask by a radius (the vehicle half-width), so the planner can
   treat the vehicle as a point.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ompl_terrain.errors import TerrainError

_EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)


def _check_non_negative(label: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise TerrainError(f"{label} must be a finite number >= 0, got {value}")
    return value


def _check_resolution(resolution_m: float) -> float:
    res = float(resolution_m)
    if not (math.isfinite(res) and res > 0.0):
        raise TerrainError(f"resolution must be > 0 m, got {resolution_m}")
    return res


def remove_small(mask: np.ndarray, resolution_m: float, min_area_m2: float) -> np.ndarray:
    """Drop 8-connected components of ``mask`` whose area (m²) is below ``min_area_m2``.

    A component of ``n`` cells has area ``n * resolution_m**2``; it is kept when that is at
    least ``min_area_m2``. Returns a new boolean array; ``min_area_m2 == 0`` keeps everything.
    """
    res = _check_resolution(resolution_m)
    min_area = _check_non_negative("minimum obstacle area (m²)", min_area_m2)
    mask = np.asarray(mask, dtype=bool)
    if min_area == 0.0 or not mask.any():
        return mask.copy()
    labels, count = ndimage.label(mask, structure=_EIGHT_CONNECTED)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    # A relative epsilon so that an area equal to the threshold counts as large enough.
    keep = sizes * (res * res) >= min_area * (1.0 - 1e-12)
    keep[0] = False
    return keep[labels]


def inflate(mask: np.ndarray, resolution_m: float, radius_m: float) -> np.ndarray:
    """Grow ``mask`` by a disk of ``radius_m`` (m).

    A cell becomes an obstacle when its centre lies within ``radius_m`` of the centre of an
    obstacle cell (Euclidean distance transform). With a 1 m grid, ``radius_m = 1`` adds the
    four edge neighbours and ``radius_m = 1.5`` also the diagonal ones.
    """
    res = _check_resolution(resolution_m)
    radius = _check_non_negative("inflation radius (m)", radius_m)
    mask = np.asarray(mask, dtype=bool)
    if radius == 0.0 or not mask.any():
        return mask.copy()
    distance_m = ndimage.distance_transform_edt(~mask, sampling=res)
    return distance_m <= radius * (1.0 + 1e-12)


def classify_obstacles(
    dtm_m: np.ndarray,
    dsm_m: np.ndarray,
    valid: np.ndarray,
    resolution_m: float,
    *,
    tolerance_m: float = 0.5,
    min_area_m2: float = 0.0,
    inflation_radius_m: float = 0.0,
) -> np.ndarray:
    """Obstacle mask: valid cells where ``dsm_m - dtm_m > tolerance_m`` (m), cleaned up.

    Cells where either grid is NaN are never seed obstacles. Small components (area below
    ``min_area_m2``, m²) are dropped, then the mask is inflated by ``inflation_radius_m`` (m);
    inflation may spread into invalid cells, which are not drivable anyway.
    """
    dtm = np.asarray(dtm_m, dtype=np.float64)
    dsm = np.asarray(dsm_m, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    if dtm.shape != dsm.shape or dtm.shape != valid.shape:
        raise TerrainError(f"DTM {dtm.shape}, DSM {dsm.shape} and validity {valid.shape} "
                           "grids must have the same shape")
    tol = _check_non_negative("obstacle tolerance (m)", tolerance_m)
    with np.errstate(invalid="ignore"):
        seeds = valid & (dsm - dtm > tol)
    seeds = remove_small(seeds, resolution_m, min_area_m2)
    return inflate(seeds, resolution_m, inflation_radius_m)


def clearance_m(obstacle: np.ndarray, valid: np.ndarray, resolution_m: float) -> np.ndarray:
    """Distance (m) from each cell's centre to the centre of the nearest blocked cell: an
    obstacle, an invalid cell, or a cell just outside the map (so the map edge counts).

    ``float32``, the shape of the masks. A motion that stays within ``r`` metres of a point
    in cell c only touches cells whose centres lie within ``r + √2·res`` of c's centre, so
    where ``clearance > r + √2·res`` it cannot meet a blocked cell, and the search skips its
    per-substep cell checks there.
    """
    res = _check_resolution(resolution_m)
    inside = ~np.asarray(valid, dtype=bool) | np.asarray(obstacle, dtype=bool)
    if not inside.any():
        return edge_clearance_m(inside.shape, res)
    blocked = np.pad(inside, 1, constant_values=True)
    dist = ndimage.distance_transform_edt(~blocked)[1:-1, 1:-1]
    return np.ascontiguousarray(dist * res, dtype=np.float32)


def edge_clearance_m(shape: tuple[int, int], resolution_m: float) -> np.ndarray:
    """:func:`clearance_m` of a map with no blocked cell inside (every cell valid and free):
    the distance (m, ``float32``) to the nearest cell just outside the map, the one straight
    across the nearest edge (any other outside cell is at least as far along that axis).
    The same numbers as the distance transform's (whole cell counts times the resolution),
    without its int32 feature arrays: a 1.5 x 2 km window's clearance in milliseconds."""
    rows, cols = shape
    to_row_edge = np.minimum(np.arange(1, rows + 1), np.arange(rows, 0, -1))
    to_col_edge = np.minimum(np.arange(1, cols + 1), np.arange(cols, 0, -1))
    cells = np.minimum.outer(to_row_edge, to_col_edge)
    return np.ascontiguousarray(cells * float(resolution_m), dtype=np.float32)
