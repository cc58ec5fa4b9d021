"""The trajectory (issue 15): smoothing, the speed profile and the closed-loop check, against
analytic speeds, independent geometry and the bundled scenarios."""

from __future__ import annotations

import dataclasses
import json
import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from footprint_check import blocked_cells_at, pieces_body_clear
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import ompl_terrain as ot
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.outputs.files import TRAJECTORY_CSV_COLUMNS, write_trajectory_csv
from ompl_terrain.outputs.ros import path_message
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory import TrajectoryPiece, build_trajectory
from ompl_terrain.trajectory.build import SAMPLE_SPACING_M, SLOWER_SHARE, SMOOTHING_LENGTHS_M
from ompl_terrain.trajectory.geometry import (
    Piece,
    curvatures,
    headings,
    max_curvature_per_m,
    split_pieces,
    steering_for_curvature,
)
from ompl_terrain.trajectory.smoother import envelope_faults, smooth_piece
from ompl_terrain.trajectory.speed_profile import (
    LIMITS,
    PLANNED_GRIP_SHARE,
    PLANNED_LATERAL_SHARE,
    lateral_allowance_m_s2,
    piece_profile,
    speed_profile,
)
from ompl_terrain.trajectory.tracking import track
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.status import LATERAL, OBSTACLE, OK, STALL
from ompl_terrain.vehicle.surface import kernel_params

V = VehicleParams()


def plane(slope_deg: float, width: int = 200, height: int = 60) -> TerrainMap:
    """An inclined plane rising along +x, 1 m cells, no obstacles."""
    x = (np.arange(width) + 0.5)[None, :].repeat(height, axis=0)
    return TerrainMap(x * math.tan(math.radians(slope_deg)), np.zeros((height, width), bool),
                      np.ones((height, width), bool), 1.0, name=f"plane {slope_deg} deg")


@pytest.mark.parametrize("slope_deg", [0.0, 5.0, -3.0])
def test_a_straight_climb_gets_the_longitudinal_models_closed_form(slope_deg):
    terrain = plane(slope_deg)
    xy = np.column_stack([np.linspace(10.0, 150.0, 561), np.full(561, 30.5)])
    kappa = np.zeros(len(xy))
    prof = speed_profile(xy, kappa, headings(xy, 1), 1, terrain, V, 0.0, None)
    assert prof.feasible, prof.reason
    # dv²/ds = 2 (A - b v²) / m along the ground: v² = (A / b) (1 - exp(-2 b s / m)),
    # A = M_m n / r - m g (sin θ + (ξ / r) cos θ), capped at v_max.
    theta = math.radians(slope_deg)
    m, g, b = V.mass_kg, V.gravity_m_s2, V.drag_kg_per_m
    a_n = 4 * V.drive_torque_nm / V.wheel_radius_m - m * g * (
        math.sin(theta) + V.rolling_resistance_m / V.wheel_radius_m * math.cos(theta))
    s = (xy[:, 0] - xy[0, 0]) / math.cos(theta)
    expected = np.minimum(np.sqrt(a_n / b * (1.0 - np.exp(-2.0 * b * s / m))), V.max_speed_m_s)
    np.testing.assert_allclose(prof.speed_m_s, expected, rtol=1e-6, atol=1e-6)
    limited = np.asarray(prof.limited_by)
    assert (limited[expected < V.max_speed_m_s - 1e-3][1:] == 2).all()  # bound by the drive


@pytest.mark.parametrize(("v_start_m_s", "feasible"), [(2.0, True), (5.0, False)])
def test_a_start_too_fast_to_brake_for_what_follows_is_infeasible(v_start_m_s, feasible):
    """A straight 0.5 m into a 2 m circle on a flat plane, started at speed: the circle's
    planned cap is sqrt(share · a_lat,max · R) (3.07 m/s). The fastest start from which the
    brakes get there: the vehicle's braking deceleration b (brakes, rolling resistance and
    drag together on level ground, vehicle/brake_law.py), v0² = v_cap² + 2 b L, recomputed
    here with L the straight's length (the curvature estimate's half-metre ramp into the
    circle leaves it below 5 m/s still): from 5 m/s the profile is infeasible, from 2 m/s
    nothing needs braking."""
    terrain = plane(0.0, 120, 60)
    xy = _arcs([(0.5, 0.0), (math.pi, 0.5)])
    prof = speed_profile(xy, curvatures(xy), headings(xy, 1), 1, terrain, V, v_start_m_s,
                         None)
    v_cap = math.sqrt(PLANNED_LATERAL_SHARE * V.max_lateral_accel_m_s2() * 2.0)
    for length_m in (0.5, 1.0):  # the straight, and with the ramp
        v0_max = math.sqrt(v_cap ** 2 + 2.0 * V.braking_decel_m_s2 * length_m)
        assert (v_start_m_s > v0_max) == (not feasible)
    assert prof.feasible == feasible, prof.reason
    if feasible:
        assert prof.speed_m_s[0] == v_start_m_s
    else:
        assert prof.reason.startswith("cannot brake from the start speed"), prof.reason


