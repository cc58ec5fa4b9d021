"""The trajectory's cusp shortcut (``ompl_terrain.trajectory.shortcut``): needless direction
changes go, the body stays clear (rasterised independently), and the route only changes
where a clear Reeds–Shepp curve drives no slower."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from footprint_check import pieces_body_clear

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory import build_trajectory
from ompl_terrain.trajectory.build import drive_time_s
from ompl_terrain.trajectory.geometry import (
    curvatures,
    max_curvature_per_m,
    split_pieces,
)
from ompl_terrain.trajectory.shortcut import RADIUS_FACTORS, curve_pieces, shortcut_cusps
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams()
TURN_RADIUS_M = 4.0


def _flat(block: bool) -> TerrainMap:
    """60 m x 60 m of level ground; with ``block``, an obstacle inside the path's corner."""
    obstacle = np.zeros((60, 60), bool)
    if block:
        obstacle[13:33, 12:37] = True  # y 13..33, x 12..37
    return TerrainMap(np.zeros((60, 60)), obstacle, np.ones((60, 60), bool), 1.0)


def _wiggle_then_corner() -> tuple[np.ndarray, ...]:
    """Samples (x, y, ψ, v) of a path east from (10, 10) to (30, 10), 0.3 m back (two cusps),
    east again to (36, 10), a left quarter circle of 4 m radius to (40, 14) and north to
    (40, 35): a planner's needless reverse before a corner."""
    xs, ys, yaws, vs = [], [], [], []

    def add(x, y, yaw, v):
        xs.extend(x)
        ys.extend(y)
        yaws.extend(yaw)
        vs.extend(v)

    n = 81
    add(np.linspace(10.0, 30.0, n), np.full(n, 10.0), np.zeros(n), np.r_[np.full(n - 1, 2.0), 0])
    add(np.linspace(29.95, 29.7, 6), np.full(6, 10.0), np.zeros(6), np.r_[np.full(5, -0.5), 0])
    add(np.linspace(29.75, 36.0, 26), np.full(26, 10.0), np.zeros(26), np.full(26, 2.0))
    a = np.linspace(0.0, math.pi / 2, 26)[1:]
    add(36.0 + TURN_RADIUS_M * np.sin(a), 14.0 - TURN_RADIUS_M * np.cos(a), a, np.full(25, 2.0))
    y = np.linspace(14.0, 35.0, 85)[1:]
    add(np.full(84, 40.0), y, np.full(84, math.pi / 2), np.full(84, 2.0))
    return tuple(np.asarray(c, float) for c in (xs, ys, yaws, vs))


def _problem(terrain: TerrainMap, x: np.ndarray, y: np.ndarray) -> TerrainProblem:
    return TerrainProblem(terrain, V, (float(x[0]), float(y[0]), 0.0),
                          (float(x[-1]), float(y[-1])), goal_tolerance_m=1.0)


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Each point's distance (m) to the polyline ``line`` (its segments)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,kj->ik", points, ab) - np.sum(a * ab, axis=1),
                0.0, None) / np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.hypot(*(points[:, None] - nearest).transpose(2, 0, 1)), axis=1)


def test_a_needless_reverse_goes_and_a_blocked_shortcut_is_not_taken():
    """With a block inside the corner, the Reeds–Shepp curve from the start to the end cuts
    through it, so the only shortcut is the straight one over the two cusps: the shortcut
    path is the planner's line without its reverse (every point within a millimetre of it),
    one piece; the trajectory (smoothed after) keeps the body clear of the block, and the
    drive reaches the goal."""
    x, y, yaw, v = _wiggle_then_corner()
    terrain = _flat(block=True)
    pieces, removed, factors = shortcut_cusps(
        split_pieces(x, y, yaw, v, 0.25), terrain, V,
        lambda pc, last: drive_time_s(pc, terrain, V, last), 0.25)
    assert removed == 2 and [pc.direction for pc in pieces] == [1] and len(factors) == 1
    line = np.column_stack([x, y])
    assert _distance_to_polyline(pieces[0].xy, line).max() < 1e-3
    problem = _problem(terrain, x, y)
    kept = build_trajectory(problem, x, y, yaw, v, shortcut=False)
    assert [pc.direction for pc in kept.pieces] == [1, -1, 1]
    traj = build_trajectory(problem, x, y, yaw, v)
    assert traj.stats["cusps_removed"] == 2 and len(traj.pieces) == 1
    assert pieces_body_clear(terrain, V, traj.pieces)
    assert traj.passed, (traj.reason, traj.tracking.reason)
    # No stop and gear change: faster than the trajectory that keeps them.
    assert traj.travel_time_s < kept.travel_time_s


