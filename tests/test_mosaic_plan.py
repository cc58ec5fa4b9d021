"""The out-of-core planner (run/mosaic_plan.py) on a small synthetic mosaic of four tiles:
one window gives the whole-map planner's path; legs give a path that re-simulates into the
goal over the whole map, across the tile seams, inside the envelope by an independent check;
a budget too small is a clear error before anything is read."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from envelope_check import envelope_report, limits
from tile_sets import X0, Y0, cut_tiles, north_up, write_tif

from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners import legs
from ompl_terrain.planners.coarse_route import coarse_route, descend
from ompl_terrain.run.mosaic_plan import MemoryBudgetError, MosaicSettings, plan_mosaic
from ompl_terrain.run.plan import plan
from ompl_terrain.run.resimulate import resimulate
from ompl_terrain.terrain.memory_limit import cgroup_available_bytes, memory_limit_bytes
from ompl_terrain.terrain.overview import decimated_view
from ompl_terrain.terrain.raster import load_geotiff
from ompl_terrain.vehicle.params import VehicleParams

N = 400                             # cells a side, 1 m
ROW_EDGES, COL_EDGES = (0, 150, N), (0, 230, N)
START = (X0 + 20.5, Y0 - 380.5, 0.8)  # (m, CRS; rad) south-west, toward the north-east
GOAL = (X0 + 380.5, Y0 - 20.5)
GiB = 2**30
FIRST_PATH = {"anytime": False}


@pytest.fixture(scope="module")
def mosaic(tmp_path_factory):
    """``(whole raster, tile folder, cache folder)``: gentle hills, and the same cut in four
    tiles of different sizes."""
    root = tmp_path_factory.mktemp("mosaic_plan")
    yy, xx = np.mgrid[0:N, 0:N].astype(float)
    z = (300.0 + 4.0 * np.sin(xx / 70.0) * np.cos(yy / 55.0) + 0.01 * xx).astype(np.float32)
    t = north_up(res=1.0)
    whole = write_tif(root / "whole.tif", z, t)
    cut_tiles(root / "tiles", z, ROW_EDGES, COL_EDGES, transform=t)
    return whole, root / "tiles", root / "cache"


def local(terrain, xy):
    return xy[0] - terrain.origin_x_m, xy[1] - terrain.origin_y_m


def test_one_window_plan_is_the_whole_map_planners(mosaic):
    whole, tiles, cache = mosaic
    # A pad that reaches past the map: the window is the whole map.
    settings = MosaicSettings(memory_limit_bytes=4 * GiB, pad_m=500.0)
    # First paths: the anytime improvements stop at a wall-clock limit (under load the two
    # plans would stop at different improvements).
    mp = plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1,
                     planner_params=FIRST_PATH)
    assert mp.single_window and mp.tiles_read == 4
    terrain = load_geotiff(whole)
    problem = TerrainProblem(terrain, VehicleParams(), (*local(terrain, START), START[2]),
                             local(terrain, GOAL))
    ref = plan(problem, "hybrid_astar", seed=1, smooth=False, planner_params=FIRST_PATH)
    got = mp.result
    assert ref.status == got.status == "exact", (ref.reason, got.reason)
    assert mp.frame.shape == terrain.shape
    assert (mp.frame.origin_x_m, mp.frame.origin_y_m) == (terrain.origin_x_m,
                                                          terrain.origin_y_m)
    np.testing.assert_allclose(got.states, ref.states, atol=1e-9)
    assert got.resim_travel_time_s == pytest.approx(ref.resim_travel_time_s, rel=1e-9)


def test_a_plan_on_the_prepared_mosaic_is_the_whole_map_planners(mosaic, tmp_path):
    """With every tile's gradient bounds cached (prepare), the window copies them in; the
    path is still the whole-map planner's, state for state."""
    from ompl_terrain.bench.prepare import prepare_tiles
    from ompl_terrain.run.gradient_radii import search_radii
    from ompl_terrain.run.mosaic_plan import grids_folder
    from ompl_terrain.terrain.tile_products import grid_tasks

    whole, tiles, _cache = mosaic
    cache = tmp_path / "cache"
    radii = search_radii(VehicleParams(), 1.0)
    prepare_tiles(grid_tasks(tiles, radii, grids_folder(cache)))
    settings = MosaicSettings(memory_limit_bytes=4 * GiB, pad_m=500.0)
    mp = plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1,
                     planner_params=FIRST_PATH)
    assert mp.single_window and mp.grid_tiles_assembled == 4 * len(radii)  # (every tile)
    terrain = load_geotiff(whole)
    problem = TerrainProblem(terrain, VehicleParams(), (*local(terrain, START), START[2]),
                             local(terrain, GOAL))
    ref = plan(problem, "hybrid_astar", seed=1, smooth=False, planner_params=FIRST_PATH)
    assert ref.status == mp.result.status == "exact"
    np.testing.assert_allclose(mp.result.states, ref.states, atol=1e-9)