@pytest.mark.parametrize("length_m", [1.0, 1.5, 2.2, 2.6, 4.0])
def test_a_descent_steeper_than_the_brakes_hold_is_profiled_on_the_brakes(length_m):
    """Backwards down a 30° plane from rest, where gravity beats the grip (μ = 0.35; the
    brakes hold any share of gravity within it, vehicle/brake_law.py): under full brakes the
    vehicle still gathers a = g sin θ − μ g cos θ − g (ξ/r) cos θ less drag k v² (k = drag /
    mass), dv²/ds = 2a − 2k v². Backwards from the reverse cap v_c at the end, v²(s) = a/k +
    (v_c² − a/k) e^{2k(L − s)}; a piece of ground length L beyond L* = ln((a/k) / (a/k −
    v_c²)) / 2k (2.3 m) passes the cap even from rest: a runaway. Full torque reaches the
    cap within a step there, where the brakes cannot hold it; the profile once failed every
    such piece from its first step, and without drag put L* at v_c² / 2a."""
    V = VehicleParams(friction_coeff=0.35)  # noqa: N806
    theta = math.radians(30.0)
    terrain = plane(-30.0, 120, 60)
    run_m = length_m * math.cos(theta)
    xy = np.column_stack([np.linspace(60.0, 60.0 + run_m, int(round(run_m / 0.25)) + 1),
                          np.full(int(round(run_m / 0.25)) + 1, 30.5)])
    prof = speed_profile(xy, np.zeros(len(xy)), headings(xy, -1), -1, terrain, V, 0.0, None)
    g = V.gravity_m_s2
    a = g * math.sin(theta) - V.friction_coeff * g * math.cos(theta) \
        - g * V.rolling_resistance_m / V.wheel_radius_m * math.cos(theta)
    k = V.drag_kg_per_m / V.mass_kg
    v_cap = V.max_reverse_speed_m_s
    assert a / k > v_cap ** 2  # (the terminal speed under brakes lies above the cap)
    critical_m = math.log((a / k) / (a / k - v_cap ** 2)) / (2.0 * k)
    ground_m = (xy[-1, 0] - xy[0, 0]) / math.cos(theta)
    if ground_m > critical_m:
        assert not prof.feasible
        assert prof.reason.startswith("runaway: under full brakes"), prof.reason
        assert prof.failed_at == 0
        return
    assert prof.feasible, prof.reason
    s = (xy[:, 0] - xy[0, 0]) / math.cos(theta)
    expected = np.sqrt(a / k + (v_cap ** 2 - a / k) * np.exp(2.0 * k * (ground_m - s)))
    np.testing.assert_allclose(prof.speed_m_s[1:], expected[1:], rtol=1e-6)
    limited = np.asarray(prof.limited_by)
    assert (limited[1:-1] == LIMITS.index("braking")).all()
    assert limited[-1] == LIMITS.index("speed cap")


