"""The vehicle's body on the map: a convex footprint, swept between substeps, checked exactly.

The body is a convex polygon in the frame of the reference point (the centre of gravity, x
forward, y left): the rectangle of :class:`~ompl_terrain.vehicle.params.VehicleParams`'
``body_*`` keys or its ``footprint_polygon_m``. It is stored in the parameter vector
(``P_FOOT_*``), so every caller of the one simulator checks the same body.

**Swept, not sampled.** A substep is a rigid motion of the body along a circular arc (or a
line) of curvature κ and signed length σ. In the frame of the substep's start, every body
point moves along an arc whose chord lies in the convex hull of the body at the start and
at the end, and the arc strays from its chord by at most its sagitta. So the *sweep hull*
``hull(P ∪ T(P))``, pushed out by the largest sagitta (a few millimetres for a 0.25 m
substep), covers all the body passes over: :func:`sweep_hull`, precomputed once per
primitive by the search and once per call elsewhere. A motion cut short inside a substep
is covered by the hull of the whole substep.

**Exact against the grid.** :func:`body_status` intersects a hull with the map's cells
exactly: for each row of cells it clips the hull's edges to the row's band, which gives the
hull's exact x-extent in the band; since the hull is convex, every cell of the row whose
columns meet that extent meets the hull (and no other cell does). A cell is blocked when it
is an obstacle or invalid (nodata); any part of the body beyond the map's edge is off the
map. Cost: one band clip per edge per row and one read per covered cell, about 10-30 cells
for the default body on a 0.5-1 m grid.

**The clearance shortcut** (:func:`sweep_status`): with the map's clearance grid (the
distance from a cell's centre to the nearest blocked cell's centre,
:meth:`TerrainMap.clearance_m`), a reference point in cell ``c`` is at most ``res/√2`` from
``c``'s centre and a blocked cell's points at most ``res/√2`` from its centre, so when
``clearance[c] > R + √2·res`` (``R`` the hull's circumscribed radius about the reference
point) no blocked cell can meet the hull, and when ``clearance[c] + res/√2 < r_in`` (the
body's inscribed radius about the reference point) a blocked cell's centre lies inside the
body. Both are proofs, so the shortcut never changes a verdict (a test checks it); the
second reports ``OBSTACLE`` whatever the blocked cell is.

The idea of checking the oriented footprint only where the clearance is below its
circumscribed radius is Nav2 Smac's; its precomputed per-heading-bin cell offsets round the
pose to a cell and a bin, which is why they clip or over-cover by up to a cell, and it does
not cover the sweep between checks. Here a hull per primitive and the band scan are exact.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ompl_terrain.errors import VehicleParamsError
from ompl_terrain.vehicle.kinematics import advance_arc
from ompl_terrain.vehicle.layout import MAX_FOOTPRINT_VERTICES, P_FOOT_N, P_FOOT_R_IN, P_FOOT_XY
from ompl_terrain.vehicle.status import INVALID_CELL, OBSTACLE, OFF_MAP, OK

if TYPE_CHECKING:  # (params imports this module, for the polygon's checks)
    from ompl_terrain.vehicle.params import VehicleParams

MAX_HULL_VERTICES = 2 * MAX_FOOTPRINT_VERTICES
HULL_ROWS = MAX_HULL_VERTICES + 1
"""Rows of a hull table: row 0 is ``(vertex count n, circumscribed radius R (m))`` about the
reference point, rows 1..n the vertices ``(x, y)`` (m, counter-clockwise) in the frame of the
reference point at the substep's start. ``n = 0``: the body is not checked (the point is)."""

_SQRT2 = math.sqrt(2.0)


