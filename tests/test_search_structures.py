"""The search's open set (packed 4-ary heap) and state table (paged dense keys) against
plain-Python oracles: sorting, and a dict from key to value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from ompl_terrain.planners import open_set
from ompl_terrain.planners.search_core import NODE_DTYPE
from ompl_terrain.planners.state_table import (
    EMPTY,
    StateTable,
    TableLayout,
    claim_slot,
    find_slot,
    key_parts,
)
from ompl_terrain.terrain.prefetch import prefetch


def test_heap_pops_in_f_then_node_order():
    rng = np.random.default_rng(3)
    n = 5000
    f = rng.uniform(0.0, 300.0, n)
    f[::7] = 12.5  # ties, broken by node index
    f[0] = 0.0
    heap = np.empty(n, dtype=np.uint64)
    size = 0
    for node in range(n):
        size = open_set.push(heap, size, open_set.make_key(float(f[node]), node))
    popped = []
    while size:
        key, size = open_set.pop(heap, size)
        popped.append(open_set.node_of(key))
    expected = sorted(range(n), key=lambda i: (np.float32(f[i]), i))
    assert popped == expected


def test_heap_interleaved_push_pop_matches_sorted_oracle():
    rng = np.random.default_rng(5)
    heap = np.empty(4096, dtype=np.uint64)
    size = 0
    oracle: list[tuple[np.float32, int]] = []
    node = 0
    for _ in range(3000):
        if oracle and rng.random() < 0.4:
            key, size = open_set.pop(heap, size)
            oracle.sort()
            assert open_set.node_of(key) == oracle.pop(0)[1]
        else:
            fv = float(rng.uniform(0.0, 1e6))
            size = open_set.push(heap, size, open_set.make_key(fv, node))
            oracle.append((np.float32(fv), node))
            node += 1
    assert size == len(oracle)


def test_heap_key_orders_like_float32():
    # Keys order as (float32(f), node): f rounded to float32 only, infinity last.
    keys = [open_set.make_key(v, 1) for v in (0.0, 1e-30, 1.0, 1.0 + 1e-6, 150.0, 1e6,
                                                math.inf)]
    assert keys == sorted(keys)
    assert open_set.make_key(2.0, 5) < open_set.make_key(2.0, 6) < open_set.make_key(2.5, 0)


@pytest.mark.parametrize("shape, velocity_key", [((37, 53), False), ((300, 300), False),
                                                 ((20, 9), True)])
def test_state_table_is_a_map_from_keys(shape, velocity_key):
    """Random inserts and lookups agree with a dict; untouched keys are empty; pages are
    allocated only for tiles that were touched."""
    layout = TableLayout.for_map(shape, 72, velocity_key)
    assert layout.page_keys <= 16384 or layout.tile_shift == 0
    table = StateTable(layout, initial_pages=1)
    lay = layout.as_array()
    rng = np.random.default_rng(11)
    oracle: dict[tuple[int, int, int], int] = {}
    pages = 0
    for value in range(4000):
        i = int(rng.integers(0, shape[0]))
        j = int(rng.integers(0, shape[1]))
        local = int(rng.integers(0, layout.keys_per_cell))
        table.ensure(pages + 1)
        slot, pages = claim_slot(table.tile_dir, lay, pages, i, j, local)
        table.pool[slot] = value
        oracle[(i, j, local)] = value
    touched_tiles = {(i >> layout.tile_shift, j >> layout.tile_shift) for i, j, _ in oracle}
    assert pages == len(touched_tiles)
    for (i, j, local), value in oracle.items():
        assert table.pool[find_slot(table.tile_dir, lay, i, j, local)] == value
    for _ in range(2000):
        key = (int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1])),
               int(rng.integers(0, layout.keys_per_cell)))
        if key in oracle:
            continue
        slot = find_slot(table.tile_dir, lay, *key)
        assert slot == -1 or table.pool[slot] == EMPTY


def test_key_parts_bins_heading_direction_and_speed():
    res = 1.0
    i, j, local = key_parts(12.7, 3.2, 0.0, 0.0, 1, res, 72, 0.0)
    assert (i, j, local) == (3, 12, 1)
    # Headings wrap: -5 deg is bin 71, 360 deg is bin 0; reverse has the even index.
    assert key_parts(0.5, 0.5, math.radians(-2.5), 0.0, -1, res, 72, 0.0)[2] == 71 * 2
    assert key_parts(0.5, 0.5, 2.0 * math.pi, 0.0, 1, res, 72, 0.0)[2] == 1
    # With a 0.5 m/s bin, 1.2 m/s is bin 2 of 64.
    assert key_parts(0.5, 0.5, 0.0, 1.2, 1, res, 72, 0.5)[2] == 1 * 64 + 2


# --- map clearance: skipping cell checks far from blocked cells -------------------------------
def test_clearance_is_the_distance_to_the_nearest_blocked_cell_or_the_edge():
    from ompl_terrain.terrain.obstacles import clearance_m

    rng = np.random.default_rng(11)
    rows, cols, res = 17, 23, 0.5
    obstacle = rng.random((rows, cols)) > 0.97
    valid = rng.random((rows, cols)) > 0.02
    got = clearance_m(obstacle, valid, res)
    # Oracle: brute force over every blocked cell centre, the ring just outside the map included.
    blocked = [(i, j) for i in range(-1, rows + 1) for j in range(-1, cols + 1)
               if not (0 <= i < rows and 0 <= j < cols) or obstacle[i, j] or not valid[i, j]]
    b = np.array(blocked, dtype=float)
    for i in range(rows):
        for j in range(cols):
            want = res * np.sqrt(((b - (i, j)) ** 2).sum(axis=1)).min()
            assert got[i, j] == pytest.approx(want, rel=1e-6), (i, j)
    assert got.dtype == np.float32 and got.shape == (rows, cols)


def test_skipping_cell_checks_by_clearance_changes_no_result(monkeypatch):
    """The search with the clearance shortcut and the search that checks every substep (zero
    clearance everywhere) expand the same nodes and return the same path, next to obstacles,
    invalid cells and the map edge, in both dynamics modes."""
    from ompl_terrain.planners.search import HybridAStarSearch, SearchConfig
    from ompl_terrain.terrain.map import TerrainMap
    from ompl_terrain.terrain.synthetic import wall_with_gap, wall_with_gap_poses
    from ompl_terrain.vehicle.params import VehicleParams

    base = wall_with_gap(width_m=60.0, height_m=40.0, wall_x_m=30.0, gap_width_m=5.0)
    valid = base.valid.copy()
    valid[30:34, 40:44] = False
    terrain = TerrainMap(base.elevation_m, base.obstacle, valid, base.resolution_m)
    poses = wall_with_gap_poses(width_m=60.0, height_m=40.0, wall_x_m=30.0, gap_width_m=5.0)
    assert (terrain.clearance_m() > 2.0 + math.sqrt(2.0)).any()   # the shortcut is taken
    for dynamics in ("paper", "integrated"):
        def run(dynamics=dynamics):
            search = HybridAStarSearch(terrain, VehicleParams(), poses["start"], poses["goal"],
                                       config=SearchConfig(heuristic="eq16", dynamics=dynamics))
            out = search.run()
            return out.status, search.statistics(), [s.end_state for s in out.segments]

        fast = run()
        monkeypatch.setattr(TerrainMap, "clearance_m",
                            lambda self: np.zeros(self.shape, dtype=np.float32))
        checked = run()
        monkeypatch.undo()
        assert fast[0] == checked[0] == "exact"
        for key in ("expanded_nodes", "generated_children", "pruned_obstacle",
                    "pruned_off_map", "pruned_invalid_cell"):
            assert fast[1][key] == checked[1][key], key
        assert fast[1]["pruned_obstacle"] > 0
        assert fast[2] == checked[2]


@njit(cache=False)
def _sum_with_prefetch(values: np.ndarray, records: np.ndarray, order: np.ndarray,
                       ahead: int) -> tuple[float, float]:
    """A gather in ``order``, hinting ``ahead`` places early (beyond the end too)."""
    total = 0.0
    total_g = 0.0
    for k in range(order.shape[0]):
        prefetch(values, order[k] + ahead * 1000)  # far outside the array near the end
        prefetch(records, order[min(k + ahead, order.shape[0] - 1)])
        total += values[order[k]]
        total_g += records[order[k]].g
    return total, total_g


def test_prefetch_is_a_hint_that_changes_no_value():
    # The search's cache hints (terrain.prefetch): the gather is the plain one, bit for bit,
    # whatever the hints' addresses (a prefetch never faults, even off the array's end).
    rng = np.random.default_rng(11)
    values = rng.uniform(-1.0, 1.0, 50_000)
    records = np.zeros(values.shape[0], dtype=NODE_DTYPE)
    records["g"] = values[::-1]
    order = rng.permutation(values.shape[0])
    for ahead in (0, 4, 64):
        total, total_g = _sum_with_prefetch(values, records, order, ahead)
        assert total == _plain_sum(values[order])
        assert total_g == _plain_sum(records["g"][order])


def _plain_sum(xs: np.ndarray) -> float:
    total = 0.0
    for v in xs.tolist():
        total += v
    return total
