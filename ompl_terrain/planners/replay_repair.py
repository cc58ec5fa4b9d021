"""Re-timing that keeps the replay on the search's path: a braking re-timed with the
primitive before it on their circle (:func:`braked_end`), and the repair of a speed the
search misjudged, a brake before a primitive that fails on a speed-dependent limit when
replayed (:func:`braked_arc`).

The search's paper model takes one slope per primitive and its tyre force at the primitive's
highest speed, so over the real terrain the replay's speed differs from the search's by a
few tenths of a m/s either way (two pits, weight 3: entering its arc 197 at 3.37 m/s where
the search had 2.97 m/s; ``slovenia-hill-climb``: 3.19 against 2.79 m/s at arc 47). Where
the replay arrives faster, a sharp arc on a side slope that the search judged within
traction fails as a side force in the replay, and the whole path was refused. Braking the end
of the arc before it, on that arc's circle, is what a driver would do; the replay is the
one simulator (:func:`~ompl_terrain.vehicle.propagate.propagate_control`), so a repaired
path is checked by the same physics as any other. Only the speed changes, not the path's
geometry.
"""

from __future__ import annotations

import math

import numpy as np

from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.layout import P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.propagate import propagate_control
from ompl_terrain.vehicle.status import LATERAL, OK, SURFACE_CAP, TIP_OVER

SPEED_LIMITED = (LATERAL, TIP_OVER, SURFACE_CAP)
"""The replay's failures a lower entry speed can cure (side force, load transfer's wheel
unloading, a slower surface class); a stall, an obstacle or a step it cannot."""

BRAKED_SHARES = (0.25, 0.5, 0.75)
"""Shares of the arc before the failing primitive that are braked (its end): the least
first. The rest of that arc is still driven at full torque, and the brake holds its
steering, so the path keeps its geometry: the arc ends where it ended, only slower."""

STOP_TOLERANCE_M = 1e-7
"""How close before the search's end a re-timed braking must end (m)."""

State = tuple[float, float, float, float]
"""``(x, y, ψ, v)``: local metres, radians, signed m/s."""

Piece = tuple[float, float, float, State]
"""One control of a repaired path: ``(steering_rad, torque_command, duration_s, end state)``."""


def replay_control(elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray,
                   res: float, p: np.ndarray, start: State, steering_rad: float,
                   torque_command: float, arc_m: float, dt_max_s: float, guess_s: float,
                   target_speed_m_s: float) -> tuple[int, float, State]:
    """One control re-timed to cover ``arc_m`` (signed, m; 0 with a braking command: to
    ``target_speed_m_s``) from ``start`` (:func:`~ompl_terrain.vehicle.drive_time.
    time_to_drive`, from ``guess_s``) and replayed for that duration
    (:func:`~ompl_terrain.vehicle.propagate.propagate_control`, steps of at most
    ``dt_max_s``): ``(status, duration_s, end state)``, the end ``start`` itself when
    re-timing fails."""
    x, y, yaw, v = start
    st, duration_s = time_to_drive(elevation_m, obstacle, valid, res, p, x, y, yaw, v,
                                   steering_rad, torque_command, arc_m, dt_max_s, guess_s,
                                   target_speed_m_s)
    if st != OK:
        return st, duration_s, start
    st, ex, ey, eyaw, ev = propagate_control(elevation_m, obstacle, valid, res, p, x, y, yaw,
                                             v, steering_rad, torque_command, duration_s,
                                             dt_max_s)
    return st, duration_s, (ex, ey, eyaw, ev)


def braked_arc(elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
               p: np.ndarray, before: State, prev: tuple[float, int, float, float],
               failing: tuple[float, int, float, float], dt_max_s: float
               ) -> list[Piece] | None:
    """The arc before a failing primitive, driven again from ``before`` with its end braked,
    so that the failing primitive, entered slower, replays: ``prev`` and ``failing`` are
    ``(steering_rad, direction, arc_m, guessed duration_s)`` of the two primitives (arc
    horizontal, m; a duration to start re-timing's search from, s). Tries
    :data:`BRAKED_SHARES` of ``prev``'s arc, least first; stepped at ``dt_max_s`` (s).
    Returns the three controls (drive, brake, the failing primitive), or None when no share
    makes both primitives replay."""
    v = before[3]
    steer0, d0, arc0_m, guess0_s = prev
    steer1, d1, arc1_m, guess1_s = failing
    if d0 != d1 or (v != 0.0 and v * d0 < 0.0):
        return None  # (a change of direction between them: the stop already slows it)
    grids = (elevation_m, obstacle, valid, res, p)
    for share in BRAKED_SHARES:
        driven_m = arc0_m * (1.0 - share)
        st, drive_s, mid = replay_control(*grids, before, steer0, float(d0), driven_m * d0,
                                          dt_max_s, guess0_s * (1.0 - share), 0.0)
        if st != OK or mid[3] * d0 <= 0.0:
            continue
        st, brake_s, braked = replay_control(*grids, mid, steer0, float(-d0),
                                             (arc0_m - driven_m) * d0, dt_max_s,
                                             guess0_s * share, 0.0)
        if st != OK or braked[3] * d0 <= 0.0:
            continue
        st, arc_s, end = replay_control(*grids, braked, steer1, float(d1), arc1_m * d1,
                                        dt_max_s, guess1_s, 0.0)
        if st == OK:
            return [(steer0, float(d0), drive_s, mid), (steer0, float(-d0), brake_s, braked),
                    (steer1, float(d1), arc_s, end)]
    return None