@pytest.fixture(scope="module")
def in_legs(mosaic):
    _whole, tiles, cache = mosaic
    settings = MosaicSettings(memory_limit_bytes=4 * GiB, force_legs=True, leg_m=150.0,
                              lookahead_m=60.0, pad_m=40.0, min_leg_m=40.0)
    return plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1)


def test_legs_give_a_path_that_re_simulates_into_the_goal_over_the_whole_map(mosaic, in_legs):
    whole, _tiles, _cache = mosaic
    mp = in_legs
    r = mp.result
    assert r.status == "exact", r.reason
    assert not mp.single_window and len(mp.legs) >= 3
    assert mp.peak_window_cells < N * N / 2  # no leg read more than half the map
    # Independently of the legs' windows: the concatenated controls from the start, over
    # the whole map, in one re-simulation.
    terrain = load_geotiff(whole)
    problem = TerrainProblem(terrain, VehicleParams(), (*local(terrain, START), START[2]),
                             local(terrain, GOAL))
    res = resimulate(problem, r.controls, r.durations, replay_step_s=math.inf)
    assert res.ok and res.reaches_goal, res.reason
    assert res.travel_time_s == pytest.approx(r.resim_travel_time_s, abs=1e-6)
    # The legs' rows are that motion (shifted from the coarse frame to the whole map's).
    dx = mp.frame.origin_x_m - terrain.origin_x_m
    dy = mp.frame.origin_y_m - terrain.origin_y_m
    assert res.dense.shape[0] == r.x.shape[0]
    assert np.abs(res.dense[:, 1] - (r.x + dx)).max() < 1e-6
    assert np.abs(res.dense[:, 2] - (r.y + dy)).max() < 1e-6
    # It crosses both seams of the tiles (a column edge at x = 230 m, a row edge 150 m
    # below the north edge).
    x_m, y_from_north_m = res.dense[:, 1], terrain.height_m - res.dense[:, 2]
    assert x_m.min() < COL_EDGES[1] < x_m.max()
    assert y_from_north_m.min() < ROW_EDGES[1] < y_from_north_m.max()
    # Every join is a stop: the speed is 0 there (to the brakes' 1e-9 s).
    assert np.sum(np.abs(res.boundary_states[1:-1, 3]) < 1e-6) >= len(mp.legs) - 1


def test_legs_path_is_inside_the_envelope_by_the_independent_check(mosaic, in_legs):
    whole, _tiles, _cache = mosaic
    terrain = load_geotiff(whole)
    r = in_legs.result
    vehicle = VehicleParams()

    class Shifted:  # the result's rows in the whole map's local metres
        t, z, yaw, v, steer, torque = r.t, r.z, r.yaw, r.v, r.steer, r.torque
        x = r.x + in_legs.frame.origin_x_m - terrain.origin_x_m
        y = r.y + in_legs.frame.origin_y_m - terrain.origin_y_m

    got = envelope_report(terrain, vehicle, Shifted)
    lim = limits(vehicle)
    assert got["max_pitch_up_deg"] <= lim["pitch_up_deg"] + 0.5
    assert -got["max_pitch_down_deg"] <= lim["pitch_down_deg"] + 0.5
    assert got["max_roll_deg"] <= lim["roll_deg"] + 0.5
    assert got["max_lateral_accel_m_s2"] <= lim["lateral_accel_m_s2"] * (1 + 1e-6)
    assert got["min_wheel_load_fraction"] > 0.0


