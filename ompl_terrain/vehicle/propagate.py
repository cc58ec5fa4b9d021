"""Propagation: the time-domain motion for a control (steering δ, torque command u) held for
a duration (:func:`propagate`), used by OMPL's StatePropagator, and the replay of a whole
control path (:func:`simulate_controls`) that re-simulates every returned path.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import gradient_at
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import footprint as fp
from ompl_terrain.vehicle.cells import segment_status
from ompl_terrain.vehicle.envelope_piece import (
    _entry_status,
    _env_piece,
    _ground_of,
    surface_cap_status,
)
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m, wrap_angle
from ompl_terrain.vehicle.layout import P_DRAG, P_MASS, P_REAR_TO_CG, P_WHEELBASE
from ompl_terrain.vehicle.longitudinal import (
    advance_distance,
    advance_time,
    net_force_cs,
    stopping_distance_m,
    time_over_distance,
)
from ompl_terrain.vehicle.motion_model import SUBSTEP_M, _speed_cap, per_substep_forces
from ompl_terrain.vehicle.rows import put_row
from ompl_terrain.vehicle.status import OK, STALL
from ompl_terrain.vehicle.surface_ahead import ceiling_ahead, lowest_cap


@njit(cache=True, inline="always")
def _direction_of(v: float, torque_command: float) -> int:
    """The direction (+1 forward, -1 reverse) a substep of :func:`propagate` drives from
    signed speed ``v`` (m/s) under torque command ``u``: the motion's, or from rest the
    torque's; 0 at rest without torque."""
    if v > 0.0:
        return 1
    if v < 0.0:
        return -1
    if torque_command > 0.0:
        return 1
    if torque_command < 0.0:
        return -1
    return 0


@njit(cache=True)
def _substep_body_status(obstacle: np.ndarray, valid: np.ndarray, res: float, p: np.ndarray,
                         hull_whole: np.ndarray, at_end: bool, kappa: float, x0: float,
                         y0: float, yaw0: float, x1: float, y1: float, yaw1: float) -> int:
    """The body's sweep over a substep of :func:`propagate` from ``(x0, y0, yaw0)`` to
    ``(x1, y1, yaw1)`` (unwrapped yaw): ``hull_whole`` when it covered the whole substep,
    else the hull of the part it covered (a motion cut by time or a stop is judged on what
    it drove, as the search, which drives whole substeps, never looked further)."""
    if hull_whole[0, 0] == 0.0:
        return OK
    hull = hull_whole
    if not at_end:
        if kappa == 0.0:
            moved = (x1 - x0) * math.cos(yaw0) + (y1 - y0) * math.sin(yaw0)
        else:
            moved = (yaw1 - yaw0) / kappa
        hull = fp.sweep_hull(p, kappa, moved)
    return fp.body_status(obstacle, valid, res, hull, x0, y0, math.cos(yaw0), math.sin(yaw0))


