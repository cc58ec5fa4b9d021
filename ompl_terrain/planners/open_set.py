"""The Hybrid-A*'s open set: a 4-ary min-heap of packed ``(f, node)`` 64-bit keys.

A key is the float32 bit pattern of ``f >= 0`` in the high 32 bits and the node index in the
low 32, so one unsigned comparison orders by ``f`` and then by node (older nodes first).
Why this shape: on a search of millions of nodes the heap lives far outside the caches, and a
pop is a walk down it. Packing halves the memory a level touches (one array, not ``f`` and
``node`` side by side) and four children per node halve the levels; the four children of a
node are adjacent, 32 bytes. The price is ``f`` rounded to float32 (relative 6e-8: 9 µs at
150 s) *for ordering only*; the search keeps every node's exact ``g`` in float64.

``f`` must be non-negative (a negative float's bits would sort after every positive one).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ompl_terrain.terrain.prefetch import prefetch

_LOW32 = np.uint64(0xFFFFFFFF)


@njit(cache=True, inline="always")
def pack(f: float, node: int, scratch_f32: np.ndarray, scratch_u32: np.ndarray) -> np.uint64:
    """The heap key of ``(f, node)``; ``scratch_u32`` is a ``uint32`` view of the one-element
    ``float32`` array ``scratch_f32`` (numba has no scalar bit cast)."""
    scratch_f32[0] = f
    return (np.uint64(scratch_u32[0]) << np.uint64(32)) | np.uint64(node)


@njit(cache=True)
def make_key(f: float, node: int) -> np.uint64:
    """:func:`pack` for callers outside a kernel (allocates its own scratch)."""
    scratch = np.empty(1, dtype=np.float32)
    return pack(f, node, scratch, scratch.view(np.uint32))


@njit(cache=True, inline="always")
def node_of(key: np.uint64) -> int:
    """The node index of a heap key."""
    return int(key & _LOW32)


@njit(cache=True, inline="always")
def push(heap: np.ndarray, size: int, key: np.uint64) -> int:
    """Insert ``key`` (capacity must allow it); returns the new size."""
    i = size
    while i > 0:
        parent = (i - 1) >> 2
        pk = heap[parent]
        if pk <= key:
            break
        heap[i] = pk
        i = parent
    heap[i] = key
    return size + 1


@njit(cache=True, inline="always")
def pop(heap: np.ndarray, size: int) -> tuple[np.uint64, int]:
    """Remove the smallest key; returns ``(key, new size)``. ``size`` must be > 0."""
    top = heap[0]
    size -= 1
    if size > 0:
        key = heap[size]
        i = 0
        while True:
            c = 4 * i + 1
            if c >= size:
                break
            # The next level's 16 keys (128 bytes, three lines at most) while this one is
            # compared: one of those groups of four is read next (a hint only).
            g = 4 * c + 1
            if g < size:
                prefetch(heap, g)
                prefetch(heap, g + 8)
                prefetch(heap, g + 15)
            # The smallest of up to four children.
            best = c
            bk = heap[c]
            end = c + 4 if c + 4 <= size else size
            for k in range(c + 1, end):
                if heap[k] < bk:
                    bk = heap[k]
                    best = k
            if bk >= key:
                break
            heap[i] = bk
            i = best
        heap[i] = key
    return top, size
