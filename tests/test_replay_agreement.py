"""The search's paths and Hybrid-A*'s own replay agree (issue 38): a braking re-timed on the
search's circle ends where the search's ended, whatever speed the replay brings to it; a
primitive the replay enters too fast for a side force is repaired by braking the arc before
it; and the two pits' weight-3 paper path, refused before, replays and passes the
independent envelope check."""

from __future__ import annotations

import math

import pytest
from envelope_check import envelope_report, limits

from ompl_terrain.errors import ProblemError
from ompl_terrain.planners.replay_repair import arc_between, braked_arc, braked_end
from ompl_terrain.run.plan import plan
from ompl_terrain.scenario.files import load_scenario
from ompl_terrain.terrain import synthetic
from ompl_terrain.vehicle.braking import arc_speed_cap_of
from ompl_terrain.vehicle.drive_time import time_to_drive
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.propagate import propagate_control
from ompl_terrain.vehicle.status import LATERAL, OK
from ompl_terrain.vehicle.surface import kernel_params

VEHICLE = VehicleParams()
ARC_M = 2.0


def _drive(grids, p, state, steer, u, arc_m, target=0.0):
    """Re-time and replay one control (the one simulator): ``(status, duration, end)``."""
    st, t = time_to_drive(*grids, p, *state, steer, u, arc_m, math.inf, 0.5, target)
    if st != OK:
        return st, t, state
    st, *end = propagate_control(*grids, p, *state, steer, u, t, math.inf)
    return st, t, tuple(end)


def _assert_replays(grids, p, start, pieces):
    """The pieces replay in sequence, each to its own end (the one simulator, chained)."""
    state = start
    for steer_rad, u, duration_s, piece_end in pieces:
        st, *state = propagate_control(*grids, p, *state, steer_rad, u, duration_s, math.inf)
        assert st == OK
        assert math.dist(state[:2], piece_end[:2]) < 1e-9


@pytest.mark.parametrize("target_share", [0.0, 0.8], ids=["stop", "brake to a cap"])
def test_a_braking_ends_where_the_search_ended_when_the_replay_comes_faster(target_share):
    # A 2 m arc up a 6 degree slope then a braking, as the search drives them from 3 m/s;
    # the replay arrives 0.15 m/s faster. Braked to its speed, it would end further round
    # the circle; re-timed with the arc, it ends at the search's pose (the same circle, the
    # same arc) and no faster than the target.
    terrain = synthetic.tilted_plane(width_m=60.0, height_m=60.0, slope_x_deg=6.0)
    grids = terrain.grids()
    p = kernel_params(VEHICLE, terrain)
    steer = 0.5 * VEHICLE.max_steering_rad
    start = (20.0, 30.0, 0.0, 3.0)
    st, _, searched = _drive(grids, p, start, steer, 1.0, ARC_M)
    target = target_share * searched[3]
    st_b, _, search_end = _drive(grids, p, searched, steer, -1.0, 0.0, target)
    assert st == OK and st_b == OK
    total_m = ARC_M + arc_between(p, steer, searched, search_end)
    faster = (*start[:3], start[3] + 0.15)
    # Re-timed apart (what re-timing did): the braking ends elsewhere.
    _, _, apart = _drive(grids, p, faster, steer, 1.0, ARC_M)
    _, _, apart_end = _drive(grids, p, apart, steer, -1.0, 0.0, target)
    assert math.dist(apart_end[:2], search_end[:2]) > 0.02
    pieces = braked_end(*grids, p, faster, steer, 1, ARC_M, 0.5, total_m, target, math.inf)
    assert pieces is not None
    end = pieces[-1][3]
    assert arc_between(p, steer, faster, end) == pytest.approx(total_m, abs=1e-6)
    assert math.dist(end[:2], search_end[:2]) < 1e-5
    assert end[3] <= target * (1.0 + 1e-9) + 1e-9
    _assert_replays(grids, p, faster, pieces)


def _assert_within_envelope(problem, result):
    """The independent check (tests/envelope_check.py, from the DTM) passes the path: side
    force, roll, friction use and wheel loads within the vehicle's limits."""
    got = envelope_report(problem.terrain, problem.vehicle, result)
    lim = limits(problem.vehicle)
    assert got["max_lateral_accel_m_s2"] <= lim["lateral_accel_m_s2"] * (1 + 1e-6)
    assert got["max_roll_deg"] <= lim["roll_deg"] + 0.5
    assert got["p99_friction_use"] <= 1.0
    assert got["min_wheel_load_fraction"] > 0.0


def test_an_arc_entered_too_fast_for_a_side_slope_is_repaired_by_braking_before_it():
    # Heading east across a 12 degree side slope rising to the north, a full left turn
    # entered at 3.1 m/s (below the arc's 3.38 m/s cap on level ground) breaks traction;
    # the straight before it braked at its end, the turn replays, on the same line.
    terrain = synthetic.tilted_plane(width_m=80.0, height_m=80.0, slope_y_deg=12.0)
    grids = terrain.grids()
    p = kernel_params(VEHICLE, terrain)
    turn = VEHICLE.max_steering_rad
    before = (20.0, 40.0, 0.0, 2.8)
    st, t_straight, entry = _drive(grids, p, before, 0.0, 1.0, ARC_M)
    assert st == OK and entry[3] < arc_speed_cap_of(p, 1, turn)
    st, _, _ = _drive(grids, p, entry, turn, 1.0, ARC_M)
    assert st == LATERAL
    pieces = braked_arc(*grids, p, before, (0.0, 1, ARC_M, t_straight),
                        (turn, 1, ARC_M, 0.7), math.inf)
    assert pieces is not None
    (_, u0, _, _), (_, u1, _, braked), (_, u2, _, _) = pieces
    assert (u0, u1, u2) == (1.0, -1.0, 1.0)
    # The straight still ends 2 m on, on its line, slower than it was.
    assert braked[0] - before[0] == pytest.approx(ARC_M, abs=1e-6)
    assert braked[1] == pytest.approx(before[1], abs=1e-9)
    assert braked[3] < entry[3]
    _assert_replays(grids, p, before, pieces)


