"""An independent check of a path's body against the map's blocked cells.

It shares no collision code with the kernel: the path is re-simulated with the body check
switched off (the motion is the same: the footprint changes no dynamics), with poses every
5 cm of travel; at each pose the body polygon is built from the vehicle's parameters and
rasterised onto the map's grid by rasterio (``all_touched=True``: every cell the polygon
touches) in a window around it. Any obstacle or invalid cell under the body, or any part of
the body off the map, counts. Used by the tests and ``tests/benchmarks/bench_footprint.py``.
"""

from __future__ import annotations

import math

import numpy as np
from affine import Affine
from rasterio.features import rasterize
from shapely.geometry import Polygon

from ompl_terrain.vehicle import dynamics


def body_outline(vehicle, x: float, y: float, yaw: float) -> np.ndarray:
    """The body's corners ``(n, 2)`` at a pose, from the parameters (rear-axle frame)."""
    if vehicle.footprint_polygon_m:
        pts = np.array(vehicle.footprint_polygon_m, dtype=float)
    else:
        x0 = -vehicle.body_rear_overhang_m
        x1 = x0 + vehicle.body_length_m
        w = vehicle.body_width_m / 2
        pts = np.array([[x0, -w], [x1, -w], [x1, w], [x0, w]])
    pts[:, 0] -= vehicle.rear_to_cg_m
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]])


def dense_poses(terrain, vehicle, result, step_m: float = 0.05,
                replay_step_s: float = math.inf) -> np.ndarray:
    """``(m, 3)`` poses ``(x, y, yaw)`` of the path re-simulated with a sample at least every
    ``step_m`` of travel (at the vehicle's top speed), the body check off."""
    elev, obst, valid, res = terrain.grids()
    p = vehicle.replace(footprint_check=False).as_array()
    start = np.array([result.x[0], result.y[0], result.yaw[0], result.v[0]])
    st, _, _, dense = dynamics.simulate_controls(
        elev, obst, valid, res, p, start, np.ascontiguousarray(result.controls),
        np.ascontiguousarray(result.durations), replay_step_s,
        step_m / max(vehicle.max_speed_m_s, vehicle.max_reverse_speed_m_s))
    assert st == dynamics.OK, dynamics.STATUS_NAMES[st]
    return np.asarray(dense)[:, 1:4]


def cells_under_body(terrain, vehicle, result, step_m: float = 0.05,
                     replay_step_s: float = math.inf) -> dict:
    """Counts of blocked cells under the body along the path (0 for a clear path), the
    poses checked, those reaching off the map, and the first offending pose."""
    return blocked_cells_at(terrain, vehicle,
                            dense_poses(terrain, vehicle, result, step_m, replay_step_s))


def blocked_cells_at(terrain, vehicle, poses) -> dict:
    """:func:`cells_under_body`'s counts for given poses ``(x, y, yaw)``."""
    res = terrain.resolution_m
    nrows, ncols = terrain.shape
    blocked = terrain.obstacle | ~terrain.valid
    n_blocked = n_off = 0
    first = None
    for x, y, yaw in poses:
        corners = body_outline(vehicle, x, y, yaw)
        j0, i0 = np.floor(corners.min(axis=0) / res).astype(int) - 1
        j1, i1 = np.floor(corners.max(axis=0) / res).astype(int) + 1
        if corners.min() < 0.0 or corners[:, 0].max() >= ncols * res \
                or corners[:, 1].max() >= nrows * res:
            n_off += 1
            first = first or (x, y, yaw)
            continue
        i0, j0 = max(i0, 0), max(j0, 0)
        i1, j1 = min(i1, nrows - 1), min(j1, ncols - 1)
        # Row r of the window is y in [(i0 + r) res, (i0 + r + 1) res): a south-up transform.
        window = Affine(res, 0.0, j0 * res, 0.0, res, i0 * res)
        under = rasterize([(Polygon(corners), 1)], out_shape=(i1 - i0 + 1, j1 - j0 + 1),
                          transform=window, all_touched=True, fill=0, dtype="uint8")
        hits = int(np.count_nonzero(under.astype(bool) & blocked[i0:i1 + 1, j0:j1 + 1]))
        if hits and first is None:
            first = (x, y, yaw)
        n_blocked += hits
    return {"poses": len(poses), "blocked_cells": n_blocked, "off_map": n_off, "first": first}
