"""One braking pass to several target speeds (:mod:`ompl_terrain.vehicle.brake_targets`,
which the search uses for a node's stop and its brakings to the arcs' side-force caps) gives
each target exactly what a braking to that target alone gives.

Both sides run the same arithmetic in the same order in one process, so the results must be
equal, not close: any difference is a change of the search's expansions."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rough_terrain import rough_map

from ompl_terrain.vehicle import surface
from ompl_terrain.vehicle.brake_targets import simulate_brake_targets
from ompl_terrain.vehicle.braking import simulate_brake_stepped
from ompl_terrain.vehicle.footprint import sweep_hull
from ompl_terrain.vehicle.kinematics import curvature_per_m
from ompl_terrain.vehicle.motion_model import SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.status import OK


@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 3), x=st.floats(8.0, 32.0), y=st.floats(8.0, 32.0),
       yaw=st.floats(-math.pi, math.pi), speed=st.floats(0.5, 8.0),
       steer_share=st.floats(-1.0, 1.0), direction=st.sampled_from([1, -1]),
       shares=st.tuples(st.floats(0.05, 0.95), st.floats(0.05, 0.95)),
       n_targets=st.integers(1, 3), footprint=st.booleans())
def test_one_pass_gives_each_target_what_braking_to_it_alone_gives(
        seed, x, y, yaw, speed, steer_share, direction, shares, n_targets, footprint):
    tm = rough_map(seed)
    vehicle = VehicleParams(footprint_check=footprint)
    p = surface.kernel_params(vehicle, tm)
    e, o, g, r = tm.grids()
    kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                            steer_share * vehicle.max_steering_rad)
    sigma = SUBSTEP_M * direction
    trig = (math.cos(kappa * sigma), math.sin(kappa * sigma), math.cos(0.5 * kappa * sigma),
            math.sin(0.5 * kappa * sigma))
    hull = sweep_hull(p, kappa, sigma)
    clearance = np.empty((0, 0), dtype=np.float32)
    hi, lo = max(shares) * speed, min(shares) * speed
    targets = sorted({hi, lo, 0.0}, reverse=True)[:n_targets]  # descending, distinct
    padded = targets + [-1.0] * (3 - len(targets))
    together = simulate_brake_targets(e, o, g, r, p, x, y, yaw, math.cos(yaw), math.sin(yaw),
                                      speed, direction, kappa, sigma, *trig, hull, clearance,
                                      *padded)
    for k, target in enumerate(targets):
        alone = simulate_brake_stepped(e, o, g, r, p, x, y, yaw, math.cos(yaw),
                                       math.sin(yaw), speed, direction, kappa, sigma, *trig,
                                       target, hull, clearance)
        assert together[k] == alone, (k, target, together[k], alone)
    for k in range(len(targets), 3):  # unused slots stay at the start, OK
        assert together[k] == (OK, x, y, yaw, 0.0)