# Not inlined: its four call sites would each compile it again (5 s of a cold compile),
# for a call per substep that OMPL's Python callback per propagation dwarfs.
@njit(cache=True)
def _substep_motion(obstacle: np.ndarray, valid: np.ndarray, res: float, p: np.ndarray,
                    hull: np.ndarray, m: float, b: float, a_n: float, speed: float,
                    s_piece: float, cos_t: float, reached: bool, v1: float, tau: float,
                    remaining: float, v_cap: float, x: float, y: float, yaw: float,
                    kappa: float, direction: int, sigma: float
                    ) -> tuple[bool, int, float, float, float, float, float, bool]:
    """One substep of :func:`propagate` under net force ``a_n`` (N): comes to rest inside
    it, ends it at rest, is cut by the time ``remaining`` (s), or covers it. ``reached, v1,
    tau`` are :func:`advance_distance` over the whole substep. The motion is checked: the
    cells the reference point crosses, and the body's sweep over what it drove
    (:func:`_substep_body_status`; ``hull`` that of the whole substep). Returns
    ``(finished, status, x, y, yaw, v, remaining, at_substep_end)``: ``finished`` when the
    motion ends here (time up, or a bad pose: ``status``), ``at_substep_end`` when the pose
    is the substep's end."""
    x0, y0, yaw0 = x, y, yaw
    at_end = False
    finished = False
    if a_n < 0.0 and stopping_distance_m(m, b, a_n, speed) <= s_piece:
        # Comes to rest inside this substep (braking, or a climb it cannot make).
        s_stop = stopping_distance_m(m, b, a_n, speed)
        t_stop = time_over_distance(m, b, a_n, speed, 0.0, s_stop)
        if t_stop >= remaining:
            v1, dist, _ = advance_time(m, b, a_n, speed, remaining, v_cap)
            x, y, yaw = advance_arc(x, y, yaw, dist * cos_t * direction, kappa)
            v = v1 * direction
            finished = True
        else:
            x, y, yaw = advance_arc(x, y, yaw, s_stop * cos_t * direction, kappa)
            v = 0.0
            remaining -= t_stop
    elif not reached:
        # Ends the substep at (numerically) zero speed: at rest at its end.
        x, y, yaw = advance_arc(x, y, yaw, sigma, kappa)
        v = 0.0
        remaining -= time_over_distance(m, b, a_n, speed, 0.0, s_piece)
        at_end = True
    elif tau >= remaining:
        v1, dist, _ = advance_time(m, b, a_n, speed, remaining, v_cap)
        x, y, yaw = advance_arc(x, y, yaw, dist * cos_t * direction, kappa)
        v = v1 * direction
        finished = True
    else:
        x, y, yaw = advance_arc(x, y, yaw, sigma, kappa)
        v = v1 * direction
        remaining -= tau
        at_end = True
    st = segment_status(obstacle, valid, res, x0, y0, x, y)
    if st == OK:
        st = _substep_body_status(obstacle, valid, res, p, hull, at_end, kappa, x0, y0, yaw0,
                                  x, y, yaw)
    return finished or st != OK, st, x, y, yaw, v, remaining, at_end


@njit(cache=True)
def _braked_ahead(obstacle: np.ndarray, valid: np.ndarray, res: float, p: np.ndarray,
                  hull: np.ndarray, no_hull: np.ndarray, m: float, b: float, a_n: float,
                  a_brake: float, s_brake: float, ceil: float, speed: float, s_piece: float,
                  cos_t: float, reached: bool, v1: float, tau: float, remaining: float,
                  v_cap: float, x: float, y: float, yaw: float, kappa: float, direction: int,
                  sigma: float) -> tuple[bool, int, float, float, float, float, float, bool]:
    """A substep of :func:`_env_propagate` braked ahead of a slower class
    (:func:`~ompl_terrain.vehicle.envelope_piece.governed_motion`): braked under ``a_brake``
    (N) over slope length ``s_brake`` (m) down to the ceiling ``ceil`` (m/s), then driven
    under ``a_n`` held at it; each part cut by the time ``remaining`` as
    :func:`_substep_motion` cuts a substep, the body's sweep checked over what the two
    drove together. Returns :func:`_substep_motion`'s tuple."""
    x0, y0, yaw0 = x, y, yaw
    t_b = time_over_distance(m, b, a_brake, speed, ceil, s_brake)
    sig_b = s_brake * cos_t * direction
    # The braking reaches the ceiling within s_brake (> 0, as the caller tests): "reached"
    # as a comparison, not the literal True, which would compile _substep_motion a second
    # time, for that literal.
    finished, st, x, y, yaw, v, remaining, at_end = _substep_motion(
        obstacle, valid, res, p, no_hull, m, b, a_brake, speed, s_brake, cos_t, s_brake > 0.0,
        ceil, t_b, remaining, v_cap, x, y, yaw, kappa, direction, sig_b)
    if not finished and st == OK:
        finished, st, x, y, yaw, v, remaining, at_end = _substep_motion(
            obstacle, valid, res, p, no_hull, m, b, a_n, ceil, s_piece - s_brake, cos_t,
            reached, v1, tau - t_b, remaining, min(v_cap, ceil), x, y, yaw, kappa, direction,
            sigma - sig_b)
    else:
        at_end = False
    if st == OK:
        st = _substep_body_status(obstacle, valid, res, p, hull, at_end, kappa, x0, y0, yaw0,
                                  x, y, yaw)
    return finished or st != OK, st, x, y, yaw, v, remaining, at_end


