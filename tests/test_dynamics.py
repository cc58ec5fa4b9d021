"""The compiled vehicle simulator: primitives (both modes), stops and the time-domain propagator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.braking import simulate_stop
from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.longitudinal import advance_distance, net_force_n
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER, SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import propagate, propagate_control, simulate_controls
from ompl_terrain.vehicle.status import INVALID_CELL, OBSTACLE, OFF_MAP, OK, STALL

# These tests pin the paper's model (closed forms, the midpoint rule); the envelope has its own
# oracles in test_envelope.py.
V = VehicleParams.paper()
P = V.as_array()
M, B = V.mass_kg, V.drag_kg_per_m
A_FLAT = 4 * V.drive_torque_nm / V.wheel_radius_m - M * V.gravity_m_s2 * \
    V.rolling_resistance_m / V.wheel_radius_m
VT = math.sqrt(A_FLAT / B)
K = math.sqrt(A_FLAT * B) / M
MODES = [MODE_PAPER, MODE_INTEGRATED]


# --- terrain helpers ------------------------------------------------------------------------
def terrain(fn, rows, cols, res=1.0, obstacle=None, valid=None):
    """A TerrainMap of z = fn(x, y) at the cell centres (south-up, local metres)."""
    i, j = np.mgrid[0:rows, 0:cols]
    z = fn((j + 0.5) * res, (i + 0.5) * res) * np.ones((rows, cols))
    obstacle = np.zeros((rows, cols), bool) if obstacle is None else obstacle
    valid = np.ones((rows, cols), bool) if valid is None else valid
    return TerrainMap(z, obstacle, valid, res)


def plane(slope_deg, uphill_heading_rad=0.0, rows=60, cols=60, res=1.0):
    """A tilted plane rising at ``slope_deg`` towards ``uphill_heading_rad``."""
    g = math.tan(math.radians(slope_deg))
    c, s = math.cos(uphill_heading_rad), math.sin(uphill_heading_rad)
    return terrain(lambda x, y: g * (c * x + s * y), rows, cols, res)


def arc(tm, x, y, yaw, speed, steering, arc_m, substep, mode, direction=1):
    e, o, v, r = tm.grids()
    return simulate_arc(e, o, v, r, P, x, y, yaw, speed, direction, steering, arc_m, substep,
                        mode)


def prop(tm, x, y, yaw, v, steering, u, duration, p=P):
    e, o, va, r = tm.grids()
    return propagate(e, o, va, r, p, x, y, yaw, v, steering, u, duration)


def stop(tm, x, y, yaw, speed, direction, steering, substep):
    e, o, v, r = tm.grids()
    return simulate_stop(e, o, v, r, P, x, y, yaw, speed, direction, steering, substep)


def flat_time_for(distance):
    """From rest at full torque on flat ground: x(t) = (m/b) ln cosh(k t), inverted."""
    return math.acosh(math.exp(B * distance / M)) / K


FLAT = terrain(lambda x, y: 3.0 + 0.0 * x, 24, 240)


# --- flat ground from rest ------------------------------------------------------------------
def test_flat_reference_numbers():
    assert VT == pytest.approx(4.0237, abs=5e-5)
    assert flat_time_for(100.0) == pytest.approx(26.576, abs=5e-4)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("arc_m", [0.5, 2.0, 10.0, 37.5, 100.0, 200.0])
def test_flat_primitive_from_rest(mode, arc_m):
    st_, x, y, yaw, v, t, capped = arc(FLAT, 5.0, 12.0, 0.0, 0.0, 0.0, arc_m, 0.5, mode)
    assert st_ == OK and not capped
    assert (x, y, yaw) == pytest.approx((5.0 + arc_m, 12.0, 0.0), abs=1e-9)
    t_exact = flat_time_for(arc_m)
    assert t == pytest.approx(t_exact, rel=1e-6)
    assert v == pytest.approx(VT * math.tanh(K * t_exact), rel=1e-6)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("arc_m", [2.0, 12.0, 40.0])
def test_flat_curved_primitive_from_rest(mode, arc_m):
    # a circle on flat ground takes as long as a straight line of the same length
    delta = math.radians(25.0)
    st_, x, y, yaw, v, t, _ = arc(FLAT, 120.0, 12.0, 1.0, 0.0, delta, arc_m, 0.25, mode)
    assert st_ == OK
    t_exact = flat_time_for(arc_m)
    assert t == pytest.approx(t_exact, rel=1e-6)
    assert v == pytest.approx(VT * math.tanh(K * t_exact), rel=1e-6)
    kappa = curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, delta)
    assert math.remainder(yaw - 1.0 - kappa * arc_m, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("t", [0.5, 2.0, 5.0, 13.0, flat_time_for(100.0), 40.0])
def test_flat_propagate_from_rest(t):
    st_, x, y, yaw, v = prop(FLAT, 5.0, 12.0, 0.0, 0.0, 0.0, 1.0, t)
    assert st_ == OK
    assert x - 5.0 == pytest.approx(M / B * math.log(math.cosh(K * t)), rel=1e-6)
    assert y == pytest.approx(12.0, abs=1e-9)
    assert v == pytest.approx(VT * math.tanh(K * t), rel=1e-6)


def test_flat_propagate_100_m():
    st_, x, _, _, _ = prop(FLAT, 5.0, 12.0, 0.0, 0.0, 0.0, 1.0, 26.576)
    assert st_ == OK
    assert x - 5.0 == pytest.approx(100.0, rel=1e-3)


def test_flat_propagate_reverse_mirrors_forward():
    fwd = prop(FLAT, 120.0, 12.0, 0.0, 0.0, 0.0, 1.0, 8.0)
    rev = prop(FLAT, 120.0, 12.0, 0.0, 0.0, 0.0, -1.0, 8.0)
    assert fwd[0] == rev[0] == OK
    assert rev[1] - 120.0 == pytest.approx(-(fwd[1] - 120.0), rel=1e-12)
    assert rev[4] == pytest.approx(-fwd[4], rel=1e-12)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("delta", [1e-13, -1e-10, 1e-7])
@pytest.mark.parametrize("direction", [1, -1])
def test_nearly_straight_primitive_is_accurate(mode, delta, direction):
    # no division by a tiny curvature: the pose matches the exact circle to 1e-9 m
    kappa = curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, delta)
    st_, x, y, yaw, v, t, _ = arc(FLAT, 120.0, 12.0, 0.4, 2.0, delta, 2.0, 0.25, mode,
                                  direction)
    assert st_ == OK
    sigma = 2.0 * direction
    mid = 0.4 + 0.5 * kappa * sigma
    assert x == pytest.approx(120.0 + sigma * math.cos(mid), abs=1e-9)
    assert y == pytest.approx(12.0 + sigma * math.sin(mid), abs=1e-9)
    assert yaw == pytest.approx(0.4 + kappa * sigma, abs=1e-15)
    straight = arc(FLAT, 120.0, 12.0, 0.4, 2.0, 0.0, 2.0, 0.25, mode, direction)
    assert (v, t) == pytest.approx(straight[4:6], rel=1e-12)


# --- climbing (tilted planes) ------------------------------------------------------------------
HEADINGS = [0.0, 0.9, -2.4]


def _closed_form(slope_deg, v0, arc_m):
    theta = math.radians(slope_deg)
    return advance_distance(M, B, net_force_n(P, 1.0, theta), v0, arc_m / math.cos(theta),
                            V.max_speed_m_s)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("heading", HEADINGS)
@pytest.mark.parametrize("direction", [1, -1])
def test_climb_9_degrees_from_rest(mode, heading, direction):
    tm = plane(9.0, heading)
    yaw = heading if direction > 0 else heading + math.pi
    st_, _, _, _, v, t, _ = arc(tm, 30.0, 30.0, yaw, 0.0, 0.0, 2.0, 0.25, mode, direction)
    assert st_ == OK
    reached, v_cf, t_cf, _ = _closed_form(9.0, 0.0, 2.0)
    assert reached
    assert v == pytest.approx(v_cf, rel=1e-9)
    assert t == pytest.approx(t_cf, rel=1e-9)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("heading", HEADINGS)
@pytest.mark.parametrize("direction", [1, -1])
def test_climb_10_5_degrees(mode, heading, direction):
    tm = plane(10.5, heading)
    yaw = heading if direction > 0 else heading + math.pi
    x0, y0 = 30.0 - 12 * math.cos(heading), 30.0 - 12 * math.sin(heading)

    def go(speed, arc_m, substep=0.25):
        return arc(tm, x0, y0, yaw, speed, 0.0, arc_m, substep, mode, direction)

    # from rest: stall
    assert go(0.0, 2.0)[0] == STALL
    # entered at 4 m/s: a 2 m primitive is covered, a 20 m one is not (momentum runs out)
    st_, _, _, _, v, t, _ = go(4.0, 2.0)
    assert st_ == OK
    reached, v_cf, t_cf, _ = _closed_form(10.5, 4.0, 2.0)
    assert reached and v == pytest.approx(v_cf, rel=1e-9) and t == pytest.approx(t_cf, rel=1e-9)
    assert v < 4.0
    assert go(4.0, 20.0)[0] == STALL
    # it stops after s_stop = (m / 2b) ln(1 + v0^2 b / |A|) of slope, about 12.2 m
    a_n = net_force_n(P, 1.0, math.radians(10.5))
    s_stop = M / (2 * B) * math.log(1.0 + 16.0 * B / -a_n)
    assert s_stop == pytest.approx(12.2, abs=0.05)
    horizontal = s_stop * math.cos(math.radians(10.5))
    assert go(4.0, 0.99 * horizontal)[0] == OK
    assert go(4.0, 1.01 * horizontal)[0] == STALL
    if mode == MODE_INTEGRATED:
        # the stall is reported at the end of the substep where the vehicle came to rest
        st_, x, y, *_ = go(4.0, 20.0, 0.1)
        assert st_ == STALL
        assert horizontal <= math.hypot(x - x0, y - y0) <= horizontal + 0.1 + 1e-9


PLANES = {d: plane(float(d), 0.0) for d in range(0, 26)}  # rising towards +x


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(slope_deg=st.integers(0, 25), yaw=st.floats(-math.pi, math.pi), v0=st.floats(0.0, 6.0),
       arc_m=st.floats(0.3, 12.0), substep=st.floats(0.05, 3.0),
       direction=st.sampled_from([1, -1]), mode=st.sampled_from(MODES))
def test_straight_primitive_on_a_plane_is_closed_form(slope_deg, yaw, v0, arc_m, substep,
                                                      direction, mode):
    # any heading on the plane: the slope along the travel direction is atan(g cos(heading))
    g = math.tan(math.radians(slope_deg))
    travel = yaw if direction > 0 else yaw + math.pi
    theta = math.atan(g * math.cos(travel))
    a_n = net_force_n(P, 1.0, theta)
    v_cap = V.max_speed_m_s if direction > 0 else V.max_reverse_speed_m_s
    reached, v_cf, t_cf, capped_cf = advance_distance(M, B, a_n, v0, arc_m / math.cos(theta),
                                                      v_cap)
    if reached:
        assume(v_cf > 1e-3)
    st_, x, y, yaw1, v, t, capped = arc(PLANES[slope_deg], 30.0, 30.0, yaw, v0, 0.0, arc_m,
                                        substep, mode, direction)
    assert (st_ == OK) == reached
    if reached:
        assert math.hypot(x - 30.0, y - 30.0) == pytest.approx(arc_m, rel=1e-9)
        assert math.remainder(yaw1 - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        assert -math.pi <= yaw1 < math.pi
        assert v == pytest.approx(v_cf, rel=1e-9)
        assert t == pytest.approx(t_cf, rel=1e-9)
        assert capped == capped_cf


# --- convergence of the integrated mode on curved terrain -------------------------------------
def _errors(tm, start, steering, arc_m, substeps, ref_substep):
    x, y, yaw, v0 = start
    ref = arc(tm, x, y, yaw, v0, steering, arc_m, ref_substep, MODE_INTEGRATED)
    assert ref[0] == OK and not ref[6]
    errs_t, errs_v = [], []
    for h in substeps:
        r = arc(tm, x, y, yaw, v0, steering, arc_m, h, MODE_INTEGRATED)
        assert r[0] == OK
        assert (r[1], r[2]) == pytest.approx((ref[1], ref[2]), abs=1e-9)
        errs_t.append(abs(r[5] - ref[5]) / ref[5])
        errs_v.append(abs(r[4] - ref[4]) / ref[4])
    return errs_t, errs_v


SADDLE = terrain(lambda x, y: 0.012 * (x - 30.0) * (y - 30.0), 60, 60, 1.0)


@pytest.mark.parametrize("steering_deg", [0.0, 10.0, -15.0])
def test_integrated_converges_quadratically_on_a_saddle(steering_deg):
    # z = c (x - x0)(y - y0) is reproduced exactly by bilinear interpolation, so its gradient
    # is smooth and the substep midpoint rule shows its clean second order.
    substeps = [2.0, 1.0, 0.5, 0.25, 0.125]
    errs_t, errs_v = _errors(SADDLE, (20.3, 22.1, 0.6, 1.0), math.radians(steering_deg), 16.0,
                             substeps, 1.0 / 1024)
    for errs in (errs_t, errs_v):
        assert errs[0] > 1e-5  # the coarse substep really is inaccurate
        ratios = [a / b for a, b in zip(errs, errs[1:], strict=False)]
        assert all(3.0 < q < 5.0 for q in ratios), ratios  # ~4 per halving


@pytest.fixture(scope="module")
def fine_curved_terrains():
    res = 0.02  # fine cells: the substeps see a smooth surface
    hill = terrain(lambda x, y: 1.5 * np.exp(-((x - 16) ** 2 + (y - 16) ** 2) / (2 * 6.0 ** 2)),
                   1600, 1600, res)
    wave = terrain(lambda x, y: 0.6 * np.sin(2 * np.pi * x / 17) * np.cos(2 * np.pi * y / 23),
                   1600, 1600, res)
    return {"hill": hill, "sinusoid": wave}


@pytest.mark.parametrize("name", ["hill", "sinusoid"])
@pytest.mark.parametrize("steering_deg", [0.0, 10.0])
def test_integrated_converges_on_a_hill_and_a_sinusoid(fine_curved_terrains, name,
                                                       steering_deg):
    # The bilinear gradient jumps at cell edges (by ~res * curvature), a noise floor under the
    # quadrature error, so the clean h^2 shows only while h >> res; below that it still shrinks.
    tm = fine_curved_terrains[name]
    coarse = [4.0, 2.0, 1.0]
    fine = [0.25, 0.125]
    errs_t, errs_v = _errors(tm, (6.3, 5.1, 0.7, 1.5), math.radians(steering_deg), 16.0,
                             coarse + fine, 1.0 / 256)
    for errs in (errs_t, errs_v):
        assert errs[0] > errs[1] > errs[2], errs  # monotone while the quadrature dominates
        assert errs[0] / errs[2] > 5.0, errs      # (quadratic would be 16)
        assert max(errs[3:]) < errs[0] / 20.0, errs  # and smaller still below the floor
        assert max(errs[3:]) < 5e-4, errs


# --- speed cap --------------------------------------------------------------------------------
DOWNHILL = plane(-15.0, 0.0, rows=20, cols=400)


def test_downhill_terminal_speed_exceeds_cap():
    a_n = net_force_n(P, 1.0, math.radians(-15.0))
    assert math.sqrt(a_n / B) > V.max_speed_m_s


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("v0", [0.0, 4.0, 5.0, 7.0])
def test_downhill_primitive_never_exceeds_the_cap(mode, v0):
    st_, x, _, _, v, t, capped = arc(DOWNHILL, 5.0, 10.0, 0.0, v0, 0.0, 300.0, 0.5, mode)
    assert st_ == OK and capped
    assert v == pytest.approx(V.max_speed_m_s, rel=1e-12)
    assert v <= V.max_speed_m_s
    slope_len = 300.0 / math.cos(math.radians(15.0))
    assert t >= slope_len / V.max_speed_m_s * (1 - 1e-12)
    reached, v_cf, t_cf, capped_cf = _closed_form(-15.0, v0, 300.0)
    assert t == pytest.approx(t_cf, rel=1e-9) and capped_cf
    # every piece of it obeys the cap too
    for arc_m in (1.0, 5.0, 20.0, 60.0):
        r = arc(DOWNHILL, 5.0, 10.0, 0.0, v0, 0.0, arc_m, 0.5, mode)
        assert r[0] == OK and r[4] <= V.max_speed_m_s


@pytest.mark.parametrize(("yaw", "u", "cap"), [(0.0, 1.0, V.max_speed_m_s),
                                               (math.pi, -1.0, V.max_reverse_speed_m_s)])
def test_downhill_propagate_never_exceeds_the_cap(yaw, u, cap):
    # forward facing downhill, or reversing downhill while facing uphill
    e, o, va, r = DOWNHILL.grids()
    start = np.array([5.0, 10.0, yaw, 0.0])
    controls = np.array([[0.0, u]])
    status, _, boundary, dense = simulate_controls(e, o, va, r, P, start, controls,
                                                   np.array([60.0]), 0.05)
    assert status == OK
    speeds = np.abs(dense[:, 4])
    assert speeds.max() <= cap * (1 + 1e-12)
    assert speeds[-1] == pytest.approx(cap, rel=1e-9)
    assert np.all(np.diff(dense[:, 1]) > 0.0)  # always moving downhill (+x)
    assert np.all(np.sign(dense[1:, 4]) == np.sign(u))
    st_, x, _, _, v = prop(DOWNHILL, 5.0, 10.0, yaw, 0.0, 0.0, u, 60.0)
    assert st_ == OK and abs(v) == pytest.approx(cap, rel=1e-9)
    assert x == pytest.approx(boundary[-1, 0], rel=1e-9)


@pytest.fixture(scope="module")
def bumpy():
    # Gaussian hill and a ridge on a 0.25 m grid: curved, nothing too steep to climb
    return terrain(lambda x, y: 1.2 * np.exp(-((x - 22) ** 2 + (y - 18) ** 2) / 60.0)
                   + 0.4 * np.sin(x / 5.0) * np.cos(y / 7.0), 160, 160, 0.25)


@pytest.mark.parametrize(("steering_deg", "v0"), [(0.0, 0.0), (8.0, 1.5), (-20.0, 3.0)])
def test_propagate_replays_the_integrated_primitive(bumpy, steering_deg, v0):
    # propagate integrates in the same substeps as the integrated mode at SUBSTEP_M, so a
    # primitive replayed for its own simulated time ends where it ended, to rounding
    delta = math.radians(steering_deg)
    x0, y0, yaw0, arc_m = 8.0, 9.0, 0.5, 16.0
    st_, xa, ya, yawa, va, ta, _ = arc(bumpy, x0, y0, yaw0, v0, delta, arc_m, SUBSTEP_M,
                                       MODE_INTEGRATED)
    assert st_ == OK
    st_, xp, yp, yawp, vp = prop(bumpy, x0, y0, yaw0, v0, delta, 1.0, ta)
    assert st_ == OK
    assert math.hypot(xp - xa, yp - ya) < 1e-9
    assert vp == pytest.approx(va, rel=1e-9)
    assert math.remainder(yawp - yawa, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("steering_deg", "v0"), [(0.0, 0.0), (8.0, 1.5), (-20.0, 3.0)])
def test_propagate_is_close_to_a_fine_integration(bumpy, steering_deg, v0):
    delta = math.radians(steering_deg)
    x0, y0, yaw0, arc_m = 8.0, 9.0, 0.5, 16.0
    st_, xa, ya, yawa, va, ta, _ = arc(bumpy, x0, y0, yaw0, v0, delta, arc_m, 0.01,
                                       MODE_INTEGRATED)
    assert st_ == OK
    st_, xp, yp, yawp, vp = prop(bumpy, x0, y0, yaw0, v0, delta, 1.0, ta)
    assert st_ == OK
    assert math.hypot(xp - xa, yp - ya) < 0.05
    assert vp == pytest.approx(va, rel=1e-2)


# --- stopping ---------------------------------------------------------------------------------
# Braking (vehicle/brake_law.py): braking_decel_m_s2 is the vehicle's deceleration, brakes,
# rolling resistance and drag together, on level ground and downhill (the brakes hold
# gravity's share), gravity on top uphill; the brake force is set at each substep's entry
# speed and held over it (drag then falls with the speed, so the deceleration does too).
ROLLING_N = M * V.gravity_m_s2 * V.rolling_resistance_m / V.wheel_radius_m


def _stop_integrated(v0: float, substep_ground_m: float, slope_rad: float = 0.0
                     ) -> tuple[float, float]:
    """The stop's ground length (m) and time (s) from ``v0`` under the law above, integrated
    numerically (scipy) substep by substep: m dv/dt = -F_b - rolling - m g sin θ - b v²,
    F_b = max(0, m a_b - rolling - b v_k² + max(0, -m g sin θ)) at the substep's entry v_k."""
    from scipy.integrate import solve_ivp
    g_n = M * V.gravity_m_s2 * math.sin(slope_rad)
    rolling = ROLLING_N * math.cos(slope_rad)
    v, s_total, t_total = v0, 0.0, 0.0
    while v > 0.0:
        brake = max(0.0, M * V.braking_decel_m_s2 - rolling - B * v * v + max(0.0, -g_n))

        def rhs(_t, y, brake=brake):
            return [y[1], (-brake - rolling - g_n - B * y[1] * y[1]) / M]

        def end(_t, y):
            return y[0] - substep_ground_m
        end.terminal = True

        def rest(_t, y):
            return y[1]
        rest.terminal = True
        sol = solve_ivp(rhs, (0.0, 100.0), [0.0, v], events=(end, rest), rtol=1e-12,
                        atol=1e-12)
        t_total += sol.t[-1]
        s_total += sol.y[0, -1]
        v = sol.y[1, -1] if sol.t_events[1].size == 0 else 0.0
    return s_total, t_total


