"""Bicycle kinematics with the reference point at the centre of gravity (paper eqs. 2-7).

The paper's primitive moves the centre of gravity along a circle of radius
``r_N = sqrt(l_r² + r_B²)``, ``r_B = l / tan δ``, tangent to the heading at its start, and
turns the yaw by ``φ = p / r_N`` for arc length ``p``. We write the same thing with a signed
curvature ``κ = sign(δ) / r_N`` and a signed arc length ``σ`` (negative when reversing), so
that a reverse primitive exactly retraces the forward one with the same steering.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def curvature_per_m(wheelbase_m: float, rear_to_cg_m: float, steering_rad: float) -> float:
    """Signed path curvature κ = sign(δ)/r_N (1/m) of the centre of gravity; 0 when δ = 0."""
    if steering_rad == 0.0:
        return 0.0
    t = math.tan(abs(steering_rad))
    r_b = wheelbase_m / t
    r_n = math.sqrt(rear_to_cg_m * rear_to_cg_m + r_b * r_b)
    return 1.0 / r_n if steering_rad > 0.0 else -1.0 / r_n


@njit(cache=True)
def advance_arc(
    x_m: float, y_m: float, yaw_rad: float, arc_m: float, curvature: float
) -> tuple[float, float, float]:
    """Pose after moving a signed horizontal arc length ``arc_m`` (m) at curvature κ (1/m).

    Positive ``arc_m`` moves forward along the heading, negative moves in reverse; yaw changes
    by ``κ · arc_m`` (paper eq. 7 with φ = p/r_N). Exact for a circle, no stepping.
    """
    if curvature == 0.0:
        return (x_m + arc_m * math.cos(yaw_rad), y_m + arc_m * math.sin(yaw_rad), yaw_rad)
    # Chord form of (sin ψ1 − sin ψ0)/κ, −(cos ψ1 − cos ψ0)/κ: the chord 2 sin(φ/2)/κ along
    # the mean heading ψ0 + φ/2. Same circle, but no cancellation as κ → 0 (nearly straight).
    half = 0.5 * curvature * arc_m
    chord = arc_m * math.sin(half) / half if half != 0.0 else arc_m
    mid = yaw_rad + half
    return x_m + chord * math.cos(mid), y_m + chord * math.sin(mid), yaw_rad + curvature * arc_m


@njit(cache=True)
def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped into [-π, π)."""
    two_pi = 2.0 * math.pi
    w = angle_rad - two_pi * math.floor((angle_rad + math.pi) / two_pi)
    # Rounding can land one ulp outside (e.g. π − 4e-16 gives −π − 4e-16): fold it back.
    if w < -math.pi:
        w += two_pi
    elif w >= math.pi:
        w -= two_pi
    return w
