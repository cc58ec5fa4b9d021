"""What ``braking_decel_m_s2`` means: the vehicle's deceleration while braking, in one place.

``braking_decel_m_s2`` (a_b, m/s²) is the vehicle's longitudinal deceleration under full
brakes on level ground: the service brakes, rolling resistance and drag together, as a user
reads "braking deceleration". The brakes supply what the resistances do not, never a
negative force: under a brake command of share ``β`` in (0, 1] (``-u`` of a torque command
``u < 0``) the brake force is

    F_b = max(0, m a_b β − R + G_down),   R = rolling + b v²,   G_down = max(0, −m g sin θ)

(θ the slope along travel, uphill positive), and the tyres give it within the grip the
friction circle leaves (:func:`ompl_terrain.vehicle.envelope.tyre_force`). So:

* on level ground the vehicle decelerates at a_b β (at a_b β exactly while the resistances
  alone give less; faster than that only when rolling resistance and drag alone give more);
* downhill the brakes also hold gravity's share: the same net deceleration a_b β, as long as
  the grip allows (a runaway or a stop that cannot be made is then the grip's, not the
  brakes'; holding a speed cap downhill needs no deceleration and is bounded by the grip
  alone);
* uphill gravity comes on top: a_b β + g sin θ.

Within one substep the brake force is set at the substep's entry speed and held (the
longitudinal model's closed forms take a constant force ``A`` and the drag ``b v²``), so the
deceleration is a_b β at the entry and slightly less after it as the drag falls with the
speed (by b (v0² − v²) / m: 0.15 m/s² over a 0.25 m substep braked from 4 m/s with the
default vehicle), never more.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ompl_terrain.vehicle.layout import P_BRAKE, P_MASS


@njit(cache=True, inline="always")
def brake_force_n(p: np.ndarray, brake_share: float, resist_n: float, gravity_n: float
                  ) -> float:
    """The service brakes' force (N, >= 0, against the motion) under a brake command of
    share ``brake_share`` in (0, 1], before the grip bounds it: what the resistances
    ``resist_n`` (N: rolling resistance and drag, ``b v²`` at the substep's entry speed) and
    gravity downhill (``gravity_n``, N, m g sin θ, uphill positive) leave of the vehicle's
    deceleration ``braking_decel_m_s2 · brake_share`` (module doc)."""
    hold_n = -gravity_n if gravity_n < 0.0 else 0.0
    force = p[P_MASS] * p[P_BRAKE] * brake_share - resist_n + hold_n
    return force if force > 0.0 else 0.0


@njit(cache=True, inline="always")
def full_brake_decel_m_s2(braking_decel_m_s2: float, gravity_along_m_s2: float) -> float:
    """The net deceleration (m/s²) under full brakes with the grip not binding and the
    brakes engaged: a_b, and gravity on top uphill (``gravity_along_m_s2`` = g sin θ, uphill
    positive; downhill the brakes hold it)."""
    return braking_decel_m_s2 + (gravity_along_m_s2 if gravity_along_m_s2 > 0.0 else 0.0)


@njit(cache=True, inline="always")
def brake_share_for(braking_decel_m_s2: float, decel_m_s2: float, gravity_along_m_s2: float
                    ) -> float:
    """The brake command's share (>= 0; above 1 the brakes cannot) that gives the net
    deceleration ``decel_m_s2`` (m/s²) on a slope of ``gravity_along_m_s2`` = g sin θ: the
    inverse of :func:`full_brake_decel_m_s2` scaled by the share."""
    uphill = gravity_along_m_s2 if gravity_along_m_s2 > 0.0 else 0.0
    share = (decel_m_s2 - uphill) / braking_decel_m_s2
    return share if share > 0.0 else 0.0