@pytest.mark.parametrize("substep", [0.05, 0.3, 1.0, 5.0])
@pytest.mark.parametrize("direction", [1, -1])
def test_stop_on_flat(substep, direction):
    s_exact, t_exact = _stop_integrated(4.0, substep)
    # At braking_decel_m_s2 throughout it would be v0² / 2 a_b = 2.67 m: the drag the
    # brakes leave at each substep's entry falls within it, so longer (by at most the
    # deceleration's fall b (v_k² - v²) / m <= 2 b a_b ds / m).
    ideal_m = 4.0 ** 2 / (2 * V.braking_decel_m_s2)
    assert ideal_m < s_exact
    if substep < M / (2 * B):
        assert s_exact <= ideal_m / (1.0 - 2.0 * B * substep / M)
    st_, x, y, yaw, t = stop(FLAT, 100.0, 12.0, 0.3, 4.0, direction, 0.0, substep)
    assert st_ == OK
    assert math.hypot(x - 100.0, y - 12.0) == pytest.approx(s_exact, rel=1e-7)
    assert (x - 100.0) * direction > 0.0
    assert t == pytest.approx(t_exact, rel=1e-7)
    assert yaw == pytest.approx(0.3)


def test_stop_on_a_curve():
    delta = math.radians(30.0)
    kappa = curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, delta)
    s_exact, t_exact = _stop_integrated(3.0, 0.2)
    st_, x, y, yaw, t = stop(FLAT, 100.0, 12.0, 0.3, 3.0, 1, delta, 0.2)
    assert st_ == OK
    assert (yaw - 0.3) / kappa == pytest.approx(s_exact, rel=1e-7)
    assert t == pytest.approx(t_exact, rel=1e-7)