@njit(cache=True)
def propagate(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    v: float,
    steering_rad: float,
    torque_command: float,
    duration_s: float,
) -> tuple[int, float, float, float, float]:
    """Motion under control ``(δ, u)`` held for ``duration_s`` (s) from ``(x, y, ψ, v)``.

    ``v`` is signed (negative = reversing), ``u`` in [-1, 1] is the torque command (+ drives
    forward, − drives in reverse; opposing the motion it brakes). The motion is integrated in
    substeps of ``SUBSTEP_M`` of horizontal arc from the start, each in closed form with the
    terrain's slope at its midpoint, the last one cut at ``duration_s`` — exactly the
    integrated mode of :func:`simulate_arc` and :func:`simulate_stop` with that substep, so a
    primitive replayed for its simulated time ends where the search put it. From rest the
    vehicle moves only if the commanded drive beats gravity and rolling resistance; otherwise
    it stays put and the status is ``STALL``. The pose is checked after every substep, and
    with a footprint the body's sweep over it (over the part driven when the substep is cut
    short); on the first bad one the motion stops there with that status. Returns
    ``(status, x, y, yaw, v)``.
    """
    if per_substep_forces(p):
        return _env_propagate(elevation_m, obstacle, valid, res, p, x, y, yaw, v, steering_rad,
                              torque_command, duration_s)
    m = p[P_MASS]
    b = p[P_DRAG]
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    # The body's sweep hull of a whole substep, built for the first direction driven and
    # rebuilt only if the direction changes (rare inside one control).
    hull = np.zeros((fp.HULL_ROWS, 2))
    hull_direction = 0
    remaining = duration_s if math.isfinite(duration_s) else 0.0
    for _ in range(10000000):
        if remaining <= 1e-12:
            break
        direction = _direction_of(v, torque_command)
        if direction == 0:  # at rest, no torque: it stays put
            return STALL, x, y, wrap_angle(yaw), 0.0
        speed = abs(v)
        if direction != hull_direction:
            hull = fp.sweep_hull(p, kappa, SUBSTEP_M * direction)
            hull_direction = direction
        u_along = torque_command * direction
        v_cap = _speed_cap(p, direction)
        sigma = SUBSTEP_M * direction
        xm, ym, yawm = advance_arc(x, y, yaw, 0.5 * sigma, kappa)
        gx, gy = gradient_at(elevation_m, res, xm, ym)
        tan_t = (gx * math.cos(yawm) + gy * math.sin(yawm)) * direction
        sec_t = math.sqrt(1.0 + tan_t * tan_t)
        cos_t = 1.0 / sec_t
        a_n = net_force_cs(p, u_along, cos_t, tan_t / sec_t, speed)
        s_piece = SUBSTEP_M * sec_t
        if speed == 0.0 and a_n <= 0.0:
            return STALL, x, y, wrap_angle(yaw), 0.0
        reached, v1, tau, _ = advance_distance(m, b, a_n, speed, s_piece, v_cap)
        finished, st, x, y, yaw, v, remaining, _end = _substep_motion(
            obstacle, valid, res, p, hull, m, b, a_n,
            speed, s_piece, cos_t, reached, v1, tau, remaining, v_cap, x, y, yaw, kappa,
            direction, sigma)
        if finished:
            return st, x, y, wrap_angle(yaw), v
    return OK, x, y, wrap_angle(yaw), v


