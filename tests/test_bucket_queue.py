"""The grid heuristics' bucket queue: the grids it builds are the shortest paths of the same
graph, solved here independently by scipy's Dijkstra."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ompl_terrain.planners.bucket_queue import MAX_COST_S, BucketQueue, bucket_pop, bucket_push
from ompl_terrain.planners.grid_search import DI, DJ
from ompl_terrain.planners.heuristics import (
    EDGE_ADMISSIBLE,
    EDGE_DISTANCE,
    EDGE_STEADY_SPEED,
    _edge_time_s,
    grid_costs,
    ground_table,
)
from ompl_terrain.vehicle.params import VehicleParams

V = VehicleParams.paper()


def _terrain(seed: int, size: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Random hills with slopes the paper vehicle cannot climb at steady state in places, and
    obstacle blobs."""
    rng = np.random.default_rng(seed)
    z = ndimage.gaussian_filter(rng.normal(0.0, 1.0, (size, size)), 2.0) * 5.0
    passable = ~ndimage.binary_dilation(rng.random((size, size)) > 0.97)
    return np.ascontiguousarray(z), passable.astype(np.uint8)


def _scipy_costs(z: np.ndarray, passable: np.ndarray, res: float, model: int,
                 ground: np.ndarray, gi: int, gj: int) -> np.ndarray:
    """Each step from cell (a, b) into its neighbour (i, j), timed as grid_costs times it,
    reversed (the grids are costs to the goal) and solved by scipy from the goal."""
    rows, cols = z.shape
    vmax = max(V.max_speed_m_s, V.max_reverse_speed_m_s)
    climb = math.tan(V.max_climbable_slope_rad()) if len(ground) == 1 else math.inf
    src, dst, weight = [], [], []
    for i in range(rows):
        for j in range(cols):
            for di, dj in zip(DI, DJ, strict=True):
                a, b = i + int(di), j + int(dj)
                if not (0 <= a < rows and 0 <= b < cols) or not passable[a, b]:
                    continue
                run = res * (math.sqrt(2.0) if di and dj else 1.0)
                k = int(passable[a, b]) - 1
                t = _edge_time_s(model, z[i, j] - z[a, b], run, min(vmax, ground[k, 1]),
                                 V.drive_force_n, V.mass_kg * V.gravity_m_s2, ground[k, 0],
                                 V.drag_kg_per_m, climb, V.mass_kg)
                if math.isfinite(t):
                    src.append(i * cols + j)  # reversed: from the goal side
                    dst.append(a * cols + b)
                    weight.append(t)
    graph = csr_matrix((weight, (src, dst)), shape=(rows * cols, rows * cols))
    return dijkstra(graph, indices=gi * cols + gj).reshape(rows, cols)


@pytest.mark.parametrize("model", [EDGE_DISTANCE, EDGE_STEADY_SPEED, EDGE_ADMISSIBLE])
@pytest.mark.parametrize("seed", [0, 1])
def test_grid_costs_are_scipys_shortest_paths(model, seed):
    z, passable = _terrain(seed)
    gi, gj = 17, 11
    passable[gi, gj] = 1
    got = grid_costs(z, passable, 1.0, V, gi, gj, model)
    want = _scipy_costs(z, passable, 1.0, model, ground_table(V), gi, gj)
    assert np.isfinite(got).sum() > 0.5 * got.size  # (a real test: most cells reached)
    if model == EDGE_STEADY_SPEED:
        assert np.isinf(want).sum() > np.isinf(_scipy_costs(
            z, passable, 1.0, EDGE_DISTANCE, ground_table(V), gi, gj)).sum()  # walls exist
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=1e-12)


def test_grid_costs_with_surface_classes_and_speed_caps():
    """Two ground classes, one capped at 0.7 m/s: buckets stay exact when steps differ in
    speed by a factor of seven (and at a 2 m resolution)."""
    z, passable = _terrain(3)
    passable = np.where(passable > 0, 1 + (np.arange(z.shape[1]) % 7 < 3), 0).astype(np.uint8)
    ground = np.array([[0.02, math.inf], [0.08, 0.7]])
    got = grid_costs(z, passable, 2.0, V, 4, 25, EDGE_STEADY_SPEED, ground=ground)
    want = _scipy_costs(z, passable, 2.0, EDGE_STEADY_SPEED, ground, 4, 25)
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=1e-12)


def test_costs_beyond_the_ceiling_stay_unreached():
    """A corridor of 1 mm/s ground: each 1 m step costs 1000 s, so cells 1000 steps or more
    from the goal would cost 10^6 s or more, and are left infinite (the bucket array would
    otherwise grow with the cost)."""
    z = np.zeros((1, 1500))
    passable = np.ones(z.shape, np.uint8)
    ground = np.array([[0.02, 1e-3]])
    got = grid_costs(z, passable, 1.0, V, 0, 0, EDGE_STEADY_SPEED, ground=ground)[0]
    reached = np.isfinite(got)
    assert reached[:999].all() and not reached[1001:].any()
    np.testing.assert_allclose(got[:999], np.arange(999) * 1000.0, rtol=1e-9)
    assert got[reached].max() < MAX_COST_S


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 50.0), min_size=1, max_size=200), st.floats(0.05, 3.0))
def test_pops_come_in_bucket_order(costs, width):
    """Nodes leave the queue in non-decreasing bucket order, each once per push, whatever
    order they were pushed in (all pushed before the first pop)."""
    queue = BucketQueue(len(costs), width, 0)
    heads = queue.heads
    inv_width = 1.0 / width
    # Node 0 (cost 0) is queued by the constructor; push the others.
    for node, c in enumerate(costs[1:], start=1):
        heads = bucket_push(heads, queue.node_of, queue.next_of, queue.state, inv_width,
                            c, node)
    popped = []
    while (node := bucket_pop(heads, queue.node_of, queue.next_of, queue.state)) >= 0:
        popped.append(node)
    assert sorted(popped) == list(range(len(costs)))
    buckets = [0 if n == 0 else int(costs[n] * inv_width) for n in popped]
    assert buckets == sorted(buckets)
    assert queue.pending == 0
