"""Planners under the envelope: a 60 deg wall between two plateaus, with and without a ramp.

The oracle is geometry: a path that crosses the wall's footprint drove the 60 deg face (past
every tip-over angle and, downhill, past what the brakes hold), and with no ramp no path may
come back at all.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_terrain import TerrainProblem, VehicleParams, plan
from ompl_terrain.terrain.map import TerrainMap

# The 60 deg face spans x = 30 .. 32.3 m (a reference point beside it, its wheels at the
# face's foot, is not on it).
WALL_X = (30.0, 32.4)
RAMP_Y = 10.0  # the ramp runs along y < 10 m


def wall_terrain(with_ramp: bool) -> TerrainMap:
    """70 m x 40 m: a plateau 4 m up for x > 32.3, a 60 deg face from x = 30; optionally a
    6 deg ramp along y < 10 m from x = 5 (level with the low ground) to x = 43 (the top)."""
    res = 1.0
    x = (np.arange(70) + 0.5) * res
    y = (np.arange(40) + 0.5) * res
    X, Y = np.meshgrid(x, y)
    z = np.clip((X - 30.0) * math.tan(math.radians(60.0)), 0.0, 4.0)
    if with_ramp:
        ramp = np.clip((X - 5.0) * math.tan(math.radians(6.0)), 0.0, 4.0)
        z = np.where(Y < RAMP_Y, ramp, z)
    return TerrainMap(elevation_m=z, obstacle=np.zeros(z.shape, bool),
                      valid=np.ones(z.shape, bool), resolution_m=res, name="wall")


LOW, HIGH = (15.0, 25.0), (55.0, 25.0)


def crosses_wall(result) -> bool:
    on_face = (result.x > WALL_X[0]) & (result.x < WALL_X[1]) & (result.y >= RAMP_Y)
    return bool(on_face.any())


@pytest.mark.parametrize("start, goal", [(LOW, HIGH), (HIGH, LOW)], ids=["up", "down"])
def test_hybrid_astar_takes_the_ramp_both_ways(start, goal):
    terrain = wall_terrain(with_ramp=True)
    yaw = 0.0 if start[0] < goal[0] else math.pi
    problem = TerrainProblem(terrain, VehicleParams(), (*start, yaw), goal)
    # Downhill: the first path after 2.2 s of CPU, the improvements done by 2.8 s; the limit
    # is a safety net (60 s was 21 times the need).
    result = plan(problem, "hybrid_astar", time_limit_s=600.0, seed=1)
    assert result.status == "exact", result.reason
    assert not crosses_wall(result)
    assert result.y.min() < RAMP_Y - 1.0  # it really drove the ramp


def test_the_paper_model_drives_down_the_wall():
    # What the envelope is for: the paper's model, no limit downhill, takes the face.
    terrain = wall_terrain(with_ramp=True)
    problem = TerrainProblem(terrain, VehicleParams.paper(), (*HIGH, math.pi), LOW)
    result = plan(problem, "hybrid_astar", time_limit_s=60.0, seed=1)
    assert result.status == "exact" and crosses_wall(result)


@pytest.mark.parametrize("planner", ["rrt", "kpiece", "est"])
def test_baselines_never_return_a_path_over_the_wall(planner):
    # Randomised planners may find nothing in their time; any path they return must use the
    # ramp, since the propagator they share refuses the face.
    terrain = wall_terrain(with_ramp=True)
    for start, goal in ((LOW, HIGH), (HIGH, LOW)):
        yaw = 0.0 if start[0] < goal[0] else math.pi
        problem = TerrainProblem(terrain, VehicleParams(), (*start, yaw), goal)
        result = plan(problem, planner, time_limit_s=4.0, seed=3)
        if result.x is not None and result.valid:
            assert not crosses_wall(result)


def test_no_ramp_means_no_path_with_the_reason():
    terrain = wall_terrain(with_ramp=False)
    problem = TerrainProblem(terrain, VehicleParams(), (*HIGH, math.pi), LOW)
    result = plan(problem, "hybrid_astar", time_limit_s=60.0, seed=1)
    assert result.status == "none"
    assert "exhausted" in result.reason
    stats = result.stats
    pruned = sum(stats.get(k, 0) for k in ("pruned_runaway", "pruned_tip_over", "pruned_step",
                                           "pruned_side_force"))
    assert pruned > 0