@pytest.mark.parametrize(("rolling_resistance_m", "drive_torque_nm"), [(None, None), (0.07, 150.0)])
def test_a_circle_gets_the_planned_lateral_speed_or_the_grips(rolling_resistance_m,
                                                              drive_torque_nm):
    """Laps of a 3 m circle on a plane. The arc's cap: the share of the lateral limit the
    profile plans with, v² / R = share · a_lat,max (R the centre of gravity's radius, the
    path's). The default vehicle settles at that cap; one on soft ground (rolling resistance
    lever arm 0.07 m, so the drive that holds the speed takes most of the tyres' grip)
    settles lower, where the friction circle binds: (v² / R)² + (g ξ / r + b v² / m)² =
    (μ g)², solved here."""
    overrides = {k: v for k, v in (("rolling_resistance_m", rolling_resistance_m),
                                   ("drive_torque_nm", drive_torque_nm)) if v is not None}
    vehicle = VehicleParams(**overrides)
    terrain = plane(0.0, width=120, height=120)
    radius = 3.0
    phi = np.linspace(0.0, 4.0 * math.pi, int(4.0 * math.pi * radius / 0.25) + 1)
    xy = np.column_stack([60.0 + radius * np.cos(phi), 60.0 + radius * np.sin(phi)])
    kappa = curvatures(xy)
    np.testing.assert_allclose(kappa[5:-5], 1.0 / radius, rtol=1e-3)
    prof = speed_profile(xy, kappa, headings(xy, 1), 1, terrain, vehicle, 0.0, None)
    v_lateral = math.sqrt(PLANNED_LATERAL_SHARE * vehicle.max_lateral_accel_m_s2() * radius)
    assert v_lateral < vehicle.max_speed_m_s
    np.testing.assert_allclose(prof.cap_m_s[5:-5], v_lateral, rtol=1e-3)
    g, m, b = vehicle.gravity_m_s2, vehicle.mass_kg, vehicle.drag_kg_per_m
    c_rr = vehicle.rolling_resistance_m / vehicle.wheel_radius_m

    def excess(v: float) -> float:
        return math.hypot(v * v / radius, g * c_rr + b * v * v / m) - \
            vehicle.friction_coeff * g

    v_steady = brentq(excess, 0.1, math.sqrt(vehicle.friction_coeff * g * radius))
    last_half_lap = prof.speed_m_s[-len(xy) // 4:]
    np.testing.assert_allclose(last_half_lap, min(v_steady, v_lateral), rtol=1e-3)
    if rolling_resistance_m is None:
        assert v_lateral < v_steady  # the planned share leaves the grip room
    else:
        assert v_steady < 0.95 * v_lateral  # the grip binds first


def _v_path(terrain, cusp=(60.0, 30.0)):
    """Samples of a path driven forward east to ``cusp``, then reversed north-west."""
    cx, cy = cusp
    t = np.linspace(0.0, 1.0, 201)
    fx, fy = 20.0 + (cx - 20.0) * t, cy + 4.0 * np.sin(math.pi * t) ** 2 * 0.0
    back = np.linspace(0.0, 25.0, 101)
    rx, ry = cx - back * math.cos(math.radians(30)), cy + back * math.sin(math.radians(30))
    x = np.concatenate([fx, rx[1:]])
    y = np.concatenate([fy, ry[1:]])
    yaw = np.concatenate([np.zeros(201), np.full(100, -math.radians(30))])
    v = np.concatenate([np.full(200, 3.0), [0.0], np.full(100, -1.5)])
    return x, y, yaw, v


def test_a_cusp_stays_a_cusp():
    terrain = plane(0.0, width=120, height=80)
    x, y, yaw, v = _v_path(terrain)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assert [p.direction for p in pieces] == [1, -1]
    smoothed = [smooth_piece(p, terrain, V).piece for p in pieces]
    np.testing.assert_allclose(smoothed[0].xy[-1], (60.0, 30.0), atol=1e-9)
    np.testing.assert_allclose(smoothed[1].xy[0], (60.0, 30.0), atol=1e-9)
    # The headings at the cusp are those of the two pieces' own ends (a kink of 30°).
    assert headings(smoothed[0].xy, 1)[-1] == pytest.approx(0.0, abs=1e-6)
    assert headings(smoothed[1].xy, -1)[0] == pytest.approx(-math.radians(30), abs=1e-6)
    problem = TerrainProblem(terrain, V, (20.0, 30.0, 0.0), (x[-1], y[-1]))
    # Without the cusp shortcut, which finds this open plane faster without the cusp.
    traj = build_trajectory(problem, x, y, yaw, v, check=False, shortcut=False)
    k = int(np.argmin(np.hypot(traj.x - 60.0, traj.y - 30.0)))
    assert traj.v[k] == 0.0 and (traj.v[:k] >= 0).all() and (traj.v[k + 1:] <= 0).all()


def _u_turn_around_a_block():
    """A U around an obstacle block, 2 m from it: clear, but any strong smoothing of the U
    pulls it into the block."""
    rows, cols = 40, 50
    obstacle = np.zeros((rows, cols), bool)
    obstacle[12:28, 5:30] = True  # y 12..28, x 5..30
    terrain = TerrainMap(np.zeros((rows, cols)), obstacle, np.ones((rows, cols), bool), 1.0)
    xs = np.concatenate([np.linspace(5.0, 32.0, 109), np.full(63, 32.0)[1:],
                         np.linspace(32.0, 5.0, 109)[1:]])
    ys = np.concatenate([np.full(109, 10.0), np.linspace(10.0, 30.0, 63)[1:],
                         np.full(108, 30.0)])
    return terrain, Piece(np.column_stack([xs, ys]), 1, 0.0, math.pi)


def test_smoothing_keeps_the_body_clear_of_the_block_it_goes_round():
    terrain, piece = _u_turn_around_a_block()
    out = smooth_piece(piece, terrain, V)
    assert out.smoothed, out.reason
    # Independently of the smoother's own check: the body rasterised at every point.
    assert pieces_body_clear(terrain, V, [out.piece])
    # And it did smooth: the U's corners are rounded.
    assert np.abs(curvatures(out.piece.xy)).max() < 0.5 * np.abs(curvatures(piece.xy)).max()


def test_smoothing_that_cuts_through_the_block_falls_back_to_the_search_path():
    terrain, piece = _u_turn_around_a_block()
    out = smooth_piece(piece, terrain, V, smoothing_length_m=40.0, attempts=1)
    assert not out.smoothed
    assert "obstacle" in out.reason
    np.testing.assert_array_equal(out.piece.xy, piece.xy)


@pytest.mark.parametrize("curb_m", [0.15, 1.0])
def test_the_envelope_faults_are_where_a_wheel_crosses_a_curb(curb_m):
    """A straight path east over a curb across the map (the ground 0 west of x = 30 m,
    ``curb_m`` east of it; bilinear between cell centres, so the rise spans a metre). The
    faults are exactly the points where some wheel's height (its contact recomputed here
    from the wheelbase, the centre of gravity and the track, on the map's own bilinear
    elevation) changed by more than ``max_step_m`` from the point before: none for a
    0.15 m curb (under the 0.2 m limit), the front and then the rear wheels' crossings for
    a 1 m one; none on the flat either side. (The body's pitch over the 1 m curb, 34° at
    most, stays inside the tip-over limit, so only the step check can fire.)"""
    elevation = np.zeros((40, 60))
    elevation[:, 30:] = curb_m
    terrain = TerrainMap(elevation, np.zeros((40, 60), bool), np.ones((40, 60), bool), 1.0)
    xy = np.column_stack([np.arange(40, 201) * 0.25, np.full(161, 20.0)])  # x 10 .. 50 m
    faults = envelope_faults(Piece(xy, 1, 0.0, 0.0), terrain, V)
    front, rear = V.wheelbase_m - V.rear_to_cg_m, V.rear_to_cg_m
    heights = np.column_stack([
        terrain.elevations_at(xy[:, 0] + dx, xy[:, 1] + dy)
        for dx in (front, -rear) for dy in (0.5 * V.track_width_m, -0.5 * V.track_width_m)])
    expected = np.flatnonzero(np.abs(np.diff(heights, axis=0)).max(axis=1) > V.max_step_m) + 1
    np.testing.assert_array_equal(faults, expected)
    if curb_m < V.max_step_m:
        assert len(faults) == 0
    else:
        crossing = xy[faults, 0]
        assert len(faults) > 0 and np.all((crossing > 29.0 - front) & (crossing < 31.0 + rear))
        assert crossing.min() < 30.0 - front + 1.0 and crossing.max() > 30.0 + rear - 1.0


def _arcs(segments: list[tuple[float, float]], step_m: float = 0.25) -> np.ndarray:
    """Points every ``step_m`` along arcs ``(length_m, curvature_per_m)`` from (10, 10),
    heading east."""
    x, y, yaw = 10.0, 10.0, 0.0
    pts = [(x, y)]
    for length, k in segments:
        for _ in range(int(round(length / step_m))):
            if k == 0.0:
                x, y = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw)
            else:
                yaw1 = yaw + k * step_m
                x += (math.sin(yaw1) - math.sin(yaw)) / k
                y -= (math.cos(yaw1) - math.cos(yaw)) / k
                yaw = yaw1
            pts.append((x, y))
    return np.array(pts)