# --- the polygon (Python: set up once per vehicle) ---------------------------------------
def body_polygon_m(params: VehicleParams) -> np.ndarray:
    """The body polygon ``(n, 2)`` (m) in the reference point's frame, counter-clockwise.

    From ``params.footprint_polygon_m`` (rear-axle frame) when given, else the
    ``body_length_m`` x ``body_width_m`` rectangle ``body_rear_overhang_m`` behind the rear
    axle. Raises :class:`VehicleParamsError` naming the problem for a polygon with too few
    or too many vertices, one that is not convex (or whose vertices are out of order), or one
    that does not contain the centre of gravity.
    """
    if params.footprint_polygon_m:
        key = "vehicle.footprint_polygon_m"
        pts = np.array(params.footprint_polygon_m, dtype=np.float64).reshape(-1, 2)
    else:
        key = "vehicle.body_*"
        x0 = -params.body_rear_overhang_m
        x1 = x0 + params.body_length_m
        w = 0.5 * params.body_width_m
        pts = np.array([[x0, -w], [x1, -w], [x1, w], [x0, w]], dtype=np.float64)
    given = pts.tolist()  # (errors show the user's numbers, not the shifted ones)
    if len(pts) > 3 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]  # the closing vertex repeated, as GIS rings have it: not a vertex
    n = len(pts)
    if not 3 <= n <= MAX_FOOTPRINT_VERTICES:
        raise VehicleParamsError(f"{key} needs 3 to {MAX_FOOTPRINT_VERTICES} vertices, got {n}")
    repeats = np.all(pts == np.roll(pts, -1, axis=0), axis=1)
    if repeats.any():
        k = int(np.argmax(repeats))
        raise VehicleParamsError(f"{key} repeats vertex {k} ({given[k]}) in a row: "
                                 f"every edge needs a length, got {given}")
    pts = pts - np.array([params.rear_to_cg_m, 0.0])
    nxt = np.roll(pts, -1, axis=0)
    area2 = float(np.sum(pts[:, 0] * nxt[:, 1] - nxt[:, 0] * pts[:, 1]))
    scale = float(np.max(np.abs(pts))) or 1.0
    if abs(area2) <= 1e-9 * scale * scale:
        raise VehicleParamsError(f"{key} encloses no area: {given}")
    if area2 < 0.0:
        pts = pts[::-1].copy()
        nxt = np.roll(pts, -1, axis=0)
    edge = nxt - pts
    after = np.roll(edge, -1, axis=0)
    turn = edge[:, 0] * after[:, 1] - edge[:, 1] * after[:, 0]
    heading = np.arctan2(edge[:, 1], edge[:, 0])
    total_turn = float(np.sum(np.remainder(np.roll(heading, -1) - heading + math.pi,
                                           2.0 * math.pi) - math.pi))
    if np.any(turn < -1e-9 * scale * scale) or abs(total_turn - 2.0 * math.pi) > 1e-6:
        raise VehicleParamsError(
            f"{key} must be a convex polygon with its vertices in order, got {given}")
    # The origin (the centre of gravity) must lie inside: on the left of every edge.
    side = edge[:, 0] * (-pts[:, 1]) - edge[:, 1] * (-pts[:, 0])
    if np.any(side < 0.0):
        if params.footprint_polygon_m:
            hint = "move the polygon's vertices"
        else:
            x0 = -params.body_rear_overhang_m
            hint = (f"the body spans [{x0:g}, {x0 + params.body_length_m:g}] m from the rear "
                    f"axle: set body_length_m and body_rear_overhang_m")
        raise VehicleParamsError(
            f"{key} must contain the centre of gravity, {params.rear_to_cg_m:g} m ahead of "
            f"the rear axle (rear_to_cg_m); {hint}")
    return pts


def inscribed_radius_m(poly: np.ndarray) -> float:
    """Radius (m) of the largest circle about the origin inside a counter-clockwise convex
    polygon that contains the origin: its least distance to an edge's line."""
    edge = np.roll(poly, -1, axis=0) - poly
    cross = edge[:, 0] * (-poly[:, 1]) - edge[:, 1] * (-poly[:, 0])
    return float(np.min(cross / np.hypot(edge[:, 0], edge[:, 1])))