def test_a_budget_too_small_is_a_clear_error_before_any_window_is_read(mosaic):
    _whole, tiles, cache = mosaic
    settings = MosaicSettings(memory_limit_bytes=2**20, force_legs=True, min_leg_m=40.0)
    with pytest.raises(MemoryBudgetError, match=r"needs [\d,]+ cells of the fine map .* "
                                                r"beyond the memory limit of 1 MB; use a "
                                                r"coarser resolution .*--memory-limit"):
        plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1)


def test_the_coarse_route_goes_through_the_gap_of_a_wall(mosaic, tmp_path):
    _whole, tiles, cache = mosaic
    view = decimated_view(tiles, cache_dir=cache)
    # A wall of obstacle cells across the middle, open in one coarse cell near the east.
    share = np.zeros(view.shape, np.float32)
    mid = view.shape[0] // 2
    share[mid, :] = 1.0
    share[mid, view.shape[1] - 5] = 0.0
    walled = type(view)(**{**view.__dict__, "obstacle_share": share})
    west = (view.origin_x_m + 20.0, view.origin_y_m + 20.0)
    north = (view.origin_x_m + 20.0, view.origin_y_m + view.shape[0] * view.cell_m - 20.0)
    route = coarse_route(walled, VehicleParams(), west, north)
    assert route is not None
    crossing = route.xy[np.argmin(np.abs(route.xy[:, 1] - (view.origin_y_m + (mid + 0.5)
                                                            * view.cell_m)))]
    gap_x = view.origin_x_m + (view.shape[1] - 5 + 0.5) * view.cell_m
    assert crossing[0] == pytest.approx(gap_x, abs=1.5 * view.cell_m)
    share[mid, view.shape[1] - 5] = 1.0  # closed: no route
    assert coarse_route(walled, VehicleParams(), west, north) is None


def test_descent_follows_the_cost_field_to_its_zero():
    cost = np.add.outer(np.arange(5.0), np.arange(5.0))  # 0 at (0, 0)
    path = descend(cost, 4, 4)
    assert path[0] == (4, 4) and path[-1] == (0, 0)
    assert all(cost[b] < cost[a] for a, b in zip(path, path[1:], strict=False))


def test_a_window_is_snapped_to_the_cells_and_clipped_to_the_mosaic():
    clip = (100.0, 200.0, 300.0, 400.0)
    box = legs.padded_box(np.array([[150.3, 250.7], [160.2, 390.1]]), 10.0, clip, 2.0)
    assert box == (140.0, 240.0, 172.0, 400.0)
    assert legs.window_cells(box, 2.0) == 16 * 80
    route = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    s = np.array([0.0, 100.0, 200.0])
    first = legs.leg_plan(route, s, (0.0, 0.0), 0.0, 80.0, 40.0, 5.0, (-50, -50, 150, 150),
                          1.0)
    assert not first.last and first.commit_m == 80.0
    assert first.goal_xy == (100.0, 20.0)
    assert first.window == (-5.0, -5.0, 105.0, 25.0)
    last = legs.leg_plan(route, s, (100.0, 60.0), 160.0, 80.0, 40.0, 5.0,
                         (-50, -50, 150, 150), 1.0)
    assert last.last and last.goal_xy == (100.0, 100.0) and last.commit_m == 200.0


def test_the_memory_budget_reads_cgroup_limits(tmp_path):
    limit, usage = tmp_path / "memory.max", tmp_path / "memory.current"
    limit.write_text("max\n")
    usage.write_text("100\n")
    files = ((str(limit), str(usage)),)
    assert cgroup_available_bytes(files) is None
    limit.write_text(f"{3 * GiB}\n")
    usage.write_text(f"{GiB}\n")
    assert cgroup_available_bytes(files) == 2 * GiB
    assert cgroup_available_bytes(((str(tmp_path / "none"), str(usage)),)) is None
    assert memory_limit_bytes(1500) == 1500 * 2**20
    assert 0 < memory_limit_bytes() < memory_limit_bytes(None, share=1.0) + 2**30
    with pytest.raises(Exception, match="memory limit must be a number of MB > 0"):
        memory_limit_bytes(-1)