def test_stop_from_rest_is_a_no_op():
    assert stop(FLAT, 10.0, 12.0, 1.0, 0.0, 1, 0.0, 0.5) == (OK, 10.0, 12.0, 1.0, 0.0)


@pytest.mark.parametrize("slope_deg", [-15.0, -30.0])
def test_a_stop_downhill_is_the_stop_on_the_level(slope_deg):
    """The brakes hold gravity's share downhill (the paper's model: no grip limit), so the
    stop along the ground is the level one: even on 30°, beyond the old brakes alone."""
    tm = plane(slope_deg)
    theta = math.radians(slope_deg)
    s_exact, t_exact = _stop_integrated(4.0, 0.25 / math.cos(theta), theta)
    s_level, t_level = _stop_integrated(4.0, 0.25 / math.cos(theta))
    assert s_exact == pytest.approx(s_level, rel=1e-9)
    assert t_exact == pytest.approx(t_level, rel=1e-9)
    st_, x, y, _, t = stop(tm, 20.0, 30.0, 0.0, 4.0, 1, 0.0, 0.25)
    assert st_ == OK
    assert x - 20.0 == pytest.approx(s_exact * math.cos(theta), rel=1e-7)
    assert t == pytest.approx(t_exact, rel=1e-7)


@pytest.mark.parametrize(("yaw", "direction"), [(0.0, 1), (math.pi, -1)])
def test_a_stop_uphill_has_gravity_on_top(yaw, direction):
    tm = plane(-30.0)
    theta = math.radians(30.0)
    s_exact, _ = _stop_integrated(2.0, 0.25 / math.cos(theta), theta)
    assert s_exact < 2.0 ** 2 / (2 * V.braking_decel_m_s2)  # shorter than on the level
    st_, x, *_ = stop(tm, 40.0, 30.0, yaw + math.pi, 2.0, direction, 0.0, 0.25)
    assert st_ == OK
    assert 40.0 - x == pytest.approx(s_exact * math.cos(theta), rel=1e-7)


