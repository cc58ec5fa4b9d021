"""The one compiled vehicle simulator shared by the search, the OMPL propagator and re-simulation.

Three entry points, all over plain arrays (``elevation_m, obstacle, valid, resolution_m`` from
:meth:`TerrainMap.grids` and the vector ``p`` from :meth:`VehicleParams.as_array`), all in local
metres (see :mod:`ompl_terrain.terrain.queries`):

* :func:`simulate_arc` — a motion primitive of fixed horizontal arc length at full torque,
  evaluated either the paper's way (``MODE_PAPER``: one slope θ = atan(ΔH/p) from the end
  elevations, eqs. 8-9, closed form) or over the real terrain (``MODE_INTEGRATED``: the
  directional slope at every substep, each substep in closed form).
* :func:`simulate_stop` — brake to rest along the current arc (before a direction change).
* :func:`propagate` — the time-domain motion for a control (steering δ, torque command u) held
  for a duration, used by OMPL's StatePropagator and to re-simulate every returned path.

Distances along the ground: the arc length ``p`` is horizontal (the paper's triangle, eq. 8);
the speed ``v`` is along the slope, so a slope length ``s`` covers ``s cos θ`` horizontally.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import directional_slope_rad, elevation_at
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m, wrap_angle
from ompl_terrain.vehicle.longitudinal import (
    advance_distance,
    advance_time,
    net_force_n,
    stopping_distance_m,
    time_over_distance,
)
from ompl_terrain.vehicle.params import (
    P_DRAG,
    P_MASS,
    P_REAR_TO_CG,
    P_VMAX,
    P_VREV_MAX,
    P_WHEELBASE,
)

MODE_PAPER = 0
MODE_INTEGRATED = 1

# Outcome of a motion (first failing reason).
OK = 0
STALL = 1
OBSTACLE = 2
OFF_MAP = 3
INVALID_CELL = 4
CANNOT_STOP = 5

STATUS_NAMES = ("ok", "stall", "obstacle", "off-map", "invalid cell", "cannot stop")


@njit(cache=True)
def cell_status(obstacle: np.ndarray, valid: np.ndarray, res: float, x: float, y: float) -> int:
    """OK, OFF_MAP, INVALID_CELL or OBSTACLE for the vehicle's reference point at ``(x, y)``."""
    nrows, ncols = obstacle.shape
    fi = y / res
    fj = x / res
    if not (0.0 <= fj < ncols and 0.0 <= fi < nrows):
        return OFF_MAP
    i = int(fi)
    j = int(fj)
    if not valid[i, j]:
        return INVALID_CELL
    if obstacle[i, j]:
        return OBSTACLE
    return OK


@njit(cache=True)
def _speed_cap(p: np.ndarray, direction: int) -> float:
    return p[P_VMAX] if direction > 0 else p[P_VREV_MAX]


