"""Braking ahead of a slower surface class: the speed ceiling the caps ahead set.

A surface class may cap the speed (``low_vegetation``: 2 m/s). A substep driven on such a
class (the class under its end point, :mod:`ompl_terrain.vehicle.surface`) must be entered
at or below the cap: the vehicle brakes before it, within ``braking_decel_m_s2`` and
traction, as it already brakes before an arc whose side-force cap is below its speed. The
one simulator does this per substep, for every caller alike (the search's primitives in both
modes, OMPL's propagator, re-simulation, the tracker): :func:`ceiling_ahead` looks along the
current arc for lower caps and gives the highest speed at a substep's end from which the
brakes still reach each of them by the start of the substep that enters it;
:func:`~ompl_terrain.vehicle.envelope_piece.governed_motion` then drives the substep at full
command up to that ceiling and holds it, or brakes down to it first. Where the vehicle still
arrives too fast (a turn towards the class, a slope that eats the brakes), the motion fails
with :data:`~ompl_terrain.vehicle.status.SURFACE_CAP`.

The ceiling is v = sqrt(c² + 2 a d) with a = ``braking_decel_m_s2`` (the vehicle's
deceleration under full brakes on level ground and downhill, :mod:`ompl_terrain.vehicle.
brake_law`; slightly less within a substep as the drag the brakes were set for falls, at
most 2 b a d_s / m over a substep d_s, 5 % for the default vehicle, which the substep of
margin below covers; short of it only where the grip bounds the brakes: a turn, a slippery
class), d the horizontal distance from the substep's end to one substep before the start of the
substep that enters the class (a substep of margin: a motion restarted mid-substep, as
OMPL's steps are, moves its substeps by up to one), the class sampled every substep along
the arc. It depends on the pose and the arc
alone, not on how long the motion lasts, so a primitive and the same control replayed by the
propagator agree. Maps without a capped class never call it (the table has no finite cap).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle import surface as sf
from ompl_terrain.vehicle.kinematics import advance_arc
from ompl_terrain.vehicle.layout import P_BRAKE, P_SURF, P_SURF_N, SURF_STRIDE


@njit(cache=True, inline="always")
def lowest_cap(p: np.ndarray) -> float:
    """The lowest speed cap (m/s) of the parameter vector's surface table (inf: none)."""
    low = math.inf
    for k in range(int(p[P_SURF_N])):
        cap = p[P_SURF + SURF_STRIDE * k + 2]
        if cap < low:
            low = cap
    return low


@njit(cache=True, inline="always")
def _cap_along(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float, yaw: float,
               kappa: float, along_m: float) -> float:
    """The speed cap (m/s) of the class ``along_m`` (m, signed) along the arc from the pose."""
    xk, yk, _ = advance_arc(x, y, yaw, along_m, kappa)
    return sf.surface_at_xy(p, valid, res, xk, yk)[2]


@njit(cache=True, _nrt=False, error_model="numpy")
def ceiling_ahead(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float,
                  cos_h: float, sin_h: float, kappa: float, direction: int, speed_m_s: float,
                  step_m: float, low_m_s: float) -> float:
    """The speed ceiling (m/s) at pose ``(x, y)``, heading ``(cos_h, sin_h)``, on the arc of
    curvature ``kappa`` (1/m) in ``direction``: the highest speed there from which braking at
    ``braking_decel_m_s2`` reaches every class cap met along the arc by the start of the
    substep (``step_m``, m horizontal) that enters it; inf when no cap within reach binds.

    ``speed_m_s`` bounds the speed the caller can reach (caps it cannot exceed are not looked
    for) and ``low_m_s`` is :func:`lowest_cap` (passed in, the caller knows it)."""
    a = p[P_BRAKE]
    if not speed_m_s > low_m_s or not a > 0.0:
        return math.inf
    # Beyond this a sample cannot bind: from it, braking at a from the speed reaches the
    # lowest cap in time.
    n = int(math.ceil((speed_m_s * speed_m_s - low_m_s * low_m_s) / (2.0 * a * step_m))) + 2
    yaw = math.atan2(sin_h, cos_h)
    best = math.inf
    for k in range(1, n + 1):
        # Braking room (m²/s²): down to the cap one substep before the substep that enters
        # the class, so that a motion restarted mid-substep (OMPL's steps, each from where
        # the last one stopped, on substeps of their own) still enters it at the cap.
        room = 2.0 * a * max(k - 2, 0) * step_m
        if low_m_s * low_m_s + room >= best * best:
            break  # no sample further on can lower the ceiling
        cap = _cap_along(p, valid, res, x, y, yaw, kappa, k * step_m * direction)
        if cap < math.inf:
            ceil = math.sqrt(cap * cap + room)
            if ceil < best:
                best = ceil
    return best


@njit(cache=True, _nrt=False, error_model="numpy")
def cap_within(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float,
               cos_h: float, sin_h: float, kappa: float, direction: int, dist_m: float,
               step_m: float) -> float:
    """The lowest class cap (m/s) met every ``step_m`` along the arc from pose ``(x, y)``
    over ``dist_m`` (m horizontal; inf: none): whether a primitive must be driven substep
    by substep, braking ahead (the paper mode's one closed form cannot)."""
    yaw = math.atan2(sin_h, cos_h)
    low = math.inf
    for k in range(1, int(math.ceil(dist_m / step_m)) + 1):
        cap = _cap_along(p, valid, res, x, y, yaw, kappa, k * step_m * direction)
        if cap < low:
            low = cap
    return low
