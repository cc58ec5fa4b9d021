"""Braking along the current arc to up to three target speeds in one pass.

Braking at full service brakes from one state to a lower speed ``c`` and braking from it to
rest drive the same substeps until the speed falls to ``c``: the braking to ``c`` is a prefix
of the stop. The search needs, from every node it expands, the stop (before a direction
change) and the brakings to the side-force caps of the arcs slower than the node's speed;
:func:`simulate_brake_targets` integrates the braking once and reports where each target
speed is reached, each with the same arithmetic, in the same order, as
:func:`ompl_terrain.vehicle.braking.simulate_brake_stepped` alone (which calls it with one
target): the results are bit for bit those of separate calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.cells import segment_status
from ompl_terrain.vehicle.distance_bounds import brake_beyond
from ompl_terrain.vehicle.envelope_piece import _env_piece, _ground_of, surface_cap_status
from ompl_terrain.vehicle.kinematics import advance_arc, wrap_angle
from ompl_terrain.vehicle.layout import P_DRAG, P_MASS
from ompl_terrain.vehicle.longitudinal import braking_distance_m, time_over_distance
from ompl_terrain.vehicle.status import CANNOT_STOP, OK

BrakeResult = tuple[int, float, float, float, float]
"""``(status, x, y, yaw, time_s)`` of one braking, as :func:`simulate_brake_stepped`'s."""


@njit(cache=True, _nrt=False, error_model="numpy")
def simulate_brake_targets(
    elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
    p: np.ndarray, x: float, y: float, yaw: float, c_yaw: float, s_yaw: float, speed: float,
    direction: int, kappa: float, sigma: float, c_step: float, s_step: float, c_half: float,
    s_half: float, hull: np.ndarray, clearance: np.ndarray, target0: float,
    target1: float, target2: float
) -> tuple[BrakeResult, BrakeResult, BrakeResult]:
    """:func:`~ompl_terrain.vehicle.braking.simulate_brake_stepped` from ``speed`` to each of
    the target speeds ``target0 > target1 > target2 >= 0`` (m/s; a negative target and those
    after it are unused, their results ``(OK, x, y, yaw, 0)``; always passed, -1.0 for
    unused, so that one compiled signature serves every caller), in one pass over the
    substeps. Returns the three targets' ``(status, x, y, yaw, time_s)``: a braking that fails
    (an obstacle, ``CANNOT_STOP``, ...) before a target's speed fails that target the same."""
    n_targets = 1 if target1 < 0.0 else (2 if target2 < 0.0 else 3)
    m = p[P_MASS]
    b = p[P_DRAG]
    ds = abs(sigma)
    half = 0.5 * kappa * sigma
    chord = sigma * s_half / half if half != 0.0 else sigma
    dx = chord * (c_yaw * c_half - s_yaw * s_half)
    dy = chord * (s_yaw * c_half + c_yaw * s_half)
    z0fl, z0fr, z0rl, z0rr = env.wheel_heights(elevation_m, res, p, x, y, c_yaw, s_yaw)
    v = speed
    t_total = 0.0
    xi, yi = x, y
    travelled = 0.0
    body = hull[0, 0] > 0.0
    # (The targets' results; ``done`` of them are known.)
    r0 = r1 = r2 = (OK, x, y, yaw, 0.0)
    done = 0
    fail = (CANNOT_STOP, xi, yi, yaw, 0.0)
    for _ in range(100000):
        x0, y0 = xi, yi
        if body:
            st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, xi, yi, c_yaw, s_yaw)
            if st != OK:
                fail = (st, xi, yi, yaw + kappa * travelled, 0.0)
                break
        xn, yn = xi + dx, yi + dy
        c1 = c_yaw * c_step - s_yaw * s_step
        s1 = s_yaw * c_step + c_yaw * s_step
        xi_m, mu, v_cap, v = _ground_of(p, valid, res, xn, yn, math.inf, v)
        st = surface_cap_status(v, v_cap)
        if st != OK:  # ground whose cap is below the speed: braking came too late
            fail = (st, xn, yn, yaw + kappa * (travelled + sigma), 0.0)
            break
        st, a_n, reached, v1, t, _cap, sec_t, zfl, zfr, zrl, zrr, _sb, _ab = _env_piece(
            elevation_m, res, p, direction, kappa, -1.0, v, v_cap, ds, xn, yn, c1, s1,
            z0fl, z0fr, z0rl, z0rr, xi_m, mu, math.inf)
        if st != OK:
            fail = (st, xn, yn, yaw + kappa * (travelled + sigma), 0.0)
            break
        if a_n >= b * v * v:  # no deceleration even at the entry speed (brake_law)
            fail = (CANNOT_STOP, xi, yi, yaw + kappa * travelled, 0.0)
            break
        s_piece = ds * sec_t
        while done < n_targets:  # the targets reached in this substep
            target = target0 if done == 0 else (target1 if done == 1 else target2)
            if brake_beyond(m, b, a_n, v, target, s_piece):
                break  # (proven not reached here, without the logarithm: distance_bounds)
            s_target = braking_distance_m(m, b, a_n, v, target)
            if s_target > s_piece:
                break
            t_end = t_total + time_over_distance(m, b, a_n, v, target, s_target)
            gone = travelled + s_target / sec_t * direction
            xe, ye, yaw_e = advance_arc(x, y, yaw, gone, kappa)
            st = segment_status(obstacle, valid, res, x0, y0, xe, ye)
            out = (st, xe, ye, yaw_e, 0.0) if st != OK else (OK, xe, ye, wrap_angle(yaw_e),
                                                             t_end)
            if done == 0:
                r0 = out
            elif done == 1:
                r1 = out
            else:
                r2 = out
            done += 1
        if done == n_targets:
            return r0, r1, r2
        xi, yi = xn, yn
        dx, dy = dx * c_step - dy * s_step, dx * s_step + dy * c_step
        c_yaw, s_yaw = c1, s1
        z0fl, z0fr, z0rl, z0rr = zfl, zfr, zrl, zrr
        travelled += sigma
        st = segment_status(obstacle, valid, res, x0, y0, xi, yi)
        if st != OK:
            fail = (st, xi, yi, yaw + kappa * travelled, 0.0)
            break
        v = v1
        t_total += t
    else:
        fail = (CANNOT_STOP, xi, yi, yaw + kappa * travelled, 0.0)
    # The targets not reached share the failure that ended the braking.
    if done == 0:
        r0 = fail
    if done <= 1 and n_targets > 1:
        r1 = fail
    if n_targets > 2:
        r2 = fail
    return r0, r1, r2