# --- the sweep hull (compiled) -----------------------------------------------------------
@njit(cache=True)
def _convex_hull(pts: np.ndarray, m: int, out: np.ndarray) -> int:
    """Andrew's monotone chain over ``pts[:m]``: the hull's vertices counter-clockwise into
    ``out[1:]`` without collinear points; returns their count."""
    order = np.arange(m)
    for a in range(1, m):  # insertion sort by (x, y): m is at most 2 * 12
        k = order[a]
        b = a - 1
        while b >= 0 and (pts[order[b], 0] > pts[k, 0] or
                          (pts[order[b], 0] == pts[k, 0] and pts[order[b], 1] > pts[k, 1])):
            order[b + 1] = order[b]
            b -= 1
        order[b + 1] = k
    chain = np.empty(2 * m + 1, dtype=np.int64)
    h = 0
    for step in range(2):
        start = h
        for a in range(m):
            k = order[a] if step == 0 else order[m - 1 - a]
            while h >= start + 2:
                o, q = chain[h - 2], chain[h - 1]
                cross = (pts[q, 0] - pts[o, 0]) * (pts[k, 1] - pts[o, 1]) - \
                    (pts[q, 1] - pts[o, 1]) * (pts[k, 0] - pts[o, 0])
                if cross > 0.0:
                    break
                h -= 1
            chain[h] = k
            h += 1
        h -= 1  # the chain's last point starts the other chain
    for a in range(h):
        out[1 + a, 0] = pts[chain[a], 0]
        out[1 + a, 1] = pts[chain[a], 1]
    return h


@njit(cache=True)
def sweep_hull(p: np.ndarray, kappa: float, sigma: float) -> np.ndarray:
    """The hull table (:data:`HULL_ROWS` x 2) covering the body over one substep of signed
    horizontal arc ``sigma`` (m) at curvature ``kappa`` (1/m) from the reference point's
    start pose; ``sigma = 0`` gives the body at rest. All zeros without a footprint."""
    out = np.zeros((HULL_ROWS, 2))
    n = int(p[P_FOOT_N])
    if n == 0:
        return out
    ex, ey, eyaw = advance_arc(0.0, 0.0, 0.0, sigma, kappa)
    ce = math.cos(eyaw)
    se = math.sin(eyaw)
    pts = np.empty((2 * n, 2))
    r_icr = 0.0
    for k in range(n):
        vx = p[P_FOOT_XY + 2 * k]
        vy = p[P_FOOT_XY + 2 * k + 1]
        pts[k, 0] = vx
        pts[k, 1] = vy
        pts[n + k, 0] = ex + ce * vx - se * vy
        pts[n + k, 1] = ey + se * vx + ce * vy
        if kappa != 0.0:
            r_icr = max(r_icr, math.hypot(vx, vy - 1.0 / kappa))
    m = _convex_hull(pts, 2 * n if sigma != 0.0 else n, out)
    # Every body point moves on an arc about the turn centre; it strays from its chord (in
    # the hull) by at most the sagitta r (1 - cos(κσ/2)): push the edges out by that much
    # (the offset polygon contains the hull's ε-neighbourhood), plus rounding.
    eps = r_icr * (1.0 - math.cos(0.5 * kappa * sigma)) + 1e-9 if kappa != 0.0 else 0.0
    if eps > 0.0:
        nx = np.empty(m)
        ny = np.empty(m)
        for a in range(m):
            b = a + 1 if a + 1 < m else 0
            dx = out[1 + b, 0] - out[1 + a, 0]
            dy = out[1 + b, 1] - out[1 + a, 1]
            d = math.hypot(dx, dy)
            nx[a] = dy / d
            ny[a] = -dx / d
        for a in range(m):
            prev = a - 1 if a > 0 else m - 1
            f = eps / (1.0 + nx[prev] * nx[a] + ny[prev] * ny[a])
            out[1 + a, 0] += f * (nx[prev] + nx[a])
            out[1 + a, 1] += f * (ny[prev] + ny[a])
    radius = 0.0
    for a in range(m):
        radius = max(radius, math.hypot(out[1 + a, 0], out[1 + a, 1]))
    out[0, 0] = m
    out[0, 1] = radius
    return out


@njit(cache=True)
def body_hull(p: np.ndarray) -> np.ndarray:
    """The hull table of the body at rest (:func:`sweep_hull` with ``sigma = 0``)."""
    return sweep_hull(p, 0.0, 0.0)