# --- propagate: stall, collisions, map edge -----------------------------------------------------
@pytest.mark.parametrize("u", [1.0, 0.5])
def test_propagate_stalls_from_rest_on_a_slope_too_steep(u):
    tm = plane(12.0)
    assert prop(tm, 20.0, 30.0, 0.0, 0.0, 0.0, u, 5.0) == (STALL, 20.0, 30.0, 0.0, 0.0)
    # reversing down it works: the drive helps gravity
    st_, x, _, _, v = prop(tm, 20.0, 30.0, 0.0, 0.0, 0.0, -u, 2.0)
    assert st_ == OK and x < 20.0 and v < 0.0


def test_propagate_stalls_without_enough_drive_or_torque():
    assert prop(FLAT, 20.0, 12.0, 0.0, 0.0, 0.0, 0.0, 5.0)[0] == STALL
    # a third of the torque cannot beat the rolling resistance (390 N < 490.5 N)
    assert prop(FLAT, 20.0, 12.0, 0.0, 0.0, 0.0, 0.3, 5.0) == (STALL, 20.0, 12.0, 0.0, 0.0)


def test_propagate_coasts_to_rest_under_rolling_resistance():
    st_, x, _, _, v = prop(FLAT, 20.0, 12.0, 0.0, 2.0, 0.0, 0.0, 60.0)
    assert st_ in (OK, STALL) and v == 0.0
    s_coast = M / (2 * B) * math.log(1.0 + B * 4.0 / (M * V.gravity_m_s2 * 0.1))
    assert x - 20.0 == pytest.approx(s_coast, rel=1e-6)