@njit(cache=True)
def _env_propagate(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    v: float,
    steering_rad: float,
    torque_command: float,
    duration_s: float,
) -> tuple[int, float, float, float, float]:
    """:func:`propagate` with the envelope: the same substeps and closed-form pieces, each
    through :func:`_env_piece` (a substep cut short by the duration takes the forces and
    checks of the whole substep, as the search, which always drives whole ones, does; a
    sliver under 1 µm takes those of the substep before)."""
    m = p[P_MASS]
    b = p[P_DRAG]
    kappa = curvature_per_m(p[P_WHEELBASE], p[P_REAR_TO_CG], steering_rad)
    # The body's sweep hull of a whole substep, built for the first direction driven and
    # rebuilt only if the direction changes (rare inside one control).
    hull = np.zeros((fp.HULL_ROWS, 2))
    hull_direction = 0
    remaining = duration_s if math.isfinite(duration_s) else 0.0
    z0fl, z0fr, z0rl, z0rr = env.wheel_heights(elevation_m, res, p, x, y, math.cos(yaw),
                                               math.sin(yaw))
    a_prev = math.nan
    cos_prev = 1.0
    low = lowest_cap(p)  # a slower class ahead is braked for (surface_ahead)
    no_hull = np.zeros((1, 2))  # the two parts of a substep braked ahead: checked whole
    for _ in range(10000000):
        if remaining <= 1e-12:
            break
        direction = _direction_of(v, torque_command)
        if direction == 0:  # at rest, no torque: it stays put
            return STALL, x, y, wrap_angle(yaw), 0.0
        speed = abs(v)
        if direction != hull_direction:
            hull = fp.sweep_hull(p, kappa, SUBSTEP_M * direction)
            hull_direction = direction
        v_cap = env.arc_speed_cap(p, direction, kappa)
        st = _entry_status(p, direction, v_cap, speed)
        if st != OK:
            return st, x, y, wrap_angle(yaw), v
        x0, y0 = x, y
        u_along = torque_command * direction
        if speed > v_cap:
            speed = v_cap
        sigma = SUBSTEP_M * direction
        if remaining * max(speed, v_cap) < 1e-6 and a_prev == a_prev and speed > 0.0:
            # A sliver of a substep (re-timing by bisection ends a primitive ~1e-9 s past its
            # last whole substep): it moves on the forces of the substep before, rather than
            # judging the whole 0.25 m ahead that the search, which drove whole substeps,
            # never looked at.
            v1, dist, _ = advance_time(m, b, a_prev, speed, remaining, v_cap)
            yaw0 = yaw
            x, y, yaw = advance_arc(x, y, yaw, dist * cos_prev * direction, kappa)
            st = segment_status(obstacle, valid, res, x0, y0, x, y)
            if st == OK:
                # at the substep's end: never, for a sliver (an expression, not the literal
                # False, which would compile the body's sweep a second time, for that literal)
                st = _substep_body_status(obstacle, valid, res, p, hull, dist >= SUBSTEP_M,
                                          kappa, x0, y0, yaw0, x, y, yaw)
            return st, x, y, wrap_angle(yaw), v1 * direction
        xe, ye, yawe = advance_arc(x, y, yaw, sigma, kappa)
        xi_m, mu, v_cap, speed = _ground_of(p, valid, res, xe, ye, v_cap, speed)
        st = surface_cap_status(speed, v_cap)
        if st != OK:
            return st, x, y, wrap_angle(yaw), v
        ce, se = math.cos(yawe), math.sin(yawe)
        ceil = ceiling_ahead(p, valid, res, xe, ye, ce, se, kappa, direction, v_cap,
                             SUBSTEP_M, low) if low < v_cap else math.inf
        st, a_n, reached, v1, tau, _c, sec_t, zfl, zfr, zrl, zrr, s_brake, a_brake = \
            _env_piece(elevation_m, res, p, direction, kappa, u_along, speed, v_cap,
                       SUBSTEP_M, xe, ye, ce, se, z0fl, z0fr, z0rl, z0rr, xi_m, mu, ceil)
        if st != OK:
            return st, x, y, wrap_angle(yaw), v
        a_prev = a_n
        cos_prev = 1.0 / sec_t
        cos_t = 1.0 / sec_t
        s_piece = SUBSTEP_M * sec_t
        if speed == 0.0 and a_n <= 0.0:
            return STALL, x, y, wrap_angle(yaw), 0.0
        if 0.0 < s_brake < s_piece:
            finished, st, x, y, yaw, v, remaining, at_end = _braked_ahead(
                obstacle, valid, res, p, hull, no_hull, m, b, a_n, a_brake, s_brake, ceil,
                speed, s_piece, cos_t, reached, v1, tau, remaining, v_cap, x, y, yaw, kappa,
                direction, sigma)
        else:
            # (Held at the ceiling ahead of a slower class, also when cut by the time; a
            # substep braked all along brakes from above it.)
            v_hold = min(v_cap, ceil) if s_brake == 0.0 else v_cap
            finished, st, x, y, yaw, v, remaining, at_end = _substep_motion(
                obstacle, valid, res, p, hull, m, b, a_n,
                speed, s_piece, cos_t, reached, v1, tau, remaining, v_hold, x, y, yaw, kappa,
                direction, sigma)
        if finished:
            return st, x, y, wrap_angle(yaw), v
        if at_end:
            z0fl, z0fr, z0rl, z0rr = zfl, zfr, zrl, zrr
        else:  # at rest inside the substep: the wheels where it stands
            z0fl, z0fr, z0rl, z0rr = env.wheel_heights(elevation_m, res, p, x, y,
                                                       math.cos(yaw), math.sin(yaw))
    return OK, x, y, wrap_angle(yaw), v