@pytest.mark.parametrize(("run_up_m", "kappa_per_m"), [(8.0, 0.45), (20.0, 0.45), (30.0, 0.5)])
def test_the_tracker_brakes_ahead_for_a_sharp_turn(run_up_m, kappa_per_m):
    """A straight run-up at full torque into a quarter turn (a raw search path's kink): the
    profile drops to the arc's cap within one or two 0.25 m points, less than one 0.1 s
    control step. The tracker must brake ahead for it and keep its steering within the
    side-force limit: it reaches the goal within 0.3 m of the path, the lateral acceleration
    of its own drive (v times the yaw rate, from its states) stays within the limit, its
    speed within 2 % of the caps of the points it passes: the profile's, planned at a share
    of the lateral limit (recomputed here from sqrt(a_lat,max / κ)), and so the physical
    ones."""
    terrain = plane(0.0, 120, 60)
    xy = _arcs([(run_up_m, 0.0), (math.pi / 2 / kappa_per_m, kappa_per_m), (20.0, 0.0)])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    yaw, kappa = headings(xy, 1), curvatures(xy)
    prof = speed_profile(xy, kappa, yaw, 1, terrain, V)
    assert prof.feasible
    piece = TrajectoryPiece(xy, s, 1, kappa, yaw, prof.speed_m_s, prof.accel_m_s2,
                            prof.time_s, prof.tan_pitch, prof.cap_m_s, prof.limited_by,
                            False, "")
    problem = TerrainProblem(terrain, V, (float(xy[0, 0]), float(xy[0, 1]), 0.0),
                             (float(xy[-1, 0]), float(xy[-1, 1])))
    report = track([piece], problem)
    assert report.reached_goal, report.reason
    assert report.max_cross_track_m < 0.3
    yaw_rate = np.diff(np.unwrap(report.yaw)) / np.diff(report.t)
    v_mid = 0.5 * (report.v[1:] + report.v[:-1])
    # Within the share of the limit the tracker's steering may use (0.9), itself above the
    # profile's planned 0.8.
    assert np.max(np.abs(v_mid * yaw_rate)) <= 1.02 * 0.9 * V.max_lateral_accel_m_s2()
    nearest = [int(np.argmin(np.hypot(xy[:, 0] - x, xy[:, 1] - y)))
               for x, y in zip(report.x, report.y, strict=True)]
    lateral = np.sqrt(V.max_lateral_accel_m_s2() / np.maximum(np.abs(kappa), 1e-9))
    assert np.all(np.abs(report.v) <= 1.02 * np.minimum(lateral, V.max_speed_m_s)[nearest])
    assert np.all(np.abs(report.v) <= 1.02 * prof.cap_m_s[nearest])
    np.testing.assert_allclose(prof.cap_m_s, np.minimum(
        math.sqrt(PLANNED_LATERAL_SHARE) * lateral, V.max_speed_m_s), rtol=1e-6)


def _timed_piece(terrain, xy, kappa, direction, yaw_start=None, yaw_end=None,
                 v_end_m_s=0.0) -> TrajectoryPiece:
    """A trajectory piece along ``xy`` with the curvature ``kappa`` and its speed profile
    (from rest; at ``v_end_m_s`` at its end, None: free)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    yaw = headings(xy, direction)
    if yaw_start is not None:
        yaw[0], yaw[-1] = yaw_start, yaw_end
    prof = speed_profile(xy, kappa, yaw, direction, terrain, V, 0.0, v_end_m_s)
    assert prof.feasible, prof.reason
    return TrajectoryPiece(xy, s, direction, kappa, yaw, prof.speed_m_s, prof.accel_m_s2,
                           prof.time_s, prof.tan_pitch, prof.cap_m_s, prof.limited_by,
                           False, "")


@pytest.mark.parametrize("direction", [1, -1])
def test_the_tracker_meets_a_tightening_turn_into_a_cusp_on_its_heading(direction):
    """A straight, then a turn tightening from 0.1 to 0.5 1/m a metre at a time, ending at
    a cusp, then 10 m straight out the other way; driven forward, or (the same ground
    track) in reverse. Pure pursuit alone asks for the mean bend of its 1.5 m lookahead
    chord, less than the tightening turn's own, and stops at the cusp more than 6° short of
    its heading (10° forward); with the path's curvature fed forward the tracker stops
    within 3° of it (the analytic end heading: the sum of length times curvature, 1.5 rad,
    turned by π in reverse) and reaches the goal."""
    terrain = plane(0.0, 120, 80)
    segments = [(15.0, 0.0)] + [(1.0, k) for k in (0.1, 0.2, 0.3, 0.4, 0.5)]
    xy = _arcs(segments)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    kappa = np.zeros(len(xy))
    for start_m, (_, k) in zip(np.cumsum([0.0] + [seg[0] for seg in segments]), segments,
                               strict=False):
        kappa[s > start_m + 1e-9] = k
    travel_end = sum(length * k for length, k in segments)
    assert travel_end == pytest.approx(1.5)
    flip = 0.0 if direction > 0 else math.pi
    turn = _timed_piece(terrain, xy, kappa, direction, flip, travel_end + flip)
    out = xy[-1] - np.outer(np.arange(41) * 0.25, [math.cos(travel_end),
                                                   math.sin(travel_end)])
    away = _timed_piece(terrain, out, np.zeros(41), -direction, travel_end + flip,
                        travel_end + flip, None)
    problem = TerrainProblem(terrain, V, (float(xy[0, 0]), float(xy[0, 1]), flip),
                             (float(out[-1, 0]), float(out[-1, 1])))

    def heading_error_at_the_cusp_deg(**settings) -> float:
        report = track([turn, away], problem, **settings)
        assert report.reached_goal, report.reason
        stop = next(i for i in range(1, len(report.v)) if abs(report.v[i]) < 1e-9)
        assert math.hypot(report.x[stop] - xy[-1, 0], report.y[stop] - xy[-1, 1]) < 0.3
        return math.degrees(math.remainder(report.yaw[stop] - travel_end - flip,
                                           2 * math.pi))

    assert abs(heading_error_at_the_cusp_deg()) < 3.0
    assert heading_error_at_the_cusp_deg(curvature_feed_forward=0.0,
                                         correction_share=0.0) < -6.0


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.integers(8, 40).map(lambda n: 0.25 * n),  # whole points
                          st.floats(-0.4, 0.4).map(lambda k: round(k, 3))),
                min_size=2, max_size=6))
def test_the_tracker_follows_any_chain_of_arcs_on_level_ground(arcs):
    """Any chain of arcs (2–10 m each, curvature within ±0.4 1/m, steps between them
    included) between two 5 m straights on level ground, driven at its profile: the tracker
    reaches the goal, and every position it drives stays within 8 cm of the path (the
    distance to the arcs sampled every centimetre, not the tracker's own estimate; pure
    pursuit alone, without the curvature fed forward, strays 10 cm on these)."""
    segments = [(5.0, 0.0), *arcs, (5.0, 0.0)]
    dense = _arcs(segments, 0.01)
    shift = 10.0 - dense.min(axis=0)
    dense = dense + shift
    xy = _arcs(segments) + shift
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    kappa = np.zeros(len(xy))
    for start_m, (_, k) in zip(np.cumsum([0.0] + [seg[0] for seg in segments]), segments,
                               strict=False):
        kappa[s > start_m + 1e-9] = k
    assume(math.dist(xy[0], xy[-1]) > 3.0)  # (a chain that comes back is no problem)
    width, height = (dense.max(axis=0) + 12.0).astype(int)
    terrain = plane(0.0, int(width), int(height))
    piece = _timed_piece(terrain, xy, kappa, 1, v_end_m_s=None)
    problem = TerrainProblem(terrain, V, (float(xy[0, 0]), float(xy[0, 1]), 0.0),
                             (float(xy[-1, 0]), float(xy[-1, 1])))
    report = track([piece], problem)
    assert report.reached_goal, report.reason
    off = [float(np.min(np.hypot(dense[:, 0] - x, dense[:, 1] - y)))
           for x, y in zip(report.x, report.y, strict=True)]
    assert max(off) < 0.08


@pytest.mark.parametrize("offset_m", [0.3, 1.0])
def test_the_trackers_corrections_stay_within_a_band_round_the_paths_curvature(offset_m):
    """Started beside a straight path, the tracker turns back onto it within a quarter of
    the steering's largest curvature (its drive's own: the yaw change per metre from its
    states), where unbounded it steers up to full lock, and still ends on the path."""
    terrain = plane(0.0, 120, 80)
    xy = _arcs([(40.0, 0.0)])
    piece = _timed_piece(terrain, xy, np.zeros(len(xy)), 1, v_end_m_s=None)
    problem = TerrainProblem(terrain, V, (10.0, 10.0 + offset_m, 0.0),
                             (float(xy[-1, 0]), float(xy[-1, 1])))
    band = 0.25 * max_curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, V.max_steering_rad)

    def largest_curvature(**settings) -> float:
        report = track([piece], problem, **settings)
        assert report.reached_goal, report.reason
        assert report.cross_track_m[-1] < 0.02
        step = np.hypot(np.diff(report.x), np.diff(report.y))
        turn = np.diff(np.unwrap(report.yaw))
        return float(np.max(np.abs(turn[step > 1e-3] / step[step > 1e-3])))

    assert largest_curvature() <= band * 1.01
    assert largest_curvature(correction_share=0.0) > 2.0 * band


@pytest.mark.parametrize("share", [0.8, 0.9])
@pytest.mark.parametrize("slope_deg", [0.0, 10.0, 25.0])
def test_the_lateral_allowance_leaves_room_for_the_cross_slope(slope_deg, share):
    """On a plane rising to the north at φ: heading east, the left side is the high one and
    gravity pulls the body to its right (downhill), so the tyres already push g sin φ to
    the left. A left turn (its centripetal force also to the left) may use ``share`` of the
    grip μ g cos φ less g sin φ, a right turn the grip plus g sin φ; heading up the plane
    (pitched, no roll) either turn the whole ``share`` μ g cos φ; never more than ``share``
    of the side-force limit, nor below a tenth of the grip. Recomputed from the plane's
    angle and the vehicle's parameters."""
    phi = math.radians(slope_deg)
    y = (np.arange(60) + 0.5)[:, None].repeat(80, axis=1)
    terrain = TerrainMap(y * math.tan(phi), np.zeros((60, 80), bool), np.ones((60, 80), bool),
                         1.0)
    elevation, _obstacle, valid, res = terrain.grids()
    p = kernel_params(V, terrain)
    g, mu, a_lat = V.gravity_m_s2, V.friction_coeff, V.max_lateral_accel_m_s2()
    grip = share * mu * g * math.cos(phi)
    left, right = lateral_allowance_m_s2(elevation, valid, res, p, 40.0, 30.0, 0.0, share)
    assert left == pytest.approx(min(share * a_lat, max(grip - g * math.sin(phi), 0.1 * grip)),
                                 rel=1e-9)
    assert right == pytest.approx(min(share * a_lat, grip + g * math.sin(phi)), rel=1e-9)
    up = lateral_allowance_m_s2(elevation, valid, res, p, 40.0, 30.0, math.pi / 2, share)
    assert up == pytest.approx((min(share * a_lat, grip),) * 2, rel=1e-9)


