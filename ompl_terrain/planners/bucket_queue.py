"""A bucket queue for the grid heuristics' backward Dijkstra: O(1) pushes and pops, and the
same costs as a binary heap, bit for bit.

Dial's idea with buckets no wider than the shortest edge (Dinitz 1978; Cherkassky, Goldberg
and Radzik, "Shortest paths algorithms: theory and experimental evaluation", Math.
Programming 73, 1996, §3.4): bucket k holds the cells whose tentative cost lies in
``[k w, (k + 1) w)``. When bucket k is reached every cell in it is final, in any order: a
cell's best predecessor costs at least one edge, so at least ``w``, less, and lies in an
earlier bucket, already scanned. Each cell's cost is then the minimum of the same sums
``cost[u] + t(u, c)`` over the same predecessors as with a heap, so the grids do not change.
The heap's ``log n`` per pop was most of a grid's time (1.5 pushes per cell on the 1 km
``slovenia_hill``); the buckets cut the steady-state grid there by about 40 %.

Entries are a singly linked list per bucket in two ``int32`` pools (``node_of``,
``next_of``), 8 bytes per push. A cell improved twice is pushed twice (lazy deletion): the
stale entry is skipped when popped because the cell is already final. The bucket array
grows with the largest cost pushed, 4 bytes per bucket; the searches push no cost at or
beyond the queue's ``max_cost_s`` (such cells stay unreached): ``MAX_COST_S``, or less where
that many buckets would take more than 16 bytes per cell (a fine map with fast ground), so
the array stays within the pools' own size whatever the map's speeds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

Q_BUCKET = 0
"""``state`` slot: the bucket being scanned."""
Q_USED = 1
"""``state`` slot: pool entries used."""
Q_PENDING = 2
"""``state`` slot: entries pushed and not popped (0: the search is finished)."""

MAX_COST_S = 1.0e6
"""Cost ceiling (s, 11.6 days of driving): the searches leave a cell that costs this much or
more unreached (infinite), as the guidance grids' ``UNREACHABLE_GUIDANCE_S`` treats it."""

BUCKETS_PER_CELL = 4
"""At most this many buckets per cell (plus 1024): 16 bytes per cell, the pools' own size.
With 0.2 s buckets (1 m cells, 5 m/s) a 1 km map's ceiling stays at 10⁶ s; a 200 x 200 map's
is 3.2 x 10⁴ s, nine hours of driving."""


class BucketQueue:
    """The queue's arrays: ``heads[k]`` the first entry of bucket k (-1: empty), the pools
    ``node_of``/``next_of`` (capacity ``8 n + 16``: a cell is pushed at most once per
    neighbour that becomes final; ``np.empty``, so only the entries used become resident)
    and ``state`` (``Q_*``). ``width_s`` must not exceed the shortest edge's cost."""

    def __init__(self, n_nodes: int, width_s: float, first_node: int) -> None:
        capacity = 8 * n_nodes + 16
        if capacity >= 2 ** 31:
            raise ValueError(f"a grid of {n_nodes} cells is too large for the bucket queue's "
                             f"int32 entries (at most {(2 ** 31 - 17) // 8} cells)")
        if not width_s > 0.0:
            raise ValueError(f"bucket width must be > 0 s, got {width_s}")
        self.width_s = float(width_s)
        self.max_cost_s = min(MAX_COST_S, (BUCKETS_PER_CELL * n_nodes + 1024) * self.width_s)
        """Costs at or beyond this (s) are not pushed: the cell stays unreached."""
        self.heads = np.full(1024, -1, dtype=np.int32)
        self.node_of = np.empty(capacity, dtype=np.int32)
        self.next_of = np.empty(capacity, dtype=np.int32)
        self.state = np.array([0, 1, 1], dtype=np.int64)
        self.node_of[0] = first_node
        self.next_of[0] = -1
        self.heads[0] = 0

    @property
    def pending(self) -> int:
        """Entries still queued (0: the search has finished)."""
        return int(self.state[Q_PENDING])


@njit(cache=True, inline="always")
def bucket_push(heads: np.ndarray, node_of: np.ndarray, next_of: np.ndarray,
                state: np.ndarray, inv_width_per_s: float, cost_s: float, node: int
                ) -> np.ndarray:
    """Queue ``node`` at ``cost_s`` (below the queue's ``max_cost_s``; never below the
    bucket being scanned); returns ``heads``, reallocated when it had to grow."""
    k = int(cost_s * inv_width_per_s)
    if k < state[Q_BUCKET]:
        k = state[Q_BUCKET]  # (rounding at a bucket's edge: this bucket is still open)
    if k >= heads.size:
        grown = np.full(max(2 * heads.size, k + 1), -1, dtype=np.int32)
        for q in range(heads.size):  # (a loop: a slice copy compiles numba's shape checks)
            grown[q] = heads[q]
        heads = grown
    used = state[Q_USED]
    node_of[used] = node
    next_of[used] = heads[k]
    heads[k] = used
    state[Q_USED] = used + 1
    state[Q_PENDING] += 1
    return heads


@njit(cache=True, inline="always")
def bucket_pop(heads: np.ndarray, node_of: np.ndarray, next_of: np.ndarray,
               state: np.ndarray) -> int:
    """The next node of the lowest non-empty bucket (-1 when the queue is empty). Its
    entry's cost is not kept: the caller reads the cell's own (final) cost."""
    if state[Q_PENDING] == 0:
        return -1
    k = state[Q_BUCKET]
    while heads[k] < 0:
        k += 1
    state[Q_BUCKET] = k
    e = heads[k]
    heads[k] = next_of[e]
    state[Q_PENDING] -= 1
    return node_of[e]
