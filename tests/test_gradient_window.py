"""The map's gradient bound over a window of cells (``terrain/gradient_window.py``) is the
whole map's bound there, bit for bit, whatever the window and the map's shape; the guidance
grid and the search that use it over a corridor get the same grid and the same path as with
the whole map's bound."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_terrain.planners.envelope_grid import search_window
from ompl_terrain.planners.heuristics import build_heuristic_grid
from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig
from ompl_terrain.planners.step_tilt import cells_to_check
from ompl_terrain.terrain.gradient_window import gradient_bound_block, window_of, window_size
from ompl_terrain.terrain.map import WHOLE_MAP_SHARE, TerrainMap
from ompl_terrain.vehicle.params import VehicleParams
from ompl_terrain.vehicle.surface import kernel_params


def _map(rows: int, cols: int, seed: int, res: float = 1.0) -> TerrainMap:
    rng = np.random.default_rng(seed)
    z = np.cumsum(rng.normal(0.0, 0.3, (rows, cols)), axis=1) + rng.normal(0, 0.2, (rows, 1))
    return TerrainMap(z, np.zeros((rows, cols), bool), np.ones((rows, cols), bool), res)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 30), st.integers(2, 30), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([0.3, 1.0, 2.5, 4.4, 40.0]), st.data())
def test_a_window_of_the_bound_is_the_whole_maps_bound_there(rows, cols, seed, radius_m, data):
    """Every window of every small map (edges, single cells, windows wider than the
    half-size), radii of a fraction of a cell to more than the map."""
    terrain = _map(rows, cols, seed, res=0.5)
    full = terrain.max_gradient_within(radius_m)
    r0 = data.draw(st.integers(0, rows - 1))
    r1 = data.draw(st.integers(r0 + 1, rows))
    c0 = data.draw(st.integers(0, cols - 1))
    c1 = data.draw(st.integers(c0 + 1, cols))
    block = gradient_bound_block(terrain.elevation_m, terrain.resolution_m,
                                 window_size(radius_m, terrain.resolution_m), (r0, r1, c0, c1))
    np.testing.assert_array_equal(block, full[r0:r1, c0:c1])


def test_the_maps_windowed_bound_is_inf_outside_and_cached():
    terrain = _map(60, 80, 3)
    window = (10, 25, 5, 40)  # (15 x 35 cells: under WHOLE_MAP_SHARE of the map)
    bound = terrain.max_gradient_within(2.6, window)
    full = _map(60, 80, 3).max_gradient_within(2.6)  # (another map object: nothing cached)
    assert not np.array_equal(full[10:25, 5:40], np.zeros((15, 35)))
    np.testing.assert_array_equal(bound[10:25, 5:40], full[10:25, 5:40])
    outside = np.ones(terrain.shape, bool)
    outside[10:25, 5:40] = False
    assert np.isposinf(bound[outside]).all()
    assert terrain.max_gradient_within(2.6, window) is bound
    # A second window of the radius replaces the first (one map-sized array per radius).
    other = terrain.max_gradient_within(2.6, (0, 10, 0, 10))
    np.testing.assert_array_equal(other[:10, :10], full[:10, :10])
    assert terrain.max_gradient_within(2.6, window) is not bound
    # Once the whole map's bound is there, every window gets it; so does a window of more
    # than WHOLE_MAP_SHARE of the map.
    whole = terrain.max_gradient_within(2.6)
    np.testing.assert_array_equal(whole, full)
    assert terrain.max_gradient_within(2.6, window) is whole
    big = (0, 60, 0, math.ceil(WHOLE_MAP_SHARE * 80) + 1)
    np.testing.assert_array_equal(_map(60, 80, 3).max_gradient_within(2.6, big), full)


def test_window_of_a_mask_is_its_box_widened_within_the_grid():
    mask = np.zeros((20, 30), bool)
    assert window_of(mask, 3) is None
    mask[4, 7] = mask[9, 12] = True
    assert window_of(mask, 0) == (4, 10, 7, 13)
    assert window_of(mask, 5) == (0, 15, 2, 18)
    mask[19, 29] = True
    assert window_of(mask, 2) == (2, 20, 5, 30)


def _band_problem() -> tuple[TerrainMap, VehicleParams, np.ndarray]:
    """A rolling 200 m x 160 m map at 1 m with a 6 m mound whose flanks are tilt walls, and a
    band 24 m wide along it (a corridor)."""
    n_rows, n_cols = 160, 200
    y, x = np.mgrid[0:n_rows, 0:n_cols] + 0.5
    z = 2.5 * np.sin(x / 10.0) * np.cos(y / 13.0) + 0.08 * x \
        + 6.0 * np.exp(-((x - 100.0) ** 2 + (y - 76.0) ** 2) / 30.0)
    terrain = TerrainMap(z, np.zeros(z.shape, bool), np.ones(z.shape, bool), 1.0)
    region = np.zeros(z.shape, bool)
    region[68:92, :] = True
    return terrain, VehicleParams(), region


def test_the_corridors_guidance_grid_is_the_one_of_the_whole_maps_bound():
    terrain, vehicle, region = _band_problem()
    p = kernel_params(vehicle, terrain)
    window = window_of(region, 0)
    checks = cells_to_check(terrain, p, window)
    whole = cells_to_check(_band_problem()[0], p)
    r0, r1, c0, c1 = window
    np.testing.assert_array_equal(checks[r0:r1, c0:c1], whole[r0:r1, c0:c1])
    assert checks[r0:r1, c0:c1].any() and not checks[r0:r1, c0:c1].all()
    assert (checks[:r0] == 1).all() and (checks[r1:] == 1).all()  # (checked: no proof there)
    goal = (190.5, 80.5)
    grid = build_heuristic_grid("terrain", terrain, vehicle, goal, 2.0, region=region)
    np.testing.assert_array_equal(
        grid, build_heuristic_grid("terrain", _whole_bound_map(), vehicle, goal, 2.0,
                                   region=region))


def _whole_bound_map() -> TerrainMap:
    """The band map with every bound computed over the whole map (a gradient source that
    hands out the whole map's: a window never applies)."""
    terrain = _band_problem()[0]
    whole = _band_problem()[0]
    return TerrainMap(terrain.elevation_m, terrain.obstacle, terrain.valid, 1.0,
                      gradient_source=lambda _map, radius_m: whole.max_gradient_within(
                          radius_m).copy())


def test_a_corridor_search_with_windowed_bounds_finds_the_same_path():
    """The search's two bound grids over the corridor (inf beyond) against the whole map's:
    the same expansions and the same path, node for node."""
    terrain, vehicle, region = _band_problem()
    goal = (190.5, 80.5)
    grid = build_heuristic_grid("terrain", terrain, vehicle, goal, 2.0, region=region)
    config = SearchConfig(heuristic="terrain", weight=3.0)
    runs = []
    for ground, reg in ((terrain, region), (_whole_bound_map(), None)):
        search = HybridAStarSearch(ground, vehicle, (8.5, 80.5, 0.0), goal, config=config,
                                   heuristic_grid=grid, region=reg)
        runs.append((search, search.run()))
    (windowed, a), (whole, b) = runs
    window = search_window(terrain, vehicle, region, config.primitive_length_m)
    assert window is not None and window[0] > 0 and window[1] < terrain.shape[0]
    assert np.isposinf(windowed.grad_bound).any() and np.isfinite(whole.grad_bound).all()
    assert a.status == b.status == "exact"
    assert windowed.statistics()["expanded_nodes"] == whole.statistics()["expanded_nodes"]
    assert [s.end_state for s in a.segments] == [s.end_state for s in b.segments]
    assert a.cost_s == b.cost_s
