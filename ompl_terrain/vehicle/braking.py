"""Braking along the current arc: to a lower speed before an arc whose side-force cap is
below it (:func:`simulate_brake`), or to rest before a direction change
(:func:`simulate_stop`), always integrated over the terrain in substeps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import gradient_at
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.brake_targets import simulate_brake_targets
from ompl_terrain.vehicle.cells import segment_status
from ompl_terrain.vehicle.distance_bounds import stop_beyond
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m, wrap_angle
from ompl_terrain.vehicle.layout import P_DRAG, P_MASS, P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.longitudinal import (
    advance_distance,
    net_force_cs,
    stopping_distance_m,
    time_over_distance,
)
from ompl_terrain.vehicle.motion_model import per_substep_forces
from ompl_terrain.vehicle.status import CANNOT_STOP, OK


@njit(cache=True, _nrt=False, error_model="numpy")
def simulate_brake_stepped(
    elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
    p: np.ndarray, x: float, y: float, yaw: float, c_yaw: float, s_yaw: float, speed: float,
    direction: int, kappa: float, sigma: float, c_step: float, s_step: float, c_half: float,
    s_half: float, target_speed: float, hull: np.ndarray, clearance: np.ndarray
) -> tuple[int, float, float, float, float]:
    """Brake at full service brakes within traction along the current arc from ``speed`` to
    ``target_speed`` (m/s, 0 = a stop). Substeps of signed arc ``sigma``; returns
    ``(status, x, y, yaw, time_s)``, ``CANNOT_STOP`` when the brakes cannot slow it.
    ``hull`` and ``clearance`` as in :func:`simulate_arc_stepped`; the body's check of the
    last substep, cut short by the stop, covers the whole substep (the search, which calls
    this, cannot allocate a hull for the part)."""
    # (One pass for several targets is the search's; one target is this.)
    return simulate_brake_targets(elevation_m, obstacle, valid, res, p, x, y, yaw, c_yaw,
                                  s_yaw, speed, direction, kappa, sigma, c_step, s_step,
                                  c_half, s_half, hull, clearance, target_speed, -1.0,
                                  -1.0)[0]


@njit(cache=True)
def simulate_brake(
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
    target_speed: float,
) -> tuple[int, float, float, float, float]:
    """Brake along the current arc from ``speed`` to ``target_speed`` (m/s): before an arc
    whose side-force cap is below the speed (:func:`arc_speed_cap_of`), or to rest (0).
    Returns ``(status, x, y, yaw, time_s)``; with the paper's model only stops exist."""
    if target_speed <= 0.0:
        return simulate_stop(elevation_m, obstacle, valid, res, p, x, y, yaw, speed,
                             direction, steering_rad, substep_m)
    if speed <= target_speed:
        return OK, x, y, yaw, 0.0
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    sigma = substep_m * direction
    return simulate_brake_stepped(
        elevation_m, obstacle, valid, res, p, x, y, yaw, math.cos(yaw), math.sin(yaw), speed,
        direction, kappa, sigma, math.cos(kappa * sigma), math.sin(kappa * sigma),
        math.cos(0.5 * kappa * sigma), math.sin(0.5 * kappa * sigma), target_speed,
        fp.sweep_hull(p, kappa, sigma), np.empty((0, 0), dtype=np.float32))


@njit(cache=True)
def arc_speed_cap_of(p: np.ndarray, direction: int, steering_rad: float) -> float:
    """Speed cap (m/s) on the arc of steering ``steering_rad`` in ``direction``."""
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    return env.arc_speed_cap(p, direction, kappa)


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
) -> tuple[int, float, float, float, float]:
    """Brake to rest (full service brakes, u = -1) along the current arc from ``speed``.

    Always integrated over the terrain in substeps of ``substep_m`` (m), whatever mode the
    search uses: a stop taken on the slope at its start alone lets a vehicle "brake" metres
    up a wall it could never climb. Returns ``(status, x, y, yaw, time_s)``;
    ``CANNOT_STOP`` when a slope downhill is too steep for the brakes to hold the vehicle.
    """
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    sigma = substep_m * direction
    return simulate_stop_stepped(
        elevation_m, obstacle, valid, res, p, x, y, yaw, math.cos(yaw), math.sin(yaw), speed,
        direction, kappa, sigma, math.cos(0.5 * kappa * sigma), math.sin(0.5 * kappa * sigma),
        math.cos(kappa * sigma), math.sin(kappa * sigma), fp.sweep_hull(p, kappa, sigma),
        np.empty((0, 0), dtype=np.float32))


