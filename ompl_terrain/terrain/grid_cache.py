"""A byte-bounded store of grids derived from one map (the planners' heuristic grids).

A :class:`~ompl_terrain.terrain.map.TerrainMap` owns one (``terrain.grid_cache``), so every
planner, problem and ``plan()`` call on the same map object shares what was built for it:
repeated runs of one problem in ``compare`` or in a benchmark worker build each grid once.
The keys are the caller's (the planners key by vehicle, goal, tolerance and kind); the map
itself is implied, since the cache lives on it and a map never changes.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable

import numpy as np

DEFAULT_MAX_BYTES = 512 * 2**20
"""Default budget (bytes) of one map's cache: a momentum grid of a 2 km map is 350 MB."""


class GridCache:
    """Least-recently-used grids (``numpy`` arrays, or None) under a byte budget.

    The newest grid is always kept, even alone over the budget (it is in use); older ones go
    first when a new grid would take the total past ``max_bytes``. Safe to share between
    threads: one lock guards the store (a grid is built outside it).
    """

    def __init__(self, max_bytes: int = DEFAULT_MAX_BYTES) -> None:
        if max_bytes < 0:
            raise ValueError(f"GridCache: max_bytes must be >= 0, got {max_bytes}")
        self.max_bytes = int(max_bytes)
        self._grids: OrderedDict[Hashable, np.ndarray | None] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def lookup(self, key: Hashable) -> tuple[bool, np.ndarray | None]:
        """``(True, grid)`` when ``key`` is held (counted as a hit), else ``(False, None)``
        (a miss)."""
        with self._lock:
            if key in self._grids:
                self._grids.move_to_end(key)
                self.hits += 1
                return True, self._grids[key]
            self.misses += 1
            return False, None

    def store(self, key: Hashable, grid: np.ndarray | None) -> None:
        """Keep ``grid`` under ``key``, dropping the least recently used grids to stay within
        the budget (the new one stays whatever its size)."""
        size = _nbytes(grid)
        with self._lock:
            self._grids.pop(key, None)
            while self._grids and self._nbytes() + size > self.max_bytes:
                self._grids.popitem(last=False)
            self._grids[key] = grid

    def get(self, key: Hashable, build: Callable[[], np.ndarray | None]
            ) -> tuple[np.ndarray | None, bool]:
        """``(grid, hit)``: the grid held under ``key``, or ``build()``'s, stored. An
        exception from ``build`` stores nothing."""
        found, grid = self.lookup(key)
        if found:
            return grid, True
        grid = build()
        self.store(key, grid)
        return grid, False

    def clear(self) -> None:
        """Drop every grid (the counters stay)."""
        with self._lock:
            self._grids.clear()

    @property
    def nbytes(self) -> int:
        """Bytes held by the cached grids."""
        with self._lock:
            return self._nbytes()

    def _nbytes(self) -> int:
        return sum(_nbytes(g) for g in self._grids.values())

    def __len__(self) -> int:
        return len(self._grids)

    def __repr__(self) -> str:
        return (f"GridCache({len(self)} grids, {self.nbytes / 2**20:.1f} of "
                f"{self.max_bytes / 2**20:.0f} MiB, {self.hits} hits, {self.misses} misses)")


def _nbytes(grid: np.ndarray | None) -> int:
    return 0 if grid is None else int(grid.nbytes)
