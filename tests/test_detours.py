"""The trajectory's detour shortcut (``ompl_terrain.trajectory.detours``): a needless loop
within a piece goes, a detour round an obstacle stays round it (the body rasterised
independently), a curve no faster is never put in, and a piece stays one direction."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from footprint_check import pieces_body_clear
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory import build_trajectory, detours
from ompl_terrain.trajectory.build import drive_time_s
from ompl_terrain.trajectory.detours import shortcut_detours
from ompl_terrain.trajectory.geometry import (
    Piece,
    max_curvature_per_m,
    split_pieces,
)
from ompl_terrain.trajectory.shortcut import RADIUS_FACTORS, curve_pieces
from ompl_terrain.trajectory.speed_profile import piece_profile
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams()
LOOP_RADIUS_M = 4.0


def _flat(block: bool = False, loop_top: bool = False) -> TerrainMap:
    """70 m x 60 m of level ground; with ``block``, an obstacle on the line y = 30 m; with
    ``loop_top``, one at the top of :func:`_loop_path`'s loop."""
    obstacle = np.zeros((60, 70), bool)
    if block:
        obstacle[27:34, 30:37] = True  # y 27..34, x 30..37
    if loop_top:
        obstacle[38:40, 24:27] = True  # y 38..40, x 24..27
    return TerrainMap(np.zeros((60, 70)), obstacle, np.ones((60, 70), bool), 1.0)


def _samples(points: list[tuple[np.ndarray, np.ndarray, np.ndarray]], direction: int
             ) -> tuple[np.ndarray, ...]:
    """(x, y, ψ, v) of the travel-direction segments ``points`` (x, y, travel heading)
    driven ``direction`` (+1 forward, -1 in reverse: the vehicle's heading is turned by π)
    at 2 m/s, at rest at the end."""
    x = np.concatenate([p[0] for p in points])
    y = np.concatenate([p[1] for p in points])
    travel = np.concatenate([p[2] for p in points])
    yaw = travel if direction > 0 else travel + math.pi
    v = np.full(len(x), 2.0 * direction)
    v[-1] = 0.0
    return x, y, yaw, v


def _loop_path(direction: int = 1) -> tuple[np.ndarray, ...]:
    """East along y = 30 m from x = 10 to 25, a full left circle of 4 m radius back to
    (25, 30), and east to x = 50: a planner's needless loop on open ground (65.1 m; the
    line without it is 40 m)."""
    n = 61
    a = np.linspace(0.0, 2.0 * math.pi, 101)[1:]
    return _samples([
        (np.linspace(10.0, 25.0, n), np.full(n, 30.0), np.zeros(n)),
        (25.0 + LOOP_RADIUS_M * np.sin(a), 30.0 + LOOP_RADIUS_M * (1.0 - np.cos(a)), a),
        (np.linspace(25.0, 50.0, 101)[1:], np.full(100, 30.0), np.zeros(100)),
    ], direction)


def _bump_path() -> tuple[np.ndarray, ...]:
    """East along y = 30 m to x = 22, a half ellipse over the block (to y = 39.5 at its
    top, x 22..45), and east to x = 55."""
    n = 49
    a = np.linspace(math.pi, 0.0, 161)[1:]
    bx, by = 33.5 + 11.5 * np.cos(a), 30.0 + 9.5 * np.sin(a)
    travel = np.arctan2(-9.5 * np.cos(a), 11.5 * np.sin(a))  # −d/da: a runs from π to 0
    return _samples([
        (np.linspace(10.0, 22.0, n), np.full(n, 30.0), np.zeros(n)),
        (bx, by, travel),
        (np.linspace(45.0, 55.0, 41)[1:], np.full(40, 30.0), np.zeros(40)),
    ], 1)


def _problem(terrain: TerrainMap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray
             ) -> TerrainProblem:
    return TerrainProblem(terrain, V, (float(x[0]), float(y[0]), float(yaw[0])),
                          (float(x[-1]), float(y[-1])), goal_tolerance_m=1.0)


