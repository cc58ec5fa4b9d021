"""How long a control must be held to drive a primitive's arc (or to slow to a speed):
:func:`time_to_drive`, by regula falsi and bisection over replays of
:func:`~ompl_terrain.vehicle.propagate.propagate_control` (the search's re-timing).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.layout import P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.propagate import propagate_control
from ompl_terrain.vehicle.status import OK, STALL


@njit(cache=True)
def _arc_travelled(x0: float, y0: float, yaw0: float, x1: float, y1: float, yaw1: float,
                   kappa: float) -> float:
    """Signed arc (m) between two poses on one circle (or line) of curvature ``kappa``."""
    if kappa == 0.0:
        return (x1 - x0) * math.cos(yaw0) + (y1 - y0) * math.sin(yaw0)
    d = yaw1 - yaw0
    d -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
    return d / kappa


@njit(cache=True)
def time_to_drive(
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
    arc_m: float,
    dt_max_s: float,
    guess_s: float,
    target_speed_m_s: float = 0.0,
) -> tuple[int, float]:
    """Duration (s) for which control ``(δ, u = ±1)`` from ``(x, y, ψ, v)`` covers the signed
    horizontal arc ``arc_m`` under :func:`propagate_control` — so that replaying the control
    for that duration ends where the primitive ends. A braking control (``u`` opposing ``v``)
    with ``arc_m = 0`` asks instead for the time to slow to ``target_speed_m_s`` (0: to come
    to rest). Found to 1e-9 s: the smallest such duration lies in the returned ``(d - 1e-9,
    d]``.
    Returns ``(status, duration_s)``; a status other than OK means the motion fails first.

    Each trial duration replays the control from the start (the propagator's steps are the
    duration split evenly, so a longer replay is not a shorter one continued). The duration
    is plain bisection's, but found in about 7 replays instead of its 30 (most of the time
    :func:`ompl_terrain.planners.search.retime` took on a long path): Illinois regula falsi
    on the progress left (m, or m/s for a stop), from a probe just below the guess,
    brackets it first, and the bisection then replays only the midpoints inside that
    bracket.
    """
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    stopping = arc_m == 0.0
    sign = 1.0 if (v > 0.0 or (v == 0.0 and torque_command > 0.0)) else -1.0

    def progress(t_s: float) -> tuple[int, float]:
        """Status of the replay for ``t_s``, and how far it got past the goal (>= 0:
        reached): the arc beyond ``|arc_m|``, or for a stop the speed below the target."""
        st, x1, y1, yaw1, v1 = propagate_control(elevation_m, obstacle, valid, res, p, x, y,
                                                 yaw, v, steering_rad, torque_command, t_s,
                                                 dt_max_s)
        if st != OK:
            return st, -math.inf
        if stopping:
            return OK, target_speed_m_s - v1 * sign
        return OK, _arc_travelled(x, y, yaw, x1, y1, yaw1, kappa) * sign - abs(arc_m)

    lo = 0.0
    f_lo = -math.inf  # (unknown until a replay ends short of the goal without failing)
    hi = max(guess_s, 1e-3)
    f_hi = 0.0
    for _ in range(60):
        st, f_hi = progress(hi)
        if st == OK and f_hi >= 0.0:
            break
        if st != OK:
            # Fails before covering the arc: shrink towards where it still succeeds.
            hi_fail = hi
            for _ in range(60):
                mid = 0.5 * (lo + hi_fail)
                st_mid, f_mid = progress(mid)
                if st_mid == OK and f_mid >= 0.0:
                    hi, f_hi = mid, f_mid
                    break
                if st_mid != OK:
                    hi_fail = mid
                else:
                    lo, f_lo = mid, f_mid
                if hi_fail - lo < 1e-9:
                    return st, hi_fail
            else:
                return st, hi_fail
            break
        lo, f_lo = hi, f_hi
        hi *= 1.5
    else:
        return STALL, hi
    # A bracket [known_lo, known_hi] of the smallest duration that reaches, narrowed by
    # Illinois regula falsi (a bisection every eighth step, a guard: on re-timing's own
    # drives Illinois alone needs no more replays)...
    known_lo, known_hi = lo, hi
    side = 0  # which end the last step moved (for Illinois' halving)
    k = 0
    # While no replay has ended short of the goal, the next probe is a little below the
    # shortest that reached (2 % of it, then 4, 8...): the guess is the search's duration,
    # a few per cent off, where the midpoint of [0, guess] would waste a replay or two.
    below = 0.02
    while known_hi - known_lo > 1e-9:
        k += 1
        t = 0.5 * (known_lo + known_hi)
        if f_lo == -math.inf and below < 0.5:
            t = max(known_hi * (1.0 - below), t)
            below *= 2.0
        elif k % 8 != 0 and f_lo > -math.inf and f_hi > f_lo:
            t = known_hi - f_hi * (known_hi - known_lo) / (f_hi - f_lo)
            t = min(max(t, known_lo + 0.25e-9), known_hi - 0.25e-9)
        st, f_t = progress(t)
        if st == OK and f_t >= 0.0:
            known_hi, f_hi = t, f_t
            if side > 0:
                f_lo *= 0.5
            side = 1
        else:
            known_lo = t
            f_lo = f_t if st == OK else -math.inf
            if side < 0 and f_lo > -math.inf:
                f_hi *= 0.5
            side = -1
    # ...then the bisection of [lo, hi] to 1e-9 s, replaying only the midpoints inside that
    # bracket (the others' answers are known where the progress grows with the duration, as
    # a drive's arc and a brake's loss of speed do): plain bisection's duration, bit for bit,
    # in a replay or two more.
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        if mid <= known_lo:
            lo = mid
        elif mid >= known_hi:
            hi = mid
        else:
            st, f_mid = progress(mid)
            if st == OK and f_mid >= 0.0:
                hi = known_hi = mid
            else:
                lo = known_lo = mid
    return OK, hi