@pytest.mark.parametrize("turn", [1, -1])
def test_the_simulator_slides_where_the_whole_grip_allowance_ends(turn):
    """The allowance's sign against the simulator: heading east on a 10° plane rising to the
    north, the grip left for a left turn (uphill) is μ g cos φ − g sin φ, less than a right
    turn's. A short full-lock step at 0.97 of the speed that allowance gives holds; at 1.03
    the simulator reports a side force for the left turn, and not for the right one, whose
    own allowance is larger."""
    phi = math.radians(10.0)
    y = (np.arange(60) + 0.5)[:, None].repeat(80, axis=1)
    terrain = TerrainMap(y * math.tan(phi), np.zeros((60, 80), bool), np.ones((60, 80), bool),
                         1.0)
    elevation, obstacle, valid, res = terrain.grids()
    p = kernel_params(V, terrain)
    g, mu = V.gravity_m_s2, V.friction_coeff
    kappa = max_curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, V.max_steering_rad)
    v_left = math.sqrt((mu * g * math.cos(phi) - g * math.sin(phi)) / kappa)
    assert lateral_allowance_m_s2(elevation, valid, res, p, 40.0, 30.0, 0.0, 1.0)[0] == \
        pytest.approx(v_left ** 2 * kappa, rel=1e-9)

    def status(speed: float) -> int:
        return simulate_arc(elevation, obstacle, valid, res, p, 40.0, 30.0, 0.0, speed,
                                     1, turn * V.max_steering_rad, 0.02, 0.02,
                                     MODE_INTEGRATED)[0]

    assert status(0.97 * v_left) == OK
    assert status(1.03 * v_left) == (LATERAL if turn > 0 else OK)


