"""Every bundled scenario's Hybrid-A* path, checked against the envelope and for obstacle
cells under the body, independently.

The simulator refuses motions past the limits; here the re-simulated paths are resampled
every 0.1 m and pitch, roll, wheel steps, lateral acceleration, friction demand and wheel
loads are recomputed from the DTM by ``tests/envelope_check.py`` (scipy interpolation,
numpy), then compared with the limits derived from the vehicle parameters.

Tolerances: the simulator checks poses at its 0.25 m substeps and the DTM is bilinear, so
between two substeps pitch and roll can exceed the last checked value by a little (0.5 deg
here); the friction demand is a finite difference of the speed (5 %, its maximum over
substep-length intervals).
"""

from __future__ import annotations

import math

import pytest
from envelope_check import envelope_report, limits, longitudinal_report
from footprint_check import cells_under_body

import ompl_terrain as ot
from ompl_terrain.vehicle.motion_model import SUBSTEP_M

CASES = [("smoke", None), ("quarry-floor-to-rim", None), ("two-pits-passage", None),
         ("hill-torque-sweep", "paper-torque")]


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def planned(request):
    name, variant = request.param
    scenario = ot.load_scenario(name)
    case = scenario.case(variant)
    result = scenario.plan("hybrid_astar", variant=variant, seed=1, time_limit_s=120.0)
    return scenario.terrain(), case.vehicle, result


def test_the_path_stays_inside_the_envelope(planned):
    terrain, vehicle, result = planned
    assert result.status == "exact", result.reason
    got = envelope_report(terrain, vehicle, result)
    lim = limits(vehicle)
    assert got["max_pitch_up_deg"] <= lim["pitch_up_deg"] + 0.5
    assert -got["max_pitch_down_deg"] <= lim["pitch_down_deg"] + 0.5
    assert got["max_roll_deg"] <= lim["roll_deg"] + 0.5
    assert got["max_step_m"] <= lim["step_m"] + 0.01
    assert got["max_lateral_accel_m_s2"] <= lim["lateral_accel_m_s2"] * (1 + 1e-6)
    assert got["p99_friction_use"] <= 1.0
    # The largest demand over intervals of the simulator's substep: within one, the 0.1 m
    # samples see DTM crests its mean slope averages (two pits: +4.6 then -1.2 degrees in one
    # 0.25 m substep at the grip limit read as 6 % over it, and 0.99 over the substep).
    per_substep = envelope_report(terrain, vehicle, result, step_m=SUBSTEP_M)
    assert per_substep["max_friction_use"] <= 1.05
    assert got["min_wheel_load_fraction"] > 0.0
    assert got["max_reverse_speed_m_s"] <= vehicle.max_reverse_speed_m_s * (1 + 1e-9)
    # The longitudinal side (issue 37), from the rows: no deceleration beyond the vehicle's
    # braking_decel_m_s2 (brakes, rolling resistance and drag together on level ground),
    # no brake force beyond the grip, no drive beyond the torque and the grip (ratios to
    # those limits, over 2 m stretches between control boundaries: 1.0005 of the drive
    # limit on the quarry's bench edges, 1.001 on two pits; see longitudinal_report).
    along = longitudinal_report(terrain, vehicle, result)
    assert along["max_decel_ratio"] <= 1.01, along
    assert along["max_brake_ratio"] <= 1.01, along
    assert along["max_drive_ratio"] <= 1.01, along


def test_the_reported_margins_agree_with_the_independent_check(planned):
    terrain, vehicle, result = planned
    got = envelope_report(terrain, vehicle, result)
    # Both sample every 0.1 m, the report along the re-simulated rows, the check along the
    # resampled path (and the DTM through scipy): close, not equal.
    assert result.max_roll_deg == pytest.approx(got["max_roll_deg"], abs=0.5)
    assert result.max_pitch_up_deg == pytest.approx(got["max_pitch_up_deg"], abs=0.5)
    assert result.max_pitch_down_deg == pytest.approx(got["max_pitch_down_deg"], abs=0.5)
    assert result.max_lateral_accel_m_s2 == pytest.approx(got["max_lateral_accel_m_s2"],
                                                          rel=0.05, abs=0.05)


def test_no_obstacle_cell_under_the_body(planned):
    """The body rasterised (rasterio, all cells touched) every 5 cm along the re-simulated
    path covers no obstacle or invalid cell and stays on the map; the reported clearance is
    then positive."""
    terrain, vehicle, result = planned
    check = cells_under_body(terrain, vehicle, result)
    assert check["poses"] > 100
    assert check["blocked_cells"] == 0 and check["off_map"] == 0, check["first"]
    assert result.min_clearance_m > 0.0


@pytest.mark.realdata
def test_real_forest_route_keeps_the_body_off_the_trees(data_dir):
    """The Tahoe forest plot (0.5 m, 59 % tree crowns): the route planned for the reference
    point puts the 2.2 m x 1.4 m body over crown cells; the one planned for the body does
    not, by the independent check, and its clearance is what the check implies."""
    from ompl_terrain import TerrainProblem, VehicleParams, plan
    from ompl_terrain.terrain.raster import load_geotiff

    d = data_dir / "tahoe_pair"
    terrain = load_geotiff(d / "tahoe_bareearth_utm10_0.5m.tif",
                           d / "tahoe_highesthit_utm10_0.5m.tif")
    start, goal = (10.75, 10.25), (35.01, 15.85)
    yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
    body = VehicleParams()
    found = {}
    for label, vehicle in (("point", body.replace(footprint_check=False)), ("body", body)):
        problem = TerrainProblem(terrain, vehicle, (*start, yaw), goal)
        result = plan(problem, "hybrid_astar", time_limit_s=120.0, seed=0)
        assert result.status == "exact", (label, result.reason)
        found[label] = (result, cells_under_body(terrain, body, result))
    point, point_check = found["point"]
    assert point_check["blocked_cells"] > 0 and point.min_clearance_m == 0.0
    result, check = found["body"]
    assert check["blocked_cells"] == 0 and check["off_map"] == 0, check["first"]
    assert result.min_clearance_m > 0.0


@pytest.mark.realdata
def test_real_quarry_route_stays_inside_the_envelope(data_dir):
    """ISPRS samp53 (real LiDAR quarry), pit floor to east rim: before the envelope the route
    began by reversing at 5 m/s down a 32-41 deg bank."""
    from ompl_terrain import TerrainProblem, VehicleParams, plan
    from ompl_terrain.terrain.raster import load_geotiff

    d = data_dir / "isprs"
    terrain = load_geotiff(d / "isprs_samp53_dtm_1m.tif", d / "isprs_samp53_dsm_1m.tif")
    vehicle = VehicleParams()
    problem = TerrainProblem(terrain, vehicle, (90.0, 260.0, 0.0), (405.0, 290.0))
    result = plan(problem, "hybrid_astar", time_limit_s=120.0, seed=1)
    assert result.status == "exact", result.reason
    got = envelope_report(terrain, vehicle, result)
    lim = limits(vehicle)
    assert -got["max_pitch_down_deg"] <= lim["pitch_down_deg"] + 0.5
    assert got["max_pitch_up_deg"] <= lim["pitch_up_deg"] + 0.5
    assert got["max_roll_deg"] <= lim["roll_deg"] + 0.5
    assert got["p99_friction_use"] <= 1.0
    assert got["min_wheel_load_fraction"] > 0.0
    assert got["max_reverse_speed_m_s"] <= vehicle.max_reverse_speed_m_s * (1 + 1e-9)
    assert got["reverse_share"] < 0.5