def _timed(terrain: TerrainMap):
    return lambda pc, last: drive_time_s(pc, terrain, V, last)


@pytest.mark.parametrize("direction", [1, -1])
def test_a_needless_loop_goes(direction):
    """On open ground the loop is cut: the piece is the planner's line without it (every
    point within 5 cm of y = 30 m, so the curve from the loop's start to its end is the
    straight line between them), 40 m long instead of 65.1 m, still one piece driven the
    same way, ending on the planner's end pose, and faster. (Its time is judged on a window
    that had to be widened: the straight's shorter run-up arrives slower than the loop's
    exit speed 5 m on.)"""
    x, y, yaw, v = _loop_path(direction)
    terrain = _flat()
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assert len(pieces) == 1 and pieces[0].length_m == pytest.approx(
        40.0 + 2 * math.pi * LOOP_RADIUS_M, abs=0.05)
    out, removed = shortcut_detours(pieces, terrain, V, 0.25)
    assert removed >= 1
    assert len(out) == 1 and out[0].direction == direction
    assert out[0].length_m == pytest.approx(40.0, abs=0.1)
    assert np.abs(out[0].xy[:, 1] - 30.0).max() < 0.05
    np.testing.assert_allclose(out[0].xy[[0, -1]], pieces[0].xy[[0, -1]], atol=1e-9)
    time = _timed(terrain)
    assert time(out[0], True) < time(pieces[0], True) < math.inf


def test_the_trajectory_drives_without_the_loop():
    """The whole build: the loop is gone from the trajectory (no point north of y = 31 m),
    the body clear, and the closed-loop drive reaches the goal."""
    x, y, yaw, v = _loop_path()
    terrain = _flat()
    traj = build_trajectory(_problem(terrain, x, y, yaw), x, y, yaw, v)
    assert traj.stats["detours_removed"] >= 1
    assert traj.y.max() < 31.0
    assert pieces_body_clear(terrain, V, traj.pieces)
    assert traj.passed, (traj.reason, traj.tracking.reason)


def test_a_detour_round_an_obstacle_stays_round_it():
    """With a block on the straight line, no curve through it is put in: the body stays
    clear of it at every point (rasterised independently), the path still passes north of
    the block (above y = 34 m plus half the body's width); the trajectory reaches the
    goal."""
    x, y, yaw, v = _bump_path()
    terrain = _flat(block=True)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assert pieces_body_clear(terrain, V, pieces)
    out, _ = shortcut_detours(pieces, terrain, V, 0.25)
    assert len(out) == 1 and out[0].direction == 1
    assert pieces_body_clear(terrain, V, out)
    over = out[0].xy[(out[0].xy[:, 0] > 30.0) & (out[0].xy[:, 0] < 37.0)]
    assert len(over) and over[:, 1].min() > 34.0 + V.body_width_m / 2
    traj = build_trajectory(_problem(terrain, x, y, yaw), x, y, yaw, v)
    assert pieces_body_clear(terrain, V, traj.pieces)
    assert traj.passed, (traj.reason, traj.tracking.reason)


def _hill(height_m: float) -> TerrainMap:
    """The open ground of :func:`_flat` with a round hill of ``height_m`` (Gaussian, σ 3 m)
    where the bump path's straight line crosses it, at (33.5, 30): 50° at its steepest for
    6 m, so the vehicle cannot climb it."""
    yy, xx = np.mgrid[0:60, 0:70] + 0.5
    z = height_m * np.exp(-((xx - 33.5) ** 2 + (yy - 30.0) ** 2) / (2 * 3.0 ** 2))
    return TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool), 1.0)


