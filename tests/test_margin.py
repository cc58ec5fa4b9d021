"""The tracker's margin to the wheel step limit (``ompl_terrain.trajectory.margin``): the ratio
against a plane's analytic gradient, the geometric check that holds new lines to it, and the
trajectory's rebuild with it after a closed-loop step breach (RRT's 143 N·m hill path)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_detours import _bump_path

import ompl_terrain as ot
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.trajectory import build_trajectory
from ompl_terrain.trajectory.detours import shortcut_detours
from ompl_terrain.trajectory.geometry import Piece, split_pieces
from ompl_terrain.trajectory.margin import STEP_SHARE, room, step_ratios
from ompl_terrain.trajectory.smoother import piece_violations
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams()
SUBSTEP_M = 0.25

RRT_CREST = Path(__file__).parent / "data" / "hill_high_torque_rrt_path.npz"
"""A re-simulated path (x, y, ψ, v, steering per 0.1 s sample) of the 143 N·m hill case:
RRT's (seed 1, 30 s of wall time) from ``tests/benchmarks/bench_trajectory.py`` in December
2026, 72 pieces. Its cusp shortcut near (192, 103) moves a cusp onto the crest's edge, where
the tracker, stopped 2° off the line, put a wheel over the step limit restarting in reverse.
Saved because a sampling planner's result depends on how much CPU its time limit buys."""


def _plane(gradient: float) -> TerrainMap:
    """z = gradient · x on a 1 m grid (bilinear between cell centres reproduces a plane
    exactly)."""
    rows, cols = 60, 80
    _, xc = np.mgrid[0:rows, 0:cols] + 0.5
    z = gradient * xc
    return TerrainMap(z, np.zeros((rows, cols), bool), np.ones((rows, cols), bool), 1.0)


def _line(heading_rad: float, n: int = 41, spacing_m: float = 0.25) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    s = np.arange(n) * spacing_m
    xy = np.column_stack([30.0 + s * math.cos(heading_rad), 25.0 + s * math.sin(heading_rad)])
    return xy, np.full(n, heading_rad)


@pytest.mark.parametrize("drive_deg", [0.0, 30.0, 90.0, 180.0])
def test_the_step_ratio_on_a_plane_is_its_gradient_along_travel_over_a_substep(drive_deg):
    """On z = g x every wheel rises g cos(θ) per metre driven at θ to the fall line, so the
    ratio is g |cos θ| SUBSTEP_M / max_step_m at every point after the first (0 across the
    slope), whatever the point spacing."""
    g = 0.68  # 0.85 of the limit up the fall line
    terrain = _plane(g)
    for spacing in (0.25, 0.1):
        xy, yaw = _line(math.radians(drive_deg), spacing_m=spacing)
        ratios = step_ratios(xy, yaw, terrain, V)
        expected = g * abs(math.cos(math.radians(drive_deg))) * SUBSTEP_M / V.max_step_m
        assert ratios[0] == 0.0
        np.testing.assert_allclose(ratios[1:], expected, atol=1e-9)


def test_the_step_ratio_is_zero_with_the_step_limit_off():
    xy, yaw = _line(0.0)
    off = VehicleParams(step_limit=False)
    assert not step_ratios(xy, yaw, _plane(0.68), off).any()


def test_a_new_line_is_held_to_the_step_room_and_the_search_s_own_points_are_not():
    """A straight line up a plane at 0.85 of the step limit: no geometric fault without a
    margin (the simulator's limit alone) or with room 0.9; with the 0.75 margin every point
    after the first is a fault, named as the margin; points marked as the search's own are
    not held to it."""
    terrain = _plane(0.68)
    xy, yaw = _line(0.0)
    piece = Piece(xy, 1, 0.0, 0.0)
    bad, why = piece_violations(piece, terrain, V)
    assert not len(bad) and why == ""
    assert not len(piece_violations(piece, terrain, V, step_room=0.9)[0])
    bad, why = piece_violations(piece, terrain, V, step_room=STEP_SHARE)
    np.testing.assert_array_equal(bad, np.arange(1, len(xy)))
    assert "margin" in why and "(30.2, 25.0)" in why
    searched = np.zeros(len(xy), bool)
    searched[:20] = True
    bad, _ = piece_violations(piece, terrain, V, searched, step_room=STEP_SHARE)
    np.testing.assert_array_equal(bad, np.arange(20, len(xy)))


