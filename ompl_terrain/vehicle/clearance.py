"""How close the body comes to the obstacles along a path: the distance (m) between the body
polygon and the nearest blocked cell (an obstacle or an invalid cell, as a square), exact, at
every pose given.

A report, not a check (the check is :mod:`ompl_terrain.vehicle.footprint`, in the
simulator): it runs once per returned path, over shapely's STR-tree of the blocked cells
near the path, and measures the body of the vehicle's parameters whether or not the plan
checked it (a path planned for the reference point alone can then show a clearance of 0: its
body overlaps an obstacle).
"""

from __future__ import annotations

import numpy as np
import shapely

from ompl_terrain.vehicle.footprint import body_polygon_m

REACH_M = 20.0
"""Clearances are measured up to this far (m); a pose with nothing blocked within it reports
``inf``."""


def body_clearance_m(obstacle: np.ndarray, valid: np.ndarray, res: float, vehicle,
                     x: np.ndarray, y: np.ndarray, yaw: np.ndarray,
                     reach_m: float = REACH_M) -> np.ndarray:
    """Distance (m) from the body at each pose ``(x, y, yaw)`` (local m, rad) to the nearest
    blocked cell: 0 where they touch or overlap, ``inf`` beyond ``reach_m``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    out = np.full(x.shape, np.inf)
    if x.size == 0:
        return out
    poly = body_polygon_m(vehicle)
    margin = reach_m + float(np.max(np.hypot(poly[:, 0], poly[:, 1]))) + res
    nrows, ncols = obstacle.shape
    i0 = max(int((y.min() - margin) / res), 0)
    i1 = min(int((y.max() + margin) / res) + 1, nrows)
    j0 = max(int((x.min() - margin) / res), 0)
    j1 = min(int((x.max() + margin) / res) + 1, ncols)
    ii, jj = np.nonzero(obstacle[i0:i1, j0:j1] | (valid[i0:i1, j0:j1] == 0))
    if ii.size == 0:
        return out
    ii = ii + i0
    jj = jj + j0
    cells = shapely.box(jj * res, ii * res, (jj + 1) * res, (ii + 1) * res)
    tree = shapely.STRtree(cells)
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    wx = x[:, None] + c * poly[:, 0] - s * poly[:, 1]
    wy = y[:, None] + s * poly[:, 0] + c * poly[:, 1]
    bodies = shapely.polygons(np.stack([wx, wy], axis=-1))
    (which, _), dist = tree.query_nearest(bodies, max_distance=reach_m, return_distance=True,
                                          all_matches=False)
    out[which] = dist
    return out