def test_a_detour_round_a_climb_too_steep_stays_round_it():
    """Slopes are not obstacles; the profile keeps the path off the hill. The straight line
    over it is clear of obstacles but its profile is infeasible (recomputed here), so no
    curve up the hill is put in: the path never rises 1 m (the hill is 6 m); the same path
    over level ground is cut to a line within 1 m of y = 30 m."""
    x, y, yaw, v = _bump_path()
    hill = _hill(6.0)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    straight = Piece(np.column_stack([np.linspace(22.0, 45.0, 93), np.full(93, 30.0)]), 1,
                     0.0, 0.0, np.zeros(93))
    assert not piece_profile(straight, hill, V, 0.0, None).feasible
    out, _ = shortcut_detours(pieces, hill, V, 0.25)
    assert hill.elevations_at(out[0].xy[:, 0], out[0].xy[:, 1]).max() < 1.0
    level, _ = shortcut_detours(pieces, _hill(0.0), V, 0.25)
    assert np.abs(level[0].xy[:, 1] - 30.0).max() < 1.0


def test_a_detour_round_a_kerb_stays_round_it_judged_from_its_points(monkeypatch):
    """A 1 m plateau where :func:`_flat`'s block is (no obstacle: a kerb no wheel may
    mount, 0.2 m being the step limit): no curve over it is put in, and none reaches the
    speed profile (the envelope's wheel-step check on the curve's points refuses it first):
    every window and piece profiled keeps its four wheel contacts (placed here from the
    wheelbase, the centre of gravity and the track, headings from the points) below 0.1 m,
    on level ground or the foot of a ramp (a curve over the plateau puts wheels at 1 m), and
    so does the result."""
    x, y, yaw, v = _bump_path()
    z = np.zeros((60, 70))
    z[27:34, 30:37] = 1.0
    kerb = TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool), 1.0)
    profiled = []

    def recording_profile(piece, *args, **kwargs):
        profiled.append(piece.xy)
        return piece_profile(piece, *args, **kwargs)

    monkeypatch.setattr(detours, "piece_profile", recording_profile)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    out, _ = shortcut_detours(pieces, kerb, V, 0.25)
    assert profiled  # the piece itself, at least
    front, rear, half = V.wheelbase_m - V.rear_to_cg_m, V.rear_to_cg_m, 0.5 * V.track_width_m
    for xy in profiled + [out[0].xy]:
        d = np.diff(xy, axis=0)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        c, s = np.cos(yaw), np.sin(yaw)
        for lon, lat in itertools.product((front, -rear), (half, -half)):
            wx = xy[1:, 0] + lon * c - lat * s
            wy = xy[1:, 1] + lon * s + lat * c
            assert kerb.elevations_at(wx, wy).max() < 0.1


@pytest.mark.parametrize("hill_m", [0.0, 1.5, 6.0])
def test_the_local_judgement_agrees_with_the_whole_pieces_profile(hill_m):
    """The time rule, checked against its reference: for the first 40 candidate curves of
    the bump path (level ground; a 1.5 m hill under it, which the straight line climbs and
    still beats the bump; a 6 m one it cannot climb), every curve the local window judges
    no slower makes the whole piece, profiled from end to end, feasible and no slower than
    it was; on level ground and on the low hill some curve is judged so."""
    x, y, yaw, v = _bump_path()
    terrain = _hill(hill_m)
    piece = split_pieces(x, y, yaw, v, 0.25)[0]
    own = piece_profile(piece, terrain, V, 0.0, None)
    assert own.feasible
    xy, s, yaw_pts = detours._poses(piece)
    r_min = 1.0 / max_curvature_per_m(V.wheelbase_m, V.rear_to_cg_m, V.max_steering_rad)
    judged_no_slower = 0
    for a, b, factor in itertools.islice(detours._candidates(
            xy, s, yaw_pts, 8, 1, RADIUS_FACTORS, r_min, None), 40):
        curve = curve_pieces((*xy[a], yaw_pts[a]), (*xy[b], yaw_pts[b]), factor * r_min, 0.25)
        if curve is None or len(curve) != 1:
            continue
        if not detours._no_slower_locally(piece, own, s, yaw_pts, a, b, curve[0], None,
                                          terrain, V):
            continue
        judged_no_slower += 1
        whole = piece_profile(detours._spliced(piece, a, b, curve[0]), terrain, V, 0.0, None)
        assert whole.feasible and whole.time_s[-1] <= own.time_s[-1] + 1e-9, (a, b, factor)
    if hill_m < 6.0:
        assert judged_no_slower > 0