def _obstacle_map():
    rows, cols = 20, 40
    obstacle = np.zeros((rows, cols), bool)
    obstacle[:, 25] = True   # a wall at x in [25, 26)
    valid = np.ones((rows, cols), bool)
    valid[15:, :] = False   # no data north of y = 15
    return terrain(lambda x, y: 0.0 * x, rows, cols, 1.0, obstacle, valid)


OBST = _obstacle_map()


def test_propagate_into_an_obstacle():
    st_, x, y, _, _ = prop(OBST, 10.2, 7.3, 0.0, 2.0, 0.0, 1.0, 30.0)
    assert st_ == OBSTACLE
    i, j = OBST.cell_of_local(x, y)
    assert OBST.obstacle[i, j] and j == 25
    assert 25.0 <= x < 26.0


@pytest.mark.parametrize("mode", MODES)
def test_primitive_into_an_obstacle(mode):
    st_, x, y, *_ = arc(OBST, 20.1, 7.3, 0.0, 2.0, 0.0, 10.0, 0.25, mode)
    assert st_ == OBSTACLE
    i, j = OBST.cell_of_local(x, y)
    assert OBST.obstacle[i, j]
    # and with a substep of a cell it still lands in the one-cell wall
    st_, x, y, *_ = arc(OBST, 20.05, 7.3, 0.0, 2.0, 0.0, 10.0, 1.0, mode)
    assert st_ == OBSTACLE and OBST.is_obstacle(x, y)


