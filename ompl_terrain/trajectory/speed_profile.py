"""The time-optimal speed along a fixed path: a forward–backward pass.

Along a piece's points the speed is bounded by

* the speed cap of the direction and the arc's speed cap at the point's curvature: within
  :data:`PLANNED_LATERAL_SHARE` of the side-force limit (when the envelope has it) and the
  grip the slope leaves a turn that way (:func:`lateral_allowance_m_s2`), while every step
  of the forward pass is checked against the simulator's whole limits;
* forward, full torque, each step driven by the simulator itself
  (:func:`~ompl_terrain.vehicle.primitive.simulate_arc`: drive force within traction, rolling
  resistance, gravity on the body's slope, drag, and the envelope's limits);
* backward, the brakes: the vehicle's braking deceleration ``braking_decel_m_s2`` on level
  ground and downhill, gravity on top uphill (:mod:`ompl_terrain.vehicle.brake_law`), the
  brake force within the grip (the grip a turn or a roll takes left out), and more where
  rolling resistance, drag and gravity alone give more. Where gravity beats the grip and
  even rest is too fast for what follows (a cap, a cusp), the profile is a runaway:
  infeasible.

The forward pass accelerates as hard as the model allows from each point's speed, clipped to
the cap; the backward pass lowers the speeds ahead of every place that must be slow (caps,
cusps) to what the brakes can reach. Their minimum is the standard time-optimal profile on a
fixed path for a point mass with speed-dependent acceleration bounds (Shiller and Lu 1992;
Velenis and Tsiotras, "Minimum-time travel for a vehicle with acceleration limits", 2008).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory.geometry import (
    Piece,
    piece_curvatures,
    piece_headings,
    steering_for_curvature,
)
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.layout import ENV_EXACT_SLOPE, P_A_LAT_MAX, P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, per_substep_forces
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.status import OK, RUNAWAY, STALL, STATUS_NAMES
from ompl_terrain.vehicle.surface import kernel_params, surface_at_xy

PLANNED_LATERAL_SHARE = 0.8
"""The share of the side-force limit's lateral acceleration (a_lat,max) an arc's speed cap
plans to use. The rest is the tracker's: its steering may use 0.9 of the limit
(:mod:`.tracking`), and on an arc planned at the whole limit it could not turn tighter than
the path to correct its line (KPIECE1's slalom on the 143 N·m hill went 0.9 m wide at
3.3 m/s and slid). The forward pass's simulated steps check every step against the whole
limits."""

PLANNED_GRIP_SHARE = 0.9
"""The share of the grip the slope leaves a turn (:func:`lateral_allowance_m_s2`) an arc's
speed cap plans to use: the tracker steers within 0.9 of it (with a flat cap, or at the
whole grip, the tracker could not follow a rolled turn at the planned speed and slid wide:
KPIECE1's shortcut path on the 143 N·m hill). A trajectory whose closed-loop drive stalls
at this share is planned at the whole grip and driven again
(:func:`ompl_terrain.trajectory.build.build_trajectory`): a marginal climb may need its
speed through a rolled turn at full lock."""

LIMITS = ("speed cap", "arc cap", "drive", "braking", "surface cap")
"""What bounds the speed at a point (``SpeedProfile.limited_by`` indexes this)."""


@dataclass
class SpeedProfile:
    """Speeds along one piece's points (magnitudes, m/s) and their times."""

    speed_m_s: np.ndarray
    time_s: np.ndarray
    """From the piece's first point."""
    accel_m_s2: np.ndarray
    """Rate of change of the speed magnitude over the step that starts at each point (the
    last point repeats the one before)."""
    cap_m_s: np.ndarray
    """The speed caps (direction, arc and the ground's class) at each point; the arc's
    within :data:`PLANNED_LATERAL_SHARE` of the side-force limit and the slope's grip."""
    limited_by: np.ndarray
    """Index into :data:`LIMITS` per point."""
    tan_pitch: np.ndarray
    """Slope along the direction of travel over the step from each point (tan θ, + uphill;
    the last point repeats the last step's)."""
    feasible: bool
    """False when the vehicle stalls (cannot climb a step even at full torque) or cannot
    brake to a required speed."""
    reason: str = ""
    failed_at: int = -1
    """The point where the profile first failed (-1 when feasible)."""


def slope_along(terrain: TerrainMap, vehicle: VehicleParams, xy: np.ndarray,
                yaw: np.ndarray, direction: int) -> np.ndarray:
    """tan θ of each step ``xy[i] -> xy[i + 1]`` along the direction of travel (+ uphill),
    read as the simulator reads a substep's slope: with the envelope, the body's height
    change (the mean of its four wheel contacts, :func:`~ompl_terrain.vehicle.envelope.
    wheel_heights`) over the step, or the body's pitch at the step's end; with the paper's
    model, the DTM's gradient at the step's midpoint."""
    elevation, res = terrain.elevation_m, terrain.resolution_m
    p = kernel_params(vehicle, terrain)
    d = np.diff(xy, axis=0)
    run = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    if per_substep_forces(p):  # the simulator's per-substep slope
        z_mean, pitch = _body_heights_and_pitch(elevation, res, p,
                                                np.ascontiguousarray(xy, dtype=np.float64),
                                                np.ascontiguousarray(yaw, dtype=np.float64))
        if env.on(p, ENV_EXACT_SLOPE):
            return np.diff(z_mean) / run
        return pitch[1:] * direction
    mid = 0.5 * (xy[:-1] + xy[1:])
    out = np.empty(len(d))
    for k, (x, y) in enumerate(mid):
        gx, gy = terrain.gradient_at(float(x), float(y))
        out[k] = (gx * d[k, 0] + gy * d[k, 1]) / run[k]
    return out


def speed_profile(xy: np.ndarray, kappa: np.ndarray, yaw: np.ndarray, direction: int,
                  terrain: TerrainMap, vehicle: VehicleParams, v_start_m_s: float = 0.0,
                  v_end_m_s: float | None = 0.0,
                  grip_share: float = PLANNED_GRIP_SHARE) -> SpeedProfile:
    """The forward–backward profile along ``xy`` (local m) with curvatures ``kappa`` (1/m)
    and vehicle headings ``yaw`` (rad), starting at ``v_start_m_s`` and ending at
    ``v_end_m_s`` (None: as fast as it gets), its arcs within ``grip_share`` of the grip
    the slope leaves each turn."""
    n = len(xy)
    p = kernel_params(vehicle, terrain)
    g = vehicle.gravity_m_s2
    # The ground each step ends on (the simulator reads a substep's class there): its
    # rolling resistance and grip for the brakes, its speed cap for the point.
    elevation, obstacle, valid, res = terrain.grids()
    ground = _ground_along(p, valid, res, np.ascontiguousarray(xy, dtype=np.float64))
    c_rr = ground[:, 0] / vehicle.wheel_radius_m
    mu = ground[:, 1]
    run = np.hypot(*np.diff(xy, axis=0).T)
    mid = slope_along(terrain, vehicle, xy, yaw, direction)
    tan_t = np.append(mid, mid[-1]) if len(mid) else np.zeros(n)
    sec = np.sqrt(1.0 + mid * mid)
    cos_t, sin_t = 1.0 / sec, mid / sec
    step = run * sec  # along the ground

    v_dir = vehicle.max_speed_m_s if direction > 0 else vehicle.max_reverse_speed_m_s
    steer, arc_cap = _steering_and_arc_caps(
        elevation, valid, res, p, direction, np.ascontiguousarray(xy, dtype=np.float64),
        np.ascontiguousarray(yaw, dtype=np.float64),
        np.ascontiguousarray(kappa, dtype=np.float64), grip_share)
    arc_cap = np.nan_to_num(arc_cap, nan=v_dir, posinf=v_dir)
    cap = np.minimum(v_dir, arc_cap)
    limit = np.where(arc_cap < v_dir, 1, 0)
    limit = np.where(ground[:, 2] < cap, 4, limit)
    cap = np.minimum(cap, ground[:, 2])
    v = cap.copy()
    v[0] = min(v_start_m_s, cap[0])
    feasible, reason, failed_at = True, "", -1

    # The full brakes' deceleration over each step along the ground (m/s²,
    # brake_law): the vehicle's braking deceleration, gravity on top uphill (no drag: the
    # brakes take what it leaves); the brakes at the grip of the ground the step ends on,
    # with rolling resistance and gravity (< 0 where gravity down the slope beats the grip;
    # drag apart); rolling resistance and gravity alone (drag apart). The grip a turn or a
    # roll takes is left out (the simulator has it).
    resist_decel = g * (sin_t + c_rr[1:] * cos_t)
    brake_decel = np.stack([vehicle.braking_decel_m_s2 + g * np.maximum(sin_t, 0.0),
                            mu[1:] * g * cos_t + resist_decel, resist_decel])
    # Forward: each step driven at full torque by the simulator itself (its traction,
    # envelope and slope model), from the speed the step starts with.
    fwd, failed_at, fail_status = _forward_pass(
        elevation, obstacle, valid, res, p, np.ascontiguousarray(xy, dtype=np.float64),
        np.ascontiguousarray(yaw, dtype=np.float64), steer, run, cap, float(v[0]), direction,
        np.ascontiguousarray(brake_decel[1]))
    if failed_at >= 0:
        feasible, reason = False, (
            f"{STATUS_NAMES[fail_status]} at full torque over the step from point "
            f"{failed_at} (slope {math.degrees(math.atan(mid[failed_at])):.1f} deg, "
            f"{fwd[failed_at]:.2f} m/s)")
    limit = np.where(fwd < cap - 1e-9, 2, limit)
    v = fwd.copy()
    # Backward: the brakes, within traction, with gravity, rolling resistance and drag.
    if v_end_m_s is not None:
        v[-1] = min(v[-1], v_end_m_s)
    runaway_at = _backward_pass(v, limit, brake_decel, step,
                                vehicle.drag_kg_per_m / vehicle.mass_kg)
    if runaway_at >= 0 and feasible:
        # Gravity down the slope beats the brakes there, and even from rest the vehicle
        # would pass the speed the rest of the piece allows (a cap, or rest at a cusp).
        feasible, failed_at = False, runaway_at
        reason = (f"runaway: under full brakes the vehicle gathers speed down the descent "
                  f"from point {runaway_at} of {n} (slope "
                  f"{math.degrees(math.atan(tan_t[runaway_at])):.1f} deg) and passes the "
                  f"speed allowed further on")
    if v[0] < v_start_m_s - 1e-6 and feasible:
        # The passes only lower speeds: a start slower than the one given is one the vehicle
        # cannot have (above the first point's cap, or too fast to brake for what follows).
        feasible, reason, failed_at = False, (
            f"cannot brake from the start speed {v_start_m_s:.2f} m/s to what follows (at most "
            f"{v[0]:.2f} m/s there)"), 0
    # Times: each step at the mean of its end speeds. A piece of one step between two rests
    # is a start-stop: its time with a gentle 0.5 m/s² each way.
    mean = 0.5 * (v[:-1] + v[1:])
    dt = np.where(mean > 1e-9, step / np.maximum(mean, 1e-9), 2.0 * np.sqrt(step / 0.5))
    if n > 2 and np.any(v[1:-1] <= 1e-9) and feasible:
        k = int(np.argmax(v[1:-1] <= 1e-9)) + 1
        failed_at = k
        feasible, reason = False, (f"the profile comes to rest at point {k} of {n}, before "
                                   f"the piece's end (slope {math.degrees(math.atan(tan_t[k])):.1f}"
                                   f" deg)")
    time_s = np.concatenate([[0.0], np.cumsum(dt)])
    accel = np.empty(n)
    accel[:-1] = np.where(step > 0, (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * np.maximum(step, 1e-12)),
                          0.0)
    accel[-1] = accel[-2] if n > 1 else 0.0
    return SpeedProfile(v, time_s, accel, cap, limit, tan_t, feasible, reason, failed_at)


def piece_profile(piece: Piece, terrain: TerrainMap, vehicle: VehicleParams,
                  v_start_m_s: float = 0.0, v_end_m_s: float | None = 0.0,
                  grip_share: float = PLANNED_GRIP_SHARE) -> SpeedProfile:
    """:func:`speed_profile` along a piece, with its curvature and headings
    (:func:`.piece_curvatures`, :func:`.piece_headings`: its own end headings)."""
    return speed_profile(piece.xy, piece_curvatures(piece), piece_headings(piece),
                         piece.direction, terrain, vehicle, v_start_m_s, v_end_m_s,
                         grip_share)


@njit(cache=True)
def _backward_pass(v: np.ndarray, limit: np.ndarray, brake_decel: np.ndarray,
                   step: np.ndarray, drag_per_m: float) -> int:
    """The backward pass, in place: each speed ``v[i]`` (m/s) lowered to the fastest from
    which the full brakes reach ``v[i + 1]`` over the step of ``step[i]`` m along the ground,
    and its ``limit`` set to 3 (braking) where that binds. ``brake_decel[:, i]`` (m/s²): the
    brakes' deceleration without drag (brake_law: they take what drag leaves); at the grip,
    and the resistances alone, each with drag (``drag_per_m`` = b / m, 1/m) on top: the
    deceleration is the larger of the last and the smaller of the first two. Returns the
    first point from which even rest is too fast for ``v[i + 1]`` (a descent steeper than
    the grip holds, ending above a cap or at a cusp), or -1."""
    runaway_at = -1
    k = drag_per_m
    for i in range(v.shape[0] - 2, -1, -1):
        # The fastest speed at i from which braking over the step reaches v[i + 1]: along
        # the ground dv²/ds = -2 D - 2 k v², so v_i² = (v_{i+1}² + D/k) e^{2 k s} - D/k (the
        # longitudinal model's closed form; without drag v_i² = v_{i+1}² + 2 D s).
        reach2 = max(min(v[i + 1] ** 2 + 2.0 * brake_decel[0, i] * step[i],
                         _reach_sq(v[i + 1], brake_decel[1, i], k, step[i])),
                     _reach_sq(v[i + 1], brake_decel[2, i], k, step[i]))
        if reach2 < -1e-9:
            runaway_at = i
        reach = math.sqrt(reach2) if reach2 > 0.0 else 0.0
        if reach < v[i] - 1e-9:
            v[i] = reach
            limit[i] = 3
    return runaway_at


@njit(cache=True)
def _reach_sq(v1: float, decel: float, k: float, step: float) -> float:
    """v² (m²/s²) from which a deceleration ``decel`` (m/s²) plus drag ``k v²`` over ``step``
    (m) slows to ``v1`` (m/s)."""
    if decel == math.inf:  # (no grip limit: the traction limit off)
        return math.inf
    if k > 0.0:
        return (v1 ** 2 + decel / k) * math.exp(2.0 * k * step) - decel / k
    return v1 ** 2 + 2.0 * decel * step


@njit(cache=True)
def _body_heights_and_pitch(elevation: np.ndarray, res: float, p: np.ndarray, xy: np.ndarray,
                            yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body's mean wheel-contact height (m) and its pitch (tan) at each pose."""
    n = xy.shape[0]
    z_mean = np.empty(n)
    pitch = np.empty(n)
    for k in range(n):
        zfl, zfr, zrl, zrr = env.wheel_heights(elevation, res, p, xy[k, 0], xy[k, 1],
                                               math.cos(yaw[k]), math.sin(yaw[k]))
        z_mean[k] = 0.25 * (zfl + zfr + zrl + zrr)
        pitch[k] = env.plane_tilt(p, zfl, zfr, zrl, zrr)[0]
    return z_mean, pitch


@njit(cache=True)
def _ground_along(p: np.ndarray, valid: np.ndarray, res: float, xy: np.ndarray) -> np.ndarray:
    """``(ξ_m, μ, speed_cap_m_s)`` of the ground under each point, as the simulator reads it
    (:func:`ompl_terrain.vehicle.surface.surface_at_xy`)."""
    out = np.empty((xy.shape[0], 3))
    for k in range(xy.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = surface_at_xy(p, valid, res, xy[k, 0], xy[k, 1])
    return out


@njit(cache=True)
def lateral_allowance_m_s2(elevation: np.ndarray, valid: np.ndarray, res: float,
                           p: np.ndarray, x: float, y: float, yaw: float,
                           share: float) -> tuple[float, float]:
    """The turn's lateral acceleration v²|κ| (m/s²) that a share ``share`` of the vehicle's
    limits leaves at pose ``(x, y, ψ)``, turning left and turning right: ``share`` of the
    side-force limit, and of the grip less what gravity's sideways part on the rolled body
    already asks of the tyres. The simulator's side force is |v²κ + g_lat| (its
    ``_grip_motion``), so a turn towards the slope's low side has the grip plus g_lat, one
    towards its high side (uphill, against gravity's pull) the grip less it (a banked arc
    slid at 3.2 m/s under a flat cap of 3.7 m/s); never below a tenth of the grip; inf when
    neither limit is on. The profile plans arcs within :data:`PLANNED_GRIP_SHARE` of the
    grip and :data:`PLANNED_LATERAL_SHARE` of the side-force limit; the tracker steers
    within 0.9 of both."""
    a_side = share * p[P_A_LAT_MAX]
    mu = surface_at_xy(p, valid, res, x, y)[1]
    if mu == math.inf:
        return a_side, a_side
    zfl, zfr, zrl, zrr = env.wheel_heights(elevation, res, p, x, y, math.cos(yaw),
                                           math.sin(yaw))
    tan_pitch, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
    f_z, g_lat = env.specific_forces(p, 1.0 / math.sqrt(1.0 + tan_pitch * tan_pitch),
                                     tan_roll)
    grip = share * mu * f_z
    # g_lat is the leftward force per unit mass the tyres already give (specific_forces).
    left = min(a_side, max(grip - g_lat, 0.1 * grip))
    right = min(a_side, max(grip + g_lat, 0.1 * grip))
    return left, right


@njit(cache=True)
def _steering_and_arc_caps(elevation: np.ndarray, valid: np.ndarray, res: float,
                           p: np.ndarray, direction: int, xy: np.ndarray, yaw: np.ndarray,
                           kappa: np.ndarray, grip_share: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """The steering angle (rad) of each point's curvature (1/m) and the arc's speed cap
    (m/s) there: the direction's cap, and sqrt(a / |κ|) with ``a`` the lesser of
    :data:`PLANNED_LATERAL_SHARE` of the side-force limit and ``grip_share`` of the grip the
    point's slope leaves a turn that way (:func:`lateral_allowance_m_s2`)."""
    n = kappa.shape[0]
    steer = np.empty(n)
    caps = np.empty(n)
    for k in range(n):
        steer[k] = steering_for_curvature(p[P_WHEELBASE], p[P_REAR_TO_CG], kappa[k] * direction)
        caps[k] = env.arc_speed_cap(p, direction, 0.0)  # the direction's cap
        # The yaw curvature of the steering (which saturates beyond its range).
        k_yaw = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steer[k])
        if k_yaw != 0.0:
            left, right = lateral_allowance_m_s2(elevation, valid, res, p, xy[k, 0],
                                                 xy[k, 1], yaw[k], grip_share)
            a_side = min(PLANNED_LATERAL_SHARE * p[P_A_LAT_MAX],
                         left if k_yaw > 0.0 else right)
            if a_side < math.inf:
                caps[k] = min(caps[k], math.sqrt(a_side / abs(k_yaw)))
    return steer, caps


@njit(cache=True)
def _forward_pass(elevation: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
                  p: np.ndarray, xy: np.ndarray, yaw: np.ndarray, steer: np.ndarray,
                  run: np.ndarray, cap: np.ndarray, v0: float, direction: int,
                  brake_decel: np.ndarray) -> tuple[np.ndarray, int, int]:
    """The forward pass: each step driven at full torque by the simulator from the speed it
    starts with, clipped to the caps. Where an envelope limit refuses the entry speed (the
    side force on a banked or rolling arc, which the flat arc cap does not see) the step is
    entered slower, and that point's cap lowered (in ``cap``) for the backward pass; but a
    runaway on a descent steeper than the brakes hold (``brake_decel`` < 0, m/s² per step)
    ends at the cap, for the backward pass to resolve. Returns the speeds, the first point
    whose step failed (-1: none) and its status."""
    n = xy.shape[0]
    fwd = np.empty(n)
    fwd[0] = v0
    failed_at, fail_status = -1, OK
    for i in range(n - 1):
        st, v1 = OK, 0.0
        for _ in range(12):
            st, _x, _y, _yaw, v1, _t, _c = simulate_arc(
                elevation, obstacle, valid, res, p, xy[i, 0], xy[i, 1], yaw[i], fwd[i],
                direction, steer[i], run[i], run[i], np.int64(MODE_INTEGRATED))
            if st == RUNAWAY and brake_decel[i] < 0.0:
                # Full torque reaches the cap on a descent steeper than the brakes hold: no
                # entry speed helps the step (entering slower, as for a side force, only
                # lowered this point's cap to rest and failed the piece from its first
                # step). Its end speed is taken as the cap, not simulated, and the backward
                # pass finds the entry from which the brakes keep under it, or a runaway.
                # Where that pass's model thinks the brakes hold (the grip a roll or a turn
                # takes is the simulator's alone), the refusal stands, as before.
                st, v1 = OK, cap[i + 1]
                break
            if st == OK or st == STALL or fwd[i] <= 0.05:
                break
            fwd[i] *= 0.85
            cap[i] = fwd[i]
        if st != OK:
            if failed_at < 0:
                failed_at, fail_status = i, st
            v1 = 0.0 if st == STALL else min(fwd[i], cap[i + 1])
        fwd[i + 1] = min(v1, cap[i + 1])
    return fwd, failed_at, fail_status
