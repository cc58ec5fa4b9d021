"""Closed-loop check: a path tracker drives the trajectory through the project's propagator.

Steering is pure pursuit (Coulter, "Implementation of the pure pursuit path tracking
algorithm", CMU-RI-TR-92-01, 1992) on the piece being driven, with a lookahead that grows
with speed; in reverse the same geometry is applied to the direction of travel. Speed is the
profile's, held by the model's feed-forward force (mass times the profile's acceleration,
plus rolling resistance, gravity on the slope and drag) and a proportional correction; at a
cusp the tracker brakes to rest, then drives the next piece. Every step goes through
:func:`ompl_terrain.vehicle.dynamics.propagate`, the one simulator, with the map, the
envelope and the body, so an obstacle, an envelope breach or a stall ends the drive with the
simulator's reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ompl_terrain.trajectory.geometry import steering_for_curvature
from ompl_terrain.vehicle import dynamics

_AT_CUSP_M = 0.3  # within this of a piece's end, and slow, the tracker brakes to rest and
# switches to the next piece
_LOST_M = 3.0  # a cross-track error beyond this ends the drive


@dataclass
class TrackingReport:
    """What the closed-loop drive did."""

    reached_goal: bool
    reason: str
    """"" on success; else why the drive ended (the simulator's status, lost, time)."""
    arrival_time_s: float
    """Time of the first step inside the goal region (nan when not reached)."""
    max_cross_track_m: float
    rms_cross_track_m: float
    t: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))
    x: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))
    y: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))
    yaw: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))
    v: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))
    cross_track_m: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))

    @property
    def passed(self) -> bool:
        return self.reached_goal


def track(pieces, problem, dt_s: float = 0.1, lookahead_min_m: float = 1.5,
          lookahead_s: float = 0.4, speed_gain_per_m_s: float = 0.5) -> TrackingReport:
    """Drive ``pieces`` (each with ``xy``, ``s_m``, ``direction``, ``speed_m_s``,
    ``accel_m_s2``, ``tan_pitch``: :class:`ompl_terrain.trajectory.TrajectoryPiece`) from the
    problem's start until the goal region, a failure, or 1.5x the trajectory's time + 20 s."""
    terrain, vehicle = problem.terrain, problem.vehicle
    elevation, obstacle, valid, res = terrain.grids()
    p = vehicle.as_array()
    m, g, b = vehicle.mass_kg, vehicle.gravity_m_s2, vehicle.drag_kg_per_m
    c_rr = vehicle.rolling_resistance_m / vehicle.wheel_radius_m
    drive_n, brake_n = vehicle.drive_force_n, m * vehicle.braking_decel_m_s2
    delta_max = vehicle.max_steering_rad
    x, y, yaw, v = (float(c) for c in problem.start)
    total_s = sum(float(pc.time_s[-1]) for pc in pieces)
    t_max = 1.5 * total_s + 20.0
    rows = [(0.0, x, y, yaw, v, 0.0)]
    k, idx, t = 0, 0, 0.0
    reason, arrival = "", math.nan
    while True:
        piece = pieces[k]
        last = k == len(pieces) - 1
        idx, s_here, err = _nearest(piece.xy, piece.s_m, x, y, idx)
        rows[-1] = (*rows[-1][:5], err)
        if last and problem.is_goal(x, y, yaw):
            arrival = t
            break
        remaining = piece.s_m[-1] - s_here
        if not last and remaining < _AT_CUSP_M and abs(v) < 1e-3:
            k, idx = k + 1, 0
            continue
        if err > _LOST_M:
            reason = f"lost the path: {err:.2f} m off it at t = {t:.1f} s"
            break
        if t >= t_max:
            reason = f"did not reach the goal within {t_max:.0f} s"
            break
        d = piece.direction
        lookahead = max(lookahead_min_m, lookahead_s * abs(v))
        tx, ty = _point_at(piece.xy, piece.s_m, s_here + lookahead)
        heading = yaw if d > 0 else yaw + math.pi
        alpha = math.atan2(ty - y, tx - x) - heading
        kappa_travel = 2.0 * math.sin(alpha) / lookahead
        steer = steering_for_curvature(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                       kappa_travel * d)
        steer = max(-delta_max, min(delta_max, steer))
        # Speed: the profile a little ahead (so a piece's start, at rest, asks to move).
        s_ref = s_here + max(abs(v) * dt_s, 0.05)
        v_ref = float(np.interp(s_ref, piece.s_m, piece.speed_m_s))
        a_ref = float(np.interp(s_ref, piece.s_m, piece.accel_m_s2))
        tan_t = float(np.interp(s_here, piece.s_m, piece.tan_pitch))
        sec = math.sqrt(1.0 + tan_t * tan_t)
        force = m * a_ref + m * g * (tan_t + c_rr) / sec + b * v * v
        u = force / drive_n if force >= 0.0 else force / brake_n
        u += speed_gain_per_m_s * (v_ref - abs(v))
        # Braking distance to rest on this slope (brakes, plus gravity and rolling resistance
        # uphill): braking later would overshoot the cusp, earlier stop short of it.
        decel = max(vehicle.braking_decel_m_s2 + g * (tan_t + c_rr) / sec, 0.5)
        if not last and remaining <= v * v / (2.0 * decel) + 0.02:
            # At the cusp: brake to rest on it (the profile is nearly there), then switch.
            u = -1.0 if abs(v) > 0.0 else 0.0
        u = max(-1.0, min(1.0, u))
        if abs(v) < 1e-9 and u < 0.0:
            u = 0.0  # at rest: hold, do not brake "backwards" into the other direction
        torque = u * d
        st, x1, y1, yaw1, v1 = dynamics.propagate(elevation, obstacle, valid, res, p, x, y,
                                                  yaw, v, steer, torque, dt_s)
        if dynamics.motion_failed(st, torque, v):
            reason = (f"the simulator stopped the drive at t = {t:.1f} s, "
                      f"({x1:.1f}, {y1:.1f}): {dynamics.STATUS_NAMES[st]}")
            x, y, yaw, v = x1, y1, yaw1, v1
            t += dt_s
            rows.append((t, x, y, yaw, v, err))
            break
        x, y, yaw, v = x1, y1, yaw1, v1
        t += dt_s
        rows.append((t, x, y, yaw, v, err))
    arr = np.asarray(rows)
    e = arr[:, 5]
    return TrackingReport(not reason, reason, arrival, float(e.max()),
                          float(math.sqrt(np.mean(e * e))), arr[:, 0], arr[:, 1], arr[:, 2],
                          arr[:, 3], arr[:, 4], e)