def test_propagate_off_the_map():
    st_, x, y, _, _ = prop(OBST, 3.0, 7.3, math.pi, 2.0, 0.0, 1.0, 10.0)
    assert st_ == OFF_MAP
    assert not OBST.inside(x, y) and x < 0.0


@pytest.mark.parametrize("mode", MODES)
def test_primitive_off_the_map_and_onto_invalid_cells(mode):
    st_, x, y, *_ = arc(OBST, 1.0, 7.3, math.pi, 2.0, 0.0, 4.0, 0.25, mode)
    assert st_ == OFF_MAP and not OBST.inside(x, y)
    st_, x, y, *_ = arc(OBST, 10.0, 12.0, math.pi / 2, 2.0, 0.0, 6.0, 0.25, mode)
    assert st_ == INVALID_CELL and not OBST.is_valid(x, y) and OBST.inside(x, y)


def test_propagate_onto_invalid_cells():
    st_, x, y, _, _ = prop(OBST, 10.0, 12.0, math.pi / 2, 2.0, 0.0, 1.0, 10.0)
    assert st_ == INVALID_CELL and not OBST.is_valid(x, y)


def test_simulate_controls_records_the_boundaries():
    e, o, va, r = FLAT.grids()
    start = np.array([10.0, 12.0, 0.0, 0.0])
    controls = np.array([[0.0, 1.0], [math.radians(20.0), 1.0], [0.0, -1.0]])
    durations = np.array([5.0, 3.0, 0.5])
    status, failed, boundary, dense = simulate_controls(e, o, va, r, P, start, controls,
                                                        durations, 0.1)
    assert status == OK and failed == -1
    assert boundary.shape == (4, 4)
    first = prop(FLAT, 10.0, 12.0, 0.0, 0.0, 0.0, 1.0, 5.0)
    assert boundary[1] == pytest.approx(first[1:], rel=1e-9)
    assert dense[-1, 1:5] == pytest.approx(boundary[-1], rel=1e-9)
    assert np.all(np.diff(dense[:, 0]) > 0.0)
    assert dense[-1, 0] == pytest.approx(durations.sum())
    assert boundary[3, 3] < boundary[2, 3]  # braking in the last control


