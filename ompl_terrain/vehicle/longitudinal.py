"""Point-mass longitudinal dynamics on a slope, solved in closed form (paper eqs. 10-15).

Along the direction of travel, with the speed ``v >= 0`` and a net force ``A`` that is constant
over a piece of constant slope θ (uphill positive):

    m dv/dt = A − b v²,    A = n·u·M_m/r − m g ξ cos θ / r − m g sin θ

(``n`` driven wheels, ``u`` the torque command along the travel direction). When the torque
command opposes the motion (``u < 0``) the service brakes act instead of the motors: they
give what rolling resistance, drag and gravity downhill leave of the vehicle's braking
deceleration ``a_b |u|`` (:mod:`ompl_terrain.vehicle.brake_law`), set at the entry speed
``v0``: ``A = −F_b − m g ξ cos θ / r − m g sin θ`` with
``F_b = max(0, m a_b |u| − m g ξ cos θ / r − b v0² + max(0, −m g sin θ))``, so that
``m dv/dt = −m a_b |u|`` at ``v0`` on level ground and downhill (gravity on top uphill).

Over a slope length ``s`` the exact solution is
``v²(s) = A/b + (v0² − A/b) e^(−2bs/m)`` and the elapsed time follows from the tanh / coth
(``A > 0``) or tan (``A <= 0``) solutions in time. We write the time in a form that never
subtracts nearly equal numbers (see :func:`time_over_distance`), so it is accurate from rest,
near the terminal speed and for ``A → 0``.

At rest the vehicle stays at rest unless ``A > 0``: rolling resistance and brakes hold it
(a *stall*). A motion that comes to rest before covering its length is infeasible.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle.brake_law import brake_force_n
from ompl_terrain.vehicle.layout import (
    P_DRAG,
    P_GRAVITY,
    P_MASS,
    P_ROLLING,
    P_TORQUE,
    P_WHEEL_RADIUS,
    P_WHEELS,
)

# A speed below this (m/s) counts as standing still: a motion ending slower has stalled.
STALL_SPEED_M_S = 1e-6
# Longest slope length (in units of m/(2b)) handled in one closed-form piece: beyond it the
# factor e^(−2bs/m) underflows the time formula's precision, so longer pieces are chained
# (atanh(v_t Q) near 1 loses ~e^X/X ulps: 20 gave 7e-9 relative error at 100 m, 8 gives 1e-13).
_MAX_DECAY_EXPONENT = 8.0


@njit(cache=True, error_model="numpy")
def net_force_n(p: np.ndarray, torque_command: float, slope_rad: float,
                speed_m_s: float = 0.0) -> float:
    """Net force A (N) along the direction of travel for a moving vehicle.

    ``torque_command`` in [-1, 1] is signed relative to the travel direction: +1 full drive,
    negative values brake: the vehicle's deceleration ``braking_decel_m_s2 · |u|`` at the
    speed ``speed_m_s`` (m/s; the brakes take what drag leaves there) on level ground and
    downhill, gravity on top uphill (:mod:`ompl_terrain.vehicle.brake_law`).
    """
    return net_force_cs(p, torque_command, math.cos(slope_rad), math.sin(slope_rad),
                        speed_m_s)


@njit(cache=True, inline="always")
def net_force_cs(p: np.ndarray, torque_command: float, cos_slope: float, sin_slope: float,
                 speed_m_s: float = 0.0) -> float:
    """:func:`net_force_n` given cos θ and sin θ (saves the trigonometry in hot loops)."""
    m = p[P_MASS]
    g = p[P_GRAVITY]
    rolling = m * g * cos_slope * p[P_ROLLING] / p[P_WHEEL_RADIUS]
    gravity = m * g * sin_slope
    if torque_command >= 0.0:
        drive = p[P_WHEELS] * torque_command * p[P_TORQUE] / p[P_WHEEL_RADIUS]
    else:
        drive = -brake_force_n(p, -torque_command,
                               rolling + p[P_DRAG] * speed_m_s * speed_m_s, gravity)
    return drive - rolling - gravity


@njit(cache=True, error_model="numpy")
def speed_sq_after(m: float, b: float, a_n: float, v0: float, s: float) -> float:
    """v² (m²/s²) after slope length ``s`` (m) from speed ``v0``; negative means it stopped."""
    e = math.exp(-2.0 * b * s / m)
    return a_n / b * (1.0 - e) + v0 * v0 * e


@njit(cache=True, error_model="numpy")
def stopping_distance_m(m: float, b: float, a_n: float, v0: float) -> float:
    """Slope length (m) to coast from ``v0`` to rest when ``A <= 0``: (m/2b) ln(1 + b v0²/|A|)."""
    if a_n > 0.0:
        return math.inf
    if a_n == 0.0:
        return math.inf if v0 > 0.0 else 0.0
    return m / (2.0 * b) * math.log1p(b * v0 * v0 / -a_n)


@njit(cache=True, error_model="numpy")
def braking_distance_m(m: float, b: float, a_n: float, v0: float, v1: float) -> float:
    """Slope length (m) to slow from ``v0`` to ``v1`` under ``A < b v0²``:
    (m/2b) ln((b v0² − A) / (b v1² − A)); inf when ``v1`` is at or below the terminal speed
    sqrt(A/b) (a brake force set at the entry speed can leave ``A > 0``)."""
    if b * v1 * v1 - a_n <= 0.0:
        return math.inf
    return m / (2.0 * b) * math.log((b * v0 * v0 - a_n) / (b * v1 * v1 - a_n))


@njit(cache=True, error_model="numpy")
def time_over_distance(m: float, b: float, a_n: float, v0: float, v1: float, s: float) -> float:
    """Time (s) to cover slope length ``s`` (m) from ``v0`` to ``v1`` under constant ``A`` (N).

    ``A > 0`` (terminal speed v_t = sqrt(A/b)): t = (m / (b v_t)) atanh(v_t Q) with
    Q = (1 − E)(v_t² + v0 v1) / ((v0 + v1)(v_t² + E v0²)), E = e^(−2bs/m), which is the
    tanh and the coth branch at once. ``A <= 0`` (c = sqrt(−A/b)): t = (m / (b c)) atan(c Q')
    with Q' = (1 − E)(v0² + c²) / ((v0 + v1)(c² + v0 v1)). Both tend to (m/b) Q as A → 0.
    """
    if s <= 0.0:
        return 0.0
    return _time_from_decay(m, b, a_n, v0, v1, -math.expm1(-2.0 * b * s / m))


@njit(cache=True, error_model="numpy")
def _time_from_decay(
    m: float, b: float, a_n: float, v0: float, v1: float, one_minus_e: float
) -> float:
    """:func:`time_over_distance` given ``1 − E = 1 − e^(−2bs/m)``."""
    e = 1.0 - one_minus_e
    if a_n > 0.0:
        vt2 = a_n / b
        vt = math.sqrt(vt2)
        q = one_minus_e * (vt2 + v0 * v1) / ((v0 + v1) * (vt2 + e * v0 * v0))
        arg = vt * q
        if arg < 1e-8:
            return m / b * q
        return m / (b * vt) * math.atanh(arg)
    c2 = -a_n / b
    c = math.sqrt(c2)
    q = one_minus_e * (v0 * v0 + c2) / ((v0 + v1) * (c2 + v0 * v1))
    arg = c * q
    if arg < 1e-8:
        return m / b * q
    return m / (b * c) * math.atan(arg)


@njit(cache=True, error_model="numpy")
def _distance_to_speed(m: float, b: float, a_n: float, v0: float, v1: float) -> float:
    """Slope length (m) to accelerate from ``v0`` to ``v1 < v_t`` under ``A > 0``."""
    vt2 = a_n / b
    return m / (2.0 * b) * math.log((vt2 - v0 * v0) / (vt2 - v1 * v1))


@njit(cache=True, error_model="numpy")
def advance_distance(
    m: float, b: float, a_n: float, v0: float, s: float, v_cap: float
) -> tuple[bool, float, float, bool]:
    """Cover slope length ``s`` (m) from ``v0`` (m/s) under constant ``A`` (N), speed capped.

    Returns ``(reached, v_end, time_s, capped)``. ``reached`` is False when the vehicle
    comes to rest first (a stall); then ``time_s`` is meaningless. ``capped`` says the brakes
    held the speed at ``v_cap`` over part of the piece.
    """
    if v0 <= STALL_SPEED_M_S and a_n <= 0.0:
        return False, 0.0, 0.0, False
    if v0 > v_cap:
        v0 = v_cap
    # Speed cap: when the vehicle would accelerate past v_cap it brakes to hold it.
    if a_n > b * v_cap * v_cap:
        if v0 >= v_cap:
            return True, v_cap, s / v_cap, True
        s_cap = _distance_to_speed(m, b, a_n, v0, v_cap)
        if s >= s_cap:
            t_cap = _time_chained(m, b, a_n, v0, s_cap)
            return True, v_cap, t_cap + (s - s_cap) / v_cap, True
    decay = 2.0 * b * s / m
    if decay > _MAX_DECAY_EXPONENT:
        v1_sq = speed_sq_after(m, b, a_n, v0, s)
        if v1_sq <= STALL_SPEED_M_S * STALL_SPEED_M_S:
            return False, 0.0, 0.0, False
        return True, math.sqrt(v1_sq), _time_chained(m, b, a_n, v0, s), False
    # The common short piece: one exponential serves the speed and the time.
    one_minus_e = -math.expm1(-decay)
    v1_sq = a_n / b * one_minus_e + v0 * v0 * (1.0 - one_minus_e)
    if v1_sq <= STALL_SPEED_M_S * STALL_SPEED_M_S:
        return False, 0.0, 0.0, False
    v1 = math.sqrt(v1_sq)
    return True, v1, _time_from_decay(m, b, a_n, v0, v1, one_minus_e), False


@njit(cache=True, error_model="numpy")
def _time_chained(m: float, b: float, a_n: float, v0: float, s: float) -> float:
    """Time over ``s`` (m), chaining pieces so e^(−2bs/m) never underflows the formula."""
    piece = _MAX_DECAY_EXPONENT * m / (2.0 * b)
    t = 0.0
    v = v0
    remaining = s
    while remaining > 0.0:
        ds = remaining if remaining < piece else piece
        v1 = math.sqrt(max(speed_sq_after(m, b, a_n, v, ds), 0.0))
        t += time_over_distance(m, b, a_n, v, v1, ds)
        v = v1
        remaining -= ds
    return t


@njit(cache=True, error_model="numpy")
def _ln_cosh(x: float) -> float:
    ax = abs(x)
    return ax + math.log1p(math.exp(-2.0 * ax)) - math.log(2.0)


@njit(cache=True, error_model="numpy")
def _ln_sinh(x: float) -> float:
    # x > 0
    return x + math.log1p(-math.exp(-2.0 * x)) - math.log(2.0)


@njit(cache=True, error_model="numpy")
def advance_time(
    m: float, b: float, a_n: float, v0: float, duration_s: float, v_cap: float
) -> tuple[float, float, float]:
    """Integrate ``m dv/dt = A − b v²`` exactly for ``duration_s`` from ``v0 >= 0``, capped.

    Returns ``(v_end, slope_distance_m, time_moving_s)``; ``time_moving_s < duration_s`` when
    the vehicle came to rest (it then stays at rest: the caller decides what happens next).
    """
    if duration_s <= 0.0:
        return v0, 0.0, 0.0
    if v0 > v_cap:
        v0 = v_cap
    if a_n > 0.0:
        vt = math.sqrt(a_n / b)
        k = b * vt / m
        if v0 >= v_cap and vt > v_cap:
            return v_cap, v_cap * duration_s, duration_s
        if abs(v0 - vt) <= 1e-12 * vt:
            return vt, vt * duration_s, duration_s
        if v0 < vt:
            a0 = math.atanh(v0 / vt)
            t_free = duration_s
            if vt > v_cap:
                t_cap = (math.atanh(v_cap / vt) - a0) / k
                if t_cap < duration_s:
                    t_free = t_cap
            x = k * t_free + a0
            dist = m / b * (_ln_cosh(x) - _ln_cosh(a0))
            if t_free < duration_s:
                return v_cap, dist + v_cap * (duration_s - t_free), duration_s
            return vt * math.tanh(x), dist, duration_s
        a0 = math.atanh(vt / v0)
        x = k * duration_s + a0
        return vt / math.tanh(x), m / b * (_ln_sinh(x) - _ln_sinh(a0)), duration_s
    if v0 <= 0.0:
        return 0.0, 0.0, 0.0
    if a_n == 0.0:
        w = 1.0 + b * v0 * duration_s / m
        return v0 / w, m / b * math.log(w), duration_s
    c = math.sqrt(-a_n / b)
    k = b * c / m
    alpha0 = math.atan(v0 / c)
    t_stop = alpha0 / k
    if duration_s >= t_stop:
        return 0.0, stopping_distance_m(m, b, a_n, v0), t_stop
    alpha = alpha0 - k * duration_s
    return c * math.tan(alpha), m / b * math.log(math.cos(alpha) / math.cos(alpha0)), duration_s