def test_without_the_block_the_shortcut_cuts_the_corner():
    """On open ground the shortest Reeds–Shepp curve from the start to the end is clear and
    shorter than the planner's line (40.7 m of it; the curve is at most the straight-line
    distance plus a quarter turn at its radius): it replaces the whole path, which then
    leaves the planner's line by metres."""
    x, y, yaw, v = _wiggle_then_corner()
    terrain = _flat(block=False)
    traj = build_trajectory(_problem(terrain, x, y), x, y, yaw, v)
    assert traj.stats["cusps_removed"] == 2 and len(traj.pieces) == 1
    # One curve, at the wider radius, which the open ground leaves room for.
    assert traj.stats["shortcut_radius_factors"] == [RADIUS_FACTORS[0]]
    assert traj.stats["attempts"] == 1
    pc = traj.pieces[0]
    planner_length = float(np.hypot(np.diff(x), np.diff(y)).sum())
    radius = RADIUS_FACTORS[0] / max_curvature_per_m(V.wheelbase_m, V.rear_to_cg_m,
                                                     V.max_steering_rad)
    assert pc.s_m[-1] < min(planner_length, math.hypot(30.0, 25.0) + radius * math.pi / 2)
    assert _distance_to_polyline(pc.xy, np.column_stack([x, y])).max() > 2.0
    assert pieces_body_clear(terrain, V, traj.pieces)
    assert traj.passed, (traj.reason, traj.tracking.reason)


@pytest.mark.parametrize(("dx", "dy", "dyaw_deg"), [(10.0, 0.0, 0.0), (5.0, 5.0, 90.0),
                                                   (-6.0, 2.0, 30.0), (0.5, 3.0, 180.0)])
def test_the_curve_is_sampled_along_its_arcs_and_ends_on_the_goal_pose(dx, dy, dyaw_deg):
    """The sampled curve: pieces alternate direction, consecutive points at most the spacing
    apart, every point's curvature ±1/r or 0 with the sign of the travelled curve's bend
    (recomputed from the points, inside each arc), and it ends on the goal pose: the last
    point on it, and the vehicle's heading there recomputed from the last two points (the
    travel direction, turned by π in reverse) within the half step's turn, ds / 2r."""
    start = (20.0, 20.0, 0.3)
    c, s = math.cos(start[2]), math.sin(start[2])
    goal = (start[0] + c * dx - s * dy, start[1] + s * dx + c * dy,
            start[2] + math.radians(dyaw_deg))
    pieces = curve_pieces(start, goal, 3.0, 0.25)
    assert pieces
    assert all(a.direction != b.direction for a, b in zip(pieces, pieces[1:], strict=False))
    np.testing.assert_allclose(pieces[0].xy[0], start[:2], atol=1e-12)
    np.testing.assert_allclose(pieces[-1].xy[-1], goal[:2], atol=1e-6)
    end_yaw = pieces[-1].yaw_end_rad - goal[2]
    assert abs(math.remainder(end_yaw, 2.0 * math.pi)) < 1e-6
    for a, b in zip(pieces, pieces[1:], strict=False):
        np.testing.assert_allclose(a.xy[-1], b.xy[0], atol=1e-12)
    last = pieces[-1]
    d = last.xy[-1] - last.xy[-2]
    heading = math.atan2(d[1], d[0]) + (0.0 if last.direction > 0 else math.pi)
    assert abs(math.remainder(heading - goal[2], 2.0 * math.pi)) <= 0.25 / (2 * 3.0) + 1e-9
    for pc in pieces:
        assert np.hypot(*np.diff(pc.xy, axis=0).T).max() <= 0.25 + 1e-9
        k = pc.kappa_per_m
        assert np.all(np.isclose(np.abs(k), 1.0 / 3.0) | (k == 0.0))
        bend = curvatures(pc.xy)
        inside = [i for i in range(2, len(k) - 2) if k[i] != 0.0 and np.all(k[i - 2:i + 3] == k[i])]
        assert all(np.sign(bend[i]) == np.sign(k[i]) for i in inside)