def test_simulate_controls_reports_the_failing_control():
    e, o, va, r = OBST.grids()
    start = np.array([10.2, 7.3, 0.0, 0.0])
    controls = np.array([[0.0, 1.0], [0.0, 1.0]])
    status, failed, boundary, _ = simulate_controls(e, o, va, r, P, start, controls,
                                                    np.array([2.0, 20.0]), 0.05)
    assert status == OBSTACLE and failed == 1
    assert OBST.is_obstacle(boundary[-1, 0], boundary[-1, 1])


def test_a_whole_number_of_steps_replays_exactly_as_ompl_stepped_it():
    # OMPL propagates a control of 15 steps as 15 calls of 0.1 s; re-simulation must take the
    # same 15 steps (1.5 - 14 * 0.1 is 0.10000000000000009, a seed of divergence on rough
    # terrain that once turned valid baseline paths into stalls on replay).
    rng = np.random.default_rng(3)
    tm = terrain(lambda x, y: 0.3 * np.sin(x / 2.0) * np.cos(y / 3.0)
                 + 0.05 * rng.standard_normal(x.shape), 60, 60, 1.0)
    e, o, va, r = tm.grids()
    x, y, yaw, v = 20.0, 20.0, 0.4, 1.0
    for _ in range(15):
        _, x, y, yaw, v = propagate(e, o, va, r, P, x, y, yaw, v, 0.1, 0.7, 0.1)
    start = np.array([20.0, 20.0, 0.4, 1.0])
    status, _, boundary, _ = simulate_controls(e, o, va, r, P, start, np.array([[0.1, 0.7]]),
                                               np.array([1.5]), 0.1)
    assert status == OK
    assert tuple(boundary[-1]) == (x, y, yaw, v)


