"""A primitive in the paper's mode under the envelope: the paper's one slope per primitive
for the speed, within traction, with the roll sampled from the four wheels at the
primitive's middle and end, and the wheel geometry (tilt, steps) at every substep (skipped
where a bound on the terrain gradient proves it cannot matter); on several surface classes,
substep by substep on each one's ground.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.prefetch import prefetch
from ompl_terrain.terrain.queries import cell_index as _cell_index
from ompl_terrain.terrain.queries import elevation_at
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle import surface as sf
from ompl_terrain.vehicle.cells import _substep_status
from ompl_terrain.vehicle.envelope_piece import (
    _grip_motion,
    _ground_of,
    governed_motion,
    surface_cap_status,
)
from ompl_terrain.vehicle.kinematics import wrap_angle
from ompl_terrain.vehicle.layout import (
    P_BRAKE,
    P_GRAVITY,
    P_MASS,
    P_MAX_STEP,
    P_MU,
    P_ROLLING,
    P_TAN_PITCH_DOWN,
    P_TAN_PITCH_UP,
    P_TAN_ROLL,
    P_TORQUE,
    P_WHEEL_RADIUS,
    P_WHEEL_REACH,
    P_WHEELS,
)
from ompl_terrain.vehicle.status import OK, STALL, SURFACE_CAP
from ompl_terrain.vehicle.surface_ahead import cap_within, ceiling_ahead, lowest_cap


@njit(cache=True, _nrt=False, error_model="numpy")
def _paper_motion(p: np.ndarray, speed: float, kappa: float, s: float, v_cap: float,
                  cos_t: float, sin_t: float, cos_roll: float, g_lat_lo: float,
                  g_lat_hi: float, xi_m: float, mu: float, ceil: float
                  ) -> tuple[int, float, float, bool, float]:
    """The paper mode's one closed-form piece over slope length ``s`` at full torque within
    traction (:func:`_grip_motion`; the normal force at roll cosine ``cos_roll``, the paper's
    rolling resistance m g cos θ ξ / r), on ground of lever arm ``xi_m`` (m) and friction
    ``mu``, braked ahead of a slower class to the ceiling ``ceil`` (m/s, ``math.inf`` for
    none; :func:`governed_motion`). Returns ``(status, v1, time_s, capped, free_n)``,
    ``free_n`` the least grip left (for the caller's proof that the roll cannot matter)."""
    m = p[P_MASS]
    g = p[P_GRAVITY]
    rolling = m * g * cos_t * xi_m / p[P_WHEEL_RADIUS]
    if ceil == math.inf:
        st, _a, reached, v1, t, capped, _force, _fy, free = _grip_motion(
            p, 1.0, speed, kappa, s, v_cap, g * cos_t * cos_roll, g_lat_lo, g_lat_hi, rolling,
            m * g * sin_t, mu)
    else:
        st, _a, reached, v1, t, capped, _force, _fy, free, _sb, _ab = governed_motion(
            p, 1.0, speed, kappa, s, v_cap, ceil, g * cos_t * cos_roll, g_lat_lo, g_lat_hi,
            rolling, m * g * sin_t, mu)
    if st == OK and not reached:
        st = STALL
    if st != OK:
        return st, 0.0, 0.0, False, free
    return OK, v1, t, capped, free


@njit(cache=True, _nrt=False, error_model="numpy")
def _paper_motion_mixed(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float,
                        dx: float, dy: float, cos_step: float, sin_step: float, n_sub: int,
                        speed: float, kappa: float, s: float, v_cap: float, cos_t: float,
                        sin_t: float, cos_roll: float, g_lat_lo: float, g_lat_hi: float,
                        cos_yaw: float, sin_yaw: float, direction: int, ds: float
                        ) -> tuple[int, float, float, bool]:
    """The paper mode's primitive over several surface classes, or ahead of a slower one:
    its one slope (slope length ``s`` in all), substep by substep on the ground each substep
    ends on (chords as in :func:`_primitive_ground`), braked ahead of a slower class
    (:mod:`ompl_terrain.vehicle.surface_ahead`; heading ``cos_yaw, sin_yaw`` at the start,
    substeps of ``ds`` m). Returns ``(status, v1, time_s, capped)``."""
    v1 = speed
    t = 0.0
    capped = False
    s_sub = s / n_sub
    low = lowest_cap(p)
    for _ in range(n_sub):
        x += dx
        y += dy
        dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
        cos_yaw, sin_yaw = (cos_yaw * cos_step - sin_yaw * sin_step,
                            sin_yaw * cos_step + cos_yaw * sin_step)
        xi_k, mu_k, v_cap_k, v1 = _ground_of(p, valid, res, x, y, v_cap, v1)
        st = surface_cap_status(v1, v_cap_k)
        if st != OK:
            return st, 0.0, 0.0, False
        ceil = ceiling_ahead(p, valid, res, x, y, cos_yaw, sin_yaw, kappa, direction, v_cap_k,
                             ds, low) if low < v_cap_k else math.inf
        st, v1, t_k, cap_k, _free = _paper_motion(p, v1, kappa, s_sub, v_cap_k, cos_t, sin_t,
                                                  cos_roll, g_lat_lo, g_lat_hi, xi_k, mu_k,
                                                  ceil)
        if st != OK:
            return st, 0.0, 0.0, False
        t += t_k
        capped = capped or cap_k
    return OK, v1, t, capped


@njit(cache=True, _nrt=False, error_model="numpy")
def _primitive_ground(p: np.ndarray, valid: np.ndarray, res: float, x: float, y: float,
                      dx: float, dy: float, cos_step: float, sin_step: float, n_sub: int
                      ) -> tuple[float, float, float, bool]:
    """The ground under the ends of a primitive's substeps (first substep's chord
    ``(dx, dy)`` from ``(x, y)``, turned by the step's rotation): ``(ξ_m, μ, speed cap,
    mixed)``, the first substep's class and whether another follows."""
    xi_m, mu, cap = math.nan, math.nan, math.nan
    for k in range(n_sub):
        x += dx
        y += dy
        dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
        xi_k, mu_k, cap_k = sf.surface_at_xy(p, valid, res, x, y)
        if k == 0:
            xi_m, mu, cap = xi_k, mu_k, cap_k
        elif xi_k != xi_m or mu_k != mu or cap_k != cap:
            return xi_m, mu, cap, True
    return xi_m, mu, cap, False


@njit(cache=True, inline="always")
def _prefetch_wheels(elevation_m: np.ndarray, res: float, p: np.ndarray, x: float, y: float,
                     c: float, s: float) -> None:
    """Ask for the DTM lines under the four wheels of the pose ``(x, y)`` (m), heading
    ``(c, s)``: the two rows of each wheel's bilinear cell (:mod:`ompl_terrain.terrain.
    prefetch`; hints only, no value changes). Why: a substep's wheels cost little once
    their lines are in cache and much on the first touch, and near walls every substep's
    wheels are evaluated; asked one substep ahead, the misses overlap with this substep's
    work. The cell index is taken by a reciprocal, which may round differently from
    :func:`~ompl_terrain.terrain.queries.elevation_at`'s: a hint at a neighbouring line
    costs a little time, never a value."""
    flx, fly, frx, fry, rlx, rly, rrx, rry = env.wheel_points(p, x, y, c, s)
    inv = 1.0 / res
    _prefetch_lines(elevation_m, inv, flx, fly)
    _prefetch_lines(elevation_m, inv, frx, fry)
    _prefetch_lines(elevation_m, inv, rlx, rly)
    _prefetch_lines(elevation_m, inv, rrx, rry)


@njit(cache=True, inline="always")
def _prefetch_lines(elevation_m: np.ndarray, inv_res: float, x: float, y: float) -> None:
    """Ask for the two DTM rows of the bilinear cell around the point ``(x, y)`` (m)."""
    nrows, ncols = elevation_m.shape
    i = min(max(int(y * inv_res - 0.5), 0), nrows - 2)
    j = min(max(int(x * inv_res - 0.5), 0), ncols - 2)
    prefetch(elevation_m, i * ncols + j)
    prefetch(elevation_m, (i + 1) * ncols + j)


@njit(cache=True, _nrt=False, error_model="numpy")  # allocates nothing (see envelope.wheel_heights)
def arc_geometry_status(elevation_m: np.ndarray, res: float, p: np.ndarray, x: float,
                        y: float, cos_yaw: float, sin_yaw: float, dx: float, dy: float,
                        cos_step: float, sin_step: float, n_sub: int, ds: float, kappa: float,
                        substep_bound: np.ndarray) -> tuple[int, float, float, float, float]:
    """The wheels' geometry (tilt, steps) at the end of every substep of a primitive from
    ``(x, y)``, heading ``(cos_yaw, sin_yaw)``, first chord ``(dx, dy)`` turned by the step's
    rotation: ``(status, x, y, tan_roll_mid, tan_roll_end)``, the first failing substep's
    end, else ``(OK, ...)``. ``tan_roll_mid`` and ``tan_roll_end`` are the body plane's roll
    (:func:`~ompl_terrain.vehicle.envelope.plane_tilt`) at the ends of substeps
    ``(n_sub - 1) // 2`` and ``n_sub - 1`` (0-based), the poses where
    :func:`_env_arc_paper` samples the roll, or NaN where that substep's wheels were skipped:
    the same wheels at the same poses, so the caller need not evaluate them again.

    A substep starting in a cell whose ``substep_bound`` ``G`` (m/m) is at most the tilt
    limits and ``G ds (1 + |κ| r)`` at most the step limit passes both checks, and its wheels
    are not evaluated: the body plane's slopes are mean height differences over the
    wheelbase and the track, and a wheel's rise a height difference over at most its travel
    ``ds (1 + |κ| r)`` (``r`` the wheels' reach), all between points within the bound's
    reach (mean value theorem). The margin (1e-6 relative, 1e-9 m/m and m) covers the
    bound's float32 rounding and the heights' own. The wheels evaluated are those that the
    loop without the skip evaluates, at the same poses: the verdicts are the same."""
    nrows, ncols = elevation_m.shape
    use_bound = substep_bound.shape[0] > 0
    tilt_max = min(p[P_TAN_PITCH_UP], p[P_TAN_PITCH_DOWN], p[P_TAN_ROLL])
    travel = ds * (1.0 + abs(kappa) * p[P_WHEEL_REACH])
    g_safe = min(tilt_max - 1e-9, (p[P_MAX_STEP] - 1e-9) / travel) / (1.0 + 1e-6)
    xw, yw = x, y
    z0fl = z0fr = z0rl = z0rr = 0.0
    have_z0 = False  # whether z0* are the wheels at the substep's start
    k_mid = (n_sub - 1) // 2
    roll_mid = roll_end = math.nan
    for k in range(n_sub):
        xs, ys, cs, ss = xw, yw, cos_yaw, sin_yaw
        xw += dx
        yw += dy
        dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
        cos_yaw, sin_yaw = (cos_yaw * cos_step - sin_yaw * sin_step,
                            sin_yaw * cos_step + cos_yaw * sin_step)
        if use_bound and 0.0 <= xs < ncols * res and 0.0 <= ys < nrows * res \
                and substep_bound[int(ys / res), int(xs / res)] <= g_safe:
            have_z0 = False
            continue
        if not have_z0:
            z0fl, z0fr, z0rl, z0rr = env.wheel_heights(elevation_m, res, p, xs, ys, cs, ss)
        # (The next substep's wheels, read one substep from now.)
        _prefetch_wheels(elevation_m, res, p, xw + dx, yw + dy,
                         cos_yaw * cos_step - sin_yaw * sin_step,
                         sin_yaw * cos_step + cos_yaw * sin_step)
        zfl, zfr, zrl, zrr = env.wheel_heights(elevation_m, res, p, xw, yw, cos_yaw, sin_yaw)
        tan_pitch, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
        st_g = env.geometry_status(p, tan_pitch, tan_roll, zfl - z0fl, zfr - z0fr,
                                   zrl - z0rl, zrr - z0rr)
        if st_g != OK:
            return st_g, xw, yw, math.nan, math.nan
        if k == k_mid:
            roll_mid = tan_roll
        if k == n_sub - 1:
            roll_end = tan_roll
        z0fl, z0fr, z0rl, z0rr = zfl, zfr, zrl, zrr
        have_z0 = True
    return OK, xw, yw, roll_mid, roll_end


@njit(cache=True, _nrt=False, error_model="numpy")
def _env_arc_paper(elevation_m: np.ndarray, obstacle: np.ndarray, valid: np.ndarray,
                   res: float, p: np.ndarray, x: float, y: float, cos_yaw: float,
                   sin_yaw: float, speed: float, direction: int, kappa: float, n_sub: int,
                   sigma: float, cos_step: float, sin_step: float, cos_half: float,
                   sin_half: float, yaw_end: float, check_cells: bool, hull: np.ndarray,
                   clearance: np.ndarray, substep_bound: np.ndarray, grad_bound: float,
                   v_cap: float) -> tuple[int, float, float, float, float, float, bool]:
    """The paper mode under the envelope: the paper's one slope per primitive (eq. 9, from
    the reference point's end elevations) for the speed, within traction, with the roll that
    loads the tyres sideways from the four wheels at the primitive's middle and end; the
    wheel geometry (tilt, steps) at every substep.

    ``grad_bound`` (m/m, inf when unknown) bounds the terrain gradient within reach of the
    primitive. The wheels are skipped where it proves their answers cannot matter: tilt and
    steps are then within their limits (mean value theorem), and the friction left with the
    worst roll the bound allows still exceeds what the drive and the brakes at the cap ask
    (so traction never binds and the roll changes nothing). The verdicts and speeds are the
    same as with the wheels evaluated (a test checks it). Where they are evaluated,
    ``substep_bound`` (per cell, m/m; empty: none) skips each substep whose own bound proves
    its tilt and steps within the limits (:func:`arc_geometry_status`)."""
    nrows, ncols = obstacle.shape
    ds = abs(sigma)
    c_start, s_start = cos_yaw, sin_yaw
    half = 0.5 * kappa * sigma
    chord = sigma * sin_half / half if half != 0.0 else sigma
    dx0 = chord * (cos_yaw * cos_half - sin_yaw * sin_half)
    dy0 = chord * (sin_yaw * cos_half + cos_yaw * sin_half)
    # Positions and cells first (the paper's model needs only the end point), and the pose
    # at the middle (the roll is sampled there and at the end: one roll per half primitive,
    # in the spirit of the paper's one slope per primitive; re-simulation checks each substep).
    xi, yi = x, y
    dx, dy = dx0, dy0
    c_i, s_i = cos_yaw, sin_yaw
    k_mid = (n_sub - 1) // 2
    x_mid, y_mid, c_mid, s_mid = x, y, cos_yaw, sin_yaw
    pi, pj = _cell_index(res, nrows, ncols, xi, yi)
    body = check_cells and hull[0, 0] > 0.0
    for k in range(n_sub):
        px, py = xi, yi
        pc, ps = c_i, s_i
        xi += dx
        yi += dy
        dx, dy = dx * cos_step - dy * sin_step, dx * sin_step + dy * cos_step
        c_i, s_i = c_i * cos_step - s_i * sin_step, s_i * cos_step + c_i * sin_step
        if k == k_mid:
            x_mid, y_mid, c_mid, s_mid = xi, yi, c_i, s_i
        if check_cells:
            st, pi, pj = _substep_status(obstacle, valid, res, nrows, ncols, pi, pj, px, py,
                                         xi, yi)
            if st == OK and body:
                st = fp.sweep_status(obstacle, valid, clearance, res, p, hull, px, py, pc, ps)
            if st != OK:
                return st, xi, yi, yaw_end, 0.0, 0.0, False
    arc_m = ds * n_sub
    dh = elevation_at(elevation_m, res, xi, yi) - elevation_at(elevation_m, res, x, y)
    s = math.sqrt(dh * dh + arc_m * arc_m)
    cos_t = arc_m / s
    sin_t = dh / s
    # The ground of the substeps (one class throughout is the common case: one closed form).
    xi_m, mu, cap_ground = p[P_ROLLING], p[P_MU], math.inf
    mixed = False
    if sf.has_layer(p):
        xi_m, mu, cap_ground, mixed = _primitive_ground(p, valid, res, x, y, dx0, dy0,
                                                        cos_step, sin_step, n_sub)
    if not mixed and cap_ground < v_cap:
        v_cap = cap_ground
        if surface_cap_status(speed, v_cap) != OK:  # it must have braked for it before
            return SURFACE_CAP, xi, yi, yaw_end, 0.0, 0.0, False
    low = lowest_cap(p)
    if not mixed and low < v_cap and cap_within(
            p, valid, res, x, y, c_start, s_start, kappa, direction,
            arc_m + (v_cap * v_cap - low * low) / (2.0 * p[P_BRAKE]), ds) < v_cap:
        # A slower class within reach of the primitive (its arc, then braking room): its
        # substeps one by one, each braked ahead of it (as several classes are).
        mixed = True
    # Could the wheels change anything? Geometry: within its limits below the safe gradient.
    need_geometry = grad_bound > min(p[P_TAN_PITCH_UP], p[P_TAN_PITCH_DOWN], p[P_TAN_ROLL]) \
        or grad_bound * ds * (1.0 + abs(kappa) * p[P_WHEEL_REACH]) > p[P_MAX_STEP]
    need_roll = False
    if mixed:
        # Several classes: the one slope, each substep on its own ground (below); the roll
        # sampled as without proof that it cannot matter.
        need_roll = env.traction_on(p)
        st, v1, t, capped = OK, 0.0, 0.0, False
    elif not env.traction_on(p):
        st, v1, t, capped, _free = _paper_motion(p, speed, kappa, s, v_cap, cos_t, sin_t, 1.0,
                                                 0.0, 0.0, xi_m, mu, math.inf)
    elif grad_bound < math.inf:
        # With the worst roll the bound allows: when the drive is still not limited by grip
        # and the cap still held, the true roll (smaller) gives this same motion.
        sec_b = math.sqrt(1.0 + grad_bound * grad_bound)
        g_b = p[P_GRAVITY] * grad_bound / sec_b
        st, v1, t, capped, free_b = _paper_motion(p, speed, kappa, s, v_cap, cos_t, sin_t,
                                                  1.0 / sec_b, -g_b, g_b, xi_m, mu, math.inf)
        drive = p[P_WHEELS] * p[P_TORQUE] / p[P_WHEEL_RADIUS]
        need_roll = not (st == OK and 0.25 * p[P_WHEELS] * free_b >= drive)
    else:
        need_roll = True
        st, v1, t, capped = OK, 0.0, 0.0, False
    if not (need_geometry or need_roll or mixed):
        if st != OK:
            return st, xi, yi, yaw_end, 0.0, 0.0, False
        return OK, xi, yi, wrap_angle(yaw_end), v1, t, capped
    roll_mid = roll_end = math.nan
    if need_geometry:
        st_g, xw, yw, roll_mid, roll_end = arc_geometry_status(
            elevation_m, res, p, x, y, cos_yaw, sin_yaw, dx0, dy0, cos_step, sin_step, n_sub,
            ds, kappa, substep_bound)
        if st_g != OK:
            return st_g, xw, yw, yaw_end, 0.0, 0.0, False
    g_lat_lo = g_lat_hi = 0.0
    cos_roll = 1.0
    if need_roll:
        for xr, yr, cr, sr, known in ((x_mid, y_mid, c_mid, s_mid, roll_mid),
                                      (xi, yi, c_i, s_i, roll_end)):
            # The geometry check's own wheels at this pose, where it evaluated them: the
            # same heights, the same roll, without four more DTM queries.
            if not math.isnan(known):
                tan_roll = known
            else:
                zfl, zfr, zrl, zrr = env.wheel_heights(elevation_m, res, p, xr, yr, cr, sr)
                _tp, tan_roll = env.plane_tilt(p, zfl, zfr, zrl, zrr)
            sec_r = math.sqrt(1.0 + tan_roll * tan_roll)
            g_lat = p[P_GRAVITY] * tan_roll / sec_r
            g_lat_lo = min(g_lat_lo, g_lat)
            g_lat_hi = max(g_lat_hi, g_lat)
            cos_roll = min(cos_roll, 1.0 / sec_r)
        if not mixed:
            st, v1, t, capped, _free = _paper_motion(p, speed, kappa, s, v_cap, cos_t, sin_t,
                                                     cos_roll, g_lat_lo, g_lat_hi, xi_m, mu,
                                                     math.inf)
    if mixed:
        st, v1, t, capped = _paper_motion_mixed(p, valid, res, x, y, dx0, dy0, cos_step,
                                                sin_step, n_sub, speed, kappa, s, v_cap,
                                                cos_t, sin_t, cos_roll, g_lat_lo, g_lat_hi,
                                                c_start, s_start, direction, ds)
    if st != OK:
        return st, xi, yi, yaw_end, 0.0, 0.0, False
    return OK, xi, yi, wrap_angle(yaw_end), v1, t, capped
