"""How close to the envelope a re-simulated path drives, sample by sample.

The simulator (:mod:`ompl_terrain.vehicle.primitive` and its neighbours) refuses motions that
break a limit; this
module reports, for a path that passed, how much room each limit had left, with the same
physics (:mod:`ompl_terrain.vehicle.envelope`) evaluated at every sample of the path: the
body plane through the four wheels, the force the model's tyres apply for the sample's
control (full drive within traction, the holding force at a speed cap, the brakes), and which
of the limits bounds the speed there.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.layout import (
    P_DRAG,
    P_GRAVITY,
    P_MASS,
    P_REAR_TO_CG,
    P_VMAX,
    P_VREV_MAX,
    P_WHEEL_RADIUS,
    P_WHEELBASE,
)
from ompl_terrain.vehicle.surface import surface_at_xy

# Columns of :func:`envelope_along`.
M_PITCH_DEG = 0  # body pitch along the travel direction (deg, uphill positive)
M_ROLL_DEG = 1  # body roll (deg, left side up positive)
M_LAT_ACCEL = 2  # v² κ (m/s²), signed (positive towards the left)
M_FRICTION_USE = 3  # tyre force / μN (NaN with the traction limit off)
M_WHEEL_LOAD = 4  # smallest wheel normal force / equal share
M_LIMIT = 5  # envelope.LIMIT_* bounding the speed
M_SPEED_CAP = 6  # the arc's speed cap (m/s)
N_MARGIN_COLS = 7


@njit(cache=True)
def envelope_along(elevation_m: np.ndarray, valid: np.ndarray, res: float, p: np.ndarray,
                   dense: np.ndarray) -> np.ndarray:
    """Margins at every row ``(t, x, y, z, ψ, v, δ, u)`` of a re-simulated path, on the ground
    under each row (``valid`` the kernels' grid, :meth:`TerrainMap.grids`, which carries a
    surface layer's classes); returns an ``(m, N_MARGIN_COLS)`` array (columns ``M_*``)."""
    m_rows = dense.shape[0]
    out = np.empty((m_rows, N_MARGIN_COLS))
    m = p[P_MASS]
    g = p[P_GRAVITY]
    b = p[P_DRAG]
    for i in range(m_rows):
        x, y, yaw, v = dense[i, 1], dense[i, 2], dense[i, 4], dense[i, 5]
        steer, u = dense[i, 6], dense[i, 7]
        if v > 0.0:
            direction = 1
        elif v < 0.0:
            direction = -1
        else:
            direction = 1 if u >= 0.0 else -1
        speed = abs(v)
        kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steer)
        c, s = math.cos(yaw), math.sin(yaw)
        zfl, zfr, zrl, zrr = env.wheel_heights(elevation_m, res, p, x, y, c, s)
        tan_pitch, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
        tan_t = tan_pitch * direction
        sec_t = math.sqrt(1.0 + tan_t * tan_t)
        cos_t = 1.0 / sec_t
        sin_t = tan_t / sec_t
        f_z, g_lat = env.specific_forces(p, cos_t, tan_roll)
        f_y = speed * speed * kappa + g_lat
        xi_m, mu, ground_cap = surface_at_xy(p, valid, res, x, y)
        rolling = m * f_z * xi_m / p[P_WHEEL_RADIUS]
        gravity = m * g * sin_t
        cap = env.arc_speed_cap(p, direction, kappa)
        dir_cap = p[P_VMAX] if direction > 0 else p[P_VREV_MAX]
        if ground_cap < dir_cap:
            dir_cap = ground_cap  # the ground's cap bounds as the direction's does
        if ground_cap < cap:
            cap = ground_cap
        u_along = u * direction
        free = env.free_long_force_mu(p, mu, f_z, f_y)
        if free < 0.0:
            free = 0.0
        force, bound = env.tyre_force(p, u_along, free, rolling + b * speed * speed, gravity)
        at_cap = u_along > 0.0 and speed >= cap * (1.0 - 1e-6)
        if at_cap:
            force = rolling + gravity + b * cap * cap
        if u_along < 0.0 and speed > 0.0:
            limit = env.LIMIT_BRAKING
        elif at_cap:
            limit = env.LIMIT_ARC_CAP if cap < dir_cap else env.LIMIT_SPEED_CAP
        elif bound:
            limit = env.LIMIT_TRACTION
        else:
            limit = env.LIMIT_TORQUE
        out[i, M_PITCH_DEG] = math.degrees(math.atan(tan_t))
        out[i, M_ROLL_DEG] = math.degrees(math.atan(tan_roll))
        out[i, M_LAT_ACCEL] = speed * speed * kappa
        if mu < math.inf:
            out[i, M_FRICTION_USE] = math.hypot(force, m * f_y) / (mu * m * f_z)
        else:
            out[i, M_FRICTION_USE] = math.nan
        out[i, M_WHEEL_LOAD] = env.wheel_load_fraction(p, f_z, direction * (force - rolling) / m,
                                                        f_y)
        out[i, M_LIMIT] = float(limit)
        out[i, M_SPEED_CAP] = cap
    return out


