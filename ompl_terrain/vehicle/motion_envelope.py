"""A primitive under the envelope (:func:`_env_arc`): the arc's side-force speed cap at
entry, then the paper's mode (:mod:`ompl_terrain.vehicle.motion_paper`) or the integrated
one, each substep through :func:`~ompl_terrain.vehicle.envelope_piece._env_piece`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import cell_index as _cell_index
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.cells import _substep_status
from ompl_terrain.vehicle.envelope_piece import (
    _entry_status,
    _env_piece,
    _ground_of,
    surface_cap_status,
)
from ompl_terrain.vehicle.kinematics import wrap_angle
from ompl_terrain.vehicle.motion_model import MODE_PAPER
from ompl_terrain.vehicle.motion_paper import _env_arc_paper
from ompl_terrain.vehicle.status import OK, STALL
from ompl_terrain.vehicle.surface_ahead import ceiling_ahead, lowest_cap


@njit(cache=True, _nrt=False, error_model="numpy")
def _env_arc(elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray, res: float,
             p: np.ndarray, x: float, y: float, cos_yaw: float, sin_yaw: float, speed: float,
             direction: int, kappa: float, n_sub: int, sigma: float, cos_step: float,
             sin_step: float, cos_half: float, sin_half: float, yaw_end: float, mode: int,
             check_cells: bool, hull: np.ndarray, clearance: np.ndarray,
             substep_bound: np.ndarray, grad_bound: float
             ) -> tuple[int, float, float, float, float, float, bool]:
    """:func:`simulate_arc_stepped` with the envelope (see there)."""
    v_cap = env.arc_speed_cap(p, direction, kappa)
    st = _entry_status(p, direction, v_cap, speed)
    if st != OK:
        return st, x, y, yaw_end, 0.0, 0.0, False
    if speed > v_cap:
        speed = v_cap
    if mode == MODE_PAPER:
        return _env_arc_paper(elevation_m, obstacle, valid, res, p, x, y, cos_yaw, sin_yaw,
                              speed, direction, kappa, n_sub, sigma, cos_step, sin_step,
                              cos_half, sin_half, yaw_end, check_cells, hull, clearance,
                              substep_bound, grad_bound, v_cap)
    nrows, ncols = obstacle.shape
    body = check_cells and hull[0, 0] > 0.0
    ds = abs(sigma)
    xi, yi = x, y
    pi, pj = _cell_index(res, nrows, ncols, xi, yi)
    half = 0.5 * kappa * sigma
    chord = sigma * sin_half / half if half != 0.0 else sigma
    # The chord of a substep along its mean heading, turned by kappa*sigma per substep.
    dx = chord * (cos_yaw * cos_half - sin_yaw * sin_half)
    dy = chord * (sin_yaw * cos_half + cos_yaw * sin_half)
    z0fl, z0fr, z0rl, z0rr = env.wheel_heights(elevation_m, res, p, xi, yi, cos_yaw, sin_yaw)
    v = speed
    t_total = 0.0
    capped = False
    low = lowest_cap(p)  # a slower class ahead is braked for (surface_ahead)
    for _ in range(n_sub):
        px, py = xi, yi
        pc, ps = cos_yaw, sin_yaw
        xi += dx
        yi += dy
        dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
        cos_yaw, sin_yaw = (cos_yaw * cos_step - sin_yaw * sin_step,
                            sin_yaw * cos_step + cos_yaw * sin_step)
        if check_cells:
            st, pi, pj = _substep_status(obstacle, valid, res, nrows, ncols, pi, pj, px, py,
                                         xi, yi)
            if st == OK and body:
                st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, px, py, pc, ps)
            if st != OK:
                return st, xi, yi, yaw_end, 0.0, 0.0, False
        xi_m, mu, v_cap_here, v = _ground_of(p, valid, res, xi, yi, v_cap, v)
        st = surface_cap_status(v, v_cap_here)
        if st != OK:
            return st, xi, yi, yaw_end, 0.0, 0.0, False
        ceil = ceiling_ahead(p, valid, res, xi, yi, cos_yaw, sin_yaw, kappa, direction,
                             v_cap_here, ds, low) if low < v_cap_here else math.inf
        st, _a, reached, v, t, cap_here, _sec, z0fl, z0fr, z0rl, z0rr, _sb, _ab = _env_piece(
            elevation_m, res, p, direction, kappa, 1.0, v, v_cap_here, ds, xi, yi, cos_yaw,
            sin_yaw, z0fl, z0fr, z0rl, z0rr, xi_m, mu, ceil)
        if st != OK:
            return st, xi, yi, yaw_end, 0.0, 0.0, False
        if not reached:
            return STALL, xi, yi, yaw_end, 0.0, 0.0, False
        t_total += t
        capped = capped or cap_here
    return OK, xi, yi, wrap_angle(yaw_end), v, t_total, capped
