"""Closed-form point-mass dynamics on a slope (paper eqs. 10-15) against analytic and numeric truth.

The reference is ``scipy.integrate.solve_ivp`` in time, ``m dv/dt = A − b v²``, ``dx/dt = v``,
with events for the distance, for coming to rest and for reaching the speed cap, at tight
tolerances (rtol 1e-11, atol 1e-12). The closed forms must agree to 1e-6 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ompl_terrain.vehicle.longitudinal import (
    STALL_SPEED_M_S,
    advance_distance,
    advance_time,
    net_force_n,
    speed_sq_after,
    stopping_distance_m,
    time_over_distance,
)
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams()
P = V.as_array()
M, B = V.mass_kg, V.drag_kg_per_m
G, XI, R = V.gravity_m_s2, V.rolling_resistance_m, V.wheel_radius_m
A_FLAT = 4 * V.drive_torque_nm / R - M * G * XI / R
VT_FLAT = math.sqrt(A_FLAT / B)
K_FLAT = math.sqrt(A_FLAT * B) / M
THETA_MAX = V.max_climbable_slope_rad()

RTOL = 1e-6
HYP = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- reference integrator ------------------------------------------------------------------
def _ode(m, b, a_n):
    def rhs(_t, y):
        return [y[1], (a_n - b * y[1] * y[1]) / m]
    return rhs


def _integrate(m, b, a_n, v0, t_end, s_target=None, v_cap=math.inf):
    """Integrate from (x=0, v0) until t_end, the distance s_target, rest or the cap.

    Returns (reason, t, x, v) with reason in {"time", "distance", "stop", "cap"}.
    """
    events = []
    names = []

    def stop(_t, y):
        return y[1]
    stop.terminal = True
    stop.direction = -1
    events.append(stop)
    names.append("stop")
    if s_target is not None:
        def dist(_t, y):
            return y[0] - s_target
        dist.terminal = True
        dist.direction = 1
        events.append(dist)
        names.append("distance")
    if math.isfinite(v_cap):
        def cap(_t, y):
            return y[1] - v_cap
        cap.terminal = True
        cap.direction = 1
        events.append(cap)
        names.append("cap")
    # Events are found from sign changes between steps: when braking, a step must not jump
    # over the stop (after it v < 0 and x comes back, hiding the distance event). The stop
    # comes before m v0 / |A| (deceleration >= |A| / m), so steps are kept shorter than that.
    max_step = max(0.05 * m * v0 / -a_n, 1e-9) if a_n < 0.0 else math.inf
    sol = solve_ivp(_ode(m, b, a_n), (0.0, t_end), [0.0, v0], method="DOP853",
                    rtol=1e-11, atol=1e-12, events=events, max_step=max_step)
    assert sol.status in (0, 1), sol.message
    if sol.status == 1:
        for name, te, ye in zip(names, sol.t_events, sol.y_events, strict=True):
            if len(te):
                return name, float(te[0]), float(ye[0][0]), float(ye[0][1])
    return "time", float(sol.t[-1]), float(sol.y[0, -1]), float(sol.y[1, -1])


def ref_advance_distance(m, b, a_n, v0, s, v_cap=math.inf):
    """Reference (reached, v_end, time, capped) over slope length s."""
    v0 = min(v0, v_cap)
    if v0 <= STALL_SPEED_M_S and a_n <= 0.0:
        return False, 0.0, 0.0, False
    if v0 >= v_cap and a_n > b * v_cap * v_cap:
        return True, v_cap, s / v_cap, True
    # A generous horizon, long enough for any reachable s: with A >= 0 the speed never falls
    # below the A = 0 coast v0 / (1 + b v0 t / m); from rest it passes v_t / 2 within m/(b v_t).
    if a_n < 0.0:
        t_end = 2.0 * m * v0 / -a_n
    elif v0 > 0.0:
        t_end = 2.0 * math.expm1(min(b * s / m, 700.0)) * m / (b * v0)
    else:
        vt = math.sqrt(a_n / b)
        t_end = 2.0 * (m / (b * vt) + 2.0 * s / vt)
    t_end += 100.0
    reason, t, x, v = _integrate(m, b, a_n, v0, t_end, s_target=s, v_cap=v_cap)
    if reason == "cap":
        return True, v_cap, t + (s - x) / v_cap, True
    if reason == "distance":
        return True, v, t, False
    assert reason == "stop", reason
    return False, 0.0, 0.0, False


def ref_advance_time(m, b, a_n, v0, duration, v_cap=math.inf):
    """Reference (v_end, distance, time_moving) over a duration."""
    v0 = min(v0, v_cap)
    if v0 <= 0.0 and a_n <= 0.0:
        return 0.0, 0.0, 0.0
    if v0 >= v_cap and a_n > b * v_cap * v_cap:
        return v_cap, v_cap * duration, duration
    reason, t, x, v = _integrate(m, b, a_n, v0, duration, v_cap=v_cap)
    if reason == "cap":
        return v_cap, x + v_cap * (duration - t), duration
    if reason == "stop":
        return 0.0, x, t
    return v, x, t


def _check_distance(m, b, a_n, v0, s, v_cap=math.inf):
    got = advance_distance(m, b, a_n, v0, s, v_cap)
    want = ref_advance_distance(m, b, a_n, v0, s, v_cap)
    if want[0] and want[1] < 10.0 * STALL_SPEED_M_S:
        # arriving at a crawl: within the stall threshold either answer is right
        assume(False)
    assert got[0] == want[0], (got, want)
    if want[0]:
        assert got[1] == pytest.approx(want[1], rel=RTOL, abs=1e-9), (got, want)
        assert got[2] == pytest.approx(want[2], rel=RTOL), (got, want)
        assert got[3] == want[3], (got, want)
    return got, want


def _check_time(m, b, a_n, v0, duration, v_cap=math.inf):
    got = advance_time(m, b, a_n, v0, duration, v_cap)
    want = ref_advance_time(m, b, a_n, v0, duration, v_cap)
    assert got[0] == pytest.approx(want[0], rel=RTOL, abs=1e-9), (got, want)
    assert got[1] == pytest.approx(want[1], rel=RTOL, abs=1e-12), (got, want)
    assert got[2] == pytest.approx(want[2], rel=RTOL, abs=1e-12), (got, want)
    return got, want


# --- flat ground, full torque from rest --------------------------------------------------------
def test_flat_constants():
    assert VT_FLAT == pytest.approx(4.0237, abs=5e-5)
    assert net_force_n(P, 1.0, 0.0) == pytest.approx(A_FLAT, rel=1e-14)
    reached, v, t, capped = advance_distance(M, B, A_FLAT, 0.0, 100.0, math.inf)
    assert reached and not capped
    assert t == pytest.approx(26.576, abs=5e-4)


@pytest.mark.parametrize("t", [0.05, 0.5, 1.0, 2.5, 5.0, 10.0, 26.576, 60.0, 300.0])
def test_flat_from_rest_in_time(t):
    v, x, t_moving = advance_time(M, B, A_FLAT, 0.0, t, math.inf)
    assert t_moving == t
    assert v == pytest.approx(VT_FLAT * math.tanh(K_FLAT * t), rel=1e-12)
    assert x == pytest.approx(M / B * math.log(math.cosh(K_FLAT * t)), rel=1e-11)


@pytest.mark.parametrize("s", [0.01, 0.5, 2.0, 10.0, 50.0, 100.0, 250.0, 1000.0, 5000.0])
def test_flat_from_rest_over_distance(s):
    # x(t) = (m/b) ln cosh(k t)  =>  t(x) = acosh(exp(b x / m)) / k
    t_exact = math.acosh(math.exp(B * s / M)) / K_FLAT if B * s / M < 700 else \
        (B * s / M + math.log(2.0)) / K_FLAT
    reached, v, t, capped = advance_distance(M, B, A_FLAT, 0.0, s, math.inf)
    assert reached and not capped
    assert t == pytest.approx(t_exact, rel=1e-10)
    assert v == pytest.approx(VT_FLAT * math.tanh(K_FLAT * t_exact), rel=1e-10)


def test_flat_time_and_distance_are_inverse():
    for t in (0.3, 3.0, 30.0):
        v, x, _ = advance_time(M, B, A_FLAT, 0.0, t, math.inf)
        reached, v2, t2, _ = advance_distance(M, B, A_FLAT, 0.0, x, math.inf)
        assert reached
        assert t2 == pytest.approx(t, rel=1e-10)
        assert v2 == pytest.approx(v, rel=1e-10)


# --- climbing ------------------------------------------------------------------------------
def test_max_slope_net_force_vanishes():
    assert math.degrees(THETA_MAX) == pytest.approx(9.58, abs=5e-3)
    assert abs(net_force_n(P, 1.0, THETA_MAX)) < 1e-9
    assert net_force_n(P, 1.0, math.radians(9.0)) > 0.0
    assert net_force_n(P, 1.0, math.radians(10.5)) < 0.0


def test_climb_9_degrees_from_rest():
    a_n = net_force_n(P, 1.0, math.radians(9.0))
    reached, v, t, _ = advance_distance(M, B, a_n, 0.0, 2.0 / math.cos(math.radians(9.0)), 5.0)
    assert reached and v > 0.0 and t > 0.0
    _check_distance(M, B, a_n, 0.0, 2.0 / math.cos(math.radians(9.0)), 5.0)


def test_climb_10_5_degrees():
    a_n = net_force_n(P, 1.0, math.radians(10.5))
    assert a_n < 0.0
    # from rest: stall
    assert not advance_distance(M, B, a_n, 0.0, 2.0, 5.0)[0]
    assert advance_time(M, B, a_n, 0.0, 5.0, 5.0) == (0.0, 0.0, 0.0)
    # at 4 m/s: coasts s_stop = (m / 2b) ln(1 + v0^2 b / |A|) up the slope
    s_stop = M / (2 * B) * math.log(1.0 + 16.0 * B / -a_n)
    assert s_stop == pytest.approx(12.2, abs=0.05)
    assert stopping_distance_m(M, B, a_n, 4.0) == pytest.approx(s_stop, rel=1e-12)
    assert advance_distance(M, B, a_n, 4.0, 2.0, 5.0)[0]
    assert advance_distance(M, B, a_n, 4.0, 0.999 * s_stop, 5.0)[0]
    assert not advance_distance(M, B, a_n, 4.0, 1.001 * s_stop, 5.0)[0]
    assert not advance_distance(M, B, a_n, 4.0, 20.0, 5.0)[0]
    _check_distance(M, B, a_n, 4.0, 2.0)
    _check_distance(M, B, a_n, 4.0, 20.0)
    # in time it comes to rest after exactly s_stop
    v, x, t_moving = advance_time(M, B, a_n, 4.0, 60.0, 5.0)
    assert v == 0.0
    assert x == pytest.approx(s_stop, rel=1e-12)
    c = math.sqrt(-a_n / B)
    assert t_moving == pytest.approx(M / (B * c) * math.atan(4.0 / c), rel=1e-12)
    _check_time(M, B, a_n, 4.0, 60.0)


def test_stopping_distance_cases():
    assert stopping_distance_m(M, B, 10.0, 1.0) == math.inf
    assert stopping_distance_m(M, B, 0.0, 1.0) == math.inf
    assert stopping_distance_m(M, B, 0.0, 0.0) == 0.0
    assert stopping_distance_m(M, B, -100.0, 0.0) == 0.0


def test_speed_sq_after_negative_means_stopped():
    a_n = -500.0
    s_stop = stopping_distance_m(M, B, a_n, 3.0)
    assert speed_sq_after(M, B, a_n, 3.0, 0.9 * s_stop) > 0.0
    assert speed_sq_after(M, B, a_n, 3.0, 1.1 * s_stop) < 0.0
    assert speed_sq_after(M, B, a_n, 3.0, s_stop) == pytest.approx(0.0, abs=1e-12)


def test_net_force_drive_and_brake():
    theta = math.radians(5.0)
    rolling = M * G * math.cos(theta) * XI / R
    gravity = M * G * math.sin(theta)
    assert net_force_n(P, 1.0, theta) == pytest.approx(1300.0 - rolling - gravity)
    assert net_force_n(P, 0.5, theta) == pytest.approx(650.0 - rolling - gravity)
    assert net_force_n(P, 0.0, theta) == pytest.approx(-rolling - gravity)
    # Braking (vehicle/brake_law.py): the vehicle decelerates at braking_decel_m_s2 |u|,
    # the brakes taking what rolling resistance and drag (b v² at the speed given) leave;
    # uphill gravity on top, downhill the brakes hold it; never a negative brake force.
    drag = B * 2.0 ** 2
    assert net_force_n(P, -1.0, theta) == pytest.approx(-M * V.braking_decel_m_s2 - gravity)
    assert net_force_n(P, -1.0, theta, 2.0) - drag == pytest.approx(
        -M * V.braking_decel_m_s2 - gravity)
    assert net_force_n(P, -0.5, -theta, 2.0) - drag == pytest.approx(
        -0.5 * M * V.braking_decel_m_s2)
    # A light brake command below what the resistances give: they alone act (coasting).
    assert net_force_n(P, -0.1, 0.0, 2.0) == pytest.approx(net_force_n(P, 0.0, 0.0))


def test_time_over_distance_zero_length_and_terminal_speed():
    assert time_over_distance(M, B, A_FLAT, 2.0, 2.0, 0.0) == 0.0
    # at exactly the terminal speed the speed holds: t = s / v_t
    assert time_over_distance(M, B, A_FLAT, VT_FLAT, VT_FLAT, 30.0) == \
        pytest.approx(30.0 / VT_FLAT, rel=1e-12)
    got = advance_distance(M, B, A_FLAT, VT_FLAT, 30.0, math.inf)
    assert got[0] and got[1] == pytest.approx(VT_FLAT, rel=1e-12)
    assert got[2] == pytest.approx(30.0 / VT_FLAT, rel=1e-12)
    v, x, _ = advance_time(M, B, A_FLAT, VT_FLAT, 7.0, math.inf)
    assert v == pytest.approx(VT_FLAT, rel=1e-12)
    assert x == pytest.approx(7.0 * VT_FLAT, rel=1e-12)


# --- closed form vs solve_ivp ---------------------------------------------------------------
lengths = st.floats(0.01, 300.0)
durations = st.floats(0.01, 80.0)


@HYP
@given(theta=st.floats(math.radians(-20.0), THETA_MAX - 1e-3), frac=st.floats(0.0, 0.999),
       s=lengths, t=durations)
def test_ivp_accelerating_below_terminal(theta, frac, s, t):
    a_n = net_force_n(P, 1.0, theta)
    assert a_n > 0.0
    v0 = frac * math.sqrt(a_n / B)
    _check_distance(M, B, a_n, v0, s)
    _check_time(M, B, a_n, v0, t)


@HYP
@given(theta=st.floats(math.radians(-20.0), THETA_MAX - 1e-3), excess=st.floats(1e-3, 3.0),
       s=lengths, t=durations)
def test_ivp_decelerating_from_above_terminal(theta, excess, s, t):
    a_n = net_force_n(P, 1.0, theta)
    v0 = (1.0 + excess) * math.sqrt(a_n / B)
    got, _ = _check_distance(M, B, a_n, v0, s)
    assert got[0] and got[1] < v0
    got, _ = _check_time(M, B, a_n, v0, t)
    assert math.sqrt(a_n / B) <= got[0] < v0


@HYP
@given(theta=st.floats(math.radians(-15.0), math.radians(30.0)), u=st.floats(-1.0, 1.0),
       v0=st.floats(0.05, 7.0), frac=st.floats(0.01, 0.99), t=durations)
def test_ivp_coasting_reaches(theta, u, v0, frac, t):
    a_n = net_force_n(P, u, theta)
    assume(a_n < -1e-3)
    s_stop = stopping_distance_m(M, B, a_n, v0)
    got, want = _check_distance(M, B, a_n, v0, frac * s_stop)
    assert got[0]
    _check_time(M, B, a_n, v0, t)


@HYP
@given(theta=st.floats(math.radians(-15.0), math.radians(30.0)), u=st.floats(-1.0, 1.0),
       v0=st.floats(0.0, 7.0), over=st.floats(1.001, 10.0), t_over=st.floats(1.001, 5.0))
def test_ivp_coasting_to_a_stop(theta, u, v0, over, t_over):
    a_n = net_force_n(P, u, theta)
    assume(a_n < -1e-3)
    s_stop = stopping_distance_m(M, B, a_n, v0)
    # stop detection: a length beyond the stopping distance is not reached
    assert not advance_distance(M, B, a_n, v0, over * s_stop + 1e-9, math.inf)[0]
    assert not ref_advance_distance(M, B, a_n, v0, over * s_stop + 1e-9)[0]
    # in time: it rests after t_stop, having covered s_stop
    c = math.sqrt(-a_n / B)
    t_stop = M / (B * c) * math.atan(v0 / c)
    v, x, t_moving = advance_time(M, B, a_n, v0, t_over * t_stop + 1e-9, math.inf)
    assert v == 0.0
    assert x == pytest.approx(s_stop, rel=1e-12, abs=1e-15)
    assert t_moving == pytest.approx(t_stop, rel=1e-12, abs=1e-15)
    if v0 > 0.0:
        _check_time(M, B, a_n, v0, t_over * t_stop)


@settings(max_examples=60, deadline=None)
@given(log_a=st.floats(-9.0, 1.0), sign=st.sampled_from([-1.0, 0.0, 1.0]),
       v0=st.floats(0.05, 6.0), s=st.floats(0.01, 100.0), t=durations)
def test_ivp_net_force_near_zero(log_a, sign, v0, s, t):
    a_n = sign * 10.0 ** log_a
    if a_n < 0.0:
        s = min(s, 0.99 * stopping_distance_m(M, B, a_n, v0))
    _check_distance(M, B, a_n, v0, s)
    _check_time(M, B, a_n, v0, t)


@HYP
@given(d_theta=st.floats(-1e-6, 1e-6), v0=st.floats(0.0, 6.0), s=st.floats(0.01, 100.0),
       t=durations)
def test_ivp_at_the_climbable_limit(d_theta, v0, s, t):
    # A from the real force balance within a micro-radian of the steepest climbable slope
    a_n = net_force_n(P, 1.0, THETA_MAX + d_theta)
    assert abs(a_n) < 1e-2
    if v0 <= STALL_SPEED_M_S and a_n <= 0.0:
        assert not advance_distance(M, B, a_n, v0, s, math.inf)[0]
        return
    _check_time(M, B, a_n, v0, t)
    if a_n < 0.0:
        s_stop = stopping_distance_m(M, B, a_n, v0)
        assume(s < 0.99 * s_stop)
    assume(v0 > 1e-3 or a_n > 1e-6)  # from rest at A ~ 0 the 100 m take ~forever
    _check_distance(M, B, a_n, v0, s)


@HYP
@given(theta=st.floats(math.radians(-25.0), math.radians(5.0)),
       cap_frac=st.floats(0.1, 0.99), v0_frac=st.floats(0.0, 1.5), s=lengths, t=durations)
def test_ivp_speed_cap(theta, cap_frac, v0_frac, s, t):
    a_n = net_force_n(P, 1.0, theta)
    v_cap = cap_frac * math.sqrt(a_n / B)   # a cap below the terminal speed binds
    v0 = v0_frac * v_cap
    got, want = _check_distance(M, B, a_n, v0, s, v_cap)
    assert got[1] <= v_cap
    got_t, _ = _check_time(M, B, a_n, v0, t, v_cap)
    assert got_t[0] <= v_cap
    if v0 >= v_cap:
        assert got[3] and got[1] == v_cap


@settings(max_examples=80, deadline=None)
@given(m=st.floats(100.0, 3000.0), b=st.floats(5.0, 200.0),
       theta=st.floats(math.radians(-30.0), math.radians(30.0)), u=st.floats(-1.0, 1.0),
       v0=st.floats(0.0, 8.0), s=lengths, t=durations,
       v_cap=st.one_of(st.just(math.inf), st.floats(0.5, 8.0)))
def test_ivp_random_vehicle(m, b, theta, u, v0, s, t, v_cap):
    # Torque scaled with the mass (the paper vehicle's torque per kilogram): a heavier
    # vehicle on 65 N·m could not leave rest on flat ground, which VehicleParams refuses.
    p = V.replace(mass_kg=m, drag_kg_per_m=b, drive_torque_nm=65.0 * m / 500.0).as_array()
    a_n = net_force_n(p, u, theta)
    _check_time(m, b, a_n, v0, t, v_cap)
    if a_n < 0.0 and v0 > 0.0:
        s_stop = stopping_distance_m(m, b, a_n, min(v0, v_cap))
        assume(abs(s - s_stop) > 1e-3 * s_stop)
        if s > s_stop:
            assert not advance_distance(m, b, a_n, v0, s, v_cap)[0]
            return
        v_end_sq = speed_sq_after(m, b, a_n, min(v0, v_cap), s)
        assume(v_end_sq > 1e-8)
    _check_distance(m, b, a_n, v0, s, v_cap)


@pytest.mark.parametrize("s", [99.0, 100.0, 101.0, 199.9, 200.1, 450.0, 2000.0])
@pytest.mark.parametrize("v0", [0.0, 2.0, 6.0])
def test_long_pieces_are_chained(s, v0):
    # beyond 20 m/(2b) of slope length the time is chained; no seam at the piece length
    _check_distance(M, B, A_FLAT, v0, s)
    a_down = net_force_n(P, 1.0, math.radians(-6.0))
    _check_distance(M, B, a_down, v0, s)


def test_advance_time_zero_duration_and_rest():
    assert advance_time(M, B, A_FLAT, 1.5, 0.0, 5.0) == (1.5, 0.0, 0.0)
    assert advance_time(M, B, -10.0, 0.0, 3.0, 5.0) == (0.0, 0.0, 0.0)
    assert advance_time(M, B, 0.0, 0.0, 3.0, 5.0) == (0.0, 0.0, 0.0)


def test_speed_cap_entered_above_cap_brakes_to_it():
    # entering faster than the cap: the speed is clamped to the cap at once
    a_down = net_force_n(P, 1.0, math.radians(-15.0))
    assert math.sqrt(a_down / B) > V.max_speed_m_s
    got = advance_distance(M, B, a_down, 7.0, 10.0, V.max_speed_m_s)
    assert got == (True, V.max_speed_m_s, pytest.approx(10.0 / V.max_speed_m_s), True)
    v, x, t = advance_time(M, B, a_down, 7.0, 4.0, V.max_speed_m_s)
    assert (v, x, t) == (V.max_speed_m_s, pytest.approx(20.0), 4.0)
    # the cap only binds when the terminal speed exceeds it
    got = advance_distance(M, B, A_FLAT, 0.0, 500.0, V.max_speed_m_s)
    assert not got[3]


def test_values_are_finite_for_extreme_inputs():
    for a_n in (-5000.0, -1e-12, 0.0, 1e-12, 5000.0):
        for v0 in (0.0, 1e-9, 1.0, 20.0):
            for s in (1e-9, 1.0, 1e4):
                reached, v, t, _ = advance_distance(M, B, a_n, v0, s, 8.0)
                assert np.isfinite([v, t]).all()
                if reached:
                    assert 0.0 < v <= 8.0 and t > 0.0
            for dur in (1e-9, 1.0, 1e4):
                v, x, tm = advance_time(M, B, a_n, v0, dur, 8.0)
                assert np.isfinite([v, x, tm]).all()
                assert 0.0 <= v <= 8.0 and x >= 0.0 and 0.0 <= tm <= dur
