"""Elevation values no ground has: fill values, and single-cell spikes and pits.

Exported DTMs often carry a fill value with no nodata tag (−9999, −32768, the float32
minimum −3.4e38) or a lone spike from a bird or a power line. Left in, one such cell makes a
wall (or, for the guidance grids, a slope kilometres long in one step). The loaders call
:func:`mark_implausible` on every DTM they read: those cells become invalid, with a
:class:`~ompl_terrain.errors.TerrainWarning` that counts them.

* **Beyond any ground on Earth:** below :data:`MIN_ELEVATION_M` (the Dead Sea shore is at
  −430 m) or above :data:`MAX_ELEVATION_M` (Everest is 8,849 m).
* **A single-cell outlier:** a cell that differs from the median of its eight neighbours by
  more than ``spike_min_m``, from all but at most one of them by more than that (all of
  them, for a cell with fewer than seven neighbours), and by more than ``spike_mads``
  robust deviations of those neighbours (1.4826 × their median absolute deviation, at
  least ``res`` × 0.05 so that flat ground does not make every centimetre a spike). A cell
  on a cliff edge is not one: its neighbours split between the two levels, so their
  deviation is large.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit

from ompl_terrain.errors import TerrainWarning

MIN_ELEVATION_M = -500.0
MAX_ELEVATION_M = 9000.0
SPIKE_MIN_M = 10.0
"""Least difference (m) from the neighbours' median for a cell to count as a spike."""
SPIKE_MADS = 10.0
"""... and least multiple of the neighbours' robust deviation."""


@njit(cache=True)
def _spikes(z: np.ndarray, valid: np.ndarray, min_jump_m: float, n_mads: float,
            floor_m: float) -> np.ndarray:
    """Cells whose value stands out of all eight (valid) neighbours (see the module doc);
    cells with fewer than five valid neighbours are left alone."""
    rows, cols = z.shape
    out = np.zeros((rows, cols), dtype=np.bool_)
    nb = np.empty(8)
    dev = np.empty(8)
    for i in range(rows):
        for j in range(cols):
            if not valid[i, j]:
                continue
            n = 0
            far = 0  # neighbours more than min_jump_m off the cell
            for di in range(-1, 2):
                for dj in range(-1, 2):
                    a, b = i + di, j + dj
                    if (di == 0 and dj == 0) or a < 0 or a >= rows or b < 0 or b >= cols:
                        continue
                    if valid[a, b]:
                        nb[n] = z[a, b]
                        far += abs(z[a, b] - z[i, j]) > min_jump_m
                        n += 1
            # The isolation test below, first (n - far neighbours are alike): on ground it
            # fails for nearly every cell, which then skips the sorts.
            if n < 5 or n - far > (1 if n >= 7 else 0):
                continue
            vals = np.sort(nb[:n])
            med = 0.5 * (vals[(n - 1) // 2] + vals[n // 2])
            jump = abs(z[i, j] - med)
            if jump <= min_jump_m:
                continue
            # Isolated: at most one neighbour near its value (a ridge or a seam of cells at
            # one level, like a column along a data edge, is not a spike); none for a cell
            # on the map's edge or beside nodata, which has too few neighbours to tell.
            alike = 0
            for k in range(n):
                if abs(vals[k] - z[i, j]) <= min_jump_m:
                    alike += 1
            if alike > (1 if n >= 7 else 0):
                continue
            for k in range(n):
                dev[k] = abs(vals[k] - med)
            devs = np.sort(dev[:n])
            mad = 0.5 * (devs[(n - 1) // 2] + devs[n // 2])
            if jump > n_mads * max(1.4826 * mad, floor_m):
                out[i, j] = True
    return out


def implausible_cells(elevation_m: np.ndarray, valid: np.ndarray, resolution_m: float,
                      spike_min_m: float = SPIKE_MIN_M, spike_mads: float = SPIKE_MADS
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(out_of_range, spikes)``: boolean masks of valid cells beyond any ground's
    elevation, and of single-cell outliers among the rest (see the module doc)."""
    z = np.asarray(elevation_m, dtype=np.float64)
    ok = np.asarray(valid, dtype=np.bool_) & np.isfinite(z)
    out_of_range = ok & ((z < MIN_ELEVATION_M) | (z > MAX_ELEVATION_M))
    spikes = _spikes(np.ascontiguousarray(z), np.ascontiguousarray(ok & ~out_of_range),
                     float(spike_min_m), float(spike_mads), 0.05 * float(resolution_m))
    return out_of_range, spikes


def mark_implausible(elevation_m: np.ndarray, valid: np.ndarray, resolution_m: float,
                     source: str) -> np.ndarray:
    """``valid`` with implausible cells (:func:`implausible_cells`) made invalid, warning
    with their counts and ``source`` (the file) when there are any."""
    out_of_range, spikes = implausible_cells(elevation_m, valid, resolution_m)
    n_range, n_spikes = int(out_of_range.sum()), int(spikes.sum())
    if n_range or n_spikes:
        parts = []
        if n_range:
            lo = float(np.min(elevation_m[out_of_range]))
            hi = float(np.max(elevation_m[out_of_range]))
            parts.append(f"{n_range} cell(s) beyond any ground elevation "
                         f"([{MIN_ELEVATION_M:g}, {MAX_ELEVATION_M:g}] m; values "
                         f"{_fmt(lo)}..{_fmt(hi)} m: an undeclared nodata or fill value?)")
        if n_spikes:
            parts.append(f"{n_spikes} single-cell spike(s) or pit(s) more than "
                         f"{SPIKE_MIN_M:g} m off their neighbours")
        warnings.warn(f"{source}: {' and '.join(parts)} marked invalid", TerrainWarning,
                      stacklevel=3)
    return np.asarray(valid, dtype=np.bool_) & ~out_of_range & ~spikes


def _fmt(value: float) -> str:
    return f"{value:.4g}" if math.isfinite(value) else str(value)