def _failing_first(monkeypatch, failing_drives: int, status: int) -> list:
    """Replace the tracker's report of the first ``failing_drives`` drives by a failure with
    the simulator's ``status``; returns the list of reports the real tracker gave."""
    import ompl_terrain.trajectory.build as trajectory_module

    real_track = trajectory_module.track
    calls = []

    def track_failing_first(pieces, problem):
        report = real_track(pieces, problem)
        calls.append(report)
        if len(calls) <= failing_drives:
            return dataclasses.replace(report, reached_goal=False, reason="made to fail",
                                       simulator_status=status)
        return report

    monkeypatch.setattr(trajectory_module, "track", track_failing_first)
    return calls


@pytest.mark.parametrize("failing_drives", [1, 2])
def test_a_failed_drive_after_wide_turns_is_built_again_with_the_tight_ones(monkeypatch,
                                                                          failing_drives):
    """The radius ladder: on open ground the first build shortcuts the corner with the
    wider turn; when its closed-loop drive fails (here the tracker's report is replaced by
    a collision), the trajectory is built again with the tightest turns only, and that one
    is returned if it passes; if it fails too, the first build is returned (the one with
    the wider turn), and both count as attempts."""
    from ompl_terrain.vehicle.status import OBSTACLE

    calls = _failing_first(monkeypatch, failing_drives, OBSTACLE)
    x, y, yaw, v = _wiggle_then_corner()
    terrain = _flat(block=False)
    traj = build_trajectory(_problem(terrain, x, y), x, y, yaw, v)
    assert len(calls) == 2 and traj.stats["attempts"] == 2
    assert traj.stats["step_share"] is None
    if failing_drives == 1:
        assert traj.passed and traj.stats["shortcut_radius_factors"] == [RADIUS_FACTORS[-1]]
    else:
        assert not traj.passed and traj.stats["shortcut_radius_factors"] == [RADIUS_FACTORS[0]]


@pytest.mark.parametrize("failing_drives", [1, 2, 3, 4])
def test_a_wheel_step_in_the_drive_is_built_again_with_the_margin_then_the_tight_turns(
        monkeypatch, failing_drives):
    """A wheel-step failure in the closed loop: the same build again with the tracker's
    margin to the step limit (:mod:`ompl_terrain.trajectory.margin`), then, if that fails
    too, with the tightest turns and no margin (the ladder as it was before the margin),
    then the tightest turns with the margin; the first that passes is returned, else the
    first built (the wider turn, no margin)."""
    from ompl_terrain.trajectory.margin import STEP_SHARE
    from ompl_terrain.vehicle.status import STEP

    calls = _failing_first(monkeypatch, failing_drives, STEP)
    x, y, yaw, v = _wiggle_then_corner()
    traj = build_trajectory(_problem(_flat(block=False), x, y), x, y, yaw, v)
    expected = {1: (2, STEP_SHARE, RADIUS_FACTORS[0]), 2: (3, None, RADIUS_FACTORS[-1]),
                3: (4, STEP_SHARE, RADIUS_FACTORS[-1]),
                4: (4, None, RADIUS_FACTORS[0])}[failing_drives]
    attempts, share, factor = expected
    assert len(calls) == attempts and traj.stats["attempts"] == attempts
    assert traj.passed == (failing_drives < 4)
    assert traj.stats["step_share"] == share
    assert traj.stats["shortcut_radius_factors"] == [factor]


def test_an_infeasible_margin_build_still_leads_to_the_tight_turns(monkeypatch):
    """The margin's rebuild can come out infeasible (its lines refused, a piece's own
    profile failing); the tight-turn build is tried all the same, and returned when it
    passes."""
    import ompl_terrain.trajectory.build as trajectory_module
    from ompl_terrain.vehicle.status import STEP

    _failing_first(monkeypatch, 1, STEP)
    real_from_pieces = trajectory_module._from_pieces
    shares = []

    def margin_infeasible(*args, **kwargs):
        traj = real_from_pieces(*args, **kwargs)
        shares.append(args[7] if len(args) > 7 else kwargs.get("step_share"))
        if shares[-1] is not None:
            traj.feasible = False
            traj.tracking = dataclasses.replace(traj.tracking, reached_goal=False)
        return traj

    monkeypatch.setattr(trajectory_module, "_from_pieces", margin_infeasible)
    x, y, yaw, v = _wiggle_then_corner()
    traj = build_trajectory(_problem(_flat(block=False), x, y), x, y, yaw, v)
    assert shares[:3] == [None, 0.75, None]
    assert traj.passed and traj.stats["attempts"] == 3
    assert traj.stats["shortcut_radius_factors"] == [RADIUS_FACTORS[-1]]