@pytest.mark.parametrize("slope_deg", [0.0, 3.0, 6.0, 8.0])
def test_the_tracker_stops_on_a_cusp_at_the_top_of_a_climb_and_backs_down(slope_deg):
    """12 m up a plane to a cusp, then 3 m back down, each piece with its own profile. On
    the 6° climb the profile's braking into the cusp (brakes plus gravity) brought the
    tracker to rest 4 cm short; gravity then rolled it back, and it cycled brake, roll back,
    drive until its time ran out. It must stop on the cusp and reach the goal, whose
    distance from the drive's end is recomputed here; and it must not roll back on the way
    up (braking that ignored the slope's own deceleration rolled it back at 0.05 m/s on the
    3° climb)."""
    terrain = plane(slope_deg, 120, 60)
    up = _arcs([(12.0, 0.0)])
    down = up[::-1][:13]
    pieces = []
    for xy, direction in ((up, 1), (down, -1)):
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        yaw, kappa = headings(xy, direction), curvatures(xy)
        prof = speed_profile(xy, kappa, yaw, direction, terrain, V, 0.0,
                             0.0 if direction > 0 else None)
        assert prof.feasible, prof.reason
        pieces.append(TrajectoryPiece(xy, s, direction, kappa, yaw, prof.speed_m_s,
                                      prof.accel_m_s2, prof.time_s, prof.tan_pitch,
                                      prof.cap_m_s, prof.limited_by, False, ""))
    goal = (float(down[-1, 0]), float(down[-1, 1]))
    problem = TerrainProblem(terrain, V, (float(up[0, 0]), float(up[0, 1]), 0.0), goal)
    report = track(pieces, problem)
    assert report.reached_goal, report.reason
    assert math.hypot(report.x[-1] - goal[0], report.y[-1] - goal[1]) <= \
        problem.goal_tolerance_m + 1e-9
    assert report.x.max() <= float(up[-1, 0]) + 0.3  # (it stopped at the cusp, not beyond)
    at_rest = next(i for i in range(1, len(report.v)) if abs(report.v[i]) < 1e-9)
    assert report.v[:at_rest].min() >= 0.0
    assert math.hypot(report.x[at_rest] - up[-1, 0], report.y[at_rest] - up[-1, 1]) < 0.1


@pytest.mark.parametrize("slope_deg", [3.0, 6.0, 10.0])
def test_a_reverse_climb_to_a_cusp_does_not_run_away_forwards(slope_deg):
    """6 m backwards up a plane to a cusp, then 3 m forwards down it, at 143 N·m. Braking
    into the cusp, gravity rolls the vehicle forwards past rest; a tracker that then kept
    "braking" (torque against the reverse piece's direction, now a drive the way it rolls)
    ran away forwards to 5 m/s and lost the path (EST's hill path). It must reach the cusp,
    then the goal, never more than 0.3 m/s faster than the profiles where it is."""
    vehicle = VehicleParams(drive_torque_nm=143.0)
    terrain = plane(slope_deg, 120, 60)
    up = _arcs([(6.0, 0.0)])
    down = up[::-1][:13]
    pieces = []
    for xy, direction in ((up, -1), (down, 1)):
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        yaw, kappa = headings(xy, direction), curvatures(xy)
        prof = speed_profile(xy, kappa, yaw, direction, terrain, vehicle, 0.0,
                             0.0 if direction < 0 else None)
        assert prof.feasible, prof.reason
        pieces.append(TrajectoryPiece(xy, s, direction, kappa, yaw, prof.speed_m_s,
                                      prof.accel_m_s2, prof.time_s, prof.tan_pitch,
                                      prof.cap_m_s, prof.limited_by, False, ""))
    goal = (float(down[-1, 0]), float(down[-1, 1]))
    problem = TerrainProblem(terrain, vehicle, (float(up[0, 0]), float(up[0, 1]), math.pi),
                             goal)
    report = track(pieces, problem)
    assert report.reached_goal, report.reason
    assert report.x.max() >= float(up[-1, 0]) - 0.3  # (backed up to the cusp)
    for x, y, v in zip(report.x, report.y, report.v, strict=True):
        # The fastest of the two pieces' profiles at the nearest point and its neighbours
        # (the pieces overlap there; the profile between points lies within theirs).
        near = []
        for pc in pieces:
            k = int(np.argmin(np.hypot(pc.xy[:, 0] - x, pc.xy[:, 1] - y)))
            near.append(pc.speed_m_s[max(k - 1, 0):k + 2].max())
        assert abs(v) <= max(near) + 0.3, (x, y, v)


def test_a_piece_that_fails_only_at_its_tight_turns_is_smoothed_elsewhere():
    """S-bends at the steering's limit, then a turn at the limit into the piece's fixed end:
    every λ bends some turn past the limit, and the whole piece fell back to the search's
    path (1.0x). Anchoring the failing stretches smooths the rest: the points stay within
    the limit and the curvature change drops at least 3x."""
    kmax = max_curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, V.max_steering_rad)
    xy = _arcs([(4.0, 0.0), (2.0, kmax), (2.0, -kmax), (2.0, kmax), (2.0, -kmax), (8.0, 0.0),
                (math.pi / 2 / kmax, kmax)])
    terrain = TerrainMap(np.zeros((60, 60)), np.zeros((60, 60), bool), np.ones((60, 60), bool),
                         1.0)
    piece = Piece(xy, 1, 0.0, math.pi / 2, None)
    assert smooth_piece(piece, terrain, V, 3.0, anchor_rounds=0).smoothed is False
    out = smooth_piece(piece, terrain, V, 3.0)
    assert out.smoothed and out.anchored_points > 0, out.reason
    # The anchored points are the search's own; the piece's ends too.
    held = np.all(out.piece.xy == xy, axis=1)
    assert held.sum() >= out.anchored_points + 4 and not held.all()
    assert np.abs(curvatures(out.piece.xy)).max() <= kmax * 1.02
    rough = lambda q: np.abs(np.diff(curvatures(q))).mean()  # noqa: E731
    assert rough(out.piece.xy) * 3.0 <= rough(xy)


def test_the_tracker_fails_loudly_on_an_infeasible_trajectory():
    # A straight piece through a wall: the simulator stops the drive at the wall.
    obstacle = np.zeros((40, 80), bool)
    obstacle[:, 40] = True
    terrain = TerrainMap(np.zeros((40, 80)), obstacle, np.ones((40, 80), bool), 1.0)
    problem = TerrainProblem(terrain, V, (10.0, 20.0, 0.0), (70.0, 20.0))
    xy = np.column_stack([np.linspace(10.0, 70.0, 241), np.full(241, 20.0)])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    speed = np.minimum(np.sqrt(2.0 * s), 4.0)
    piece = TrajectoryPiece(xy, s, 1, np.zeros(241), np.zeros(241), speed,
                            np.gradient(speed ** 2 / 2, s), np.zeros(241), np.zeros(241),
                            np.full(241, 5.0), np.zeros(241, int), False, "")
    report = track([piece], problem)
    assert not report.reached_goal
    assert "obstacle" in report.reason
    assert report.x.max() < 40.0