# Not inlined: the search calls it once per node that changes direction, not per child, and
# inlined it compiled twice (the search's and simulate_stop's copies).
@njit(cache=True, _nrt=False, error_model="numpy")
def simulate_stop_stepped(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    c_yaw: float,
    s_yaw: float,
    speed: float,
    direction: int,
    kappa: float,
    sigma: float,
    c_half: float,
    s_half: float,
    c_step: float,
    s_step: float,
    hull: np.ndarray,
    clearance: np.ndarray,
) -> tuple[int, float, float, float, float]:
    """:func:`simulate_stop` with the trigonometry precomputed (the search's hot path):
    substeps of signed arc ``sigma`` (m) at curvature ``kappa`` (1/m), ``c_/s_half`` and
    ``c_/s_step`` the cosine and sine of ``kappa·sigma/2`` and ``kappa·sigma``, ``c_/s_yaw``
    of the start heading; ``hull`` and ``clearance`` as in :func:`simulate_brake_stepped`."""
    if speed <= 0.0:
        return OK, x, y, yaw, 0.0
    if per_substep_forces(p):
        return simulate_brake_stepped(elevation_m, obstacle, valid, res, p, x, y, yaw, c_yaw,
                                      s_yaw, speed, direction, kappa, sigma, c_step, s_step,
                                      c_half, s_half, 0.0, hull, clearance)
    m = p[P_MASS]
    b = p[P_DRAG]
    substep_m = abs(sigma)
    v = speed
    t_total = 0.0
    xi, yi = x, y
    travelled = 0.0
    body = hull[0, 0] > 0.0
    for _ in range(100000):
        x0, y0 = xi, yi
        if body:
            st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, xi, yi, c_yaw, s_yaw)
            if st != OK:
                return st, xi, yi, yaw + kappa * travelled, 0.0
        # Slope at the substep's midpoint along the travel direction.
        cm = c_yaw * c_half - s_yaw * s_half
        sm = s_yaw * c_half + c_yaw * s_half
        if kappa == 0.0:
            xm, ym = xi + 0.5 * sigma * c_yaw, yi + 0.5 * sigma * s_yaw
        else:
            xm, ym = xi + (sm - s_yaw) / kappa, yi - (cm - c_yaw) / kappa
        gx, gy = gradient_at(elevation_m, res, xm, ym)
        tan_t = (gx * cm + gy * sm) * direction
        sec_t = math.sqrt(1.0 + tan_t * tan_t)
        a_n = net_force_cs(p, -1.0, 1.0 / sec_t, tan_t / sec_t, v)
        if a_n >= b * v * v:  # no deceleration even at the entry speed (brake_law)
            return CANNOT_STOP, xi, yi, yaw + kappa * travelled, 0.0
        s_piece = substep_m * sec_t
        # (A stop proven longer than the substep skips its logarithm: distance_bounds.)
        s_stop = math.inf if stop_beyond(m, b, a_n, v, s_piece) else \
            stopping_distance_m(m, b, a_n, v)
        if s_stop <= s_piece:
            t_total += time_over_distance(m, b, a_n, v, 0.0, s_stop)
            travelled += s_stop / sec_t * direction
            xi, yi, yaw1 = advance_arc(x, y, yaw, travelled, kappa)
            st = segment_status(obstacle, valid, res, x0, y0, xi, yi)
            if st != OK:
                return st, xi, yi, yaw1, 0.0
            return OK, xi, yi, wrap_angle(yaw1), t_total
        reached, v, t, _ = advance_distance(m, b, a_n, v, s_piece, math.inf)
        if kappa == 0.0:
            xi, yi = xi + sigma * c_yaw, yi + sigma * s_yaw
        else:
            c1 = c_yaw * c_step - s_yaw * s_step
            s1 = s_yaw * c_step + c_yaw * s_step
            xi, yi = xi + (s1 - s_yaw) / kappa, yi - (c1 - c_yaw) / kappa
            c_yaw, s_yaw = c1, s1
        travelled += sigma
        st = segment_status(obstacle, valid, res, x0, y0, xi, yi)
        if st != OK:
            return st, xi, yi, yaw + kappa * travelled, 0.0
        t_total += t
    return CANNOT_STOP, xi, yi, yaw + kappa * travelled, 0.0