def _bisection_time(tm, p, x, y, yaw, v, steering, u, arc_m, target_v):
    """The smallest replay duration that covers ``arc_m`` (or slows to ``target_v`` when
    ``arc_m`` is 0), by plain bisection to 1e-9 s: the reference for time_to_drive."""
    e, o, va, r = tm.grids()
    kappa = curvature_per_m(p[1], p[2], steering)
    sign = 1.0 if (v > 0 or (v == 0 and u > 0)) else -1.0

    def reached(t):
        st_, x1, y1, yaw1, v1 = propagate_control(e, o, va, r, p, x, y, yaw, v, steering, u,
                                                  t, 0.1)
        assert st_ == OK
        if arc_m == 0.0:
            return v1 * sign <= target_v
        if kappa == 0.0:
            along = (x1 - x) * math.cos(yaw) + (y1 - y) * math.sin(yaw)
        else:
            along = math.remainder(yaw1 - yaw, 2 * math.pi) / kappa
        return along * sign >= abs(arc_m)

    lo, hi = 0.0, 0.05
    while not reached(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if reached(mid) else (mid, hi)
    return hi


@pytest.mark.parametrize(("steering_deg", "v0", "u", "arc_m", "target_v"), [
    (0.0, 0.0, 1.0, 2.0, 0.0), (12.0, 1.5, 1.0, 6.0, 0.0), (-30.0, 3.0, 1.0, 2.0, 0.0),
    (20.0, -1.0, -1.0, -2.0, 0.0), (0.0, 3.0, -1.0, 0.0, 0.0), (-15.0, 4.0, -1.0, 0.0, 1.5)])
def test_time_to_drive_finds_the_shortest_replay_to_1e_9_s(bumpy, steering_deg, v0, u, arc_m,
                                                           target_v):
    # The envelope vehicle on the bumpy map: the replay's progress is not a closed form.
    p = VehicleParams().as_array()
    e, o, va, r = bumpy.grids()
    delta = math.radians(steering_deg)
    st_, d = time_to_drive(e, o, va, r, p, 8.0, 9.0, 0.5, v0, delta, u, arc_m, 0.1, 0.3,
                           target_v)
    assert st_ == OK
    reference = _bisection_time(bumpy, p, 8.0, 9.0, 0.5, v0, delta, u, arc_m, target_v)
    assert d == pytest.approx(reference, abs=2e-9)
