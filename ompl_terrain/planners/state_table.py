"""The Hybrid-A*'s state table: the best node of each discrete key, or "closed".

A key is (cell row, cell column, heading bin, direction[, velocity bin]). The table is dense
over keys, but allocated in *pages* of ``T x T`` cells on first touch, so its memory grows
with the area the search reaches, not with the map (a 2 km map at 1 m has 576 M keys).

Why not a hash table (the first version): a node's children all land within one primitive
(2 m) of it, so their keys share a few cells. A hash scatters them over a table of hundreds
of megabytes and every lookup is a cache miss; here a cell's keys are one run of memory and
its neighbours sit in the same page. On the bundled quarry (eq. 16, 4.07 M expansions) that
alone took the search from 207 k to 241 k expanded nodes/s, with the same nodes expanded.

Layout: ``tile_dir[tile]`` is the page of a tile of cells (``-1`` until touched), and
``pool[page * page_keys + (cell in tile) * keys_per_cell + key in cell]`` holds a node index,
``EMPTY`` or ``CLOSED``. A closed key needs no node: its children are dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

EMPTY = -1
CLOSED = -2

VELOCITY_BINS = 64
"""Velocity bins per (cell, heading, direction) when the key includes velocity."""

_TARGET_PAGE_KEYS = 16384
"""Upper bound on a page's keys (64 KB of int32): small enough that a sparse frontier does
not allocate much it never uses, large enough that a 2 m primitive mostly stays in a page."""


@dataclass(frozen=True)
class TableLayout:
    """Shape of the paged table for a map and key."""

    keys_per_cell: int
    """Heading bins x 2 directions (x velocity bins when the key includes velocity)."""
    tile_shift: int
    """Tiles are ``2**tile_shift`` cells on a side."""
    tile_cols: int
    """Tiles per map row."""
    n_tiles: int

    @property
    def page_keys(self) -> int:
        return (1 << (2 * self.tile_shift)) * self.keys_per_cell

    @classmethod
    def for_map(cls, shape: tuple[int, int], heading_bins: int, velocity_key: bool
                ) -> TableLayout:
        keys = heading_bins * 2 * (VELOCITY_BINS if velocity_key else 1)
        shift = 0
        while (1 << (2 * (shift + 1))) * keys <= _TARGET_PAGE_KEYS:
            shift += 1
        side = 1 << shift
        rows = -(-shape[0] // side)
        cols = -(-shape[1] // side)
        return cls(keys, shift, cols, rows * cols)

    def as_array(self) -> np.ndarray:
        """``[keys_per_cell, tile_shift, tile_cols, page_keys]`` for the compiled kernels."""
        return np.array([self.keys_per_cell, self.tile_shift, self.tile_cols, self.page_keys],
                        dtype=np.int64)


L_KEYS_PER_CELL = 0
L_TILE_SHIFT = 1
L_TILE_COLS = 2
L_PAGE_KEYS = 3


class StateTable:
    """The growable arrays of the table (Python side); the kernels take ``tile_dir, pool``
    and keep the count of pages in use in the search's counters."""

    def __init__(self, layout: TableLayout, initial_pages: int = 16) -> None:
        self.layout = layout
        self.tile_dir = np.full(layout.n_tiles, -1, dtype=np.int32)
        self.pool = np.full(max(1, initial_pages) * layout.page_keys, EMPTY, dtype=np.int32)

    def capacity_pages(self) -> int:
        return self.pool.shape[0] // self.layout.page_keys

    def ensure(self, pages_needed: int) -> None:
        """Grow the pool (doubling) to hold at least ``pages_needed`` pages."""
        if pages_needed <= self.capacity_pages():
            return
        old_size = self.pool.shape[0]
        new_pages = max(pages_needed, 2 * self.capacity_pages())
        # In place (realloc remaps large blocks instead of copying them); see search._Arrays.
        self.pool.resize(new_pages * self.layout.page_keys, refcheck=False)
        self.pool[old_size:] = EMPTY

    @property
    def nbytes(self) -> int:
        return self.tile_dir.nbytes + self.pool.nbytes


@njit(cache=True, inline="always")
def key_parts(x: float, y: float, yaw: float, v: float, direction: int, res: float,
              heading_bins: int, vbin_m_s: float) -> tuple[int, int, int]:
    """``(row, col, key within the cell)`` of a continuous node (position on the map)."""
    i = int(y / res)
    j = int(x / res)
    two_pi = 2.0 * math.pi
    a = yaw - two_pi * math.floor(yaw / two_pi)
    hb = int(a / two_pi * heading_bins)
    if hb >= heading_bins:
        hb = heading_bins - 1
    local = hb * 2 + (1 if direction > 0 else 0)
    if vbin_m_s > 0.0:
        local = local * VELOCITY_BINS + min(int(v / vbin_m_s), VELOCITY_BINS - 1)
    return i, j, local


@njit(cache=True, inline="always")
def find_slot(tile_dir: np.ndarray, layout: np.ndarray, i: int, j: int, local: int) -> int:
    """Pool index of a key, or -1 when its page was never touched (so the key is empty)."""
    shift = layout[L_TILE_SHIFT]
    page = tile_dir[(i >> shift) * layout[L_TILE_COLS] + (j >> shift)]
    if page < 0:
        return -1
    side_mask = (1 << shift) - 1
    cell = ((i & side_mask) << shift) + (j & side_mask)
    return page * layout[L_PAGE_KEYS] + cell * layout[L_KEYS_PER_CELL] + local


@njit(cache=True, inline="always")
def claim_slot(tile_dir: np.ndarray, layout: np.ndarray, pages: int, i: int, j: int,
               local: int) -> tuple[int, int]:
    """Pool index of a key, giving its tile the next free page (``pages``) if it has none.

    Returns ``(slot, pages in use)``; the caller guarantees the pool has room for one more.
    """
    shift = layout[L_TILE_SHIFT]
    tile = (i >> shift) * layout[L_TILE_COLS] + (j >> shift)
    page = tile_dir[tile]
    if page < 0:
        page = pages
        tile_dir[tile] = page
        pages += 1
    side_mask = (1 << shift) - 1
    cell = ((i & side_mask) << shift) + (j & side_mask)
    return page * layout[L_PAGE_KEYS] + cell * layout[L_KEYS_PER_CELL] + local, pages
