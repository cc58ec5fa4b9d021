"""The search's open set (packed 4-ary heap) and state table (paged dense keys) against
plain-Python oracles: sorting, and a dict from key to value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_terrain.planners import open_set
from ompl_terrain.planners.state_table import (
    EMPTY,
    StateTable,
    TableLayout,
    claim_slot,
    find_slot,
    key_parts,
)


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
