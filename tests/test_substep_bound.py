"""The per-substep gradient bound (:func:`ompl_terrain.planners.envelope_grid.
substep_bound_grid`) that lets the paper mode skip a substep's wheels: it bounds the exact
tilt and wheel steps of every substep that starts in the cell, and the geometry check with
the skip gives the verdicts of the check without it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rough_terrain import rough_map

from ompl_terrain.planners.envelope_grid import substep_bound_grid
from ompl_terrain.vehicle import envelope as env
from ompl_terrain.vehicle import surface
from ompl_terrain.vehicle.kinematics import advance_arc, curvature_per_m
from ompl_terrain.vehicle.layout import P_MAX_STEP, P_TAN_ROLL, P_WHEEL_REACH
from ompl_terrain.vehicle.motion_model import SUBSTEP_M
from ompl_terrain.vehicle.motion_paper import arc_geometry_status
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.status import OK

_SETTINGS = settings(max_examples=200, deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.too_slow])
_POSE = dict(seed=st.integers(0, 3), x=st.floats(6.0, 34.0), y=st.floats(6.0, 34.0),
             yaw=st.floats(-math.pi, math.pi), steer_share=st.floats(-1.0, 1.0),
             direction=st.sampled_from([1, -1]))


@_SETTINGS
@given(**_POSE)
def test_the_bound_holds_the_exact_tilt_and_steps_of_a_substep(seed, x, y, yaw, steer_share,
                                                               direction):
    tm = rough_map(seed)
    vehicle = VehicleParams()
    p = surface.kernel_params(vehicle, tm)
    e, _o, _g, r = tm.grids()
    bound = float(substep_bound_grid(tm, vehicle, SUBSTEP_M)[int(y / r), int(x / r)])
    kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                            steer_share * vehicle.max_steering_rad)
    x1, y1, yaw1 = advance_arc(x, y, yaw, SUBSTEP_M * direction, kappa)
    z0 = env.wheel_heights(e, r, p, x, y, math.cos(yaw), math.sin(yaw))
    z1 = env.wheel_heights(e, r, p, x1, y1, math.cos(yaw1), math.sin(yaw1))
    slack = 1e-6 * bound + 1e-9
    for z in (z0, z1):
        tan_pitch, tan_roll = env.plane_tilt(p, *z)
        assert abs(tan_pitch) <= bound + slack and abs(tan_roll) <= bound + slack
    travel = SUBSTEP_M * (1.0 + abs(kappa) * p[P_WHEEL_REACH])
    for a, b in zip(z0, z1, strict=True):
        assert abs(b - a) <= bound * travel + slack


@_SETTINGS
@given(**_POSE, max_step=st.floats(0.02, 0.3), safety=st.floats(1.0, 4.0),
       n_sub=st.integers(1, 24))
def test_skipping_the_bounded_substeps_keeps_every_verdict(seed, x, y, yaw, steer_share,
                                                           direction, max_step, safety,
                                                           n_sub):
    tm = rough_map(seed)
    vehicle = VehicleParams(max_step_m=max_step, stability_safety_factor=safety)
    p = surface.kernel_params(vehicle, tm)
    e, _o, _g, r = tm.grids()
    bound = substep_bound_grid(tm, vehicle, SUBSTEP_M)
    kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                            steer_share * vehicle.max_steering_rad)
    sigma = SUBSTEP_M * direction
    c_step, s_step = math.cos(kappa * sigma), math.sin(kappa * sigma)
    half = 0.5 * kappa * sigma
    chord = sigma * math.sin(half) / half if half != 0.0 else sigma
    dx = chord * math.cos(yaw + half)
    dy = chord * math.sin(yaw + half)
    args = (e, r, p, x, y, math.cos(yaw), math.sin(yaw), dx, dy, c_step, s_step, n_sub,
            SUBSTEP_M, kappa)
    skipped = arc_geometry_status(*args, bound)
    every = arc_geometry_status(*args, np.empty((0, 0), dtype=np.float32))
    assert skipped[:3] == every[:3]
    # The rolls it reports (for the caller's traction) are those of the wheels at the roll's
    # sample poses, evaluated there; NaN where the skip left them unevaluated.
    for known, full in zip(skipped[3:], every[3:], strict=True):
        assert math.isnan(known) or known == full


@_SETTINGS
@given(**_POSE, n_sub=st.integers(1, 12))
def test_the_reported_rolls_are_the_wheels_at_the_sample_poses(seed, x, y, yaw, steer_share,
                                                               direction, n_sub):
    # Oracle: the body plane's roll from the four wheel heights at the poses the paper mode
    # samples (the ends of substeps (n - 1) // 2 and n - 1), stepped by the closed-form arc.
    tm = rough_map(seed)
    vehicle = VehicleParams(step_limit=False, tip_over_limit=False)
    p = surface.kernel_params(vehicle, tm)
    e, _o, _g, r = tm.grids()
    kappa = curvature_per_m(vehicle.wheelbase_m, vehicle.rear_to_cg_m,
                            steer_share * vehicle.max_steering_rad)
    sigma = SUBSTEP_M * direction
    half = 0.5 * kappa * sigma
    chord = sigma * math.sin(half) / half if half != 0.0 else sigma
    st_g, _x, _y, roll_mid, roll_end = arc_geometry_status(
        e, r, p, x, y, math.cos(yaw), math.sin(yaw), chord * math.cos(yaw + half),
        chord * math.sin(yaw + half), math.cos(kappa * sigma), math.sin(kappa * sigma), n_sub,
        SUBSTEP_M, kappa, np.empty((0, 0), dtype=np.float32))
    assert st_g == OK
    for k, got in (((n_sub - 1) // 2, roll_mid), (n_sub - 1, roll_end)):
        xk, yk, yawk = advance_arc(x, y, yaw, sigma * (k + 1), kappa)
        z = env.wheel_heights(e, r, p, xk, yk, math.cos(yawk), math.sin(yawk))
        assert got == pytest.approx(env.plane_tilt(p, *z)[1], abs=1e-9)


def test_the_bound_clears_part_of_the_rough_map_and_never_the_kerb():
    """The bound proves a straight substep safe on part of the rough map (else the skip
    would never pay) and never at the kerb, where a wheel rises 0.3 m > max_step_m."""
    tm = rough_map(0)
    vehicle = VehicleParams()
    p = surface.kernel_params(vehicle, tm)
    bound = substep_bound_grid(tm, vehicle, SUBSTEP_M)
    safe = bound <= min(p[P_MAX_STEP] / SUBSTEP_M, p[P_TAN_ROLL])
    assert 0.05 < safe.mean() < 0.95
    kerb_col = int(np.argmax(np.abs(np.diff(tm.elevation_m, axis=1)).max(axis=0)))
    assert not safe[:, kerb_col].any()
