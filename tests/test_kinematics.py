"""Bicycle kinematics at the centre of gravity (paper eqs. 2-7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m, wrap_angle
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams()
L, LR = V.wheelbase_m, V.rear_to_cg_m
DMAX = V.max_steering_rad

poses = st.tuples(
    st.floats(-100.0, 100.0), st.floats(-100.0, 100.0), st.floats(-math.pi, math.pi))
steerings = st.floats(-DMAX, DMAX)
arcs = st.floats(-20.0, 20.0)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


@pytest.mark.parametrize("delta_deg", [0.5, 5.0, 20.0, 40.0, 75.0])
def test_curvature_is_inverse_r_n(delta_deg):
    delta = math.radians(delta_deg)
    r_b = L / math.tan(delta)
    r_n = math.sqrt(LR * LR + r_b * r_b)
    assert curvature_per_m(L, LR, delta) == pytest.approx(1.0 / r_n, rel=1e-14)
    assert curvature_per_m(L, LR, -delta) == pytest.approx(-1.0 / r_n, rel=1e-14)
    assert curvature_per_m(L, LR, delta) == pytest.approx(1.0 / V.turning_radius_m(delta),
                                                          rel=1e-14)
    assert curvature_per_m(L, LR, 0.0) == 0.0


def test_default_min_turning_radius_value():
    # l = 1.5, l_r = 0.75, delta = 40 deg: r_B = 1.5 / tan 40 = 1.7876, r_N = 1.9386
    assert V.min_turning_radius_m == pytest.approx(1.93857, abs=1e-4)


@pytest.mark.parametrize("delta_deg", [-40.0, -12.0, 3.0, 25.0, 40.0])
@pytest.mark.parametrize("n_steps", [1, 7, 1000])
def test_full_circle_closes(delta_deg, n_steps):
    kappa = curvature_per_m(L, LR, math.radians(delta_deg))
    r_n = 1.0 / abs(kappa)
    x0, y0, yaw0 = 12.3, -4.5, 0.7
    # centre of the circle: left of the heading for a left turn, right for a right turn
    side = math.copysign(1.0, kappa)
    cx = x0 - side * r_n * math.sin(yaw0)
    cy = y0 + side * r_n * math.cos(yaw0)
    step = 2.0 * math.pi * r_n / n_steps
    x, y, yaw = x0, y0, yaw0
    for _ in range(n_steps):
        x, y, yaw = advance_arc(x, y, yaw, step, kappa)
        assert math.hypot(x - cx, y - cy) == pytest.approx(r_n, rel=1e-12)
    assert x == pytest.approx(x0, abs=1e-9)
    assert y == pytest.approx(y0, abs=1e-9)
    assert _angle_diff(yaw, yaw0) < 1e-9
    assert yaw - yaw0 == pytest.approx(side * 2.0 * math.pi, abs=1e-9)


def test_straight_line():
    x, y, yaw = advance_arc(1.0, 2.0, math.radians(30.0), 10.0, 0.0)
    assert (x, y) == pytest.approx((1.0 + 10.0 * math.cos(math.radians(30.0)),
                                    2.0 + 10.0 * math.sin(math.radians(30.0))))
    assert yaw == math.radians(30.0)
    xr, yr, _ = advance_arc(x, y, yaw, -10.0, 0.0)
    assert (xr, yr) == pytest.approx((1.0, 2.0))


@pytest.mark.parametrize("delta", [1e-17, 1e-13, 1e-9, 1e-6, -1e-11])
@pytest.mark.parametrize("sigma", [5.0, -2.0])
def test_nearly_straight_arcs_are_accurate(delta, sigma):
    # No cancellation as kappa -> 0: compare with the series x = s cos(psi + k s / 2) ...
    kappa = curvature_per_m(L, LR, delta)
    x0, y0, yaw0 = 40.0, -7.0, 1.0
    x, y, yaw = advance_arc(x0, y0, yaw0, sigma, kappa)
    mid = yaw0 + 0.5 * kappa * sigma
    chord = sigma * (1.0 - (kappa * sigma) ** 2 / 24.0)
    assert x == pytest.approx(x0 + chord * math.cos(mid), abs=1e-12)
    assert y == pytest.approx(y0 + chord * math.sin(mid), abs=1e-12)
    assert yaw == pytest.approx(yaw0 + kappa * sigma, abs=1e-15)


@settings(max_examples=300, deadline=None)
@given(pose=poses, delta=steerings, sigma=arcs)
def test_reverse_retraces_forward(pose, delta, sigma):
    kappa = curvature_per_m(L, LR, delta)
    x1, y1, yaw1 = advance_arc(*pose, sigma, kappa)
    x2, y2, yaw2 = advance_arc(x1, y1, yaw1, -sigma, kappa)
    assert x2 == pytest.approx(pose[0], abs=1e-9)
    assert y2 == pytest.approx(pose[1], abs=1e-9)
    assert yaw2 == pytest.approx(pose[2], abs=1e-12)
    # the arc length really is |sigma|: the chord of a circle of radius r_N through angle phi
    if kappa != 0.0:
        phi = abs(kappa * sigma)
        chord = abs(2.0 / kappa * math.sin(0.5 * phi))
    else:
        chord = abs(sigma)
    assert math.hypot(x1 - pose[0], y1 - pose[1]) == pytest.approx(chord, rel=1e-9, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(pose=poses, delta=steerings, s1=arcs, s2=arcs)
def test_arcs_compose(pose, delta, s1, s2):
    kappa = curvature_per_m(L, LR, delta)
    xa, ya, yawa = advance_arc(*advance_arc(*pose, s1, kappa), s2, kappa)
    xb, yb, yawb = advance_arc(*pose, s1 + s2, kappa)
    assert xa == pytest.approx(xb, abs=1e-8)
    assert ya == pytest.approx(yb, abs=1e-8)
    assert yawa == pytest.approx(yawb, abs=1e-12)


def _paper_eq6(x0, y0, psi0, p, delta):
    """Paper eqs. (2)-(7) for a turn with delta > 0 (left), or straight for delta = 0."""
    rot = np.array([[math.cos(psi0), -math.sin(psi0)], [math.sin(psi0), math.cos(psi0)]])
    if delta == 0.0:
        d = rot @ np.array([p, 0.0])
        return x0 + d[0], y0 + d[1], psi0
    r_b = L / math.tan(delta)
    r_n = math.sqrt(LR ** 2 + r_b ** 2)
    phi = p / r_n
    d = rot @ np.array([r_n * math.sin(phi), r_n * (1.0 - math.cos(phi))])
    return x0 + d[0], y0 + d[1], psi0 + phi


@settings(max_examples=200, deadline=None)
@given(pose=poses, delta=st.floats(1e-3, DMAX), p=st.floats(0.01, 30.0))
def test_paper_eq6_left_turn(pose, delta, p):
    kappa = curvature_per_m(L, LR, delta)
    got = advance_arc(*pose, p, kappa)
    want = _paper_eq6(*pose, p, delta)
    assert got[0] == pytest.approx(want[0], abs=1e-9)
    assert got[1] == pytest.approx(want[1], abs=1e-9)
    assert got[2] == pytest.approx(want[2], abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(pose=poses, delta=st.floats(1e-3, DMAX), p=st.floats(0.01, 30.0))
def test_right_turn_mirrors_left_turn(pose, delta, p):
    # In the vehicle frame a right turn is the left turn reflected across the heading axis.
    x0, y0, psi0 = pose
    left = advance_arc(0.0, 0.0, 0.0, p, curvature_per_m(L, LR, delta))
    right = advance_arc(0.0, 0.0, 0.0, p, curvature_per_m(L, LR, -delta))
    assert right[0] == pytest.approx(left[0], abs=1e-12)
    assert right[1] == pytest.approx(-left[1], abs=1e-12)
    assert right[2] == pytest.approx(-left[2], abs=1e-12)
    # and from any pose it is the rotated vehicle-frame displacement
    xg, yg, yawg = advance_arc(x0, y0, psi0, p, curvature_per_m(L, LR, -delta))
    c, s = math.cos(psi0), math.sin(psi0)
    assert xg == pytest.approx(x0 + c * right[0] - s * right[1], abs=1e-9)
    assert yg == pytest.approx(y0 + s * right[0] + c * right[1], abs=1e-9)
    assert yawg == pytest.approx(psi0 + right[2], abs=1e-12)


def test_paper_eq6_straight():
    got = advance_arc(3.0, 4.0, 1.1, 2.0, curvature_per_m(L, LR, 0.0))
    assert got == pytest.approx(_paper_eq6(3.0, 4.0, 1.1, 2.0, 0.0))


@pytest.mark.parametrize(
    ("angle", "expected"),
    [(0.0, 0.0), (math.pi, -math.pi), (-math.pi, -math.pi), (3 * math.pi, -math.pi),
     (2 * math.pi, 0.0), (7.0, 7.0 - 2 * math.pi), (-7.0, -7.0 + 2 * math.pi), (1.0, 1.0)],
)
def test_wrap_angle(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("angle", [3.1415926535897927, -3.1415926535897936, math.pi,
                                   math.nextafter(math.pi, 0.0), -math.pi, 3 * math.pi,
                                   math.nextafter(-3 * math.pi, 0.0), 1e6 * math.pi])
def test_wrap_angle_stays_in_range_at_the_seam(angle):
    # one ulp below pi used to come back as -pi - 4e-16, outside [-pi, pi)
    w = wrap_angle(angle)
    assert -math.pi <= w < math.pi
    assert _angle_diff(w, angle) < 1e-9


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3))
def test_wrap_angle_range(angle):
    w = wrap_angle(angle)
    assert -math.pi <= w < math.pi
    assert _angle_diff(w, angle) < 1e-9
