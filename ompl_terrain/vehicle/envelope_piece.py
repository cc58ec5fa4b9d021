"""One substep of motion under the vehicle envelope's forces.

With any envelope limit on (``p[P_ENVELOPE] != 0``) or a surface layer, every motion runs
through :func:`_env_piece` at each substep: the body's wheels on the DTM give the slope,
pitch and roll; the friction circle bounds the tyre force (:func:`_grip_motion`); holding
the speed cap, load transfer, tip-over and steps are checked; :func:`_ground_of` gives the
surface class the substep drives on, and :func:`_entry_status` refuses an arc entered faster
than its side-force cap. With every limit off these functions are never called and the
paper's model runs unchanged (bit for bit).

(The envelope's larger pieces are called, not inlined: inlining them into every caller, the
search kernel twice, multiplied numba's compile time for a cold run, for a call overhead of
a few ns a substep.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import surface as sf
from ompl_terrain.vehicle.layout import P_DRAG, P_GRAVITY, P_MASS, P_MU, P_ROLLING, P_WHEEL_RADIUS
from ompl_terrain.vehicle.longitudinal import (
    advance_distance,
    braking_distance_m,
    time_over_distance,
)
from ompl_terrain.vehicle.motion_model import _speed_cap
from ompl_terrain.vehicle.status import LATERAL, OK, SURFACE_CAP


@njit(cache=True, inline="always")
def _entry_status(p: np.ndarray, direction: int, cap: float, speed: float) -> int:
    """LATERAL when the vehicle enters an arc faster than its side-force cap ``cap`` (m/s,
    :func:`ompl_terrain.vehicle.envelope.arc_speed_cap`; it must brake before the arc, see
    :func:`simulate_brake`), else OK."""
    if speed > cap * (1.0 + 1e-9) + 1e-12 and cap < _speed_cap(p, direction):
        return LATERAL
    return OK


@njit(cache=True, inline="always")
def _ground_of(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float,
               v_cap: float, speed: float) -> tuple[float, float, float, float]:
    """The ground a substep ending at ``(x, y)`` drives on (:mod:`ompl_terrain.vehicle.
    surface`): ``(ξ_m, μ, v_cap, speed)``, the entry speed held to the cap ``v_cap`` passed
    in (the arc's), then the cap lowered to the class's speed cap. The entry speed is not
    lowered to the class's cap: the vehicle must have braked for it before
    (:mod:`ompl_terrain.vehicle.surface_ahead`), and a caller seeing ``speed > v_cap`` fails
    the motion (:func:`surface_cap_status`). The class's μ bounds the side force through the
    friction circle (:func:`_grip_motion`), not through the arc's speed cap, which is the
    vehicle's own μ's: a turn too fast for slippery ground fails as a slide rather than
    being slowed."""
    if not sf.has_layer(p):
        return p[P_ROLLING], p[P_MU], v_cap, min(speed, v_cap)
    xi_m, mu, cap = sf.surface_at_xy(p, valid, res, x, y)
    if speed > v_cap:
        speed = v_cap
    if cap < v_cap:
        v_cap = cap
    return xi_m, mu, v_cap, speed


@njit(cache=True, inline="always")
def surface_cap_status(speed: float, v_cap: float) -> int:
    """SURFACE_CAP when a substep is entered faster than its cap ``v_cap`` (the class's,
    from :func:`_ground_of`) beyond rounding, else OK."""
    if speed > v_cap * (1.0 + 1e-9) + 1e-12:
        return SURFACE_CAP
    return OK


@njit(cache=True, _nrt=False, error_model="numpy")
def _grip_motion(p: np.ndarray, u_along: float, v0: float, kappa: float, s: float,
                 v_cap: float, f_z: float, g_lat_lo: float, g_lat_hi: float, rolling: float,
                 gravity: float, mu: float) -> tuple[int, float, bool, float, float, bool,
                                                     float, float, float]:
    """One closed-form piece of slope length ``s`` (m) from ``v0`` under torque command
    ``u_along``, the tyre force within the friction circle: normal specific force ``f_z``,
    side force that of the turn at the piece's highest speed plus the lateral gravity in
    ``[g_lat_lo, g_lat_hi]`` that loads the tyres most, on ground of friction coefficient
    ``mu``. Holding the speed cap ``v_cap`` must fit the brakes and the grip.

    Returns ``(status, A, reached, v1, time_s, capped, tyre_force_n, f_y_max, free_min_n)``:
    ``status`` LATERAL (sliding) or RUNAWAY (the cap cannot be held), else OK with the
    motion (``reached`` False when it comes to rest first); ``f_y_max`` the largest lateral
    specific force met (m/s²) and ``free_min_n`` the least grip left beside it (N).
    """
    m = p[P_MASS]
    b = p[P_DRAG]
    turn = v0 * v0 * kappa
    f_y_max = max(abs(turn + g_lat_lo), abs(turn + g_lat_hi))
    free = env.free_long_force_mu(p, mu, f_z, f_y_max)
    if free < 0.0:
        return LATERAL, 0.0, False, 0.0, 0.0, False, 0.0, f_y_max, free
    resist = rolling + b * v0 * v0  # (the brakes take what it leaves: brake_law)
    force, _bound = env.tyre_force(p, u_along, free, resist, gravity)
    a_n = force - rolling - gravity
    reached, v1, t, capped = advance_distance(m, b, a_n, v0, s, v_cap)
    if reached and v1 > v0 and kappa != 0.0:
        turn = v1 * v1 * kappa
        f_y1 = max(abs(turn + g_lat_lo), abs(turn + g_lat_hi))
        if f_y1 > f_y_max:
            f_y_max = f_y1
            free = env.free_long_force_mu(p, mu, f_z, f_y1)
            if free < 0.0:
                return LATERAL, 0.0, False, 0.0, 0.0, False, 0.0, f_y_max, free
            force1, bound1 = env.tyre_force(p, u_along, free, resist, gravity)
            if bound1 and abs(force1) < abs(force):
                # At the (higher) end speed the turn takes more of the grip than the drive
                # left it: drive the piece again on what is left then.
                force = force1
                a_n = force - rolling - gravity
                reached, v1, t, capped = advance_distance(m, b, a_n, v0, s, v_cap)
    if capped:
        # Held at the cap: the tyres give exactly what balances the slope, rolling and drag.
        turn = v_cap * v_cap * kappa
        f_y_cap = max(abs(turn + g_lat_lo), abs(turn + g_lat_hi))
        f_y_max = max(f_y_max, f_y_cap)
        st = env.hold_status_mu(p, mu, f_z, f_y_cap, rolling + gravity + b * v_cap * v_cap)
        if st != OK:
            return st, a_n, reached, v1, t, capped, force, f_y_max, free
        free = min(free, env.free_long_force_mu(p, mu, f_z, f_y_cap))
    return OK, a_n, reached, v1, t, capped, force, f_y_max, free


@njit(cache=True, _nrt=False, error_model="numpy")
def governed_motion(p: np.ndarray, u_along: float, v0: float, kappa: float, s: float,
                    v_cap: float, ceil: float, f_z: float, g_lat_lo: float, g_lat_hi: float,
                    rolling: float, gravity: float, mu: float
                    ) -> tuple[int, float, bool, float, float, bool, float, float, float,
                               float, float]:
    """:func:`_grip_motion` under the speed ceiling ``ceil`` (m/s) of a slower surface class
    ahead (:func:`ompl_terrain.vehicle.surface_ahead.ceiling_ahead`; inf: the same as
    :func:`_grip_motion`). A piece that would end above the ceiling is driven up to it and
    held there, or, entered above it, braked down to it at full service brakes within
    traction first, then held: the brake-ahead the search already does before an arc's
    side-force cap, here within the substep.

    Returns :func:`_grip_motion`'s tuple and ``(s_brake_m, a_brake_n)``: the slope length
    braked first (0: none; ``s``: the whole piece) and the net force (N) meanwhile; the
    tuple's ``A`` is then the force of the held rest (a caller that cuts the piece by time
    needs both). SURFACE_CAP when the brakes cannot slow the vehicle here at all."""
    out = _grip_motion(p, u_along, v0, kappa, s, v_cap, f_z, g_lat_lo, g_lat_hi, rolling,
                       gravity, mu)
    st, a_n, reached, v1, t, capped, force, f_y, free = out
    if st != OK or not reached or not v1 > ceil * (1.0 + 1e-12):
        return st, a_n, reached, v1, t, capped, force, f_y, free, 0.0, 0.0
    hold = min(v_cap, ceil)
    if v0 <= ceil:  # up to the ceiling, then held there by the brakes (as any cap)
        st, a_n, reached, v1, t, capped, force, f_y, free = _grip_motion(
            p, u_along, v0, kappa, s, hold, f_z, g_lat_lo, g_lat_hi, rolling, gravity, mu)
        return st, a_n, reached, v1, t, capped, force, f_y, free, 0.0, 0.0
    st, a_b, reached_b, v_b, t_b, _c, force_b, f_y_b, free_b = _grip_motion(
        p, -1.0, v0, kappa, s, v_cap, f_z, g_lat_lo, g_lat_hi, rolling, gravity, mu)
    if st != OK:
        return st, a_b, False, 0.0, 0.0, False, force_b, f_y_b, free_b, 0.0, 0.0
    m = p[P_MASS]
    b = p[P_DRAG]
    if a_b >= b * v0 * v0:  # (no deceleration even at the entry: brake_law)
        return SURFACE_CAP, a_b, False, 0.0, 0.0, False, force_b, f_y_b, free_b, 0.0, 0.0
    s_b = braking_distance_m(m, b, a_b, v0, ceil)
    if s_b >= s:  # braking all along (and still above the ceiling at its end)
        return OK, a_b, reached_b, v_b, t_b, False, force_b, f_y_b, free_b, s, a_b
    t1 = time_over_distance(m, b, a_b, v0, ceil, s_b)
    st, a_n, reached, v1, t, capped, force, f_y, free = _grip_motion(
        p, u_along, ceil, kappa, s - s_b, hold, f_z, g_lat_lo, g_lat_hi, rolling, gravity, mu)
    if st != OK:
        return st, a_n, False, 0.0, 0.0, False, force, f_y, free, 0.0, 0.0
    # The load check takes the larger of the two forces (the brakes').
    return (OK, a_n, reached, v1, t1 + t, capped, force_b if abs(force_b) > abs(force)
            else force, max(f_y, f_y_b), min(free, free_b), s_b, a_b)


@njit(cache=True, _nrt=False, error_model="numpy")
def _env_piece(elevation_m: np.ndarray, res: float, p: np.ndarray, direction: int,
               kappa: float, u_along: float, v0: float, v_cap: float, run_m: float,
               xe: float, ye: float, ce: float, se: float, z0fl: float, z0fr: float,
               z0rl: float, z0rr: float, xi_m: float, mu: float, ceil: float
               ) -> tuple[int, float, bool, float, float, bool, float, float, float, float,
                          float, float, float]:
    """One substep of horizontal run ``run_m`` (m) ending at pose ``(xe, ye)``, heading
    ``(ce, se)``, from speed ``v0`` under torque command ``u_along`` (signed along travel),
    the start's wheel heights ``z0*`` given, on ground of rolling-resistance lever arm
    ``xi_m`` (m) and friction coefficient ``mu`` (:func:`_ground_of`).

    Returns ``(status, A, reached, v1, time_s, capped, sec θ, zfl, zfr, zrl, zrr, s_brake_m,
    a_brake_n)``: the net force A (N) the substep integrates, the closed-form motion over
    the whole substep at the speed cap ``v_cap`` (``reached`` False when it comes to rest
    first), the end's wheel heights for the next substep, and the braking ahead of a slower
    class under the ceiling ``ceil`` (m/s, ``math.inf`` for none; :func:`governed_motion`;
    always passed, so that one signature serves every caller). A status other than OK
    is the first limit broken.
    """
    zfl, zfr, zrl, zrr = env.wheel_heights(elevation_m, res, p, xe, ye, ce, se)
    tan_pitch, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
    st = env.geometry_status(p, tan_pitch, tan_roll, zfl - z0fl, zfr - z0fr, zrl - z0rl,
                             zrr - z0rr)
    if st != OK:
        return st, 0.0, False, 0.0, 0.0, False, 1.0, zfl, zfr, zrl, zrr, 0.0, 0.0
    z_mean0 = 0.25 * (z0fl + z0fr + z0rl + z0rr)
    z_mean1 = 0.25 * (zfl + zfr + zrl + zrr)
    tan_t = env.body_slope(p, z_mean0, z_mean1, tan_pitch, direction, run_m)
    sec_t = math.sqrt(1.0 + tan_t * tan_t)
    cos_t = 1.0 / sec_t
    sin_t = tan_t / sec_t
    m = p[P_MASS]
    g = p[P_GRAVITY]
    f_z, g_lat = env.specific_forces(p, cos_t, tan_roll)
    # Rolling resistance on the true normal force (the paper's m g cos θ, times cos φ).
    rolling = m * f_z * xi_m / p[P_WHEEL_RADIUS]
    gravity = m * g * sin_t
    s_brake = a_brake = 0.0
    if ceil == math.inf:  # (the common case: no slower class ahead)
        st, a_n, reached, v1, t, capped, force, f_y_hi, _free = _grip_motion(
            p, u_along, v0, kappa, run_m * sec_t, v_cap, f_z, g_lat, g_lat, rolling, gravity,
            mu)
    else:
        st, a_n, reached, v1, t, capped, force, f_y_hi, _free, s_brake, a_brake = \
            governed_motion(p, u_along, v0, kappa, run_m * sec_t, v_cap, ceil, f_z, g_lat,
                            g_lat, rolling, gravity, mu)
    if st != OK:
        return st, a_n, reached, v1, t, capped, sec_t, zfl, zfr, zrl, zrr, s_brake, a_brake
    fx_worst = force - rolling
    if capped:
        hold = rolling + gravity + p[P_DRAG] * v_cap * v_cap
        if abs(hold - rolling) > abs(fx_worst):
            fx_worst = hold - rolling
    st = env.load_status(p, f_z, direction * fx_worst / m, f_y_hi)
    return st, a_n, reached, v1, t, capped, sec_t, zfl, zfr, zrl, zrr, s_brake, a_brake