def test_the_room_is_the_margin_or_the_replaced_stretch_s_own_worst():
    assert room(np.array([0.1, 0.3]), None) == math.inf
    assert room(np.array([0.1, 0.3]), STEP_SHARE) == STEP_SHARE
    assert room(np.array([0.1, 1.04]), STEP_SHARE) == 1.04
    assert room(np.array([]), STEP_SHARE) == STEP_SHARE


def test_a_step_breach_in_the_closed_loop_is_built_again_with_the_margin():
    """RRT's 143 N·m hill path (``RRT_CREST``): the first build moves a cusp onto the crest
    and the tracker meets the step limit there; the build with the margin drives closed loop
    to the goal with no breach (the simulator's own check, not the margin's), within 0.5 m,
    the second of the builds."""
    scenario = ot.load_scenario("hill-torque-sweep")
    problem = scenario.problem(scenario.case("high-torque"))
    path = np.load(RRT_CREST)
    traj = build_trajectory(problem, path["x"], path["y"], path["yaw"], path["v"],
                            path["steer"])
    assert traj.passed, traj.reason or traj.tracking.reason
    assert traj.stats["attempts"] == 2 and traj.stats["step_share"] == STEP_SHARE
    assert traj.tracking.max_cross_track_m < 0.5
    miss_m = math.hypot(traj.tracking.x[-1] - problem.goal[0],
                        traj.tracking.y[-1] - problem.goal[1])
    assert miss_m <= problem.goal_tolerance_m


def _ridge(height_m: float = 0.68) -> TerrainMap:
    """Level ground with a ridge across the line y = 30 m at x = 33.5 m (where
    :func:`test_detours._bump_path`'s straight cut would cross it): ``height_m`` on one
    column of cells, bilinear to 0 a metre either side (a gradient of ``height_m`` per
    metre along x: 0.85 of the step limit for 0.68 m), over |y - 30| <= 2 m and tapering
    to nothing at 4 m from cell centre to cell centre (bilinear between them, so by 4.5 m)."""
    yy, xx = np.mgrid[0:60, 0:70] + 0.5
    z = height_m * np.clip(1.0 - np.abs(xx - 33.5), 0.0, None) * \
        np.clip((4.0 - np.abs(yy - 30.0)) / 2.0, 0.0, 1.0)
    return TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool), 1.0)


def _worst_wheel_ratio(terrain: TerrainMap, xy: np.ndarray) -> float:
    """The largest wheel height change per 0.25 m of travel over ``max_step_m`` along a line,
    recomputed here: contacts from the wheelbase, the centre of gravity and the track, the
    heading from the points' own differences, heights from the map's bilinear elevation."""
    d = np.diff(xy, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.concatenate([yaw[:1], yaw])
    c, s = np.cos(yaw), np.sin(yaw)
    front, rear, half = V.wheelbase_m - V.rear_to_cg_m, V.rear_to_cg_m, 0.5 * V.track_width_m
    heights = np.column_stack([
        terrain.elevations_at(xy[:, 0] + lon * c - lat * s, xy[:, 1] + lon * s + lat * c)
        for lon in (front, -rear) for lat in (half, -half)])
    ds = np.hypot(d[:, 0], d[:, 1])
    return float((np.abs(np.diff(heights, axis=0)).max(axis=1) / ds * SUBSTEP_M).max()
                 / V.max_step_m)


def test_detours_with_the_margin_keep_off_a_ridge_that_leaves_no_room():
    """A detour round a ridge the step limit allows (0.85 of it along the straight cut):
    without the margin the cut is taken over it; with it, no line put in has a wheel past
    0.75 of the limit (recomputed here from the DTM), and the piece still gets shorter
    where the ground leaves room."""
    x, y, yaw, v = _bump_path()
    terrain = _ridge()
    pieces = split_pieces(x, y, yaw, v, 0.25)
    assert _worst_wheel_ratio(terrain, pieces[0].xy) < 0.1  # the planner's line is level
    free, removed = shortcut_detours(pieces, terrain, V, 0.25)
    assert removed >= 1 and _worst_wheel_ratio(terrain, free[0].xy) > 0.8
    held, removed = shortcut_detours(pieces, terrain, V, 0.25, step_share=STEP_SHARE)
    assert len(held) == 1 and held[0].direction == 1
    assert _worst_wheel_ratio(terrain, held[0].xy) <= STEP_SHARE + 0.02
    assert removed >= 1 and held[0].length_m < pieces[0].length_m - 1.0