def _nearest(xy: np.ndarray, s: np.ndarray, x: float, y: float, start: int
             ) -> tuple[int, float, float]:
    """The nearest segment of the polyline from ``start`` on (a window, so progress is
    monotone): ``(segment index, arc length of the projection, distance)``."""
    hi = min(len(xy) - 1, start + 40)
    lo = max(0, start - 2)
    a = xy[lo:hi]
    bvec = xy[lo + 1:hi + 1] - a
    length2 = np.maximum((bvec * bvec).sum(axis=1), 1e-12)
    w = np.clip(((x - a[:, 0]) * bvec[:, 0] + (y - a[:, 1]) * bvec[:, 1]) / length2, 0.0, 1.0)
    px, py = a[:, 0] + w * bvec[:, 0], a[:, 1] + w * bvec[:, 1]
    dist = np.hypot(px - x, py - y)
    j = int(np.argmin(dist))
    i = lo + j
    return i, float(s[i] + w[j] * (s[i + 1] - s[i])), float(dist[j])


def _point_at(xy: np.ndarray, s: np.ndarray, s_query: float) -> tuple[float, float]:
    """The point at arc length ``s_query``, extended along the last tangent beyond the end."""
    if s_query <= s[-1]:
        return float(np.interp(s_query, s, xy[:, 0])), float(np.interp(s_query, s, xy[:, 1]))
    tangent = xy[-1] - xy[-2]
    tangent = tangent / max(float(np.hypot(*tangent)), 1e-12)
    extra = s_query - s[-1]
    return float(xy[-1, 0] + extra * tangent[0]), float(xy[-1, 1] + extra * tangent[1])