def test_the_tracker_keeps_the_momentum_of_a_full_torque_climb():
    """The 43 N·m hill: the vehicle climbs at full torque all the way (every profile point is
    bound by the drive) and crosses the steep stretches on momentum. A tracker that eases
    off where it runs a little above the profile (its speed controller braking towards a
    profile that falls on the climb) stalled at t = 332 s; it must drive at full torque
    there, reach the goal, and never run more than 0.25 m/s below the profile."""
    scenario = ot.load_scenario("hill-torque-sweep")
    case = scenario.case("low-torque")
    problem = scenario.problem(case)
    result = ot.plan(problem, "hybrid_astar", time_limit_s=600.0, seed=1,
                     planner_params={"heuristic": "terrain", "anytime": False})
    assert result.status == "exact", result.reason
    traj = result.trajectory
    assert traj.passed, traj.reason or traj.tracking.reason
    tr = traj.tracking
    gx, gy = problem.goal[:2]
    assert math.hypot(tr.x[-1] - gx, tr.y[-1] - gy) <= problem.goal_tolerance_m + 1e-9
    for piece in traj.pieces:
        drive = piece.limited_by == LIMITS.index("drive")
        for x, y, v in zip(tr.x, tr.y, tr.v, strict=True):
            d = np.hypot(piece.xy[:, 0] - x, piece.xy[:, 1] - y)
            k = int(d.argmin())
            if d[k] < 0.5 and drive[k]:
                assert abs(v) >= piece.speed_m_s[k] - 0.25, (x, y, v, piece.speed_m_s[k])


HILL_SWITCHBACKS = Path(__file__).parent / "data" / "hill_low_torque_anytime_path.npz"
"""A re-simulated path (x, y, ψ, v, steering per 0.1 s sample) of the 43 N·m hill: Hybrid-A*'s
anytime result (``plan(problem, seed=1, time_limit_s=60, smooth=False)`` at commit
f6365d2), 27 pieces of a marginal climb in switchbacks. Saved because the anytime search's
result depends on how much CPU its time limit buys."""


def test_switchbacks_that_slow_when_smoothed_are_smoothed_more_lightly():
    """Straightening a marginal climb's switchbacks makes it steeper and slower; such a piece
    is smoothed again over shorter lengths rather than kept raw. The whole must pass the
    closed-loop check within 0.5 m, more than half the pieces be smoothed, some over less
    than the first length; and (a regression check of the time rule, by the same profile
    the code uses) every smoothed piece profile within ``SLOWER_SHARE`` of its searched
    geometry. (Since the tracker feeds the path's curvature forward its drive at 0.9 of the
    grip stalls on this path, at t = 262 s in a reverse full-lock climb it enters slower
    than planned, and the drive at the whole grip, the stall fallback, passes: every piece
    is at one share or the other.)"""
    scenario = ot.load_scenario("hill-torque-sweep")
    problem = scenario.problem(scenario.case("low-torque"))
    v = problem.vehicle
    path = np.load(HILL_SWITCHBACKS)
    traj = build_trajectory(problem, path["x"], path["y"], path["yaw"], path["v"],
                            path["steer"])
    assert traj.passed, traj.reason or traj.tracking.reason
    assert traj.tracking.max_cross_track_m < 0.5
    raw = split_pieces(path["x"], path["y"], path["yaw"], path["v"], SAMPLE_SPACING_M,
                       path["steer"], v.wheelbase_m, v.rear_to_cg_m)
    assert len(raw) == len(traj.pieces) == 27
    assert len({pc.grip_share for pc in traj.pieces}) == 1
    lengths = []
    for k, (searched, out) in enumerate(zip(raw, traj.pieces, strict=True)):
        np.testing.assert_allclose(out.xy[[0, -1]], searched.xy[[0, -1]], atol=1e-9)
        if not out.smoothed:
            assert out.smoothing_length_m == 0.0
            continue
        lengths.append(out.smoothing_length_m)
        # Both at the share and end headings the smoothing chose by (the piece may have
        # been profiled again at the whole grip, the stall fallback, after it was chosen).
        end_speed = None if k == len(raw) - 1 else 0.0
        prof = piece_profile(searched, problem.terrain, v, 0.0, end_speed)
        chosen = piece_profile(Piece(out.xy, out.direction, float(out.yaw_rad[0]),
                                     float(out.yaw_rad[-1]), out.kappa_per_m),
                               problem.terrain, v, 0.0, end_speed)
        assert prof.feasible and chosen.feasible, (k, prof.reason, chosen.reason)
        assert chosen.time_s[-1] <= prof.time_s[-1] * (1.0 + SLOWER_SHARE) + 1e-9, k
    assert min(lengths) < SMOOTHING_LENGTHS_M[0]
    assert len(lengths) >= 15  # (6 of 27 when only the first length was tried)


def test_a_drive_that_stalls_is_driven_again_with_the_arcs_at_the_whole_grip(monkeypatch):
    """The grip fallback: when the closed-loop drive stalls (here the tracker's first report
    is replaced by a stall), every piece is profiled again at the whole grip and driven
    again, and that drive is returned when it reaches the goal; its arc caps are those of
    the whole grip (never below the margin's). Another failure (here a collision; a wheel
    step has its own rebuild, ``test_margin``) is not driven again at the whole grip."""
    import ompl_terrain.trajectory.build as trajectory_module

    real_track = trajectory_module.track
    for status, retried in ((STALL, True), (OBSTACLE, False)):
        calls = []

        def failing_once(pieces, problem, status=status, calls=calls):
            report = real_track(pieces, problem)
            calls.append([pc.grip_share for pc in pieces])
            if len(calls) == 1:
                return dataclasses.replace(report, reached_goal=False, reason="failed",
                                           simulator_status=status)
            return report

        monkeypatch.setattr(trajectory_module, "track", failing_once)
        # A plane rising 8° to the north; the path heads east and turns left, uphill, where
        # the grip less gravity's sideways part binds the arc's cap.
        phi = math.radians(8.0)
        rows = (np.arange(60) + 0.5)[:, None].repeat(80, axis=1)
        terrain = TerrainMap(rows * math.tan(phi), np.zeros((60, 80), bool),
                             np.ones((60, 80), bool), 1.0)
        xy = _arcs([(6.0, 0.0), (6.0, 0.45), (4.0, 0.0)]) + np.array([10.0, 10.0])
        x, y = xy[:, 0], xy[:, 1]
        yaw = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
        problem = TerrainProblem(terrain, V, (float(x[0]), float(y[0]), 0.0),
                                 (float(x[-1]), float(y[-1])), goal_tolerance_m=1.0)
        traj = build_trajectory(problem, x, y, yaw, np.full(len(x), 2.0))
        if retried:
            assert calls == [[PLANNED_GRIP_SHARE], [1.0]] and traj.passed
            assert traj.pieces[0].grip_share == 1.0
            margin = build_trajectory(problem, x, y, yaw, np.full(len(x), 2.0), check=False)
            assert np.all(traj.cap_m_s >= margin.cap_m_s - 1e-9)
            assert np.any(traj.cap_m_s > margin.cap_m_s + 1e-3)
        else:
            assert calls == [[PLANNED_GRIP_SHARE]] and not traj.passed