def test_the_two_pits_weighted_paper_path_replays_without_the_fallback():
    """Before: the weight-3 paper path failed its replay at arc 197 (a side force; the
    replay 3.37 m/s where the search had 2.97) and the integrated search ran again. Now the
    paper path itself is returned, re-simulates to its re-timed travel time, and passes the
    independent check of the envelope."""
    scenario = load_scenario("two-pits-passage")
    case = scenario.case(planners=["hybrid_astar"])
    params = {**case.planners[0].params, "anytime": False, "weight": 3.0}
    problem = scenario.problem(case)
    result = plan(problem, "hybrid_astar", time_limit_s=300.0, seed=1, planner_params=params,
                  smooth=False)
    assert result.status == "exact", result.reason
    assert result.stats["dynamics"] == "paper"
    assert "fallback" not in result.stats
    assert result.resim_travel_time_s == pytest.approx(result.travel_time_s, rel=1e-6)
    _assert_within_envelope(problem, result)


def test_a_path_the_replay_refuses_gets_one_bounded_retry_with_a_margin(monkeypatch):
    """Where re-timing still refuses (here: made to refuse the paper path and the integrated
    fallback's), the planner searches once more with a margin instead of answering "no
    path"; that path is re-timed and re-simulated with the true vehicle."""
    from ompl_terrain.ompl_glue.problem import TerrainProblem
    from ompl_terrain.planners import hybrid_astar

    kw = {"width_m": 60.0, "height_m": 40.0, "wall_x_m": 30.0, "gap_width_m": 8.0}
    poses = synthetic.wall_with_gap_poses(**kw)
    problem = TerrainProblem(synthetic.wall_with_gap(**kw), None, poses["start"],
                             poses["goal"])
    calls = []
    real = hybrid_astar.retime

    def refusing(*args, **kwargs):
        calls.append(args[1])  # the vehicle it replays with
        segments, why = real(*args, **kwargs)
        return (segments[:3], "drive 3: side force (refused by the test)") \
            if len(calls) <= 2 else (segments, why)

    monkeypatch.setattr(hybrid_astar, "retime", refusing)
    params = {"anytime": False}
    result = plan(problem, "hybrid_astar", time_limit_s=300.0, seed=1, planner_params=params,
                  smooth=False)
    assert result.status == "exact", result.reason
    assert result.stats["replay_retry"] == "margin"
    assert result.stats["refused_attempt"]["retime_failure"].startswith("drive 3")
    assert len(calls) == 3 and all(v is problem.vehicle for v in calls)
    assert result.resim_travel_time_s == pytest.approx(result.travel_time_s, rel=1e-6)
    # Off: the refusal is the answer (no path, with the reason), as before.
    monkeypatch.setattr(hybrid_astar, "retime", refusing)
    calls.clear()
    refused = plan(problem, "hybrid_astar", time_limit_s=300.0, seed=1, smooth=False,
                   planner_params={**params, "replay_retry": False})
    assert refused.status != "exact"
    assert "refused by the test" in (refused.reason or "")


def test_retime_repair_always_repairs_a_weight_one_path_instead_of_searching_again(data_dir):
    """ISPRS samp53 with surfaces, one search at weight 1: its paper path does not replay
    (a speed it misjudged). By default (``"weighted"``) the integrated fallback searches
    again; with ``"always"`` (the mosaic planner's legs) re-timing brakes the arc before and
    the one search's path is the answer, re-simulated with the true vehicle, within the
    envelope, and no more than 1 % slower than the fallback's."""
    scenario = load_scenario("examples/isprs-samp53-surfaces")
    case = scenario.case(planners=["hybrid_astar"])
    problem = scenario.problem(case)
    params = {**case.planners[0].params, "anytime": False}
    by_mode = {mode: plan(problem, "hybrid_astar", time_limit_s=300.0, seed=1, smooth=False,
                          planner_params={**params, "retime_repair": mode})
               for mode in ("weighted", "always")}
    fallback, repaired = by_mode["weighted"], by_mode["always"]
    assert fallback.status == repaired.status == "exact"
    assert fallback.stats["weight"] == repaired.stats["weight"] == 1.0
    assert fallback.stats.get("fallback") == "integrated"
    assert "fallback" not in repaired.stats and repaired.stats["dynamics"] == "paper"
    assert repaired.stats["retime_inserted_brakes"] > 0
    assert repaired.resim_travel_time_s == pytest.approx(repaired.travel_time_s, rel=1e-6)
    assert repaired.resim_travel_time_s <= 1.01 * fallback.resim_travel_time_s
    _assert_within_envelope(problem, repaired)
    with pytest.raises(ProblemError, match="retime_repair"):
        plan(problem, "hybrid_astar", planner_params={**params, "retime_repair": True})
