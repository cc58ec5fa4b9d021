"""Braking ahead of a slower surface class, in the one simulator (issue 37).

A flat field crossed by a 10 m band of ``low_vegetation`` (speed cap 2 m/s, or lower). The
re-simulated paths of Hybrid-A* and of an OMPL planner are read back row by row: the speed
in the band is at most the cap, and the deceleration before it is what the brakes give,
checked independently by ``tests/envelope_check.py`` (the brakes' share of the tyre force,
recomputed from the rows and the DTM, within the grip) and the vehicle's deceleration
between rows within ``braking_decel_m_s2`` (brakes, rolling resistance and drag together on
this level ground: ``vehicle/brake_law.py``). Before
this change the search entered the band at its cap from full speed, 20-40 m/s² between two
rows. Also: a primitive or a propagation that cannot slow down in time fails with
``SURFACE_CAP``; the search's braked primitive and the propagator agree; a cap below
0.5 m/s still brakes ahead; a cap of 0 is an error naming the class.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from envelope_check import longitudinal_report

from ompl_terrain.errors import TerrainError
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.run.plan import plan
from ompl_terrain.terrain import synthetic
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.terrain.surface_layer import DEFAULT_CLASSES, SurfaceClass, SurfaceLayer
from ompl_terrain.vehicle import surface
from ompl_terrain.vehicle.motion_model import MODE_INTEGRATED, MODE_PAPER, SUBSTEP_M
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.primitive import simulate_arc
from ompl_terrain.vehicle.propagate import propagate
from ompl_terrain.vehicle.status import OK, STATUS_NAMES, SURFACE_CAP

BAND_M = (35.0, 45.0)
NAMES = [c.name for c in DEFAULT_CLASSES]
UNDERGROWTH = NAMES.index("low_vegetation")


def banded_field(cap_m_s: float = 2.0) -> TerrainMap:
    """Flat 80 m x 30 m, a band of undergrowth (its cap ``cap_m_s``) at x in [35, 45)."""
    tm = synthetic.flat(width_m=80.0, height_m=30.0)
    classes = tuple(c.replace(speed_cap_m_s=cap_m_s) if k == UNDERGROWTH else c
                    for k, c in enumerate(DEFAULT_CLASSES))
    codes = np.zeros(tm.shape, dtype=np.uint8)
    x_m = (np.arange(tm.shape[1]) + 0.5) * tm.resolution_m
    codes[:, (x_m >= BAND_M[0]) & (x_m < BAND_M[1])] = UNDERGROWTH
    return tm.with_surfaces(SurfaceLayer(codes, classes))


def _check_rows(terrain: TerrainMap, vehicle: VehicleParams, result, cap_m_s: float) -> None:
    """The path's rows: at most the cap on the band, braked for it within the brakes."""
    assert result.status == "exact", result.reason
    # (A substep drives on the class under its end: the last one out of the band, from up
    # to SUBSTEP_M before its end, already on the ground beyond, may speed up.)
    on_band = (result.x >= BAND_M[0]) & (result.x < BAND_M[1] - SUBSTEP_M)
    assert on_band.any()
    assert np.abs(result.v[on_band]).max() <= cap_m_s * (1 + 1e-6)
    got = longitudinal_report(terrain, vehicle, result)
    assert got["max_brake_ratio"] <= 1.01, got
    assert got["max_drive_ratio"] <= 1.01, got  # (as in test_envelope_paths)
    # ... and the vehicle's deceleration between rows: braking_decel_m_s2 on this level
    # ground is the brakes, rolling resistance and drag together (vehicle/brake_law.py),
    # against the 20-40 m/s² before braking ahead, and 3.4-3.6 m/s² while the brakes alone
    # gave it and the resistances came on top. (Below 4.49 m/s, rolling resistance and drag
    # alone give less than 3 m/s², so the bound is braking_decel_m_s2 itself.)
    assert got["max_decel_ratio"] <= 1.01, got
    assert got["max_decel_m_s2"] <= vehicle.braking_decel_m_s2 * 1.01, got


@pytest.fixture(scope="module")
def field() -> tuple[TerrainMap, TerrainProblem]:
    terrain = banded_field()
    return terrain, TerrainProblem(terrain, VehicleParams(), (10.0, 15.0, 0.0), (70.0, 15.0),
                                   goal_tolerance_m=2.0)


@pytest.mark.parametrize("dynamics", ["paper", "integrated"])
def test_hybrid_astar_brakes_ahead_of_the_band(field, dynamics: str) -> None:
    terrain, problem = field
    result = plan(problem, "hybrid_astar", time_limit_s=60.0, seed=1, smooth=False,
                  planner_params={"dynamics": dynamics, "anytime": False})
    _check_rows(terrain, problem.vehicle, result, 2.0)
    # The braking is in the planner's own time: its cost is the re-simulated time.
    assert result.travel_time_s == pytest.approx(result.resim_travel_time_s, rel=0.02)


