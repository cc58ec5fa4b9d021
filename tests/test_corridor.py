"""Hierarchical planning (issue 14): the coarse grid, the band of near-fastest coarse routes,
and a corridor round it that widens until it holds the route."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ompl_terrain as ot
from ompl_terrain.ompl_glue.problem import TerrainProblem
from ompl_terrain.planners import corridor
from ompl_terrain.terrain.map import TerrainMap
from ompl_terrain.vehicle.params import VehicleParams


def test_coarse_grid_averages_valid_cells_and_counts_free_ones():
    elevation = np.arange(36, dtype=float).reshape(6, 6)
    obstacle = np.zeros((6, 6), bool)
    obstacle[0:3, 3:6] = True  # block (0, 1): all obstacles
    obstacle[3, 0] = True  # block (1, 0): 1 of 9 blocked
    valid = np.ones((6, 6), bool)
    valid[5, 5] = False  # block (1, 1): its mean leaves the invalid cell out
    terrain = TerrainMap(elevation, obstacle, valid, 1.0)
    z, passable = corridor.coarse_grid(terrain, 3)
    assert z[0, 0] == pytest.approx(elevation[0:3, 0:3].mean())
    assert z[1, 1] == pytest.approx(elevation[3:6, 3:6][valid[3:6, 3:6]].mean())
    assert passable.tolist() == [[True, False], [True, True]]


def test_partial_blocks_at_the_edges_count_their_own_cells():
    terrain = TerrainMap(np.zeros((5, 7)), np.zeros((5, 7), bool), np.ones((5, 7), bool), 1.0)
    z, passable = corridor.coarse_grid(terrain, 4)
    assert z.shape == (2, 2) and passable.all()


def test_coarse_grid_is_the_per_block_share_and_mean():
    """Each block, partial ones at the edges included, against a loop over its own cells:
    passable when at least COARSE_FREE_SHARE of its cells are valid and free, the mean
    height of its valid cells."""
    rng = np.random.default_rng(11)
    rows, cols, factor = 23, 30, 4
    elevation = rng.uniform(100.0, 110.0, (rows, cols))
    obstacle = rng.random((rows, cols)) < 0.7
    valid = rng.random((rows, cols)) > 0.2
    valid[20:, 28:] = True
    obstacle[20:, 28:] = [[False, False], [True, True], [True, True]]  # 2 of 6 cells free
    terrain = TerrainMap(elevation, obstacle, valid, 1.0)
    z, passable = corridor.coarse_grid(terrain, factor)
    assert z.shape == passable.shape == (6, 8)
    for bi in range(6):
        for bj in range(8):
            block = (slice(factor * bi, factor * bi + factor),
                     slice(factor * bj, factor * bj + factor))
            cells = valid[block].size
            free = (valid[block] & ~obstacle[block]).sum()
            assert passable[bi, bj] == (free >= corridor.COARSE_FREE_SHARE * cells)
            if valid[block].any():
                assert z[bi, bj] == pytest.approx(elevation[block][valid[block]].mean(),
                                                  abs=1e-9)
    assert passable[5, 7]  # (2 of its own 6 cells: 1/3; of a whole block's 16, 1/8)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 23), st.integers(2, 23), st.integers(1, 6), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([0.0, 0.2, 0.95]), st.sampled_from([0.0, 0.3]))
def test_coarse_grid_is_its_definition_block_by_block(rows, cols, factor, seed, invalid,
                                                      obstacles):
    """As above over random shapes and factors, with every cell valid (the blocks tiling the
    map or not: the shortcuts without padding, masking or counting), some, or almost none,
    and obstacles or none (the shortcut of the free count): the mean elevation of each
    block's valid cells (of its edge-filled cells when none is)."""
    rng = np.random.default_rng(seed)
    elevation = rng.normal(100.0, 30.0, (rows, cols))
    obstacle = rng.random((rows, cols)) < obstacles
    valid = rng.random((rows, cols)) >= invalid
    valid[0, 0] = True  # (a map has a valid cell)
    terrain = TerrainMap(elevation, obstacle, valid, 1.0)
    z, passable = corridor.coarse_grid(terrain, factor)
    assert z.shape == passable.shape == (-(-rows // factor), -(-cols // factor))
    # (np.pad's edge cells where a partial block has no valid cell)
    padded = np.pad(terrain.elevation_m, ((0, factor), (0, factor)), mode="edge")
    for bi in range(z.shape[0]):
        for bj in range(z.shape[1]):
            block = np.s_[bi * factor:(bi + 1) * factor, bj * factor:(bj + 1) * factor]
            cells = terrain.valid[block]
            want = terrain.elevation_m[block][cells].mean() if cells.any() else \
                padded[bi * factor:(bi + 1) * factor, bj * factor:(bj + 1) * factor].mean()
            assert z[bi, bj] == pytest.approx(want, rel=1e-12)
            free = (terrain.valid & ~terrain.obstacle)[block]
            assert passable[bi, bj] == (free.sum() >= corridor.COARSE_FREE_SHARE * free.size)


def _walled_map(gap_m: float) -> tuple[TerrainMap, tuple[float, float, float], tuple[float, float]]:
    """160 m x 120 m of flat ground, 1 m cells, a wall along x = 80 m from y = 0 to 110 m
    with a gap of ``gap_m`` at y = 60 m: the straight line from (20, 60) to (140, 60) runs
    through the gap; around the wall, the way is by its north end."""
    rows, cols = 120, 160
    obstacle = np.zeros((rows, cols), bool)
    obstacle[0:110, 80] = True
    half = int(round(gap_m / 2))
    if gap_m > 0:
        obstacle[60 - half:60 - half + max(1, int(round(gap_m))), 80] = False
    terrain = TerrainMap(np.zeros((rows, cols)), obstacle, np.ones((rows, cols), bool), 1.0,
                         name="walled")
    return terrain, (20.5, 60.5, 0.0), (140.5, 60.5)


def test_the_coarse_band_goes_through_a_gap_the_fine_grid_has():
    terrain, start, goal = _walled_map(gap_m=1.0)
    found = corridor.coarse_route_times(terrain, VehicleParams(), start[:2], goal, cell_m=4.0)
    assert found is not None
    through_s, best_s, factor = found
    assert factor == 4
    band = through_s <= 1.02 * best_s
    # Straight through: a 1 m gap leaves 3 of 4 cells of its coarse block free.
    rows = np.nonzero(band.any(axis=1))[0] * factor + factor / 2
    assert np.abs(rows - 60.5).max() < 8.0
    mask = corridor.corridor_mask(terrain, band, factor, 8.0, (start[:2], goal))
    assert mask[60, 20] and mask[60, 140] and not mask[100, 80]


def test_the_band_holds_the_routes_within_its_margin():
    """Flat ground, a wall across with a 5 m gap in the middle and open ends: the straight
    way through the gap is the fastest, the ways round the ends are about 21 % longer in a
    straight line (a little more on the 8-connected grid). ``through_s`` at a block is the
    fastest route through it, between the straight legs' time at v_max and 10 % above; a
    5 % band holds the gap and not the ends, a 40 % band holds the ends too."""
    rows, cols = 120, 200
    obstacle = np.zeros((rows, cols), bool)
    obstacle[8:112, 100] = True
    obstacle[58:63, 100] = False
    terrain = TerrainMap(np.zeros((rows, cols)), obstacle, np.ones((rows, cols), bool), 1.0)
    start, goal = (20.5, 60.5), (180.5, 60.5)
    vehicle = VehicleParams()
    through_s, best_s, factor = corridor.coarse_route_times(terrain, vehicle, start, goal, 4.0)
    # The steady full-torque speed on flat ground (drive force against rolling resistance
    # and drag), capped at v_max: the coarse grid's speed there.
    rolling_n = vehicle.mass_kg * vehicle.gravity_m_s2 * vehicle.rolling_resistance_m \
        / vehicle.wheel_radius_m
    vmax = min(vehicle.max_speed_m_s,
               math.sqrt((vehicle.drive_force_n - rolling_n) / vehicle.drag_kg_per_m))
    assert best_s == pytest.approx(160.0 / vmax, rel=0.02)
    north_end = (100.0, 116.0)
    legs_s = (math.dist(start, north_end) + math.dist(north_end, goal)) / vmax
    at_end = through_s[int(north_end[1]) // factor, int(north_end[0]) // factor]
    assert legs_s * 0.98 <= at_end <= 1.1 * legs_s
    gap = (int(60.5) // factor, int(100.5) // factor)
    end = (int(north_end[1]) // factor, int(north_end[0]) // factor)
    band5 = through_s <= 1.05 * best_s
    band40 = through_s <= 1.4 * best_s
    assert band5[gap] and not band5[end]
    assert band40[gap] and band40[end]


def test_a_corridor_that_holds_no_route_widens_until_it_does():
    # The 1 m gap lets the reference point through but not the 1.4 m-wide body: the search
    # exhausts the straight corridor, and finds the way round the wall's north end (35 %
    # longer than through the gap) once the corridor is wide enough to hold it.
    terrain, start, goal = _walled_map(gap_m=1.0)
    problem = TerrainProblem(terrain, VehicleParams(), start, goal)
    result = ot.plan(problem, "hybrid_astar", time_limit_s=600.0, seed=0,
                     planner_params={"corridor_min_map_cells": 0, "corridor_half_width_m": 8.0,
                                     "corridor_cell_m": 4.0, "anytime": False})
    assert result.status == "exact", result.reason
    # Exhausted in the 8 m and 16 m corridors (the gap), then wide enough for the way round
    # (a corridor that would cover the whole map is the whole map: None).
    assert result.stats["corridor_widened"] >= 2
    width = result.stats["corridor_half_width_m"]
    assert width is None or width >= 64.0 - 1e-9
    # Independently of the planner's own checks: the re-simulated path passes the wall's
    # line (x = 80 m) only north of its end (y > 110 m), never through the gap.
    x, y = np.asarray(result.x), np.asarray(result.y)
    crossing = np.nonzero(np.diff(np.sign(x - 80.5)) != 0)[0]
    assert crossing.size >= 1
    assert (y[crossing] > 110.0).all()


def test_the_corridor_is_off_on_small_maps_and_when_its_width_is_zero():
    terrain, start, goal = _walled_map(gap_m=4.0)
    vehicle = VehicleParams()
    regions = list(corridor.corridors(terrain, vehicle, start[:2], goal, 64.0, 8.0,
                                      min_map_cells=10**9))
    assert regions == [(None, None)]
    regions = list(corridor.corridors(terrain, vehicle, start[:2], goal, 0.0, 8.0, 0))
    assert regions == [(None, None)]
    regions = list(corridor.corridors(terrain, vehicle, start[:2], goal, 16.0, 4.0, 0))
    widths = [w for w, _ in regions]
    # Doubling until a corridor would cover the map (here at 64 m), then the whole map.
    assert widths == [16.0, 32.0, None]
    assert all(not mask.all() for _, mask in regions[:-1])
    assert regions[0][1].sum() < regions[1][1].sum()


def test_a_wide_gap_is_planned_inside_the_first_corridor():
    terrain, start, goal = _walled_map(gap_m=6.0)
    problem = TerrainProblem(terrain, VehicleParams(), start, goal)
    result = ot.plan(problem, "hybrid_astar", time_limit_s=600.0, seed=0,
                     planner_params={"corridor_min_map_cells": 0, "corridor_half_width_m": 8.0,
                                     "corridor_cell_m": 4.0})
    assert result.status == "exact", result.reason
    assert result.stats["corridor_widened"] == 0
    assert result.stats["corridor_cell_share"] < 0.25
    assert result.path_length_2d_m < 1.1 * math.dist(start[:2], goal)
