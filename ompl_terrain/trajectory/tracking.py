"""Closed-loop check: a path tracker drives the trajectory through the project's propagator.

Steering is pure pursuit (Coulter, "Implementation of the pure pursuit path tracking
algorithm", CMU-RI-TR-92-01, 1992) on the piece being driven, with a lookahead that grows
with speed; in reverse the same geometry is applied to the direction of travel. Pure pursuit
on the path itself asks for the mean bend of its lookahead chord, which lags a tightening
turn (into a cusp); the path's own curvature is fed forward instead (the curvature the
trajectory has there, less what pursuit asks for from the path itself, is added), so that
on the path the command is the path's curvature and pursuit and a heading term correct only
the errors, by at most a quarter of the steering's largest curvature (the plan's steering
is the one its profile checked; a correction at full lock put a wheel over a crest's step
the planned steering clears). Speed is the
profile's, held by the model's feed-forward force (mass times the profile's acceleration,
plus rolling resistance, gravity on the slope and drag) and a proportional correction; where
the profile is the drive's own (full torque, carrying momentum into a climb) the tracker
drives at full torque and does not brake; ahead of a capped point within braking reach (an
arc's cap after a raw path's kink can come within one 0.25 m point) it brakes at 0.8 of the
brakes' deceleration so as to arrive at the cap; its steering never asks for more curvature
than 0.9 of the side-force limit and of the grip the slope leaves that turn allow at the
speed it has; at a cusp it brakes to rest on it (below 0.5 m/s the last 10 cm, where
the simulator's whole-substep checks reach past the cusp, are not crept; the steering's
correction narrows to the path's own curvature within the lookahead of a cusp),
then drives the next piece. Every step goes through
:func:`ompl_terrain.vehicle.propagate.propagate`, the one simulator, with the map, the
envelope and the body, so an obstacle, an envelope breach or a stall ends the drive with the
simulator's reason. The loop is compiled (numba), like every hot loop here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ompl_terrain.trajectory.geometry import max_curvature_per_m, steering_for_curvature
from ompl_terrain.trajectory.speed_profile import LIMITS, lateral_allowance_m_s2
from ompl_terrain.vehicle.brake_law import brake_share_for, full_brake_decel_m_s2
from ompl_terrain.vehicle.braking import simulate_stop
from ompl_terrain.vehicle.layout import P_WHEEL_RADIUS
from ompl_terrain.vehicle.motion_model import SUBSTEP_M
from ompl_terrain.vehicle.propagate import motion_failed, propagate
from ompl_terrain.vehicle.rows import put_row
from ompl_terrain.vehicle.status import OK, STALL, STATUS_NAMES
from ompl_terrain.vehicle.surface import kernel_params, surface_at_xy

_AT_CUSP_M = 0.3  # within this of a piece's end, at rest, the tracker switches pieces
_CREEP_M_S = 0.05  # ... and below this speed there it brakes to rest (not to crawl on)
_AT_REST_M = 1e-3  # a stop shorter than this (m) at a cusp is taken as rest
_CREEP_TO_CUSP_M_S = 0.5  # below this speed within _STOP_NEAR_CUSP_M of a cusp ...
_STOP_NEAR_CUSP_M = 0.1  # ... the tracker stops there (not creeping on: see _drive)
# ... and within this when it came to rest by stalling on a climb it cannot hold (see _drive)
_STALLED_AT_CUSP_M = 1.0
_LOST_M = 3.0  # a cross-track error beyond this ends the drive
_WINDOW = 40  # points searched ahead for the nearest one (monotone progress)
_SIDE_MARGIN = 0.9  # share of the lateral limits (side force, grip) the steering may use
_BRAKE_AHEAD = 0.8  # share of the braking deceleration planned for the limits ahead
_CAP_SHARE = 0.95  # full drive on a drive-bound stretch only below this share of the cap

REACHED, SIMULATOR_STOPPED, LOST, TIMED_OUT = 0, 1, 2, 3
DRIVE_LIMIT = LIMITS.index("drive")

# Indices of the controller's settings vector.
(K_DT, K_LOOK_MIN, K_LOOK_S, K_GAIN, K_T_MAX, K_DRIVE_N, K_BRAKE_N, K_MASS, K_G, K_DRAG,
 K_WHEELBASE, K_LR, K_DELTA_MAX, K_BRAKE_DECEL, K_HEADING_GAIN, K_FEED_FORWARD,
 K_CORRECTION) = range(17)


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
    simulator_status: int = 0
    """The simulator's status that ended the drive (``STATUS_NAMES``; 0 when it
    did not stop it)."""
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
          lookahead_s: float = 0.4, speed_gain_per_m_s: float = 0.5,
          heading_gain: float = 1.0, curvature_feed_forward: float = 1.0,
          correction_share: float = 0.25) -> TrackingReport:
    """Drive ``pieces`` (each with ``xy``, ``s_m``, ``direction``, ``speed_m_s``,
    ``accel_m_s2``, ``tan_pitch``, ``cap_m_s``, ``kappa_per_m``, ``limited_by``:
    :class:`ompl_terrain.trajectory.TrajectoryPiece`) from the problem's start until the goal
    region, a failure, or 1.5x the trajectory's time + 20 s. ``curvature_feed_forward``
    (0 or 1) adds the path's curvature to pure pursuit's (module doc); ``correction_share``
    bounds the steering's departure from the path's curvature, in the steering's largest
    curvature (0: unbounded)."""
    terrain, vehicle = problem.terrain, problem.vehicle
    elevation, obstacle, valid, res = terrain.grids()
    total_s = sum(float(pc.time_s[-1]) for pc in pieces)
    t_max = 1.5 * total_s + 20.0
    m = vehicle.mass_kg
    ctrl = np.array([dt_s, lookahead_min_m, lookahead_s, speed_gain_per_m_s, t_max,
                     vehicle.drive_force_n, m * vehicle.braking_decel_m_s2, m,
                     vehicle.gravity_m_s2, vehicle.drag_kg_per_m, vehicle.wheelbase_m,
                     vehicle.rear_to_cg_m, vehicle.max_steering_rad,
                     vehicle.braking_decel_m_s2, heading_gain, curvature_feed_forward,
                     correction_share * max_curvature_per_m(vehicle.wheelbase_m,
                                                            vehicle.rear_to_cg_m,
                                                            vehicle.max_steering_rad)])
    gx, gy, gyaw = problem.goal
    tol = problem.goal_heading_tolerance_rad
    goal = np.array([gx, gy, problem.goal_tolerance_m, gyaw if gyaw is not None else 0.0,
                     tol if (tol is not None and gyaw is not None) else -1.0])
    offsets = np.concatenate([[0], np.cumsum([len(pc.xy) for pc in pieces])]).astype(np.int64)
    cat = lambda name: np.ascontiguousarray(  # noqa: E731
        np.concatenate([getattr(pc, name) for pc in pieces]), dtype=np.float64)
    xy = np.ascontiguousarray(np.concatenate([pc.xy for pc in pieces]), dtype=np.float64)
    directions = np.array([pc.direction for pc in pieces], dtype=np.int64)
    out = np.empty((int(t_max / dt_s) + 3, 6))
    # Where the profile is the drive's own (full torque: LIMITS index 2), the tracker drives
    # at full torque too.
    full_drive = np.ascontiguousarray(
        np.concatenate([np.asarray(pc.limited_by) == DRIVE_LIMIT for pc in pieces]),
        dtype=np.bool_)
    code, status, n, arrival = _drive(
        elevation, obstacle, valid, res, kernel_params(vehicle, terrain), xy, cat("s_m"),
        cat("speed_m_s"), cat("accel_m_s2"), cat("tan_pitch"), cat("cap_m_s"),
        cat("kappa_per_m"), full_drive, offsets, directions,
        np.asarray(problem.start, dtype=np.float64), goal, ctrl, out)
    arr = out[:n]
    t_end, x_end, y_end = arr[-1, 0], arr[-1, 1], arr[-1, 2]
    reason = ""
    if code == SIMULATOR_STOPPED:
        reason = (f"the simulator stopped the drive at t = {t_end:.1f} s, ({x_end:.1f}, "
                  f"{y_end:.1f}): {STATUS_NAMES[status]}")
    elif code == LOST:
        reason = f"lost the path: {arr[-1, 5]:.2f} m off it at t = {t_end:.1f} s"
    elif code == TIMED_OUT:
        reason = f"did not reach the goal within {t_max:.0f} s"
    e = arr[:, 5]
    return TrackingReport(code == REACHED, reason, arrival if code == REACHED else math.nan,
                          float(e.max()), float(math.sqrt(np.mean(e * e))),
                          int(status) if code == SIMULATOR_STOPPED else 0,
                          arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], arr[:, 4], e)


@njit(cache=True)
def _in_goal(goal: np.ndarray, x: float, y: float, yaw: float) -> bool:
    """:meth:`TerrainProblem.is_goal <ompl_terrain.ompl_glue.problem.TerrainProblem.is_goal>` over
    ``(x, y, tolerance, yaw, yaw tolerance or -1)``."""
    if math.hypot(x - goal[0], y - goal[1]) > goal[2]:
        return False
    if goal[4] < 0.0:
        return True
    d = yaw - goal[3]
    d -= 2.0 * math.pi * math.floor((d + math.pi) / (2.0 * math.pi))
    return abs(d) <= goal[4]


@njit(cache=True)
def _nearest(xy: np.ndarray, s: np.ndarray, lo: int, hi: int, start: int, x: float, y: float
             ) -> tuple[int, float, float]:
    """The nearest segment of points ``lo..hi-1`` from ``start - 2`` to ``start + _WINDOW``:
    ``(segment index, arc length of the projection, distance)``."""
    best_d, best_i, best_s = math.inf, start, s[start]
    for i in range(max(lo, start - 2), min(hi - 1, start + _WINDOW)):
        ax, ay = xy[i, 0], xy[i, 1]
        bx, by = xy[i + 1, 0] - ax, xy[i + 1, 1] - ay
        length2 = max(bx * bx + by * by, 1e-12)
        w = min(max(((x - ax) * bx + (y - ay) * by) / length2, 0.0), 1.0)
        d = math.hypot(ax + w * bx - x, ay + w * by - y)
        if d < best_d:
            best_d, best_i, best_s = d, i, s[i] + w * (s[i + 1] - s[i])
    return best_i, best_s, best_d


@njit(cache=True)
def _interp(s: np.ndarray, values: np.ndarray, lo: int, hi: int, i: int, q: float) -> float:
    """``values`` at arc length ``q`` on points ``lo..hi-1``, searching from index ``i``."""
    if q <= s[lo]:
        return values[lo]
    if q >= s[hi - 1]:
        return values[hi - 1]
    k = max(i, lo)
    while k + 1 < hi - 1 and s[k + 1] < q:
        k += 1
    while k > lo and s[k] > q:
        k -= 1
    w = (q - s[k]) / max(s[k + 1] - s[k], 1e-12)
    return values[k] + w * (values[k + 1] - values[k])


@njit(cache=True, inline="always")
def _stop_substep_m(stop_m: float) -> float:
    """Substeps (m) for a stop of about ``stop_m`` (m): as many as a 0.25 m substep needs,
    each just long enough that the last ends 5 % past the stop, not up to a substep past it
    (the simulator checks a substep's wheels at its end)."""
    n = math.ceil(stop_m / SUBSTEP_M)
    return min(SUBSTEP_M, max(1.05 * stop_m / max(n, 1) + 0.005, 0.02))


@njit(cache=True)
def _drive(elevation: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
           p: np.ndarray, xy: np.ndarray, s: np.ndarray, speed: np.ndarray, accel: np.ndarray,
           tanp: np.ndarray, cap: np.ndarray, kappa: np.ndarray, full_drive: np.ndarray,
           offsets: np.ndarray,
           directions: np.ndarray, start: np.ndarray,
           goal: np.ndarray, ctrl: np.ndarray, out: np.ndarray
           ) -> tuple[int, int, int, float]:
    """The drive: rows ``(t, x, y, ψ, v, cross-track)`` into ``out``; returns
    ``(code, simulator status, rows, arrival time)``."""
    dt = ctrl[K_DT]
    x, y, yaw, v = start[0], start[1], start[2], start[3]
    t = 0.0
    n = 0
    put_row(out, n, (t, x, y, yaw, v, 0.0))
    n += 1
    k = 0
    n_pieces = directions.shape[0]
    idx = offsets[0]
    while True:
        lo, hi = offsets[k], offsets[k + 1]
        last = k == n_pieces - 1
        d = directions[k]
        idx, s_here, err = _nearest(xy, s, lo, hi, max(idx, lo), x, y)
        out[n - 1, 5] = err
        if last and _in_goal(goal, x, y, yaw):
            return REACHED, 0, n, t
        remaining = s[hi - 1] - s_here
        if not last and remaining < _AT_CUSP_M and abs(v) < 1e-3:
            k += 1
            idx = offsets[k]
            continue
        if err > _LOST_M:
            return LOST, 0, n, t
        if t >= ctrl[K_T_MAX] or n >= out.shape[0] - 1:
            return TIMED_OUT, 0, n, t
        # Pure pursuit: the point a lookahead ahead (beyond the end, along its tangent).
        look = max(ctrl[K_LOOK_MIN], ctrl[K_LOOK_S] * abs(v))
        q = s_here + look
        if q <= s[hi - 1]:
            tx = _interp(s, xy[:, 0], lo, hi, idx, q)
            ty = _interp(s, xy[:, 1], lo, hi, idx, q)
        else:
            ex, ey = xy[hi - 1, 0] - xy[hi - 2, 0], xy[hi - 1, 1] - xy[hi - 2, 1]
            norm = max(math.hypot(ex, ey), 1e-12)
            tx = xy[hi - 1, 0] + (q - s[hi - 1]) * ex / norm
            ty = xy[hi - 1, 1] + (q - s[hi - 1]) * ey / norm
        heading = yaw if d > 0 else yaw + math.pi
        alpha = math.atan2(ty - y, tx - x) - heading
        kappa_travel = 2.0 * math.sin(alpha) / look
        # Curvature feed-forward: on the path with no error, pure pursuit asks for the
        # mean bend of the lookahead's chord, not the path's own curvature (less where the
        # path tightens, as into a cusp: RRT's 143 N·m hill path reached one 6° behind its
        # heading). The path's curvature less what pursuit asks for from the path itself
        # is added, so that on the path the command is the path's; off it, pursuit and
        # the heading term correct as before.
        px0 = _interp(s, xy[:, 0], lo, hi, idx, s_here)
        py0 = _interp(s, xy[:, 1], lo, hi, idx, s_here)
        # The path's direction of travel at the nearest segment (also the heading term's).
        tangent = math.atan2(xy[idx + 1, 1] - xy[idx, 1], xy[idx + 1, 0] - xy[idx, 0])
        alpha_path = math.atan2(ty - py0, tx - px0) - tangent
        kappa_ref = _interp(s, kappa, lo, hi, idx, s_here + 0.5 * abs(v) * dt)
        kappa_travel += ctrl[K_FEED_FORWARD] * (kappa_ref - 2.0 * math.sin(alpha_path) / look)
        # Plus a heading term (as Stanley's controller has; Hoffmann et al., ACC 2007): pure
        # pursuit alone lags the path's heading by a degree or two at the end of a piece,
        # and at a cusp with 10 cm of clearance that puts a corner of the body in a wall.
        heading_error = tangent - heading
        heading_error -= 2.0 * math.pi * math.floor((heading_error + math.pi) / (2.0 * math.pi))
        kappa_travel += ctrl[K_HEADING_GAIN] * heading_error / look
        if ctrl[K_CORRECTION] > 0.0:
            # Corrections within a band round the path's curvature: its profile checked
            # the planned steering, not full lock the other way. Into a cusp the band
            # narrows with the distance left within the lookahead, down to the path's own
            # curvature on it: there pursuit's point lies beyond the cusp on the tangent and
            # the heading term's lever (the lookahead) no longer shrinks with the distance,
            # so they asked for full lock over the last centimetres, where a rolled ground's
            # grip or a wall beside the cusp allows only the planned arc (the 43 N·m hill's
            # switchbacks: a side-force failure 4 cm before a cusp on a 27° roll).
            band = ctrl[K_CORRECTION]
            if not last and remaining < look:
                band *= remaining / look
            kappa_travel = max(kappa_ref - band, min(kappa_ref + band, kappa_travel))
        # No tighter than the lateral limits allow at this speed (the side force and the
        # slope's grip, that way: the arc's cap, inverted): wide of the path for a moment
        # rather than a side-force breach.
        if abs(v) > 0.1:
            left, right = lateral_allowance_m_s2(elevation, valid, res, p, x, y, yaw,
                                                 _SIDE_MARGIN)
            # In the yaw's curvature (the travelled one times the direction): left > 0.
            kappa_yaw = kappa_travel * d
            if left < math.inf:
                kappa_yaw = max(-right / (v * v), min(left / (v * v), kappa_yaw))
            kappa_travel = kappa_yaw * d
        steer = steering_for_curvature(ctrl[K_WHEELBASE], ctrl[K_LR], kappa_travel * d)
        steer = max(-ctrl[K_DELTA_MAX], min(ctrl[K_DELTA_MAX], steer))
        # Speed: the profile a little ahead (so a piece's start, at rest, asks to move).
        s_ref = s_here + max(abs(v) * dt, 0.05)
        v_ref = _interp(s, speed, lo, hi, idx, s_ref)
        v_here = _interp(s, speed, lo, hi, idx, s_here)
        a_ref = _interp(s, accel, lo, hi, idx, s_ref)
        tan_t = _interp(s, tanp, lo, hi, idx, s_here)
        sec = math.sqrt(1.0 + tan_t * tan_t)
        # The rolling resistance of the ground under the vehicle (its surface class).
        c_rr = surface_at_xy(p, valid, res, x, y)[0] / p[P_WHEEL_RADIUS]
        slope_force = ctrl[K_MASS] * ctrl[K_G] * (tan_t + c_rr) / sec
        # Braking deceleration on this slope (brake_law: the vehicle's, gravity on top
        # uphill, held downhill; more where rolling resistance and gravity alone give more):
        # braking later would overshoot a cusp, earlier stop short.
        g_along = ctrl[K_G] * tan_t / sec
        decel_m_s2 = max(full_brake_decel_m_s2(ctrl[K_BRAKE_DECEL], g_along),
                         slope_force / ctrl[K_MASS], 0.5)
        stop_m = v * v / (2.0 * decel_m_s2)
        # Brake ahead for the limits within reach (the profile may drop to an arc's cap
        # within one 0.25 m point, less than one control step of 0.1 s): the speed from
        # which _BRAKE_AHEAD of that deceleration reaches each point's limit ahead, the
        # profile's speed where a cap or the brakes bind it, the cap itself where the drive
        # does (a drive profile may be exceeded, its cap not).
        brake_ahead_m_s2 = _BRAKE_AHEAD * decel_m_s2
        reach_m = v * v / (2.0 * brake_ahead_m_s2) + look
        braking_ahead = False
        ahead = idx + 1
        while ahead < hi and s[ahead] <= s_here + reach_m:
            limit_m_s = cap[ahead] if full_drive[ahead] else speed[ahead]
            # Less the step about to be driven: the next decision comes that much closer,
            # and deciding on the whole gap started the braking one 0.1 s step late (a
            # 20 m run-up at 4 m/s entered its turn 7 % over the arc's cap).
            gap_m = max(s[ahead] - s_here - abs(v) * dt, 0.05)
            allowed_m_s = math.sqrt(limit_m_s * limit_m_s + 2.0 * brake_ahead_m_s2 * gap_m)
            if allowed_m_s < v_ref:
                v_ref = allowed_m_s
            if abs(v) > allowed_m_s:
                braking_ahead = True
                a_ref = min(a_ref, -(v * v - limit_m_s * limit_m_s) / (2.0 * gap_m))
            ahead += 1
        cap_here = _interp(s, cap, lo, hi, idx, s_here)
        if not last and a_ref < 0.0 and abs(v) < v_ref and \
                remaining < v_ref * v_ref / (2.0 * decel_m_s2) + 0.5:
            # Slower than the profile's braking into a cusp: that braking is not this
            # vehicle's (fed forward, it stopped RRT's quarry path half a metre short of a
            # cusp on a climb, to crawl there until the time ran out).
            a_ref = 0.0
        if not last:
            # Creep on to the cusp (the profile reaches rest exactly there, where rolling
            # resistance alone would stop the vehicle short of it).
            v_ref = max(v_ref, min(0.5, math.sqrt(max(remaining - 0.02, 0.0))))
        # The feed-forward force of the acceleration asked for, the slope and drag.
        force = ctrl[K_MASS] * a_ref + slope_force + ctrl[K_DRAG] * v * v
        # (Braking: the share of the brakes that gives the deceleration asked for; they take
        # what rolling resistance and drag leave, brake_law.)
        u = force / ctrl[K_DRIVE_N] if force >= 0.0 else \
            -brake_share_for(ctrl[K_BRAKE_DECEL], -a_ref, g_along)
        u += ctrl[K_GAIN] * (v_ref - abs(v))
        u_hold = slope_force / ctrl[K_DRIVE_N]  # the drive that holds the speed (no drag)
        if full_drive[idx] and full_drive[idx + 1] and not braking_ahead \
                and abs(v) < _CAP_SHARE * cap_here and (last or remaining > stop_m + 0.5):
            # The profile here is the full-torque drive (momentum into a climb): anything
            # less arrives slower than planned, and on a climb the drive barely holds that
            # is a stall short of the crest (the 43 N·m hill stalled so at t = 316 s). Above
            # it, no brakes either: the climb takes the excess (the points where braking
            # binds are the profile's "braking" ones), but never within 5 % of the point's
            # cap, nor within half a metre of the braking distance to a cusp (the stop
            # there is the cusp's own).
            u = 1.0 if abs(v) <= v_here + 0.05 else max(u, 0.0)
        elif u_hold >= 1.0 and u < 1.0 and v_ref > 0.5 * abs(v):
            # A climb steeper than the full drive holds (the plan crosses it on momentum, at
            # full torque): gravity slows the vehicle faster than any profile asks, so
            # braking for a small dip in the profile would stop it short of the crest or
            # the cusp. Full drive, as planned; the cusp's own stop still brakes on time.
            u = 1.0
        elif 0.0 <= u < u_hold:
            # Too little drive to keep rolling (it would stall under a drive command):
            # hold the speed if it is wanted, else brake for the slower one.
            u = u_hold + 0.05 if v_ref >= abs(v) else -0.2
        # At the cusp when braking now stops on it, or when crawling within reach of it: a
        # profile braking into a cusp on a climb (brakes plus gravity) brought the vehicle
        # to rest a few centimetres short, gravity rolled it back, and it cycled brake, roll
        # back, drive until its time ran out.
        # Rolling back within reach of it counts too: on a climb to a cusp, braking short of
        # it and driving up again cycled so (EST's 143 N·m hill path, until its time ran out).
        # Creeping within 10 cm of it counts too: every propagation checks the wheels and
        # the body at the end of a whole 0.25 m substep, past the cusp, on ground the
        # vehicle never reaches (RRT's quarry path, seed 2: a bench edge 18 cm past a cusp
        # read as a wheel step at 0.4 m/s 7 cm before it); it stops there instead, within
        # reach of the cusp (_AT_CUSP_M), in substeps no longer than the stop. (Stopping
        # a whole substep short left a full-lock cusp's heading 3.4° short of the plan's.)
        at_cusp = not last and (remaining <= stop_m + 0.02
                                or (remaining < _AT_CUSP_M
                                    and (abs(v) < _CREEP_M_S or v * d < 0.0))
                                or (remaining < _STOP_NEAR_CUSP_M and abs(v) < _CREEP_TO_CUSP_M_S))
        if at_cusp and 0.0 < v * v < 2.0 * decel_m_s2 * _AT_REST_M:
            # Rest within a millimetre: the simulator's stop would check the body over a
            # whole substep of the arc ahead (it cannot cut the hull short), which at a
            # full-lock cusp beside a wall is the wall (the 43 N·m hill's switchbacks, at
            # 2 mm/s 3 cm short of one).
            t += abs(v) / decel_m_s2
            v = 0.0
            put_row(out, n, (t, x, y, yaw, v, err))
            n += 1
            continue
        if at_cusp and abs(v) > 0.0:
            # Brake to rest on the cusp, as the search stops: the simulator's own stop
            # (propagate would drive on in reverse once at rest under u = -1), in substeps
            # no longer than the stop (the simulator checks a substep's wheels and body at
            # its end: see at_cusp).
            st, x1, y1, yaw1, t_stop = simulate_stop(
                elevation, obstacle, valid, res, p, x, y, yaw, abs(v), 1 if v > 0 else -1,
                steer, _stop_substep_m(stop_m))
            x, y, yaw, v = x1, y1, yaw1, 0.0
            t += t_stop
            put_row(out, n, (t, x, y, yaw, v, err))
            n += 1
            if st != OK:
                return SIMULATOR_STOPPED, st, n, t
            continue
        if at_cusp:
            u = 0.0
        elif abs(v) < 1e-9:
            u = 1.0  # from rest, as the profile's forward pass does: full torque
        elif v * d < 0.0:
            # Rolling against the piece's direction (gravity took a slow reverse climb past
            # rest): drive along the piece, which brakes the roll. A "brake" of -1 here is a
            # drive the wrong way: EST's 143 N·m hill path ran away so to 5 m/s.
            u = 1.0
        elif u < 0.0:
            # Slow down, but not through rest into the other direction within the step,
            # counting what gravity takes uphill on top of the brakes (brake_law): braked
            # on a climb to a cusp as on the level, RRT's 143 N·m hill path stopped 9 cm
            # short of one and rolled back. When that alone would stop the vehicle within
            # the step, it coasts (zero torque holds it at rest; a drive tuned to just keep
            # it rolling could stall under torque, a failure).
            u = max(u, -brake_share_for(ctrl[K_BRAKE_DECEL], 0.9 * abs(v) / dt, g_along))
        u = max(-1.0, min(1.0, u))
        torque = u * d
        st, x1, y1, yaw1, v1 = propagate(elevation, obstacle, valid, res, p, x, y,
                                                  yaw, v, steer, torque, dt)
        failed = motion_failed(st, torque, v)
        x, y, yaw, v = x1, y1, yaw1, v1
        t += dt
        put_row(out, n, (t, x, y, yaw, v, err))
        n += 1
        if failed and st == STALL and not last and remaining < _STALLED_AT_CUSP_M:
            # At rest within reach of a cusp on a climb steeper than the drive holds (the
            # plan reaches such a cusp on momentum and stops there): that is the stop the
            # cusp asks for, so the next piece starts from here.
            v = 0.0
            k += 1
            idx = offsets[k]
            continue
        if failed:
            return SIMULATOR_STOPPED, st, n, t
