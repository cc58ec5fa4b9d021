"""The motion primitive: a fixed horizontal arc length driven at full torque.

:func:`simulate_arc` evaluates it either the paper's way (``MODE_PAPER``: one slope
θ = atan(ΔH/p) from the end elevations, eqs. 8-9, closed form) or over the real terrain
(``MODE_INTEGRATED``: the directional slope at every substep, each substep in closed form);
:func:`simulate_arc_stepped` is the same with the trigonometry precomputed (the search's hot
path). With the envelope on, both hand over to :mod:`ompl_terrain.vehicle.motion_envelope`.

Over plain arrays (``elevation_m, obstacle, valid, resolution_m`` from
:meth:`TerrainMap.grids` and the vector ``p`` from :meth:`VehicleParams.as_array`), in local
metres. Distances along the ground: the arc length ``p`` is horizontal (the paper's
triangle, eq. 8); the speed ``v`` is along the slope, so a slope length ``s`` covers
``s cos θ`` horizontally.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import cell_index as _cell_index
from ompl_terrain.terrain.queries import elevation_at, gradient_at
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.cells import _substep_status
from ompl_terrain.vehicle.kinematics import curvature_per_m, wrap_angle
from ompl_terrain.vehicle.layout import P_DRAG, P_MASS, P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.longitudinal import advance_distance, net_force_cs
from ompl_terrain.vehicle.motion_envelope import _env_arc
from ompl_terrain.vehicle.motion_model import MODE_PAPER, _speed_cap, per_substep_forces
from ompl_terrain.vehicle.status import OK, STALL

NO_SUBSTEP_BOUND = np.empty((0, 0), dtype=np.float32)
"""No per-substep gradient bound (:func:`simulate_arc_stepped`'s ``substep_bound``). numba
freezes a global array as a read-only constant, so this has the type of the search's bound
grid (a terrain map's cached, read-only array), and one compiled arc serves both."""


@njit(cache=True)
def simulate_arc(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    speed: float,
    direction: int,
    steering_rad: float,
    arc_m: float,
    substep_m: float,
    mode: int,
    grad_bound: float = math.inf,
) -> tuple[int, float, float, float, float, float, bool]:
    """Drive a primitive of horizontal arc ``arc_m`` (m) at full torque from speed ``speed``.

    ``direction`` is +1 forward or -1 reverse; ``speed >= 0`` (m/s) is along that direction.
    The pose is checked for obstacles, invalid cells and the map edge every ``substep_m``
    (m, horizontal) in both modes, and with a footprint the body's sweep over each substep
    (:mod:`ompl_terrain.vehicle.footprint`). Returns
    ``(status, x, y, yaw, speed_end, time_s, speed_cap_used)``. ``grad_bound``: see
    :func:`simulate_arc_stepped`.
    """
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    n_sub = max(1, int(math.ceil(arc_m / substep_m - 1e-9)))
    sigma = arc_m / n_sub * direction
    cos_half = math.cos(0.5 * kappa * sigma)
    sin_half = math.sin(0.5 * kappa * sigma)
    # the step's rotation from the half step's by the double-angle formulas (two trig calls
    # less). Every cell is checked: ``n_sub > 0`` is always true, but not a literal ``True``,
    # which would compile the envelope's arc a second time, for that literal. The gradient
    # bound goes in as the search's bound grid holds it, float32, for the same reason.
    return simulate_arc_stepped(
        elevation_m, obstacle, valid, res, p, x, y, yaw, math.cos(yaw), math.sin(yaw), speed,
        direction, kappa, n_sub, sigma, 1.0 - 2.0 * sin_half * sin_half,
        2.0 * sin_half * cos_half, cos_half, sin_half, mode, n_sub > 0,
        fp.sweep_hull(p, kappa, sigma), np.empty((0, 0), dtype=np.float32), NO_SUBSTEP_BOUND,
        np.float32(grad_bound))


@njit(cache=True, inline="always")
def simulate_arc_stepped(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    cos_yaw: float,
    sin_yaw: float,
    speed: float,
    direction: int,
    kappa: float,
    n_sub: int,
    sigma: float,
    cos_step: float,
    sin_step: float,
    cos_half: float,
    sin_half: float,
    mode: int,
    check_cells: bool,
    hull: np.ndarray,
    clearance: np.ndarray,
    substep_bound: np.ndarray,
    grad_bound: float = math.inf,
) -> tuple[int, float, float, float, float, float, bool]:
    """:func:`simulate_arc` with the trigonometry precomputed (the search's hot path).

    ``n_sub`` substeps of signed arc ``sigma`` (m) at curvature ``kappa`` (1/m);
    ``cos_step, sin_step`` are of ``kappa·sigma``, ``cos_half, sin_half`` of half that, and
    ``cos_yaw, sin_yaw`` of the start heading. The substep poses come from rotating the
    heading vector, exactly the circle of :func:`~ompl_terrain.vehicle.kinematics.advance_arc`.
    ``check_cells=False`` skips the per-substep cell checks: only for a caller that knows no
    blocked cell lies within reach (the search, from the map's clearance), where every check
    would pass. ``hull`` is the body's sweep over one substep
    (:func:`~ompl_terrain.vehicle.footprint.sweep_hull` of ``kappa, sigma``; an empty table
    checks the reference point alone), ``clearance`` the map's clearance grid for the
    shortcut of :func:`~ompl_terrain.vehicle.footprint.sweep_status` (or an empty array).
    ``grad_bound`` (m/m) bounds the terrain gradient within reach of the primitive (the
    search's, from :meth:`TerrainMap.max_gradient_within`): the paper mode skips the
    envelope's per-substep wheel evaluation where that proves it cannot matter, and
    ``substep_bound`` (per cell, m/m, or an empty array) that of each substep whose own bound
    proves it within the tilt and step limits
    (:func:`~ompl_terrain.planners.envelope_grid.substep_bound_grid`).

    With the envelope on, the speed cap is also the arc's side-force cap, and a start speed
    above it fails (``LATERAL``): the caller brakes first (:func:`simulate_brake`).
    """
    m = p[P_MASS]
    b = p[P_DRAG]
    v_cap = _speed_cap(p, direction)
    arc_m = abs(sigma) * n_sub
    yaw_end = yaw + kappa * sigma * n_sub
    if per_substep_forces(p):
        return _env_arc(elevation_m, obstacle, valid, res, p, x, y, cos_yaw, sin_yaw, speed,
                        direction, kappa, n_sub, sigma, cos_step, sin_step, cos_half, sin_half,
                        yaw_end, mode, check_cells, hull, clearance, substep_bound,
                        grad_bound)
    xi, yi = x, y
    nrows, ncols = obstacle.shape
    body = check_cells and hull[0, 0] > 0.0
    if mode == MODE_PAPER:
        # Each substep moves by its chord, 2 sin(φ/2)/κ = σ sin(φ/2)/(φ/2) along the substep's
        # mean heading; the chord vector turns by φ = κσ from one substep to the next. (No
        # division by κ: exact for straight lines and no cancellation when nearly straight.)
        half = 0.5 * kappa * sigma
        chord = sigma * sin_half / half if half != 0.0 else sigma
        dx = chord * (cos_yaw * cos_half - sin_yaw * sin_half)
        dy = chord * (sin_yaw * cos_half + cos_yaw * sin_half)
        pi, pj = _cell_index(res, nrows, ncols, xi, yi)
        c_i, s_i = cos_yaw, sin_yaw
        for _ in range(n_sub):
            px, py = xi, yi
            xi += dx
            yi += dy
            dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
            if check_cells:
                st, pi, pj = _substep_status(obstacle, valid, res, nrows, ncols, pi, pj, px,
                                             py, xi, yi)
                if st == OK and body:
                    st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, px, py,
                                         c_i, s_i)
                if st != OK:
                    return st, xi, yi, yaw_end, 0.0, 0.0, False
            if body:  # the heading at the next substep's start
                c_i, s_i = c_i * cos_step - s_i * sin_step, s_i * cos_step + c_i * sin_step
        dh = elevation_at(elevation_m, res, xi, yi) - elevation_at(elevation_m, res, x, y)
        s = math.sqrt(dh * dh + arc_m * arc_m)
        # θ = atan(ΔH / p) (eq. 9), used through cos θ = p / s and sin θ = ΔH / s.
        a_n = net_force_cs(p, 1.0, arc_m / s, dh / s)
        reached, v1, t, capped = advance_distance(m, b, a_n, speed, s, v_cap)
        if not reached:
            return STALL, xi, yi, yaw_end, 0.0, 0.0, False
        return OK, xi, yi, wrap_angle(yaw_end), v1, t, capped
    # The integrated point mass is called, not inlined: it is the search's hot path only for
    # the paper profile's integrated dynamics, where a call per primitive costs little against
    # its per-substep gradients, while each inlined copy costs seconds of compile.
    return _integrated_arc(elevation_m, obstacle, valid, res, p, x, y, cos_yaw, sin_yaw, speed,
                           direction, kappa, n_sub, sigma, cos_step, sin_step, cos_half,
                           sin_half, yaw_end, check_cells, body, hull, clearance)


@njit(cache=True, _nrt=False, error_model="numpy")
def _integrated_arc(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    cos_yaw: float,
    sin_yaw: float,
    speed: float,
    direction: int,
    kappa: float,
    n_sub: int,
    sigma: float,
    cos_step: float,
    sin_step: float,
    cos_half: float,
    sin_half: float,
    yaw_end: float,
    check_cells: bool,
    body: bool,
    hull: np.ndarray,
    clearance: np.ndarray,
) -> tuple[int, float, float, float, float, float, bool]:
    """:func:`simulate_arc_stepped`'s point mass in ``MODE_INTEGRATED`` (arguments as
    there; ``yaw_end`` the end heading unwrapped, rad; ``body`` whether the body's sweep is
    checked)."""
    m = p[P_MASS]
    b = p[P_DRAG]
    v_cap = _speed_cap(p, direction)
    xi, yi = x, y
    nrows, ncols = obstacle.shape
    # The slope of the terrain at each substep's midpoint along the travel heading
    # (the travel heading is the vehicle's heading, reversed when reversing).
    t_total = 0.0
    v = speed
    capped = False
    ds = abs(sigma)
    # Arc midpoint and end of a substep without dividing by κ (no cancellation when nearly
    # straight): with h = κσ/2, (sin(ψ+h) − sin ψ)/κ = cos ψ·a − sin ψ·c and
    # −(cos(ψ+h) − cos ψ)/κ = sin ψ·a + cos ψ·c, where a = sin h/κ = (σ/2) sin h/h and
    # c = (1 − cos h)/κ = a sin h/(1 + cos h); the end is the chord 2a along ψ + h.
    half = 0.5 * kappa * sigma
    pi, pj = _cell_index(res, nrows, ncols, xi, yi)
    a_mid = 0.5 * sigma * sin_half / half if half != 0.0 else 0.5 * sigma
    if cos_half >= 0.0:
        c_mid = a_mid * sin_half / (1.0 + cos_half)
    else:
        c_mid = (1.0 - cos_half) / kappa
    for _ in range(n_sub):
        cm = cos_yaw * cos_half - sin_yaw * sin_half
        sm = sin_yaw * cos_half + cos_yaw * sin_half
        xm = xi + cos_yaw * a_mid - sin_yaw * c_mid
        ym = yi + sin_yaw * a_mid + cos_yaw * c_mid
        c1 = cos_yaw * cos_step - sin_yaw * sin_step
        s1 = sin_yaw * cos_step + cos_yaw * sin_step
        xn = xi + 2.0 * a_mid * cm
        yn = yi + 2.0 * a_mid * sm
        gx, gy = gradient_at(elevation_m, res, xm, ym)
        tan_t = (gx * cm + gy * sm) * direction
        sec_t = math.sqrt(1.0 + tan_t * tan_t)
        a_n = net_force_cs(p, 1.0, 1.0 / sec_t, tan_t / sec_t)
        reached, v, t, cap_here = advance_distance(m, b, a_n, v, ds * sec_t, v_cap)
        px, py = xi, yi
        pc, ps = cos_yaw, sin_yaw
        xi, yi = xn, yn
        cos_yaw, sin_yaw = c1, s1
        if not reached:
            return STALL, xi, yi, yaw_end, 0.0, 0.0, False
        if check_cells:
            st, pi, pj = _substep_status(obstacle, valid, res, nrows, ncols, pi, pj, px, py,
                                         xi, yi)
            if st == OK and body:
                st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, px, py, pc, ps)
            if st != OK:
                return st, xi, yi, yaw_end, 0.0, 0.0, False
        t_total += t
        capped = capped or cap_here
    return OK, xi, yi, wrap_angle(yaw_end), v, t_total, capped
