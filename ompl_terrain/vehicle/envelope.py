"""The vehicle envelope: the physical limits a real vehicle meets beyond the paper's model.

Compiled helpers over the parameter vector of :meth:`VehicleParams.as_array` that the one
simulator (:mod:`ompl_terrain.vehicle.envelope_piece`) calls at every substep. Nothing here steps a
motion; each function is one physical statement.

Frames and signs: the body plane is the least-squares plane through the four wheel contact
points on the DTM (for a rectangle of contacts its slopes are the mean front-minus-rear and
left-minus-right height differences). ``tan_pitch`` is positive nose up (along the heading,
not the travel direction), ``tan_roll`` positive with the left side higher. Curvature κ is
positive with the turn centre on the vehicle's left (forward or reverse).

Forces (quasi-static point mass at height h above the plane, Gillespie, *Fundamentals of
Vehicle Dynamics*, ch. 2 and 9):

* specific normal force ``f_z = g cos θ cos φ`` (θ the travel slope, φ the roll);
* lateral force the tyres must supply ``m f_y``, ``f_y = v² κ + g sin φ``;
* friction circle: ``F_x² + (m f_y)² <= (μ m f_z)²`` with ``F_x`` the drive or brake force,
  the drive share of it on ``n/4`` of the load (equal static shares);
* load transfer: axle shares ``l_r/l - f_x h/(l f_z)`` (front) and ``(l - l_r)/l + ...``
  (rear), side shares ``1/2 ∓ f_y h/(t f_z)``, with ``f_x`` the ground force along the
  heading per unit mass; a wheel's load is ``m f_z`` times its axle share times its side
  share, and none may reach zero.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ompl_terrain.terrain.queries import elevation_at
from ompl_terrain.vehicle.brake_law import brake_force_n
from ompl_terrain.vehicle.layout import (
    ENV_BRAKING,
    ENV_EXACT_SLOPE,
    ENV_STEP,
    ENV_TIP_OVER,
    ENV_TRACTION,
    P_A_LAT_MAX,
    P_CG_HEIGHT,
    P_ENVELOPE,
    P_GRAVITY,
    P_MASS,
    P_MAX_STEP,
    P_MU,
    P_REAR_TO_CG,
    P_TAN_PITCH_DOWN,
    P_TAN_PITCH_UP,
    P_TAN_ROLL,
    P_TORQUE,
    P_TRACK,
    P_VMAX,
    P_VREV_MAX,
    P_WHEEL_RADIUS,
    P_WHEELBASE,
    P_WHEELS,
)
from ompl_terrain.vehicle.status import OK, RUNAWAY, STEP, TIP_OVER

# Which limit bounds the speed at a path sample (see :func:`speed_limit_code`).
LIMIT_TORQUE = 0
LIMIT_TRACTION = 1
LIMIT_SPEED_CAP = 2
LIMIT_ARC_CAP = 3
LIMIT_BRAKING = 4
LIMIT_NAMES = ("drive torque", "traction", "speed cap", "side force (arc cap)", "braking")


@njit(cache=True, inline="always")
def on(p: np.ndarray, bit: int) -> bool:
    """Whether the envelope limit ``bit`` (``ENV_*``) is on."""
    return (int(p[P_ENVELOPE]) & bit) != 0


@njit(cache=True, inline="always")
def arc_speed_cap(p: np.ndarray, direction: int, kappa: float) -> float:
    """Speed cap (m/s) on an arc of curvature κ (1/m): the direction's cap, and
    sqrt(a_lat,max / |κ|) (the side-force limit; ``P_A_LAT_MAX`` is inf when it is off)."""
    cap = p[P_VMAX] if direction > 0 else p[P_VREV_MAX]
    if kappa != 0.0 and p[P_A_LAT_MAX] < math.inf:
        lat = math.sqrt(p[P_A_LAT_MAX] / abs(kappa))
        if lat < cap:
            cap = lat
    return cap


# Called, not inlined: four bilinear lookups inlined into every caller multiplied compile time.
# Without numba's reference counting (it allocates nothing): the incref/decref calls around
# its inlined lookups spilled every live float to the stack (issue 38, round four).
@njit(cache=True, _nrt=False, error_model="numpy")
def wheel_heights(elevation_m: np.ndarray, res: float, p: np.ndarray, x: float, y: float,
                  cos_yaw: float, sin_yaw: float) -> tuple[float, float, float, float]:
    """DTM heights (m) under the four wheel contacts ``(front left, front right, rear left,
    rear right)`` of the vehicle whose centre of gravity is at ``(x, y)`` with heading
    ``(cos ψ, sin ψ)``: axles ``l - l_r`` ahead and ``l_r`` behind, wheels ``t/2`` aside."""
    flx, fly, frx, fry, rlx, rly, rrx, rry = wheel_points(p, x, y, cos_yaw, sin_yaw)
    return (elevation_at(elevation_m, res, flx, fly),
            elevation_at(elevation_m, res, frx, fry),
            elevation_at(elevation_m, res, rlx, rly),
            elevation_at(elevation_m, res, rrx, rry))


@njit(cache=True, inline="always")
def wheel_points(p: np.ndarray, x: float, y: float, cos_yaw: float, sin_yaw: float
                 ) -> tuple[float, float, float, float, float, float, float, float]:
    """The four wheel contacts' ``(x, y)`` (m; front left, front right, rear left, rear
    right) of the vehicle whose centre of gravity is at ``(x, y)`` with heading
    ``(cos ψ, sin ψ)``, as :func:`wheel_heights` looks them up."""
    lf = p[P_WHEELBASE] - p[P_REAR_TO_CG]
    lr = p[P_REAR_TO_CG]
    ht = 0.5 * p[P_TRACK]
    fx, fy = x + lf * cos_yaw, y + lf * sin_yaw
    rx, ry = x - lr * cos_yaw, y - lr * sin_yaw
    ox, oy = -ht * sin_yaw, ht * cos_yaw  # to the left
    return fx + ox, fy + oy, fx - ox, fy - oy, rx + ox, ry + oy, rx - ox, ry - oy


@njit(cache=True, inline="always")
def plane_tilt(p: np.ndarray, zfl: float, zfr: float, zrl: float, zrr: float
               ) -> tuple[float, float]:
    """``(tan_pitch, tan_roll)`` of the body plane through the four contacts (nose up and
    left side up positive)."""
    tan_pitch = (zfl + zfr - zrl - zrr) / (2.0 * p[P_WHEELBASE])
    tan_roll = (zfl + zrl - zfr - zrr) / (2.0 * p[P_TRACK])
    return tan_pitch, tan_roll


@njit(cache=True, inline="always")
def tilt_status(p: np.ndarray, tan_pitch: float, tan_roll: float) -> int:
    """TIP_OVER when the body plane is past a static tip-over limit (divided by the safety
    factor; the limits are inf when the tip-over check is off), else OK."""
    if tan_pitch > p[P_TAN_PITCH_UP] or -tan_pitch > p[P_TAN_PITCH_DOWN] \
            or abs(tan_roll) > p[P_TAN_ROLL]:
        return TIP_OVER
    return OK


@njit(cache=True, inline="always")
def step_status(p: np.ndarray, d0: float, d1: float, d2: float, d3: float) -> int:
    """STEP when a wheel's height change over the substep (``d0..d3``, m) exceeds
    ``max_step_m`` (inf when the step check is off), else OK."""
    s = p[P_MAX_STEP]
    if abs(d0) > s or abs(d1) > s or abs(d2) > s or abs(d3) > s:
        return STEP
    return OK


@njit(cache=True, inline="always")
def specific_forces(p: np.ndarray, cos_slope: float, tan_roll: float) -> tuple[float, float]:
    """``(f_z, g_lat)`` (m/s²): the normal specific force g cos θ cos φ and gravity's lateral
    component g sin φ (the tyres push that much to the left to hold the vehicle)."""
    sec_r = math.sqrt(1.0 + tan_roll * tan_roll)
    g = p[P_GRAVITY]
    return g * cos_slope / sec_r, g * tan_roll / sec_r


@njit(cache=True, inline="always")
def free_long_force(p: np.ndarray, f_z: float, f_y: float) -> float:
    """Longitudinal force (N) the friction circle leaves beside the lateral force ``m f_y``;
    -1 when the lateral force alone exceeds μN (the vehicle slides sideways); inf when the
    traction limit is off."""
    return free_long_force_mu(p, p[P_MU], f_z, f_y)


@njit(cache=True, inline="always")
def free_long_force_mu(p: np.ndarray, mu: float, f_z: float, f_y: float) -> float:
    """:func:`free_long_force` on ground of friction coefficient ``mu`` (inf: no limit)."""
    if mu == math.inf:
        return math.inf
    m = p[P_MASS]
    mu_n = mu * m * f_z
    fy = m * abs(f_y)
    if fy > mu_n:
        return -1.0
    return math.sqrt(mu_n * mu_n - fy * fy)


@njit(cache=True, inline="always")
def tyre_force(p: np.ndarray, torque_command: float, free_n: float, resist_n: float,
               gravity_n: float) -> tuple[float, bool]:
    """Drive (``u >= 0``) or brake (``u < 0``) force (N) along the travel direction for
    torque command ``u``, within the friction left (``free_n``; the drive on the driven
    wheels' share n/4 of it). The brakes give what rolling resistance and drag
    (``resist_n``, N) and gravity downhill (``gravity_n``, N, uphill positive) leave of the
    vehicle's braking deceleration (:func:`ompl_terrain.vehicle.brake_law.brake_force_n`).
    Returns ``(force_n, traction_bound)``."""
    if torque_command >= 0.0:
        drive = p[P_WHEELS] * torque_command * p[P_TORQUE] / p[P_WHEEL_RADIUS]
        grip = 0.25 * p[P_WHEELS] * free_n
        if grip < drive:
            return grip, True
        return drive, False
    brake = brake_force_n(p, -torque_command, resist_n, gravity_n)
    if free_n < brake:
        return -free_n, True
    return -brake, False


@njit(cache=True, inline="always")
def hold_status(p: np.ndarray, f_z: float, f_y_cap: float, hold_n: float) -> int:
    """RUNAWAY when holding a speed cap needs more tyre force than the grip leaves (``hold_n``
    the tyre force that holds it, N; negative means braking); OK otherwise, and always OK
    with the braking limit off."""
    return hold_status_mu(p, p[P_MU], f_z, f_y_cap, hold_n)


@njit(cache=True, inline="always")
def hold_status_mu(p: np.ndarray, mu: float, f_z: float, f_y_cap: float, hold_n: float
                   ) -> int:
    """:func:`hold_status` on ground of friction coefficient ``mu``."""
    if not on(p, ENV_BRAKING):
        return OK
    # Drive or brakes: the brakes hold any share of gravity downhill (the cap is held at no
    # deceleration, :mod:`ompl_terrain.vehicle.brake_law`), so the grip alone bounds both.
    return OK if abs(hold_n) <= free_long_force_mu(p, mu, f_z, f_y_cap) else RUNAWAY


@njit(cache=True, inline="always")
def wheel_load_fraction(p: np.ndarray, f_z: float, f_x_heading: float, f_y: float) -> float:
    """Smallest wheel normal force as a fraction of an equal share (1 on flat ground at rest
    with the centre of gravity mid-wheelbase), under the ground force ``f_x_heading`` along
    the heading and ``f_y`` to the left (both per unit mass, m/s²)."""
    h = p[P_CG_HEIGHT]
    lw = p[P_WHEELBASE]
    lr = p[P_REAR_TO_CG]
    if f_z <= 0.0:
        return -1.0
    dx = f_x_heading * h / (lw * f_z)
    dy = abs(f_y) * h / (p[P_TRACK] * f_z)
    front = lr / lw - dx
    rear = (lw - lr) / lw + dx
    axle = front if front < rear else rear
    side = 0.5 - dy
    return 4.0 * axle * side if axle > 0.0 and side > 0.0 else min(axle, side)


@njit(cache=True, inline="always")
def body_slope(p: np.ndarray, z_mean0: float, z_mean1: float, tan_pitch: float,
               direction: int, run_m: float) -> float:
    """tan of the slope a substep integrates (uphill positive along travel): the exact height
    change of the body over its horizontal run ``run_m`` (m), or with the exact-slope option
    off the body plane's pitch at the substep's end."""
    if on(p, ENV_EXACT_SLOPE):
        return (z_mean1 - z_mean0) / run_m
    return tan_pitch * direction


@njit(cache=True, inline="always")
def geometry_status(p: np.ndarray, tan_pitch: float, tan_roll: float, d0: float, d1: float,
                    d2: float, d3: float) -> int:
    """Static tip-over, then step, for one substep's end pose."""
    if on(p, ENV_TIP_OVER):
        st = tilt_status(p, tan_pitch, tan_roll)
        if st != OK:
            return st
    if on(p, ENV_STEP):
        return step_status(p, d0, d1, d2, d3)
    return OK


@njit(cache=True, inline="always")
def load_status(p: np.ndarray, f_z: float, f_x_heading: float, f_y: float) -> int:
    """TIP_OVER when load transfer leaves a wheel without normal force (tip-over check on)."""
    if on(p, ENV_TIP_OVER) and wheel_load_fraction(p, f_z, f_x_heading, f_y) <= 0.0:
        return TIP_OVER
    return OK


@njit(cache=True, inline="always")
def traction_on(p: np.ndarray) -> bool:
    return on(p, ENV_TRACTION)