@njit(cache=True)
def control_steps(duration_s: float, dt_max_s: float) -> tuple[int, float]:
    """How a control held for ``duration_s`` is stepped: ``(steps, last_dt)``.

    Full steps of ``dt_max_s``, the last one cut to what remains (so a control that lasts a
    whole number of OMPL propagation steps is stepped exactly as OMPL stepped it, and the
    end state is a continuous function of the duration, which re-timing needs).
    """
    steps = max(1, int(math.ceil(duration_s / dt_max_s - 1e-9)))
    if steps == 1:
        return 1, duration_s
    last = duration_s - (steps - 1) * dt_max_s
    if abs(last - dt_max_s) <= 1e-9 * dt_max_s:
        # A whole number of steps (OMPL's controls): take them exactly as OMPL did; the
        # rounding of duration - (steps - 1) dt would seed a divergence on rough terrain.
        last = dt_max_s
    return steps, last


@njit(cache=True)
def motion_failed(status: int, torque_command: float, v_before: float) -> bool:
    """Whether a propagation step failed: any obstacle, invalid cell or map edge, and a stall
    under a drive command (not a vehicle braked to rest, which is what braking is for)."""
    if status == OK:
        return False
    if status != STALL:
        return True
    braking = v_before != 0.0 and torque_command * v_before < 0.0
    return torque_command != 0.0 and not braking


@njit(cache=True)
def propagate_control(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    x: float,
    y: float,
    yaw: float,
    v: float,
    steering_rad: float,
    torque_command: float,
    duration_s: float,
    dt_max_s: float,
) -> tuple[int, float, float, float, float]:
    """One control of a path, stepped exactly as :func:`simulate_controls` steps it.

    Returns ``(status, x, y, yaw, v)``; on failure the state where it failed.
    """
    steps, last_dt = control_steps(duration_s, dt_max_s)
    for i in range(steps):
        dt = dt_max_s if i < steps - 1 else last_dt
        st, x1, y1, yaw1, v1 = propagate(elevation_m, obstacle, valid, res, p, x, y, yaw, v,
                                         steering_rad, torque_command, dt)
        if motion_failed(st, torque_command, v):
            return st, x1, y1, yaw1, v1
        x, y, yaw, v = x1, y1, yaw1, v1
    return OK, x, y, yaw, v


