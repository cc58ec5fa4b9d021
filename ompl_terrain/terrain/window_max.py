"""The maximum over a square window of a float32 grid, the edges repeating their nearest
cell: ``scipy.ndimage.maximum_filter(a, size, mode="nearest")``, exactly (a maximum rounds
nothing), for the map's gradient bounds
(:meth:`~ompl_terrain.terrain.map.TerrainMap.max_gradient_within`).

Why a kernel: a first path asks for three radii (the guidance grid's tilt walls, the
search's gradient and substep bounds) on maps of millions of cells, and scipy's filter costs
several times this one (``docs/benchmarks/first-path.md``). Here each axis is a doubling in
place: after pass ``k`` entry ``i`` holds the maximum of the ``2^k`` entries from ``i``, and
two overlapping runs of the largest power of two within the window make the window (van
Herk's idea with powers of two: ``log2(size) + 1`` comparisons per cell and axis). Rows are
done one at a time in a reused buffer, columns in strips of ``STRIP`` that stay in cache.
"""

from __future__ import annotations

import numpy as np
from numba import njit

STRIP = 64
"""Columns per strip of the vertical pass: (rows + size) x 64 float32, in cache."""


@njit(cache=True)
def window_max(a: np.ndarray, size: int) -> np.ndarray:
    """``out[i, j]`` = the maximum of ``a`` over rows ``i - h .. i + h`` and columns ``j - h
    .. j + h`` (``h = size // 2``, ``size`` odd and >= 1), indices clamped to the grid (the
    nearest edge cell repeats). ``a`` is a 2-D float32 grid (NaN-free: the gradient bounds
    are)."""
    rows, cols = a.shape
    h = size // 2
    w = 1  # the largest power of two not above size
    while 2 * w <= size:
        w *= 2
    tmp = np.empty((rows, cols), np.float32)
    line = np.empty(cols + 2 * h, np.float32)
    for i in range(rows):  # the horizontal pass, one row at a time
        for j in range(cols + 2 * h):
            line[j] = a[i, min(max(j - h, 0), cols - 1)]
        width = 1
        length = cols + 2 * h
        while width < w:
            for j in range(length - width):
                line[j] = max(line[j], line[j + width])
            length -= width
            width *= 2
        for j in range(cols):
            tmp[i, j] = max(line[j], line[j + size - w])
    out = np.empty((rows, cols), np.float32)
    strip = np.empty((rows + 2 * h, STRIP), np.float32)
    for j0 in range(0, cols, STRIP):  # the vertical pass, a strip of columns at a time
        n_c = min(STRIP, cols - j0)
        for r in range(rows + 2 * h):
            src = min(max(r - h, 0), rows - 1)
            for c in range(n_c):
                strip[r, c] = tmp[src, j0 + c]
        width = 1
        length = rows + 2 * h
        while width < w:
            for r in range(length - width):
                for c in range(STRIP):
                    strip[r, c] = max(strip[r, c], strip[r + width, c])
            length -= width
            width *= 2
        for r in range(rows):
            for c in range(n_c):
                out[r, j0 + c] = max(strip[r, c], strip[r + size - w, c])
    return out