def arc_between(p: np.ndarray, steering_rad: float, a: State, b: State) -> float:
    """Signed horizontal arc (m) from pose ``a`` to pose ``b`` on the circle (or line) of
    steering ``steering_rad``."""
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    if kappa == 0.0:
        return (b[0] - a[0]) * math.cos(a[2]) + (b[1] - a[1]) * math.sin(a[2])
    turn = (b[2] - a[2] + math.pi) % (2.0 * math.pi) - math.pi
    return turn / kappa


def braked_end(elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
               p: np.ndarray, before: State, steering_rad: float, direction: int,
               drive_arc_m: float, guess_s: float, total_arc_m: float,
               target_speed_m_s: float, dt_max_s: float) -> list[Piece] | None:
    """A primitive and the braking after it on the same circle (the search's brake to the
    next arc's cap, ``target_speed_m_s`` > 0, or its stop before a change of direction, 0),
    re-timed so that the braking ends where the search's ended, ``total_arc_m`` (m) from
    ``before`` along the circle: the brake starts earlier when the replay arrives faster.

    Re-timing each to its own end (the drive to its arc, the brake to its speed) lets the
    braking distance follow the replay's speed, and on a curve that turns the heading: on the
    5 km tiled map's other diagonal the brakings took the replay 0.2 m and 1.2 mrad off the
    search's path over 3,000 primitives, enough to fail a side force the search had at its
    limit, and to end 2.04 m from a goal of 2 m. Returns ``(drive, brake)`` as two controls,
    or None when the brake cannot start within the primitive (the caller re-times them
    apart); when the replay is slower, the brake starts later, past the primitive's end on
    the same circle (the drive control then covers more than the primitive's arc)."""
    u = float(direction)
    grids = (elevation_m, obstacle, valid, res, p)

    def drive_to(s_m: float) -> tuple[int, float, State]:
        return replay_control(*grids, before, steering_rad, u, s_m * direction, dt_max_s,
                              guess_s * s_m / drive_arc_m, 0.0)

    def brake_from(mid: State, arc_m: float) -> tuple[int, float, State]:
        # arc_m 0: to the target speed; else over that arc (m)
        return replay_control(*grids, mid, steering_rad, -u, arc_m * direction, dt_max_s,
                              0.1, target_speed_m_s)

    def attempt(s_m: float) -> tuple[float, list[Piece] | None]:
        """How far past the search's end the braking from ``s_m`` ends (m), and the two
        controls; -inf/None when the motion fails."""
        st, t_d, mid = drive_to(s_m)
        if st != OK or mid[3] * direction <= 0.0:
            return -math.inf, None
        st, t_b, end = brake_from(mid, 0.0)
        if st != OK:
            return -math.inf, None
        over = arc_between(p, steering_rad, before, end) * direction - total_arc_m
        return over, [(steering_rad, u, t_d, mid), (steering_rad, -u, t_b, end)]

    over, pieces = attempt(drive_arc_m)
    if pieces is None:
        return None
    if -STOP_TOLERANCE_M < over <= 0.0:
        return pieces
    if over < 0.0:
        # Slower than the search: the brake starts later, past the primitive's end (on the
        # same circle); driven to the search's end, a replay at or below the target needs
        # no braking at all.
        lo, f_lo = drive_arc_m, over
        over, far = attempt(total_arc_m)
        if far is None:
            return pieces
        if over <= 0.0:
            return far
        hi, f_hi, best = total_arc_m, over, pieces
    else:
        lo, f_lo, hi, f_hi, best = 0.0, -total_arc_m, drive_arc_m, over, None
    # The brake's start s (m along the circle) for which it ends at the search's end:
    # regula falsi (Illinois) on the overshoot, which is nearly linear in s, bracketed by
    # [lo (short or at the end), hi (past it)]; a few replays, not bisection's thirty.
    side = 0
    for _ in range(40):
        s_m = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        s_m = min(max(s_m, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))
        over, pieces = attempt(s_m)
        if pieces is None:
            return best
        if over <= 0.0:
            lo, f_lo, best = s_m, over, pieces
            if over > -STOP_TOLERANCE_M:
                return best
            if side < 0:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = s_m, over
            if side > 0:
                f_lo *= 0.5
            side = 1
    return best