def test_a_loop_whose_own_profile_fails_is_cut_where_it_fails():
    """A piece whose own profile is infeasible (the body meets a block at the top of the
    loop; a sampling planner's path, resampled, can graze an obstacle so) takes a curve over
    the failing step: the loop goes, the body is clear (rasterised independently), the
    piece's profile is feasible and it runs along y = 30 m."""
    x, y, yaw, v = _loop_path()
    terrain = _flat(loop_top=True)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assert not pieces_body_clear(terrain, V, pieces)
    assert not piece_profile(pieces[0], terrain, V, 0.0, None).feasible
    out, removed = shortcut_detours(pieces, terrain, V, 0.25)
    assert removed >= 1
    assert pieces_body_clear(terrain, V, out)
    assert piece_profile(out[0], terrain, V, 0.0, None).feasible
    assert np.abs(out[0].xy[:, 1] - 30.0).max() < 0.05


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(loop_at_m=st.floats(15.0, 45.0), radius_m=st.floats(2.2, 7.0),
       side=st.sampled_from([1, -1]), direction=st.sampled_from([1, -1]),
       block=st.tuples(st.integers(5, 60), st.integers(5, 50)))
def test_detours_keep_the_piece_and_never_make_it_slower(loop_at_m, radius_m, side,
                                                          direction, block):
    """Any path east along y = 30 m with a full loop (either way round, 2.2–7 m radius,
    within the steering's curvature) somewhere on it, driven either way, with a 4 m block
    somewhere off it: after the detour shortcuts it is one piece driven the same way between
    the same end points, no longer, its profile feasible and no slower than before, and the
    body clear of the block at every point (rasterised independently)."""
    n = max(2, int((loop_at_m - 8.0) / 0.25) + 1)
    a = np.linspace(0.0, 2.0 * math.pi, int(2 * math.pi * radius_m / 0.25) + 1)[1:]
    tail = np.linspace(loop_at_m, 62.0, int((62.0 - loop_at_m) / 0.25) + 1)[1:]
    x, y, yaw, v = _samples([
        (np.linspace(8.0, loop_at_m, n), np.full(n, 30.0), np.zeros(n)),
        (loop_at_m + radius_m * np.sin(a), 30.0 + side * radius_m * (1.0 - np.cos(a)),
         side * a),
        (tail, np.full(len(tail), 30.0), np.zeros(len(tail))),
    ], direction)
    obstacle = np.zeros((60, 70), bool)
    obstacle[block[1]:block[1] + 4, block[0]:block[0] + 4] = True
    terrain = TerrainMap(np.zeros((60, 70)), obstacle, np.ones((60, 70), bool), 1.0)
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assume(len(pieces) == 1 and pieces_body_clear(terrain, V, pieces))
    before = piece_profile(pieces[0], terrain, V, 0.0, None)
    assume(before.feasible)
    out, _ = shortcut_detours(pieces, terrain, V, 0.25)
    assert len(out) == 1 and out[0].direction == direction
    np.testing.assert_allclose(out[0].xy[[0, -1]], pieces[0].xy[[0, -1]], atol=1e-9)
    assert out[0].length_m <= pieces[0].length_m + 1e-9
    after = piece_profile(out[0], terrain, V, 0.0, None)
    assert after.feasible and after.time_s[-1] <= before.time_s[-1] + 1e-9
    assert pieces_body_clear(terrain, V, out)