@njit(cache=True)
def simulate_arc(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    speed: float,
    direction: int,
    steering_rad: float,
    arc_m: float,
    substep_m: float,
    mode: int,
) -> tuple[int, float, float, float, float, float, bool]:
    """Drive a primitive of horizontal arc ``arc_m`` (m) at full torque from speed ``speed``.

    ``direction`` is +1 forward or -1 reverse; ``speed >= 0`` (m/s) is along that direction.
    The pose is checked for obstacles, invalid cells and the map edge every ``substep_m``
    (m, horizontal) in both modes. Returns
    ``(status, x, y, yaw, speed_end, time_s, speed_cap_used)``.
    """
    m = p[P_MASS]
    b = p[P_DRAG]
    v_cap = _speed_cap(p, direction)
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    n_sub = max(1, int(math.ceil(arc_m / substep_m - 1e-9)))
    ds = arc_m / n_sub
    sigma = ds * direction
    travel_offset = 0.0 if direction > 0 else math.pi
    capped = False
    # Substep poses by rotating the heading vector incrementally: the same circle as
    # advance_arc, with two trigonometric calls per primitive instead of two per substep.
    cos_yaw = math.cos(yaw)
    sin_yaw = math.sin(yaw)
    cos_step = math.cos(kappa * sigma)
    sin_step = math.sin(kappa * sigma)
    if mode == MODE_PAPER:
        xi, yi = x, y
        for _ in range(n_sub):
            if kappa == 0.0:
                xi += sigma * cos_yaw
                yi += sigma * sin_yaw
            else:
                c1 = cos_yaw * cos_step - sin_yaw * sin_step
                s1 = sin_yaw * cos_step + cos_yaw * sin_step
                xi += (s1 - sin_yaw) / kappa
                yi -= (c1 - cos_yaw) / kappa
                cos_yaw, sin_yaw = c1, s1
            st = cell_status(obstacle, valid, res, xi, yi)
            if st != OK:
                return st, xi, yi, yaw + kappa * sigma * n_sub, 0.0, 0.0, False
        yawi = yaw + kappa * sigma * n_sub
        dh = elevation_at(elevation_m, res, xi, yi) - elevation_at(elevation_m, res, x, y)
        theta = math.atan2(dh, arc_m)
        s = math.sqrt(dh * dh + arc_m * arc_m)
        a_n = net_force_n(p, 1.0, theta)
        reached, v1, t, capped = advance_distance(m, b, a_n, speed, s, v_cap)
        if not reached:
            return STALL, xi, yi, yawi, 0.0, 0.0, False
        return OK, xi, yi, wrap_angle(yawi), v1, t, capped
    # Integrated: the slope of the terrain at each substep's midpoint along the travel heading.
    t_total = 0.0
    v = speed
    xi, yi, yawi = x, y, yaw
    for _ in range(n_sub):
        xm, ym, yawm = advance_arc(xi, yi, yawi, 0.5 * sigma, kappa)
        theta = directional_slope_rad(elevation_m, res, xm, ym, yawm + travel_offset)
        a_n = net_force_n(p, 1.0, theta)
        reached, v, t, cap_here = advance_distance(m, b, a_n, v, ds / math.cos(theta), v_cap)
        xi, yi, yawi = advance_arc(xi, yi, yawi, sigma, kappa)
        if not reached:
            return STALL, xi, yi, yawi, 0.0, 0.0, False
        st = cell_status(obstacle, valid, res, xi, yi)
        if st != OK:
            return st, xi, yi, yawi, 0.0, 0.0, False
        t_total += t
        capped = capped or cap_here
    return OK, xi, yi, wrap_angle(yawi), v, t_total, capped


