"""The compiled Reeds–Shepp curves: OMPL's ``ReedsSheppStateSpace`` lengths as the oracle,
and the pieces, driven as exact arcs and straights, end on the goal pose."""

from __future__ import annotations

import math

import numpy as np
import ompl.base as ob
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_terrain.planners import reeds_shepp as rs
from ompl_terrain.planners.analytic import ReedsSheppShot
from ompl_terrain.terrain.synthetic import flat
from ompl_terrain.vehicle.params import VehicleParams

coordinate = st.floats(-30.0, 30.0, allow_nan=False)
heading = st.floats(-math.pi, math.pi, allow_nan=False)


def _ompl_length(radius_m, start, goal):
    space = ob.ReedsSheppStateSpace(radius_m)
    a, b = space.allocState(), space.allocState()
    for state, (x, y, yaw) in ((a, start), (b, goal)):
        state.setX(x)
        state.setY(y)
        state.setYaw(yaw)
    return space.distance(a, b)


@settings(max_examples=400, deadline=None)
@given(coordinate, coordinate, heading, coordinate, coordinate, heading,
       st.floats(0.5, 10.0))
def test_shortest_curve_matches_ompl_and_ends_on_the_goal(x0, y0, yaw0, x1, y1, yaw1, radius):
    n, kinds, lengths, total = rs.curve(x0, y0, yaw0, x1, y1, yaw1, radius)
    assert total == pytest.approx(_ompl_length(radius, (x0, y0, yaw0), (x1, y1, yaw1)),
                                  rel=1e-9, abs=1e-9)
    assert 1 <= n <= rs.MAX_PIECES
    assert total == pytest.approx(float(np.abs(lengths[:n]).sum()), rel=1e-12, abs=1e-12)
    xe, ye, yawe = rs.end_pose(x0, y0, yaw0, kinds, lengths, n, radius)
    assert math.hypot(xe - x1, ye - y1) < 1e-7 * max(1.0, radius)
    assert abs(math.remainder(yawe - yaw1, 2.0 * math.pi)) < 1e-7


@pytest.mark.parametrize("goal, expected", [
    ((10.0, 0.0, 0.0), [(1, 0, 10.0)]),            # straight ahead
    ((-10.0, 0.0, 0.0), [(-1, 0, 10.0)]),          # straight back
    # A quarter turn left: one arc of a quarter circle.
    ((2.0, 2.0, math.pi / 2), [(1, 1, math.pi)]),
])
def test_known_curves(goal, expected):
    vehicle = VehicleParams()
    shot = ReedsSheppShot(flat(width_m=40.0, height_m=40.0), vehicle)
    if expected[0][1] != 0:
        # The quarter turn's size follows the vehicle's radius.
        r = shot.radius_m
        goal = (r, r, goal[2])
        expected = [(1, 1, 0.5 * math.pi * r)]
    got = shot.segments((0.0, 0.0, 0.0), goal)
    assert len(got) == len(expected)
    for (d, t, s), (de, te, se) in zip(got, expected, strict=True):
        assert (d, t) == (de, te)
        assert s == pytest.approx(se, rel=1e-9)