@njit(cache=True)
def simulate_controls(
    elevation_m: np.ndarray,
    obstacle: np.ndarray,
    valid: np.ndarray,
    res: float,
    p: np.ndarray,
    start: np.ndarray,
    controls: np.ndarray,
    durations_s: np.ndarray,
    dt_max_s: float,
    sample_dt_s: float = 0.0,
) -> tuple[int, int, np.ndarray, np.ndarray]:
    """Re-simulate a control path from ``start = (x, y, ψ, v)``, recording every step.

    ``controls[k] = (δ, u)`` is held for ``durations_s[k]``, propagated in calls of at most
    ``dt_max_s`` (OMPL's propagation step for OMPL's paths; ``inf`` replays each control in
    one call, as a Hybrid-A* primitive was simulated). Returns
    ``(status, failed_control_index, boundary_states, dense)``: ``boundary_states[k]`` is the
    state before control ``k`` (and the last row the end state), ``dense`` has rows
    ``(t, x, y, ψ, v, control_index)`` at every step and, when ``sample_dt_s > 0``, every
    ``sample_dt_s`` inside a step (extra propagations from the step's start, which leave the
    motion itself unchanged). A stall of a control that should move the vehicle is a failure
    (``STALL``), as is any obstacle, invalid cell or map edge.
    """
    n = controls.shape[0]
    boundary = np.empty((n + 1, 4))
    steps_est = 1
    for k in range(n):
        steps_est += int(math.ceil(durations_s[k] / min(dt_max_s, durations_s[k] + 1.0))) + 1
        if sample_dt_s > 0.0:
            steps_est += int(math.ceil(durations_s[k] / sample_dt_s)) + 1
    dense = np.empty((steps_est, 6))
    x, y, yaw, v = start[0], start[1], start[2], start[3]
    t = 0.0
    row = 0
    put_row(dense, row, (t, x, y, yaw, v, 0.0))
    row += 1
    for k in range(n):
        put_row(boundary, k, (x, y, yaw, v))
        steps, last_dt = control_steps(durations_s[k], dt_max_s)
        for i in range(steps):
            dt = dt_max_s if i < steps - 1 else last_dt
            st, x1, y1, yaw1, v1 = propagate(elevation_m, obstacle, valid, res, p, x, y, yaw, v,
                                             controls[k, 0], controls[k, 1], dt)
            if sample_dt_s > 0.0 and not motion_failed(st, controls[k, 1], v):
                j = 1
                while j * sample_dt_s < dt - 1e-9 and row < steps_est - 1:
                    _, xs, ys, yaws, vs = propagate(elevation_m, obstacle, valid, res, p, x, y,
                                                    yaw, v, controls[k, 0], controls[k, 1],
                                                    j * sample_dt_s)
                    put_row(dense, row, (t + j * sample_dt_s, xs, ys, yaws, vs, float(k)))
                    row += 1
                    j += 1
            if motion_failed(st, controls[k, 1], v):
                put_row(boundary, k + 1, (x1, y1, yaw1, v1))
                put_row(dense, row, (t + dt, x1, y1, yaw1, v1, float(k)))
                return st, k, boundary[: k + 2], dense[: row + 1]
            x, y, yaw, v = x1, y1, yaw1, v1
            t += dt
            if row < steps_est:
                put_row(dense, row, (t, x, y, yaw, v, float(k)))
                row += 1
    put_row(boundary, n, (x, y, yaw, v))
    return OK, -1, boundary, dense[:row]