@njit(cache=True)
def simulate_stop(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    speed: float,
    direction: int,
    steering_rad: float,
    substep_m: float,
    mode: int = MODE_INTEGRATED,
) -> tuple[int, float, float, float, float]:
    """Brake to rest (full service brakes, u = -1) along the current arc from ``speed``.

    ``MODE_INTEGRATED`` integrates over the terrain in substeps of ``substep_m`` (m);
    ``MODE_PAPER`` takes one slope, the terrain's slope along the travel direction at the
    start, and solves the stop in closed form (the pose is still checked every substep).
    Returns ``(status, x, y, yaw, time_s)``; ``CANNOT_STOP`` when a slope downhill is too
    steep for the brakes to hold the vehicle.
    """
    if speed <= 0.0:
        return OK, x, y, yaw, 0.0
    m = p[P_MASS]
    b = p[P_DRAG]
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    travel_offset = 0.0 if direction > 0 else math.pi
    if mode == MODE_PAPER:
        theta = directional_slope_rad(elevation_m, res, x, y, yaw + travel_offset)
        a_n = net_force_n(p, -1.0, theta)
        if a_n >= 0.0:
            return CANNOT_STOP, x, y, yaw, 0.0
        s_stop = stopping_distance_m(m, b, a_n, speed)
        arc = s_stop * math.cos(theta)
        n_sub = max(1, int(math.ceil(arc / substep_m)))
        sigma = arc / n_sub * direction
        xi, yi, yawi = x, y, yaw
        for _ in range(n_sub):
            xi, yi, yawi = advance_arc(xi, yi, yawi, sigma, kappa)
            st = cell_status(obstacle, valid, res, xi, yi)
            if st != OK:
                return st, xi, yi, yawi, 0.0
        return OK, xi, yi, wrap_angle(yawi), time_over_distance(m, b, a_n, speed, 0.0, s_stop)
    v = speed
    t_total = 0.0
    xi, yi, yawi = x, y, yaw
    for _ in range(100000):
        sigma = substep_m * direction
        xm, ym, yawm = advance_arc(xi, yi, yawi, 0.5 * sigma, kappa)
        theta = directional_slope_rad(elevation_m, res, xm, ym, yawm + travel_offset)
        a_n = net_force_n(p, -1.0, theta)
        if a_n >= 0.0:
            return CANNOT_STOP, xi, yi, yawi, 0.0
        s_piece = substep_m / math.cos(theta)
        s_stop = stopping_distance_m(m, b, a_n, v)
        if s_stop <= s_piece:
            t_total += time_over_distance(m, b, a_n, v, 0.0, s_stop)
            xi, yi, yawi = advance_arc(xi, yi, yawi, s_stop * math.cos(theta) * direction, kappa)
            st = cell_status(obstacle, valid, res, xi, yi)
            if st != OK:
                return st, xi, yi, yawi, 0.0
            return OK, xi, yi, wrap_angle(yawi), t_total
        reached, v, t, _ = advance_distance(m, b, a_n, v, s_piece, math.inf)
        xi, yi, yawi = advance_arc(xi, yi, yawi, sigma, kappa)
        st = cell_status(obstacle, valid, res, xi, yi)
        if st != OK:
            return st, xi, yi, yawi, 0.0
        t_total += t
    return CANNOT_STOP, xi, yi, yawi, 0.0


@njit(cache=True)
def _time_step(
    elevation_m: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    speed: float,
    direction: int,
    kappa: float,
    u_along: float,
    dt: float,
) -> tuple[float, float, float, float, float]:
    """One predictor-corrector step in time: slope at the predicted midpoint of the step."""
    m = p[P_MASS]
    b = p[P_DRAG]
    v_cap = _speed_cap(p, direction)
    offset = 0.0 if direction > 0 else math.pi
    theta = directional_slope_rad(elevation_m, res, x, y, yaw + offset)
    a_n = net_force_n(p, u_along, theta)
    _, dist, _ = advance_time(m, b, a_n, speed, dt, v_cap)
    xm, ym, yawm = advance_arc(x, y, yaw, 0.5 * dist * math.cos(theta) * direction, kappa)
    theta = directional_slope_rad(elevation_m, res, xm, ym, yawm + offset)
    a_n = net_force_n(p, u_along, theta)
    v1, dist, t_moving = advance_time(m, b, a_n, speed, dt, v_cap)
    x1, y1, yaw1 = advance_arc(x, y, yaw, dist * math.cos(theta) * direction, kappa)
    return x1, y1, yaw1, v1, t_moving