# --- the check (compiled) ----------------------------------------------------------------
@njit(cache=True, _nrt=False, error_model="numpy")
def body_status(obstacle: np.ndarray, valid: np.ndarray, res: float, hull: np.ndarray,
                x: float, y: float, cos_yaw: float, sin_yaw: float) -> int:
    """Status of the hull table ``hull`` placed at the reference pose ``(x, y)`` with heading
    ``(cos_yaw, sin_yaw)``: ``OFF_MAP`` when any part lies beyond the map's edge, else
    ``INVALID_CELL`` when it meets an invalid cell, else ``OBSTACLE`` when it meets an
    obstacle cell, else ``OK``. Exact (see the module doc); ``OK`` for an empty table."""
    n = int(hull[0, 0])
    if n == 0:
        return OK
    nrows, ncols = obstacle.shape
    xmin = math.inf
    xmax = -math.inf
    ymin = math.inf
    ymax = -math.inf
    for k in range(1, n + 1):
        wx = x + cos_yaw * hull[k, 0] - sin_yaw * hull[k, 1]
        wy = y + sin_yaw * hull[k, 0] + cos_yaw * hull[k, 1]
        xmin = min(xmin, wx)
        xmax = max(xmax, wx)
        ymin = min(ymin, wy)
        ymax = max(ymax, wy)
    if not (xmin >= 0.0 and ymin >= 0.0 and xmax < ncols * res and ymax < nrows * res):
        return OFF_MAP
    hit = False
    i0 = int(ymin / res)
    i1 = min(int(ymax / res), nrows - 1)
    for i in range(i0, i1 + 1):
        y_lo = i * res
        y_hi = y_lo + res
        x_lo = math.inf
        x_hi = -math.inf
        ax = x + cos_yaw * hull[n, 0] - sin_yaw * hull[n, 1]
        ay = y + sin_yaw * hull[n, 0] + cos_yaw * hull[n, 1]
        for k in range(1, n + 1):
            bx = x + cos_yaw * hull[k, 0] - sin_yaw * hull[k, 1]
            by = y + sin_yaw * hull[k, 0] + cos_yaw * hull[k, 1]
            if not ((ay < y_lo and by < y_lo) or (ay > y_hi and by > y_hi)):
                # The edge clipped to the band: its x at the clamped end heights.
                if ay == by:
                    xa, xb = ax, bx
                else:
                    slope = (bx - ax) / (by - ay)
                    xa = ax + (min(max(ay, y_lo), y_hi) - ay) * slope
                    xb = ax + (min(max(by, y_lo), y_hi) - ay) * slope
                x_lo = min(x_lo, xa, xb)
                x_hi = max(x_hi, xa, xb)
            ax, ay = bx, by
        if x_lo > x_hi:
            continue
        j1 = min(int(x_hi / res), ncols - 1)
        for j in range(int(x_lo / res), j1 + 1):
            if not valid[i, j]:
                return INVALID_CELL
            if obstacle[i, j]:
                hit = True
    return OBSTACLE if hit else OK


@njit(cache=True, _nrt=False, error_model="numpy")
def sweep_status(obstacle: np.ndarray, valid: np.ndarray, clearance: np.ndarray, res: float,
                 p: np.ndarray, hull: np.ndarray, x: float, y: float, cos_yaw: float,
                 sin_yaw: float) -> int:
    """:func:`body_status` behind the clearance shortcut (module doc). ``clearance`` is the
    map's clearance grid (m) or an empty array (then the hull is always scanned)."""
    if hull[0, 0] == 0.0:
        return OK
    if clearance.shape[0] > 0:
        nrows, ncols = clearance.shape
        i = int(y / res)
        j = int(x / res)
        if 0 <= i < nrows and 0 <= j < ncols and y >= 0.0 and x >= 0.0:
            c = clearance[i, j]
            if c > hull[0, 1] + _SQRT2 * res:
                return OK
            if c + 0.5 * _SQRT2 * res < p[P_FOOT_R_IN]:
                return OBSTACLE
    return body_status(obstacle, valid, res, hull, x, y, cos_yaw, sin_yaw)


@njit(cache=True)
def pose_status(obstacle: np.ndarray, valid: np.ndarray, res: float, p: np.ndarray, x: float,
                y: float, yaw: float) -> int:
    """Status of the body at rest at ``(x, y, yaw)`` (``OK`` without a footprint): the
    validity of a state, as OMPL's checker and the start and goal checks ask it."""
    return body_status(obstacle, valid, res, body_hull(p), x, y, math.cos(yaw), math.sin(yaw))


def has_footprint(p: np.ndarray) -> bool:
    """Whether the parameter vector checks a body (not the reference point alone)."""
    return bool(p[P_FOOT_N] > 0)