@pytest.mark.parametrize("turn", [1, -1])
def test_a_rolled_arc_is_capped_within_the_planned_share_of_the_grip_it_leaves(turn):
    """The arc cap on a 12° plane rising to the north, heading east on an arc of curvature
    0.3 1/m to the left or the right, the side-force limit off (so that the grip binds both
    ways): the cap is sqrt(a / κ_yaw), a = 0.9 μ g cos θ cos φ ∓ g sin φ (less turning
    uphill, to the left; more turning downhill), the pitch θ and roll φ recomputed from the
    plane's angle and the body's heading at the point."""
    phi = math.radians(12.0)
    y0 = (np.arange(60) + 0.5)[:, None].repeat(80, axis=1)
    terrain = TerrainMap(y0 * math.tan(phi), np.zeros((60, 80), bool), np.ones((60, 80), bool),
                         1.0)
    kappa = 0.3 * turn
    xy = _arcs([(2.0, kappa)])  # from (10, 10) heading east
    xy = xy + np.array([30.0, 20.0])
    vehicle = V.replace(side_force_limit=False)
    prof = speed_profile(xy, np.full(len(xy), kappa), headings(xy, 1), 1, terrain, vehicle,
                         0.0, None)
    k = 4  # 1 m into the arc
    yaw = headings(xy, 1)[k]
    g, mu = V.gravity_m_s2, V.friction_coeff
    # The plane's normal n = (0, -sin φ, cos φ); the body's pitch and roll on it.
    tan_pitch = math.tan(phi) * math.sin(yaw)
    tan_roll = math.tan(phi) * math.cos(yaw)
    cos_pitch = 1.0 / math.sqrt(1.0 + tan_pitch ** 2)
    sec_roll = math.sqrt(1.0 + tan_roll ** 2)
    f_z, g_lat = g * cos_pitch / sec_roll, g * tan_roll / sec_roll
    grip = 0.9 * mu * f_z
    a = grip - g_lat if turn > 0 else grip + g_lat
    k_yaw = abs(curvature_per_m(V.wheelbase_m, V.rear_to_cg_m,
                                steering_for_curvature(V.wheelbase_m, V.rear_to_cg_m, kappa)))
    assert prof.cap_m_s[k] == pytest.approx(math.sqrt(a / k_yaw), rel=0.02)


@pytest.fixture(scope="module")
def quarry_result():
    scenario = ot.load_scenario("quarry-floor-to-rim")
    problem = scenario.problem(scenario.case())
    return problem, scenario.plan("hybrid_astar", time_limit_s=600.0)


def test_the_bundled_quarry_trajectory_meets_the_issues_targets(quarry_result):
    problem, result = quarry_result
    assert result.status == "exact", result.reason
    traj = result.trajectory
    assert traj is not None and traj.passed, traj.reason or traj.tracking.reason
    tr = traj.tracking
    assert tr.max_cross_track_m < 0.5 and tr.rms_cross_track_m < 0.15
    assert traj.travel_time_s <= 1.05 * result.travel_time_s
    assert traj.stats["mean_abs_dkappa_ds_raw"] >= 5.0 * traj.stats["mean_abs_dkappa_ds"]
    # Independently: the tracker's drive ends in the goal region (recomputed here) and the
    # body, rasterised at every pose it drove, covers no blocked cell.
    gx, gy = problem.goal[:2]
    assert math.hypot(tr.x[-1] - gx, tr.y[-1] - gy) <= problem.goal_tolerance_m + 1e-9
    poses = list(zip(tr.x, tr.y, tr.yaw, strict=True))
    assert blocked_cells_at(problem.terrain, problem.vehicle, poses)["blocked_cells"] == 0


def test_trajectory_exports_carry_map_coordinates_and_quaternions(quarry_result, tmp_path):
    problem, result = quarry_result
    terrain = problem.terrain
    path = write_trajectory_csv(result, terrain, tmp_path / "trajectory.csv")
    lines = path.read_text().splitlines()
    assert tuple(lines[0].split(",")) == TRAJECTORY_CSV_COLUMNS
    assert len(lines) == len(result.trajectory.t) + 1
    msg = path_message(result.trajectory, terrain, datetime.now(UTC))
    assert msg["header"]["frame_id"] == "map" and len(msg["poses"]) == len(result.trajectory.t)
    for pose, yaw in zip(msg["poses"][::50], result.trajectory.yaw[::50], strict=True):
        q = pose["pose"]["orientation"]
        assert q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0)
        assert math.atan2(2 * q["w"] * q["z"], 1 - 2 * q["z"] ** 2) == pytest.approx(
            math.remainder(float(yaw), 2 * math.pi), abs=1e-9)
    json.dumps(msg)  # plain JSON


def test_smooth_false_leaves_the_trajectory_out():
    scenario = ot.load_scenario("smoke")
    result = scenario.plan("hybrid_astar", time_limit_s=60.0, smooth=False)
    assert result.status == "exact" and result.trajectory is None
    assert result.to_dict(include_path=False)["trajectory"] is None