@njit(cache=True)
def attitude_extremes(elevation_m: np.ndarray, res: float, p: np.ndarray, dense: np.ndarray,
                      step_m: float) -> tuple[float, float, float, float]:
    """``(max pitch up, min pitch down, max |roll|, max |v² κ|)`` (deg, deg, deg, m/s²) along
    a re-simulated path sampled every ``step_m`` (m) between its rows (poses and speed
    interpolated linearly), so that peaks between propagation steps are not missed."""
    up = 0.0
    down = 0.0
    roll_max = 0.0
    lat_max = 0.0
    for i in range(dense.shape[0]):
        x0, y0, yaw0, v0 = dense[i, 1], dense[i, 2], dense[i, 4], dense[i, 5]
        n = 1
        dyaw = 0.0
        x1, y1, v1 = x0, y0, v0
        if i + 1 < dense.shape[0]:
            x1, y1, v1 = dense[i + 1, 1], dense[i + 1, 2], dense[i + 1, 5]
            dyaw = dense[i + 1, 4] - yaw0
            dyaw -= 2.0 * math.pi * math.floor((dyaw + math.pi) / (2.0 * math.pi))
            n = max(1, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / step_m)))
        steer, u = (dense[i + 1, 6], dense[i + 1, 7]) if i + 1 < dense.shape[0] else \
            (dense[i, 6], dense[i, 7])
        kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steer)
        for k in range(n):
            f = k / n
            x = x0 + f * (x1 - x0)
            y = y0 + f * (y1 - y0)
            yaw = yaw0 + f * dyaw
            v = v0 + f * (v1 - v0)
            if v > 0.0:
                direction = 1.0
            elif v < 0.0:
                direction = -1.0
            else:
                direction = 1.0 if u >= 0.0 else -1.0
            zfl, zfr, zrl, zrr = env.wheel_heights(elevation_m, res, p, x, y, math.cos(yaw),
                                                   math.sin(yaw))
            tan_pitch, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
            pitch = math.degrees(math.atan(tan_pitch * direction))
            up = max(up, pitch)
            down = min(down, pitch)
            roll_max = max(roll_max, abs(math.degrees(math.atan(tan_roll))))
            lat_max = max(lat_max, abs(v * v * kappa))
    return up, down, roll_max, lat_max


def summarise(margins: np.ndarray) -> dict[str, float | None]:
    """The path's extremes: signed pitch up and down (deg), |roll| (deg), |lateral
    acceleration| (m/s²), the smallest traction margin (1 − friction use; None with the
    traction limit off) and the smallest wheel load fraction."""
    if margins.shape[0] == 0:
        return {"max_pitch_up_deg": None, "max_pitch_down_deg": None, "max_roll_deg": None,
                "max_lateral_accel_m_s2": None, "min_traction_margin": None,
                "min_wheel_load_fraction": None}
    use = margins[:, M_FRICTION_USE]
    return {
        "max_pitch_up_deg": float(max(0.0, margins[:, M_PITCH_DEG].max())),
        "max_pitch_down_deg": float(min(0.0, margins[:, M_PITCH_DEG].min())),
        "max_roll_deg": float(np.abs(margins[:, M_ROLL_DEG]).max()),
        "max_lateral_accel_m_s2": float(np.abs(margins[:, M_LAT_ACCEL]).max()),
        "min_traction_margin": None if np.isnan(use).all() else float(1.0 - np.nanmax(use)),
        "min_wheel_load_fraction": float(margins[:, M_WHEEL_LOAD].min()),
    }


def limit_shares(margins: np.ndarray, t_s: np.ndarray) -> dict[str, float]:
    """Share of the travel time (0-1) during which each limit bounded the speed."""
    if margins.shape[0] < 2:
        return {}
    dt = np.diff(t_s)
    codes = margins[1:, M_LIMIT].astype(int)
    total = float(dt.sum())
    if total <= 0.0:
        return {}
    return {name: float(dt[codes == k].sum() / total)
            for k, name in enumerate(env.LIMIT_NAMES) if (codes == k).any()}