def test_cli_plans_a_mosaic_out_of_core(mosaic, tmp_path, monkeypatch, capsys):
    from ompl_terrain.cli import main as cli

    _whole, tiles, cache = mosaic
    monkeypatch.setenv("OMPL_TERRAIN_CACHE_DIR", str(cache))
    out = tmp_path / "out"
    code = cli.main(["plan", "--dtm", str(tiles), "--out-of-core", "--start",
                     f"{START[0]},{START[1]},{math.degrees(START[2])}", "--goal",
                     f"{GOAL[0]},{GOAL[1]}", "--seed", "1", "--out", str(out),
                     "--no-smooth", "--formats", "csv,geojson"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "out of core    one window, 4 tiles read" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["out_of_core"]["single_window"] is True
    assert summary["out_of_core"]["trajectory"].startswith("not assessed")  # (--no-smooth)
    assert summary["result"]["drivable"]["drivable"] is None
    assert summary["result"]["status"] == "exact"
    assert (out / "path.geojson").is_file()


def test_legs_get_a_trajectory_and_a_drivable_verdict_leg_by_leg(mosaic):
    from ompl_terrain.run.drivable import drivable_of

    _whole, tiles, cache = mosaic
    settings = MosaicSettings(memory_limit_bytes=4 * GiB, force_legs=True, leg_m=150.0,
                              lookahead_m=60.0, pad_m=40.0, min_leg_m=40.0)
    mp = plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1,
                     smooth=True)
    r, traj = mp.result, mp.result.trajectory
    assert r.status == "exact", r.reason
    assert traj is not None and traj.stats["legs"] == len(mp.legs) >= 3
    verdict = drivable_of(r)
    assert verdict.drivable is traj.passed  # (assessed: True or False, never None)
    assert np.all(np.diff(traj.t) >= 0.0)  # one clock, leg after leg
    # starts where the plan starts, in the frame's local metres
    assert math.hypot(traj.x[0] - r.x[0], traj.y[0] - r.y[0]) < 1.0
    gx, gy = local(mp.frame, GOAL)
    rep = traj.tracking
    assert rep is not None
    if traj.passed:  # the tracker's closed-loop drive (the propagator) ends in the goal
        assert math.hypot(rep.x[-1] - gx, rep.y[-1] - gy) <= 2.0 + 1e-6
    else:
        assert rep.reason.startswith("leg ") or traj.reason.startswith("leg ")


def test_each_leg_is_re_simulated_once_what_it_reports(mosaic, monkeypatch):
    """A leg's search path (look-ahead included) comes back unreplayed from ``plan``; the
    leg's commit and stop, what it reports, are re-simulated once."""
    import ompl_terrain.run.mosaic_plan as mosaic_plan_module
    import ompl_terrain.run.plan as plan_module

    _whole, tiles, cache = mosaic
    calls = {"plan": 0, "leg": 0}

    def counted(where, fn):
        def wrapper(*args, **kwargs):
            calls[where] += 1
            return fn(*args, **kwargs)
        return wrapper

    monkeypatch.setattr(plan_module, "resimulate", counted("plan", plan_module.resimulate))
    monkeypatch.setattr(mosaic_plan_module, "resimulate",
                        counted("leg", mosaic_plan_module.resimulate))
    settings = MosaicSettings(memory_limit_bytes=4 * GiB, force_legs=True, leg_m=150.0,
                              lookahead_m=60.0, pad_m=40.0, min_leg_m=40.0)
    mp = plan_mosaic(tiles, START, GOAL, VehicleParams(), settings, cache_dir=cache, seed=1,
                     planner_params=FIRST_PATH)
    assert mp.result.status == "exact", mp.result.reason
    assert calls == {"plan": 0, "leg": len(mp.legs)}