@njit(cache=True)
def propagate(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    v: float,
    steering_rad: float,
    torque_command: float,
    duration_s: float,
    dt_max_s: float,
) -> tuple[int, float, float, float, float]:
    """Time-domain motion under control ``(δ, u)`` for ``duration_s`` (s) from ``(x, y, ψ, v)``.

    ``v`` is signed (negative = reversing), ``u`` in [-1, 1] is the torque command (+ drives
    forward, − drives in reverse; opposing the motion it brakes). From rest the vehicle moves
    only if the commanded drive beats gravity and rolling resistance; otherwise it stays put
    and the status is ``STALL``. The pose is checked after every step of at most ``dt_max_s``;
    on the first bad step the motion stops there with that status.
    Returns ``(status, x, y, yaw, v)``.
    """
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    remaining = duration_s
    status = OK
    guard = 0
    while remaining > 1e-12 and guard < 1000000:
        guard += 1
        if v > 0.0:
            direction = 1
        elif v < 0.0:
            direction = -1
        elif torque_command > 0.0:
            direction = 1
        elif torque_command < 0.0:
            direction = -1
        else:
            return STALL, x, y, wrap_angle(yaw), 0.0
        speed = abs(v)
        u_along = torque_command * direction
        dt = remaining if remaining < dt_max_s else dt_max_s
        if speed == 0.0:
            offset = 0.0 if direction > 0 else math.pi
            theta = directional_slope_rad(elevation_m, res, x, y, yaw + offset)
            if net_force_n(p, u_along, theta) <= 0.0:
                return STALL, x, y, wrap_angle(yaw), 0.0
        x, y, yaw, speed, t_moving = _time_step(
            elevation_m, res, p, x, y, yaw, speed, direction, kappa, u_along, dt)
        st = cell_status(obstacle, valid, res, x, y)
        if st != OK:
            return st, x, y, wrap_angle(yaw), speed * direction
        if t_moving < dt:
            # Came to rest inside the step; what happens next is decided from rest.
            v = 0.0
            remaining -= t_moving
            if t_moving <= 0.0:
                # At rest and held there (braking command from rest): nothing more happens.
                return status, x, y, wrap_angle(yaw), 0.0
            continue
        v = speed * direction
        remaining -= dt
    return status, x, y, wrap_angle(yaw), v


@njit(cache=True)
def simulate_controls(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    start: np.ndarray,
    controls: np.ndarray,
    durations_s: np.ndarray,
    dt_max_s: float,
) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Re-simulate a control path from ``start = (x, y, ψ, v)``, recording every step.

    ``controls[k] = (δ, u)`` is held for ``durations_s[k]``. Returns
    ``(status, failed_control_index, boundary_states, dense)``: ``boundary_states[k]`` is the
    state before control ``k`` (and the last row the end state), ``dense`` has rows
    ``(t, x, y, ψ, v, control_index)`` at every step. A stall of a control that should move the
    vehicle is a failure (``STALL``), as is any obstacle, invalid cell or map edge.
    """
    n = controls.shape[0]
    boundary = np.empty((n + 1, 4))
    steps_est = 1
    for k in range(n):
        steps_est += int(math.ceil(durations_s[k] / dt_max_s)) + 1
    dense = np.empty((steps_est, 6))
    x, y, yaw, v = start[0], start[1], start[2], start[3]
    t = 0.0
    row = 0
    dense[row] = (t, x, y, yaw, v, 0.0)
    row += 1
    for k in range(n):
        boundary[k] = (x, y, yaw, v)
        remaining = durations_s[k]
        steps = max(1, int(math.ceil(remaining / dt_max_s - 1e-9)))
        dt = remaining / steps
        for _ in range(steps):
            st, x1, y1, yaw1, v1 = propagate(elevation_m, obstacle, valid, res, p, x, y, yaw, v,
                                             controls[k, 0], controls[k, 1], dt, dt)
            stalled_on_drive = st == STALL and abs(controls[k, 1]) > 0.0 and \
                not (v != 0.0 and controls[k, 1] * v < 0.0)
            if st != OK and (st != STALL or stalled_on_drive):
                boundary[k + 1] = (x1, y1, yaw1, v1)
                dense[row] = (t + dt, x1, y1, yaw1, v1, float(k))
                return st, k, boundary[: k + 2], dense[: row + 1]
            x, y, yaw, v = x1, y1, yaw1, v1
            t += dt
            if row < steps_est:
                dense[row] = (t, x, y, yaw, v, float(k))
                row += 1
    boundary[n] = (x, y, yaw, v)
    return OK, -1, boundary, dense[:row]
