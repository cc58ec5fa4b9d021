"""The vehicle envelope against closed-form physics on planes, circles and steps.

Every expected value here is derived in the test from the parameters (friction circle,
braking force, tip-over geometry), not read back from the simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.synthetic import flat, tilted_plane
from ompl_terrain.vehicle.braking import simulate_stop
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.motion_model import MODE_PAPER, SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import motion_failed, propagate
from ompl_terrain.vehicle.status import (
    CANNOT_STOP,
    LATERAL,
    OK,
    RUNAWAY,
    STALL,
    STATUS_NAMES,
    STEP,
    TIP_OVER,
)

G = 9.81
M = 500.0
XI_R = 0.02 / 0.2  # rolling lever arm over wheel radius
B = 50.0


def drive(terrain: TerrainMap, vehicle: VehicleParams, x: float, y: float, yaw: float,
          v: float, steer: float, u: float, duration_s: float, dt_s: float = 0.1):
    """Propagate in OMPL-sized steps; returns (status, states (k, 4)) up to the failure."""
    elev, obst, valid, res = terrain.grids()
    p = vehicle.as_array()
    states = [(x, y, yaw, v)]
    for _ in range(int(round(duration_s / dt_s))):
        st, x1, y1, yaw1, v1 = propagate(elev, obst, valid, res, p, x, y, yaw, v,
                                                  steer, u, dt_s)
        if motion_failed(st, u, v):
            return st, np.array(states)
        x, y, yaw, v = x1, y1, yaw1, v1
        states.append((x, y, yaw, v))
    return OK, np.array(states)


# --- uphill: the drive force within traction --------------------------------------------
def test_uphill_traction_limit_is_tan_mu_minus_rolling():
    # Torque far beyond traction: the climb limit is mu cos t = sin t + (xi/r) cos t.
    vehicle = VehicleParams(drive_torque_nm=500.0, friction_coeff=0.6)
    limit_deg = math.degrees(math.atan(0.6 - XI_R))  # 26.57 deg, below the 37.5 tip-over
    for slope_deg, ok in ((limit_deg - 0.5, True), (limit_deg + 0.5, False)):
        plane = tilted_plane(width_m=80.0, height_m=20.0, slope_x_deg=slope_deg)
        st, states = drive(plane, vehicle, 10.0, 10.0, 0.0, 0.0, 0.0, 1.0, 5.0)
        assert (st == OK) == ok, (slope_deg, STATUS_NAMES[st])
        if ok:
            t = math.radians(slope_deg)
            a_n = M * G * math.cos(t) * (0.6 - XI_R) - M * G * math.sin(t)
            # The traction-limited climb from rest: v(t) = v_t tanh(b v_t t / m),
            # v_t = sqrt(A / b) with A = (mu - xi/r) m g cos t - m g sin t.
            v_t = math.sqrt(a_n / B)
            st, states = drive(plane, vehicle, 10.0, 10.0, 0.0, 0.0, 0.0, 1.0, 40.0)
            assert states[-1, 3] == pytest.approx(v_t * math.tanh(B * v_t * 40.0 / M),
                                                  rel=1e-9)
    # The paper's model (no traction limit) climbs the steeper plane on its torque.
    plane = tilted_plane(width_m=80.0, height_m=20.0, slope_x_deg=limit_deg + 0.5)
    # (3 kN of drive: 10 kN would lift the front wheels by its own load transfer.)
    st, _ = drive(plane, vehicle.replace(traction_limit=False, drive_torque_nm=150.0), 10.0,
                  10.0, 0.0, 0.0, 0.0, 1.0, 5.0)
    assert st == OK


# --- downhill: brakes that hold the speed cap -------------------------------------------
def _runaway_angle_deg(mu: float, v_cap: float) -> float:
    """Steepest downhill where brakes within traction hold v_cap: the holding force
    m g sin t - (xi/r) m g cos t - b v² equals the grip mu m g cos t. (Holding asks no
    deceleration: the brakes hold any share of gravity within the grip, vehicle/brake_law.py,
    whatever braking_decel_m_s2.)"""
    def margin(t):
        need = M * G * math.sin(t) - XI_R * M * G * math.cos(t) - B * v_cap ** 2
        return mu * M * G * math.cos(t) - need
    return math.degrees(brentq(margin, 0.01, 1.2))


@pytest.mark.parametrize("decel, mu", [(2.0, 0.3), (5.0, 0.3)],
                         ids=["low-braking-decel", "high-braking-decel"])
def test_downhill_speed_cap_is_held_exactly_up_to_the_braking_limit(decel, mu):
    vehicle = VehicleParams(braking_decel_m_s2=decel, friction_coeff=mu)
    theta = _runaway_angle_deg(mu, vehicle.max_speed_m_s)
    assert theta < 37.0  # below the nose-down tip-over limit: brakes decide
    for slope_deg, ok in ((theta - 0.3, True), (theta + 0.3, False)):
        plane = tilted_plane(width_m=200.0, height_m=20.0, slope_x_deg=-slope_deg)
        st, states = drive(plane, vehicle, 10.0, 10.0, 0.0, 0.0, 0.0, 1.0, 20.0)
        if ok:
            assert st == OK
            # Held at the cap, never above it.
            assert states[-1, 3] == pytest.approx(vehicle.max_speed_m_s, rel=1e-12)
            assert states[:, 3].max() <= vehicle.max_speed_m_s * (1 + 1e-12)
        else:
            assert st == RUNAWAY, STATUS_NAMES[st]
    # The paper's model "holds" the cap on any slope with unlimited brakes.
    plane = tilted_plane(width_m=200.0, height_m=20.0, slope_x_deg=-(theta + 0.3))
    st, _ = drive(plane, VehicleParams.paper(braking_decel_m_s2=decel), 10.0, 10.0, 0.0, 0.0,
                  0.0, 1.0, 20.0)
    assert st == OK


def test_stopping_downhill_needs_brakes_within_traction():
    # A stop is possible where min(m a_b, mu m g cos t) > m g sin t - rolling.
    vehicle = VehicleParams(friction_coeff=0.4, braking_decel_m_s2=6.0)

    def margin(t):
        return min(M * 6.0, 0.4 * M * G * math.cos(t)) - (M * G * math.sin(t)
                                                           - XI_R * M * G * math.cos(t))
    limit = math.degrees(brentq(margin, 0.01, 1.2))
    for slope_deg, ok in ((limit - 0.3, True), (limit + 0.3, False)):
        plane = tilted_plane(width_m=200.0, height_m=20.0, slope_x_deg=-slope_deg)
        elev, obst, valid, res = plane.grids()
        st, *_ = simulate_stop(elev, obst, valid, res, vehicle.as_array(), 50.0, 10.0,
                                        0.0, 1.0, 1, 0.0, SUBSTEP_M)
        assert (st == OK) == ok
        if not ok:
            assert st == CANNOT_STOP


# --- across: side slope, sliding and roll-over --------------------------------------------
def test_side_slope_slides_where_the_friction_circle_leaves_no_drive():
    # Across a slope phi the tyres hold m g sin phi sideways; what is left of mu m g cos phi
    # must beat rolling resistance (xi/r) m g cos phi: tan² phi < mu² - (xi/r)².
    mu = 0.6
    limit = math.degrees(math.atan(math.sqrt(mu ** 2 - XI_R ** 2)))  # 30.6 deg < 33.5 roll
    vehicle = VehicleParams(friction_coeff=mu)
    for phi, ok in ((limit - 0.3, True), (limit + 0.3, False)):
        plane = tilted_plane(width_m=80.0, height_m=40.0, slope_y_deg=phi)
        st, states = drive(plane, vehicle, 10.0, 20.0, 0.0, 0.0, 0.0, 1.0, 5.0)
        if ok:
            assert st == OK and states[-1, 0] > 10.5
        else:
            assert st in (STALL, LATERAL)
            assert states[-1, 0] < 10.5


def test_roll_tip_over_at_the_track_angle_over_the_safety_factor():
    # Enough grip not to slide (tan phi < 1): the roll limit atan((t/2)/h) / safety binds.
    vehicle = VehicleParams(friction_coeff=1.0)
    limit = math.degrees(math.atan2(0.6, 0.5)) / 1.5  # 33.46 deg
    for phi, ok in ((limit - 0.2, True), (limit + 0.2, False)):
        plane = tilted_plane(width_m=80.0, height_m=40.0, slope_y_deg=phi)
        st, _ = drive(plane, vehicle, 10.0, 20.0, 0.0, 0.0, 0.0, 1.0, 3.0)
        assert st == (OK if ok else TIP_OVER), STATUS_NAMES[st]


def test_pitch_tip_over_uphill_with_unlimited_traction():
    # Nose up past atan(l_r / h) / safety = 37.5 deg: the front wheels would unload. (Torque
    # enough to climb it, 3.6 kN, not so much that the load transfer of its own acceleration
    # lifts the front wheels: 10 kN would, on any slope.)
    vehicle = VehicleParams(drive_torque_nm=180.0, traction_limit=False)
    limit = math.degrees(math.atan2(0.75, 0.5)) / 1.5
    for slope, ok in ((limit - 0.2, True), (limit + 0.2, False)):
        plane = tilted_plane(width_m=80.0, height_m=20.0, slope_x_deg=slope)
        st, _ = drive(plane, vehicle, 10.0, 10.0, 0.0, 0.0, 0.0, 1.0, 3.0)
        assert st == (OK if ok else TIP_OVER), STATUS_NAMES[st]


# --- a flat circle: the side-force speed cap ----------------------------------------------
def test_flat_circle_settles_at_the_roll_over_speed_cap():
    vehicle = VehicleParams(friction_coeff=1.0)  # roll-over (7.85 m/s²) binds before mu g
    a_lat = G * 0.6 / 0.5 / 1.5
    assert vehicle.max_lateral_accel_m_s2() == pytest.approx(a_lat)
    kappa = abs(curvature_per_m(1.5, 0.75, vehicle.max_steering_rad))
    cap = math.sqrt(a_lat / kappa)
    terrain = flat(width_m=60.0, height_m=60.0)
    st, states = drive(terrain, vehicle, 30.0, 25.0, 0.0, 0.0, vehicle.max_steering_rad, 1.0,
                       30.0)
    assert st == OK
    assert states[-1, 3] == pytest.approx(cap, rel=1e-9)
    assert states[:, 3].max() <= cap * (1 + 1e-9)
    # Entering the arc faster than its cap is a side-force failure.
    st, _ = drive(terrain, vehicle, 30.0, 25.0, 0.0, cap + 0.3, vehicle.max_steering_rad, 1.0,
                  1.0)
    assert st == LATERAL


def test_flat_circle_on_dirt_stays_inside_the_friction_circle():
    # mu = 0.6: at sqrt(mu g / kappa) the turn takes all the grip; the speed settles where
    # drag and rolling (the drive they need) and the side force share mu m g.
    vehicle = VehicleParams()
    kappa = abs(curvature_per_m(1.5, 0.75, vehicle.max_steering_rad))

    def circle(v):
        return math.hypot(B * v * v + XI_R * M * G, M * v * v * kappa) - 0.6 * M * G
    v_eq = brentq(circle, 0.1, 3.4)
    st, states = drive(flat(width_m=60.0, height_m=60.0), vehicle, 30.0, 25.0, 0.0, 0.0,
                       vehicle.max_steering_rad, 1.0, 30.0)
    assert st == OK
    assert states[:, 3].max() <= v_eq * (1 + 1e-6)
    assert states[-1, 3] == pytest.approx(v_eq, rel=0.02)


# --- steps -----------------------------------------------------------------------------
def _kerb(height_m: float, res: float = 0.05) -> TerrainMap:
    """A flat 14 m x 6 m map at ``res`` with a kerb of ``height_m`` across it at x = 7 m."""
    nrows, ncols = int(6.0 / res), int(14.0 / res)
    x = (np.arange(ncols) + 0.5) * res
    z = np.where(x >= 7.0, height_m, 0.0)[None, :].repeat(nrows, axis=0)
    return TerrainMap(elevation_m=z, obstacle=np.zeros(z.shape, bool),
                      valid=np.ones(z.shape, bool), resolution_m=res)


@pytest.mark.parametrize("height, crossed", [(0.12, True), (0.26, False)])
def test_a_kerb_taller_than_max_step_is_refused_both_ways(height, crossed):
    vehicle = VehicleParams()  # max_step_m = 0.2
    terrain = _kerb(height)
    for x0, yaw in ((2.0, 0.0), (12.0, math.pi)):
        st, states = drive(terrain, vehicle, x0, 3.0, yaw, 0.0, 0.0, 1.0, 6.0)
        passed = abs(states[-1, 0] - 7.0) > 2.5 and (states[-1, 0] - 7.0) * (x0 - 7.0) < 0
        assert passed == crossed, (x0, STATUS_NAMES[st], states[-1])
        if not crossed:
            assert st == STEP


def test_envelope_off_switch_by_switch():
    vehicle = VehicleParams.paper()
    assert vehicle.profile == "paper" and vehicle.envelope_flags == 0
    assert VehicleParams().profile == "envelope"
    assert VehicleParams(step_limit=False).profile == "custom"
    assert VehicleParams().replace(profile="paper") == vehicle
    assert vehicle.replace(profile="envelope") == VehicleParams()


# --- the search's shortcut ------------------------------------------------------------------
def test_the_gradient_bound_shortcut_never_changes_a_primitive():
    """Paper mode with the wheels skipped where the gradient bound proves they cannot matter
    gives bit-identical primitives to evaluating them everywhere, on rough ground."""
    from ompl_terrain.planners.envelope_grid import gradient_bound_grid
    from ompl_terrain.terrain.synthetic import two_pits

    terrain = two_pits(size_m=300.0, seed=3)
    vehicle = VehicleParams()
    bound = gradient_bound_grid(terrain, vehicle, 2.0)
    elev, obst, valid, res = terrain.grids()
    p = vehicle.as_array()
    rng = np.random.default_rng(7)
    skipped = 0
    for _ in range(4000):
        x, y = rng.uniform(5.0, 295.0, size=2)
        yaw = rng.uniform(-math.pi, math.pi)
        d = int(rng.choice([1, -1]))
        steer = float(rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0])) * vehicle.max_steering_rad
        speed = float(rng.uniform(0.0, vehicle.arc_speed_cap_m_s(steer, reverse=d < 0)))
        g = float(bound[int(y / res), int(x / res)])
        fast = simulate_arc(elev, obst, valid, res, p, x, y, yaw, speed, d, steer,
                                     2.0, 0.25, MODE_PAPER, g)
        full = simulate_arc(elev, obst, valid, res, p, x, y, yaw, speed, d, steer,
                                     2.0, 0.25, MODE_PAPER)
        assert fast == full
        skipped += g < 0.3
    assert skipped > 500  # the shortcut had gentle ground to act on