def test_an_ompl_planner_brakes_ahead_of_the_band(field) -> None:
    terrain, problem = field
    result = plan(problem, "rrt", time_limit_s=30.0, seed=1, smooth=False)
    _check_rows(terrain, problem.vehicle, result, 2.0)


def _grids(terrain: TerrainMap, vehicle: VehicleParams):
    e, o, g, r = terrain.grids()
    return e, o, g, r, surface.kernel_params(vehicle, terrain)


@pytest.mark.parametrize("mode", [MODE_PAPER, MODE_INTEGRATED])
def test_too_close_to_slow_down_is_a_named_failure(mode: int) -> None:
    """From 5 m/s half a metre before the band, no brake reaches 2 m/s: the primitive and
    the propagation fail with SURFACE_CAP (they used to enter at the cap)."""
    vehicle = VehicleParams()
    e, o, g, r, p = _grids(banded_field(), vehicle)
    st, *_ = simulate_arc(e, o, g, r, p, 34.5, 15.0, 0.0, 5.0, 1, 0.0, 2.0, SUBSTEP_M, mode)
    assert st == SURFACE_CAP, STATUS_NAMES[st]
    st, *_ = propagate(e, o, g, r, p, 34.5, 15.0, 0.0, 5.0, 0.0, 1.0, 1.0)
    assert st == SURFACE_CAP, STATUS_NAMES[st]
    assert "surface" in STATUS_NAMES[SURFACE_CAP]


def test_the_braked_primitive_is_the_propagators_motion() -> None:
    """A 3 m integrated primitive from 5 m/s that brakes for the band and the same control
    propagated for the primitive's time end in the same state (one simulator)."""
    vehicle = VehicleParams()
    e, o, g, r, p = _grids(banded_field(), vehicle)
    st, x1, y1, yaw1, v1, t1, _ = simulate_arc(e, o, g, r, p, 31.0, 15.0, 0.0, 5.0, 1, 0.05,
                                               3.0, SUBSTEP_M, MODE_INTEGRATED)
    assert st == OK
    assert v1 < 4.0  # it braked (undriven, it would have kept ~5 m/s)
    st2, x2, y2, yaw2, v2 = propagate(e, o, g, r, p, 31.0, 15.0, 0.0, 5.0, 0.05, 1.0, t1)
    assert st2 == OK
    assert np.allclose([x2, y2, yaw2, v2], [x1, y1, yaw1, v1], rtol=0, atol=1e-6)


@pytest.mark.parametrize("cap_m_s", [2.0, 0.3])
def test_full_drive_towards_the_band_arrives_at_the_cap(cap_m_s: float) -> None:
    """Full torque held from rest towards the band (a cap below 0.5 m/s too): the vehicle
    is at or below the cap where the band begins, having braked for it, from where braking
    at ``braking_decel_m_s2`` starts (v² − cap²) / 2a before it (within two substeps)."""
    vehicle = VehicleParams()
    terrain = banded_field(cap_m_s)
    e, o, g, r, p = _grids(terrain, vehicle)
    x, v, xs, vs = 2.0, 0.0, [], []
    for _ in range(600):  # 0.05 s steps, as a dense re-simulation samples
        st, x, _y, _yaw, v = propagate(e, o, g, r, p, x, 15.0, 0.0, v, 0.0, 1.0, 0.05)
        assert st == OK, STATUS_NAMES[st]
        xs.append(x)
        vs.append(v)
        if x > BAND_M[0] + 2.0:
            break
    xs, vs = np.array(xs), np.array(vs)
    assert vs[xs >= BAND_M[0]].max() <= cap_m_s * (1 + 1e-9)
    peak = int(np.argmax(vs))
    room = (vs[peak] ** 2 - cap_m_s ** 2) / (2 * vehicle.braking_decel_m_s2)
    assert BAND_M[0] - room - 3 * SUBSTEP_M <= xs[peak] <= BAND_M[0] - room + SUBSTEP_M
    # The fall of the speed per metre is within the brakes and the ground's resistances.
    fall = (vs[:-1] ** 2 - vs[1:] ** 2) / (2 * np.maximum(np.diff(xs), 1e-12))
    resist = vehicle.gravity_m_s2 * vehicle.rolling_resistance_m / vehicle.wheel_radius_m + \
        vehicle.drag_kg_per_m * vs.max() ** 2 / vehicle.mass_kg
    assert fall[np.diff(xs) > 1e-6].max() <= (vehicle.braking_decel_m_s2 + resist) * 1.01


def test_a_cap_of_zero_is_an_error_naming_the_class() -> None:
    with pytest.raises(TerrainError, match="low_vegetation.speed_cap_m_s") as err:
        SurfaceClass("low_vegetation", 0.15, 0.45, 0.0)
    assert "\n" not in str(err.value) and "> 0" in str(err.value)
    with pytest.raises(TerrainError, match="undergrowth"):
        DEFAULT_CLASSES[UNDERGROWTH].replace(name="undergrowth", speed_cap_m_s=0.0)
    assert math.isfinite(DEFAULT_CLASSES[UNDERGROWTH].speed_cap_m_s)
