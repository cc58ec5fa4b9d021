"""The time-optimal speed along a fixed path: a forward–backward pass.

Along a piece's points the speed is bounded by

* the speed cap of the direction and the arc's speed cap at the point's curvature (the
  simulator's own :func:`~ompl_terrain.vehicle.dynamics.arc_speed_cap_of`: side force within
  traction and roll-over, when the envelope has them);
* forward, full torque, each step driven by the simulator itself
  (:func:`~ompl_terrain.vehicle.dynamics.simulate_arc`: drive force within traction, rolling
  resistance, gravity on the body's slope, drag, and the envelope's limits);
* backward, the brakes (``braking_decel_m_s2`` within traction, helped by gravity uphill and
  rolling resistance, fought by gravity downhill).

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

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory.geometry import steering_for_curvature
from ompl_terrain.vehicle import dynamics
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle.params import ENV_EXACT_SLOPE, P_ENVELOPE, VehicleParams

LIMITS = ("speed cap", "arc cap", "drive", "braking")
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
    """The speed caps (direction and arc) at each point."""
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
    p = vehicle.as_array()
    d = np.diff(xy, axis=0)
    run = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
    if p[P_ENVELOPE] != 0.0:
        z_mean = np.empty(len(xy))
        pitch = np.empty(len(xy))
        for k, ((x, y), psi) in enumerate(zip(xy, yaw, strict=True)):
            zfl, zfr, zrl, zrr = env.wheel_heights(elevation, res, p, float(x), float(y),
                                                   math.cos(psi), math.sin(psi))
            z_mean[k] = 0.25 * (zfl + zfr + zrl + zrr)
            pitch[k] = env.plane_tilt(p, zfl, zfr, zrl, zrr)[0]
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
                  v_end_m_s: float | None = 0.0) -> SpeedProfile:
    """The forward–backward profile along ``xy`` (local m) with curvatures ``kappa`` (1/m)
    and vehicle headings ``yaw`` (rad), starting at ``v_start_m_s`` and ending at
    ``v_end_m_s`` (None: as fast as it gets)."""
    n = len(xy)
    p = vehicle.as_array()
    g = vehicle.gravity_m_s2
    c_rr = vehicle.rolling_resistance_m / vehicle.wheel_radius_m
    mu = vehicle.friction_coeff if vehicle.traction_limit else math.inf
    run = np.hypot(*np.diff(xy, axis=0).T)
    mid = slope_along(terrain, vehicle, xy, yaw, direction)
    tan_t = np.append(mid, mid[-1]) if len(mid) else np.zeros(n)
    sec = np.sqrt(1.0 + mid * mid)
    cos_t, sin_t = 1.0 / sec, mid / sec
    step = run * sec  # along the ground

    v_dir = vehicle.max_speed_m_s if direction > 0 else vehicle.max_reverse_speed_m_s
    arc_cap = np.array([dynamics.arc_speed_cap_of(
        p, direction, steering_for_curvature(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                             float(k) * direction)) for k in kappa])
    arc_cap = np.nan_to_num(arc_cap, nan=v_dir, posinf=v_dir)
    cap = np.minimum(v_dir, arc_cap)
    limit = np.where(arc_cap < v_dir, 1, 0)
    v = cap.copy()
    v[0] = min(v_start_m_s, cap[0])
    feasible, reason, failed_at = True, "", -1

    # Forward: each step driven at full torque by the simulator itself (its traction,
    # envelope and slope model), from the speed the step starts with.
    elevation, obstacle, valid, res = terrain.grids()
    steer = np.array([steering_for_curvature(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                                             float(k) * direction) for k in kappa])
    fwd = np.empty(n)
    fwd[0] = v[0]
    for i in range(n - 1):
        for _ in range(12):
            st, _, _, _, v1, _, _ = dynamics.simulate_arc(
                elevation, obstacle, valid, res, p, float(xy[i, 0]), float(xy[i, 1]),
                float(yaw[i]), float(fwd[i]), direction, float(steer[i]), float(run[i]),
                float(run[i]), dynamics.MODE_INTEGRATED)
            if st in (dynamics.OK, dynamics.STALL) or fwd[i] <= 0.05:
                break
            # An envelope limit at this entry speed (the side force on a banked or rolling
            # arc, which the flat arc cap does not see): enter slower; the backward pass
            # then brakes for it.
            fwd[i] *= 0.85
            cap[i] = fwd[i]
        if st != dynamics.OK:
            if feasible:
                failed_at = i
                feasible, reason = False, (
                    f"{dynamics.STATUS_NAMES[st]} at full torque over the step from point {i} "
                    f"(slope {math.degrees(math.atan(mid[i])):.1f} deg, "
                    f"{fwd[i]:.2f} m/s)")
            v1 = 0.0 if st == dynamics.STALL else min(fwd[i], cap[i + 1])
        fwd[i + 1] = min(v1, cap[i + 1])
    limit = np.where(fwd < cap - 1e-9, 2, limit)
    v = fwd.copy()
    # Backward: the brakes, within traction, with gravity and rolling resistance.
    if v_end_m_s is not None:
        v[-1] = min(v[-1], v_end_m_s)
    for i in range(n - 2, -1, -1):
        grip = mu * g * cos_t[i]
        brake = min(vehicle.braking_decel_m_s2, grip)
        decel = brake + g * (sin_t[i] + c_rr * cos_t[i])
        # The fastest speed at i from which braking over the step reaches v[i + 1].
        reach2 = v[i + 1] ** 2 + 2.0 * decel * step[i]
        reach = math.sqrt(reach2) if reach2 > 0.0 else 0.0
        if reach < v[i] - 1e-9:
            v[i] = reach
            limit[i] = 3
    if v[0] > v_start_m_s + 1e-6 and feasible:
        feasible, reason, failed_at = False, "cannot brake from the start speed to what follows", 0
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
